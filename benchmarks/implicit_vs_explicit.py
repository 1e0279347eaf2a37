"""The implicit transient (generalized-α) beside the explicit one, back to back on one thread.

Cases: the 001 1:20 cage's Fig. 8 case (scenes/gravity_cage_1to20_waves.yaml, H 0.25 m,
T 1.6 s: maximum upstream anchor tension and collar pitch) and the 000 Mediterranean cage in
waves (scenes/mediterranean_tuna_50m.yaml with H 6 m, T 10 s: peak tension of the upstream
line m180 at the collar). Each scheme runs in its own process (one Taichi runtime each, wall
time including building and compiling), the explicit one as its scene sets it, the implicit
one with ``solver.kind=implicit`` at the given step, sampling the time series at about the
explicit run's interval.

    PYTHONPATH=. python benchmarks/implicit_vs_explicit.py [--cases g20 med] [--t-end S]
        [--ramp S] [--dt-g20 5e-3] [--dt-med 0.05]

writes the cases run into ``benchmarks/results/implicit_vs_explicit.json`` (beside the
others there, each with its own ``t_end_s`` and ``ramp_s``: None = the scene's) and prints the
table.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_common import machine_info

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "implicit_vs_explicit.json"

CASES = {
    "g20": {"scene": "scenes/gravity_cage_1to20_waves.yaml",
            "set": ["waves.height_m=0.25", "waves.period_s=1.6"],
            "lines": ("up_left", "up_right"), "end": "anchor"},
    "med": {"scene": "scenes/mediterranean_tuna_50m.yaml",
            "set": ["waves.kind=regular", "waves.height_m=6", "waves.period_s=10"],
            "lines": ("m180",), "end": "fairlead"},
}

CHILD = r"""
import json, sys, time
from pathlib import Path
from taichi_cage.run import run_scene, write_json
from taichi_cage.scene import load_scene
scene = load_scene(sys.argv[1], json.loads(sys.argv[2]))
t = time.perf_counter()
s = run_scene(scene, sys.argv[3], quiet=True, threads=1)
s["wall_total_s"] = time.perf_counter() - t
write_json(Path(sys.argv[4]), s)
"""


def run_one(scene: str, sets: list[str], tmp: Path, tag: str) -> dict:
    out = tmp / tag
    summary = tmp / f"{tag}.json"
    subprocess.run([sys.executable, "-c", CHILD, str(ROOT / scene), json.dumps(sets),
                    str(out), str(summary)], check=True, cwd=ROOT,
                   env={**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"})
    return json.loads(summary.read_text())


def extract(s: dict, case: dict) -> dict:
    lines = s["moorings"]["lines"]
    key = f"{case['end']}_tension_max_N"
    peak = max(lines[n][key] for n in case["lines"] if key in lines[n])
    pitch = s.get("statistics", {}).get("collar_pitch_deg", {})
    return {"wall_s": s["wall_total_s"], "steps": s["steps"], "dt_s": s.get("solver_dt_s"),
            "peak_tension_N": peak, "pitch_max_deg": pitch.get("max"),
            "pitch_min_deg": pitch.get("min"), "message": s["message"],
            "solver": {k: v for k, v in s.items() if k.startswith("solver_")}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["g20", "med"], choices=sorted(CASES))
    ap.add_argument("--t-end", type=float, default=None, help="override solver.t_end_s")
    ap.add_argument("--ramp", type=float, default=None, help="override solver.ramp_s")
    ap.add_argument("--dt-g20", type=float, default=5e-3)
    ap.add_argument("--dt-med", type=float, default=0.05)
    args = ap.parse_args()
    # cases run before (other cases, other settings) stay in the file beside these
    previous = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    report = {"machine": machine_info(), "cases": previous.get("cases", {})}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases:
            case = CASES[name]
            base = (case["set"] + ([f"solver.t_end_s={args.t_end}"] if args.t_end else [])
                    + ([f"solver.ramp_s={args.ramp}"] if args.ramp is not None else []))
            dt = args.dt_g20 if name == "g20" else args.dt_med
            explicit = extract(run_one(case["scene"], base, Path(tmp), f"{name}_explicit"),
                               case)
            # sample about as often as the explicit run does (its check_interval × dt)
            every = max(1, round(1e-2 / dt)) if name == "g20" else max(1, round(0.1 / dt))
            implicit = extract(run_one(case["scene"], base + [
                "solver.kind=implicit", f"solver.dt_s={dt}", f"solver.check_interval={every}"],
                Path(tmp), f"{name}_implicit"), case)

            def rel(a, b):
                return (a - b) / b if a is not None and b not in (None, 0) else math.nan

            report["cases"][name] = {
                "t_end_s": args.t_end, "ramp_s": args.ramp,
                "explicit": explicit, "implicit": implicit,
                "wall_ratio_implicit_over_explicit": implicit["wall_s"] / explicit["wall_s"],
                "peak_tension_rel_diff": rel(implicit["peak_tension_N"],
                                             explicit["peak_tension_N"]),
                "pitch_max_rel_diff": rel(implicit["pitch_max_deg"], explicit["pitch_max_deg"]),
            }
            r = report["cases"][name]
            print(f"{name}: explicit {explicit['wall_s']:.1f} s, peak "
                  f"{explicit['peak_tension_N']:.4g} N; implicit (dt {dt:g} s) "
                  f"{implicit['wall_s']:.1f} s, peak "
                  f"{implicit['peak_tension_N']:.4g} N ({100 * r['peak_tension_rel_diff']:+.1f} %),"
                  f" wall ratio {r['wall_ratio_implicit_over_explicit']:.2f}", flush=True)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=2, default=str) + "\n")
    print(f"-> {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
