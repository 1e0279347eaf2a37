"""000 §3.5: the moored 50 m Mediterranean tuna cage, 0.7 m/s current alone and with regular
waves (H 6 m, T 10 s, running with the current). 000 (Fig. 17) finds the maximum tension on
the "upper side" mooring line at point A raised by 180 % (2.8x) by the waves.

"Upper side" is read as the upstream side (the line the current pulls on; 000's model tests
put their load cells on "the upper part of the front and rear mooring lines", i.e. near the
cage): our line m180, at its collar end (the fairlead tension). Both cases run the same
transient (scenes/mediterranean_tuna_50m.yaml: symplectic Euler, 20 s ramp-up of current and
waves together, by default 300 s as 000's Fig. 17); the statistics are those after the
ramp-up. The ratio is the waves' peak over the current-only peak; the current-only mean and
final values are reported beside it (the current alone should settle, so they should agree).
Criterion: our ratio within 30 % of 000's 2.8.

    PYTHONPATH=. python benchmarks/mediterranean_000.py [--out DIR] [--t-end 300]

writes ``DIR/current/`` and ``DIR/waves/`` (run directories) and
``benchmarks/results/mediterranean_000.json``, and prints the table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taichi_cage.run import run_scene  # noqa: E402
from taichi_cage.scene import load_scene  # noqa: E402

SCENE = ROOT / "scenes" / "mediterranean_tuna_50m.yaml"
UPSTREAM = "m180"  # the current comes from 180°: 000's "upper side" line
PAIR = ("m135", "m225")
#: 000 §3.5 / Fig. 17: waves + 0.7 m/s current raise the peak upper-line tension by 180 %
PAPER_RATIO = 2.8
CASES = {"current": ["waves.kind=none"],
         "waves": ["waves.kind=regular", "waves.height_m=6", "waves.period_s=10"]}


def case_result(summary: dict) -> dict:
    st = summary["statistics"]
    lines = summary["moorings"]["lines"]

    def rng(key):
        return {"min": st[key]["min"], "max": st[key]["max"], "mean": st[key]["mean"]}

    return {
        "upstream_fairlead_N": {k: lines[UPSTREAM][f"fairlead_tension_{k}N"]
                                for k in ("max_", "mean_", "")},
        "upstream_anchor_max_N": lines[UPSTREAM]["anchor_tension_max_N"],
        "pair_fairlead_max_N": {n: lines[n]["fairlead_tension_max_N"] for n in PAIR},
        "all_fairlead_max_N": {n: v["fairlead_tension_max_N"] for n, v in lines.items()},
        "collar_heave_m": rng("collar_heave_m"),
        "collar_surge_m": rng("collar_surge_m"),
        "collar_pitch_deg": rng("collar_pitch_deg"),
        "volume_m3": {"initial": summary["volume_initial_m3"], "final": summary["volume_m3"],
                      **rng("volume_m3")},
        "drag_x_N": rng("drag_x_N"),
        "stats_from_s": st["from_s"],
        "sim_time_s": summary["sim_time_s"],
        "wall_time_s": summary["wall_time_s"],
        "dt_s": summary["solver_dt_s"],
        "stable_dt_s": summary["solver_stable_dt_s"],
        "n_nodes": summary["n_nodes"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/mediterranean_000")
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results"
                                             / "mediterranean_000.json"))
    args = ap.parse_args(argv)
    res = {"scene": str(SCENE.relative_to(ROOT)), "t_end_s": args.t_end,
           "upstream_line": UPSTREAM, "paper_ratio": PAPER_RATIO, "cases": {}}
    for name, sets in CASES.items():
        scene = load_scene(SCENE, sets + [f"solver.t_end_s={args.t_end}"])
        t0 = time.perf_counter()
        summary = run_scene(scene, Path(args.out) / name, quiet=True, threads=1)
        res["cases"][name] = case_result(summary)
        print(f"{name}: {time.perf_counter() - t0:.0f} s wall", flush=True)
    c, w = res["cases"]["current"], res["cases"]["waves"]
    ratio = w["upstream_fairlead_N"]["max_"] / c["upstream_fairlead_N"]["max_"]
    res["ratio"] = ratio
    res["ratio_vs_current_mean"] = (w["upstream_fairlead_N"]["max_"]
                                    / c["upstream_fairlead_N"]["mean_"])
    res["ratio_error_vs_paper"] = ratio / PAPER_RATIO - 1.0
    res["within_30_percent"] = abs(res["ratio_error_vs_paper"]) <= 0.30
    Path(args.results).parent.mkdir(parents=True, exist_ok=True)
    Path(args.results).write_text(json.dumps(res, indent=2) + "\n")
    print("| quantity | current 0.7 m/s | + waves H 6 m, T 10 s | ratio | 000 |")
    print("|---|---:|---:|---:|---:|")
    print(f"| peak upstream ({UPSTREAM}) fairlead tension | "
          f"{c['upstream_fairlead_N']['max_'] / 1e3:.1f} kN | "
          f"{w['upstream_fairlead_N']['max_'] / 1e3:.1f} kN | {ratio:.2f} | {PAPER_RATIO} |")
    for key, unit in (("collar_heave_m", "m"), ("collar_surge_m", "m"),
                      ("collar_pitch_deg", "deg"), ("volume_m3", "m3")):
        print(f"| {key} min..max | {c[key]['min']:.2f}..{c[key]['max']:.2f} {unit} | "
              f"{w[key]['min']:.2f}..{w[key]['max']:.2f} {unit} | | |")
    print(f"ratio {ratio:.2f} vs 000 {PAPER_RATIO}: {100 * res['ratio_error_vs_paper']:+.0f} % "
          f"({'within' if res['within_30_percent'] else 'outside'} 30 %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
