"""Farm scale (docs/validation.md, farm scale): the 2 x 4 farm as shipped (coarse nets), the
20-cage 4 x 5 farm and, with ``--default-resolution``, the 2 x 4 farm with its cages at the
cage schema's default resolution (72 x 14 x 11 virtual meshes, 002's 24 side ropes). Each case
is a steady CLI run on one thread in a process of its own (a fresh Taichi runtime and heap), so
that its peak resident memory is its own: nodes, springs, the structure's build time (numpy,
timed apart before the run), the run's wall time (build, compile and solve), Newton steps,
factorisations, whether it converged and with which message, the shielding's last change.

    PYTHONPATH=. .venv/bin/python benchmarks/farm_scale.py [--default-resolution]

writes benchmarks/results/farm_scale.json and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_common import machine_info, rows_from_children  # noqa: E402

from taichi_cage.output.files import write_text  # noqa: E402

#: the cage schema's own resolution (cage.meshes_around, meshes_deep, bottom_meshes_radial;
#: side_ropes.count null = 002's 24), against the shipped farms' 12 x 3 x 3
DEFAULT_RESOLUTION = ["cage.meshes_around=72", "cage.meshes_deep=14",
                      "cage.bottom_meshes_radial=11", "cage.side_ropes.count=null"]
CASES = {
    "farm_2x4": ("farm_2x4.yaml", []),
    "farm_4x5": ("farm_4x5.yaml", []),
    "farm_2x4_default_resolution": ("farm_2x4.yaml", DEFAULT_RESOLUTION),
}
RESULTS = ROOT / "benchmarks" / "results" / "farm_scale.json"


def run_case(name: str) -> dict:
    """One case in this (fresh) process: the build timed on its own, then the CLI's steady run
    into a scratch folder; its summary's counts and this process's peak resident memory."""
    from taichi_cage.builders import build_structure
    from taichi_cage.cli import main
    from taichi_cage.scene.loader import load_scene

    file, overrides = CASES[name]
    scene_path = ROOT / "scenes" / file
    t0 = time.perf_counter()
    model = build_structure(load_scene(scene_path, overrides))
    build_s = time.perf_counter() - t0
    del model
    sets = [a for kv in overrides + ["output.render=false"] for a in ("--set", kv)]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        main(["run", str(scene_path), "--out", str(out), "--threads", "1", "--quiet", *sets])
        s = json.loads((out / "summary.json").read_text())
    return {"case": name, "scene": f"scenes/{file}", "overrides": overrides,
            "nodes": s["n_nodes"], "springs": s["n_springs"], "build_s": round(build_s, 2),
            "wall_s": round(s["wall_time_s"], 1), "newton_steps": s["steps"],
            "factorisations": s.get("solver_factorisations"), "converged": s["converged"],
            "message": s["message"],
            "shielding_refreshes": s.get("solver_shielding_refreshes"),
            "shielding_last_change": s.get("solver_shielding_last_change"),
            # ru_maxrss is in KiB on Linux
            "peak_rss_MiB": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}


def table(rows: list[dict]) -> str:
    head = ("| case | nodes | springs | build [s] | run wall [s] | Newton steps | "
            "factorisations | converged | shielding last change | peak RSS [MiB] |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "\n".join(
        f"| {r['case']} | {r['nodes']} | {r['springs']} | {r['build_s']} | {r['wall_s']} | "
        f"{r['newton_steps']} | {r['factorisations']} | {r['converged']} | "
        f"{r['shielding_last_change']:.2g} | {r['peak_rss_MiB']} |" for r in rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--default-resolution", action="store_true",
                    help="also the 2 x 4 farm at the cage schema's default resolution (long)")
    ap.add_argument("--child", choices=sorted(CASES), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:  # one case in its own process: its row on the last line
        print(json.dumps(run_case(args.child)), flush=True)
        return
    names = ["farm_2x4", "farm_4x5"] + (["farm_2x4_default_resolution"]
                                        if args.default_resolution else [])
    rows = rows_from_children(__file__, [["--child", n] for n in names], cwd=ROOT)
    write_text(RESULTS, json.dumps({"machine": machine_info(threads=1), "cases": rows},
                                   indent=1) + "\n")
    print(table(rows))


if __name__ == "__main__":
    main()
