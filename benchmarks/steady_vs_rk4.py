"""Time to the steady state: the steady solver against RK4 at 002's dt = 5e-5 s.

The case is 002's tuna cage with its egg collection net at 0.6 m/s with 78.5 N sinkers
(`scenes/tuna_cage_egg_net.yaml`). Both runs go through `taichi-cage run` (one thread, f64);
RK4 starts from the undeformed nets with the current ramped up over `solver.ramp_s` and runs
`--t-end` seconds of physical time. The report: wall time of each, RK4 steps per second, the
final metrics side by side, and when RK4's volume settled (the last time its volume was more
than `--settle` of the final value away from it).

    .venv/bin/python benchmarks/steady_vs_rk4.py --out benchmarks/results/steady_vs_rk4.json
    .venv/bin/python benchmarks/steady_vs_rk4.py --rk4-run runs/rk4_egg_06 --steady-run runs/s06

The RK4 run takes about an hour on one core; pass finished run folders to only compare.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taichi_cage.output.files import write_text  # noqa: E402

CASE = ["current.speed_m_s=0.6", "egg_net.sinker_weight_N=78.5", "output.render=false"]
METRICS = ("volume_ratio", "egg_net_bottom_depth_upstream_m",
           "egg_net_bottom_depth_downstream_m", "bottom_centre_depth_m", "max_tension_N",
           "max_penetration_m")


def run(out: Path, overrides: list[str]) -> dict:
    from taichi_cage.run import run_scene
    from taichi_cage.scene import load_scene

    scene = load_scene(ROOT / "scenes" / "tuna_cage_egg_net.yaml", overrides=CASE + overrides)
    return run_scene(scene, out, render=False, quiet=False, threads=1)


def settle_time(timeseries: Path, tolerance: float) -> dict:
    """When the volume last left the band ``final × (1 ± tolerance)``."""
    rows = list(csv.DictReader(open(timeseries)))
    t = [float(r["time_s"]) for r in rows]
    v = [float(r["volume_m3"]) for r in rows]
    final = v[-1]
    last_out = 0.0
    for ti, vi in zip(t, v, strict=True):
        if abs(vi - final) > tolerance * abs(final):
            last_out = ti
    return {"settled_at_s": last_out, "tolerance": tolerance, "t_end_s": t[-1],
            "settled_before_end": last_out < t[-1]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/steady_vs_rk4.json"))
    ap.add_argument("--rk4-run", help="finished RK4 run folder (skip running it)")
    ap.add_argument("--steady-run", help="finished steady run folder (skip running it)")
    ap.add_argument("--t-end", type=float, default=40.0, help="RK4 physical time [s]")
    ap.add_argument("--settle", type=float, default=1e-2,
                    help="relative volume band for 'settled'")
    ap.add_argument("--rk4-paused-s", type=float, default=0.0,
                    help="seconds the RK4 process was stopped (SIGSTOP), left out of its wall")
    args = ap.parse_args(argv)
    work = ROOT / "runs" / "steady_vs_rk4"
    steady_dir = Path(args.steady_run) if args.steady_run else work / "steady"
    rk4_dir = Path(args.rk4_run) if args.rk4_run else work / "rk4"
    if not args.steady_run:
        run(steady_dir, ["solver.kind=steady", "output.snapshots=0"])
    if not args.rk4_run:
        run(rk4_dir, ["solver.kind=rk4", "solver.dt_s=5e-5", f"solver.t_end_s={args.t_end}",
                      "solver.check_interval=10000", "output.snapshots=0"])
    steady = json.loads((steady_dir / "summary.json").read_text())
    rk4 = json.loads((rk4_dir / "summary.json").read_text())
    result = {
        "case": CASE, "machine": {"node": platform.node(), "cpus": os.cpu_count(),
                                  "processor": platform.processor()},
        "threads": 1, "precision": "f64",
        "steady": {"wall_s": steady["wall_time_s"], "iterations": steady["steps"],
                   "converged": steady["converged"]},
        "rk4": {"wall_s": rk4["wall_time_s"] - args.rk4_paused_s, "steps": rk4["steps"],
                "paused_s": args.rk4_paused_s, "interrupted": rk4.get("interrupted", False),
                "sim_time_s": rk4["sim_time_s"], "dt_s": rk4.get("solver_dt_s"),
                "steps_per_s": rk4["steps"] / (rk4["wall_time_s"] - args.rk4_paused_s),
                **settle_time(rk4_dir / "timeseries.csv", args.settle)},
        "metrics": {k: {"steady": steady.get(k), "rk4": rk4.get(k)} for k in METRICS},
    }
    result["speed_up"] = result["rk4"]["wall_s"] / steady["wall_time_s"]
    out = Path(args.out)
    write_text(out, json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
