"""Reproduce the cage-only volume ratios of Lee, Kwon & Ji 2025 (eq. 21) and show how much each
uncertain modelling choice moves them.

    .venv/bin/python benchmarks/cage_002_study.py [--workers 2] [--out runs/study_002]

Runs ``scenes/tuna_cage.yaml`` at 0.2-0.6 m/s for the baseline and for one change at a time,
then writes ``benchmarks/results/cage_002_study.json`` and prints a Markdown table
(docs/validation.md carries it). Every variant keeps its coefficients inside their
literature ranges.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taichi_cage.batch import Job, run_jobs  # noqa: E402
from taichi_cage.output.files import write_text  # noqa: E402

SPEEDS = [0.2, 0.3, 0.4, 0.5, 0.6]

#: name → (description, overrides)
VARIANTS = {
    "baseline": ("Choo & Casarella C_n, Kim shielding, Ø50 mm rim EI, 72×14×11 meshes", []),
    "cn_const_1.2": ("constant C_n = 1.2 (docs/physics.md §5.6)", [
        "hydrodynamics.twine_drag=constant", "hydrodynamics.normal_drag_coefficient=1.2"]),
    "cn_const_1.5": ("constant C_n = 1.5 (upper end for knotted twine)", [
        "hydrodynamics.twine_drag=constant", "hydrodynamics.normal_drag_coefficient=1.5"]),
    "knots_3d": ("knots as spheres, Ø = 3 × twine, C_d 1.5 (000)", [
        "cage.net.knot_diameter_m=0.012"]),
    "shield_none": ("no shielding", ["hydrodynamics.shielding=none"]),
    "shield_0.85": ("constant 0.85 per layer (000, model scale)", [
        "hydrodynamics.shielding=constant", "hydrodynamics.shielding_factor=0.85"]),
    "rim_weight_0.75": ("lower rim 0.75 × 18,482 N", ["cage.lower_rim.weight_in_water_N=13861.5"]),
    "rim_weight_1.25": ("lower rim 1.25 × 18,482 N", ["cage.lower_rim.weight_in_water_N=23102.5"]),
    "rim_ei_x0.1": ("rim bending stiffness × 0.1", ["cage.lower_rim.bending_stiffness_factor=0.1"]),
    "rim_ei_x10": ("rim bending stiffness × 10", ["cage.lower_rim.bending_stiffness_factor=10"]),
    "bottom_slack_0.002": ("bottom net slack 0.2 %", ["cage.bottom_net_slack=0.002"]),
    "bottom_slack_0.01": ("bottom net slack 1 %", ["cage.bottom_net_slack=0.01"]),
    "mesh_coarse": ("48 × 10 × 8 virtual meshes", [
        "cage.meshes_around=48", "cage.meshes_deep=10", "cage.bottom_meshes_radial=8"]),
    "mesh_fine": ("96 × 20 × 15 virtual meshes", [
        "cage.meshes_around=96", "cage.meshes_deep=20", "cage.bottom_meshes_radial=15"]),
    "slack_reg_0": ("no slack-spring regularisation", ["solver.slack_stiffness_fraction=0"]),
    "slack_reg_1e-4": ("slack springs keep 1e-4 EA", ["solver.slack_stiffness_fraction=1e-4"]),
}


def eq21(x: float) -> float:
    """002 eq. 21: cage volume ratio (%) vs current speed x (m/s)."""
    return -147.921407 * x * x + 38.843447 * x + 88.269740


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default=str(ROOT / "runs" / "study_002"))
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    args = ap.parse_args(argv)
    scene = str(ROOT / "scenes" / "tuna_cage.yaml")
    jobs = []
    for name in args.variants:
        for u in SPEEDS:
            jobs.append(Job(scene, f"{args.out}/{name}_{u:.1f}",
                            [f"current.speed_m_s={u}", "output.snapshots=0",
                             "output.render=false", *VARIANTS[name][1]],
                            {"variant": name, "speed_m_s": u}))
    t0 = time.perf_counter()

    def progress(job, s, skipped):
        tag = "cached" if skipped else f"{s.get('wall_time_s', 0):.1f} s"
        print(f"  {job.label['variant']:>20s} {job.label['speed_m_s']:.1f} m/s: volume ratio "
              f"{s.get('volume_ratio', float('nan')):.4f} converged={s.get('converged')} "
              f"({tag}){' ' + s['error'] if s.get('error') else ''}", flush=True)

    summaries = run_jobs(jobs, args.workers, progress)
    wall = time.perf_counter() - t0
    table: dict = {}
    for job, s in zip(jobs, summaries, strict=True):
        table.setdefault(job.label["variant"], {})[f"{job.label['speed_m_s']:.1f}"] = {
            "volume_ratio_pct": 100 * s.get("volume_ratio", float("nan")),
            "drag_x_N": (s.get("drag_N") or [float("nan")])[0],
            "converged": s.get("converged"),
            "steps": s.get("steps"),
            "wall_time_s": s.get("wall_time_s"),
            "bottom_centre_depth_m": s.get("bottom_centre_depth_m"),
        }
    result = {
        "study": "002 cage volume ratio vs speed, with sensitivities",
        "machine": {"node": platform.node(), "cpu_count": os.cpu_count(),
                    "workers": args.workers, "threads_per_run": 1, "precision": "f64"},
        "study_wall_time_s": wall,
        "paper_eq21_pct": {f"{u:.1f}": eq21(u) for u in SPEEDS},
        "variants": {k: VARIANTS[k][0] for k in args.variants},
        "results": table,
    }
    out = ROOT / "benchmarks" / "results" / "cage_002_study.json"
    write_text(out, json.dumps(result, indent=2) + "\n")
    print(markdown(result))
    print(f"study wall time {wall:.0f} s with {args.workers} workers -> {out}")
    return 0


def markdown(result: dict) -> str:
    speeds = list(result["paper_eq21_pct"])
    head = "| variant | " + " | ".join(f"{u} m/s" for u in speeds) + " |"
    lines = [head, "|" + "---|" * (len(speeds) + 1)]
    lines.append("| 002 eq. 21 | " + " | ".join(f"{result['paper_eq21_pct'][u]:.1f}"
                                               for u in speeds) + " |")
    base = result["results"].get("baseline", {})
    for name, row in result["results"].items():
        cells = []
        for u in speeds:
            r = row.get(u, {})
            v = r.get("volume_ratio_pct", float("nan"))
            mark = "" if r.get("converged") else "*"
            if name == "baseline" or u not in base:
                cells.append(f"{v:.1f}{mark}")
            else:
                cells.append(f"{v:.1f} ({v - base[u]['volume_ratio_pct']:+.1f}){mark}")
        lines.append(f"| {name}: {result['variants'][name]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
