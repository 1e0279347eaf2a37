"""The egg-net cage started from the cage alone's balance, the egg net added around it as built,
against the egg-net cage from rest.

    .venv/bin/python benchmarks/egg_net_from_cage.py [--speed 0.6] [--sinker 78.5]

Runs, each a fresh ``taichi-cage run`` on one thread: the cage alone (``scenes/tuna_cage.yaml``)
at the speed; the egg-net cage (``scenes/tuna_cage_egg_net.yaml``) from rest; and the egg-net
cage from a start whose cage nodes are at the cage alone's balance (matched by their built
positions) and whose egg-net nodes are where the builder puts them, once with the first pseudo
step of a run from rest and once with the pseudo step the cage alone's solve reached (as
``solver.initial_shape`` does with a run folder). Records, per run: converged, Newton steps,
factorisations, the solve's and the process's wall time, the volume ratio and the egg-net and
cage depths, and how far each start's balance is from the one from rest. Writes
``benchmarks/results/egg_net_from_cage.json`` (machine, threads, precision) and prints a
Markdown table. The counts are the figure; times are the shared machine's.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_common import machine_info  # noqa: E402
from steady_solvers import run_scene  # noqa: E402

from taichi_cage.builders import build_structure  # noqa: E402
from taichi_cage.output.files import write_text  # noqa: E402
from taichi_cage.output.snapshots import read_snapshot, write_snapshot  # noqa: E402
from taichi_cage.scene.loader import load_scene  # noqa: E402

CAGE = ROOT / "scenes" / "tuna_cage.yaml"
EGG = ROOT / "scenes" / "tuna_cage_egg_net.yaml"
DEPTHS = ("egg_net_bottom_depth_min_m", "egg_net_bottom_depth_max_m", "bottom_centre_depth_m",
          "cage_lower_edge_depth_min_m")


def combined_start(cage_run: Path, egg_sets: list[str], folder: Path, keep_dtau: bool) -> Path:
    """A start for the egg-net cage: its cage nodes at the cage alone's balance (each matched
    to the cage-alone node built at the same place), its egg-net nodes as built. With
    ``keep_dtau`` a run folder whose summary carries the cage alone's pseudo step."""
    cage_scene = load_scene(CAGE, [s for s in egg_sets if not s.startswith("egg_net.")])
    alone, egg = build_structure(cage_scene), build_structure(load_scene(EGG, egg_sets))
    balance = read_snapshot(cage_run / "snapshots" / "final.vtu").points
    scale = 1e-9 * (1.0 + float(np.abs(egg.position_m).max()))
    x = egg.position_m.copy()
    lookup = {tuple(np.round(p / scale).astype(np.int64)): i
              for i, p in enumerate(alone.position_m)}
    matched = 0
    for i, p in enumerate(egg.position_m):
        j = lookup.get(tuple(np.round(p / scale).astype(np.int64)))
        if j is not None:
            x[i], matched = balance[j], matched + 1
    if matched != alone.n_nodes:
        raise SystemExit(f"matched {matched} of the cage's {alone.n_nodes} nodes")
    snap = folder / "snapshots" / "final.vtu"
    snap.parent.mkdir(parents=True, exist_ok=True)
    write_snapshot(snap, x, egg.springs, egg.spring_component, egg.node_component)
    if keep_dtau:
        shutil.copy(cage_run / "summary.json", folder / "summary.json")
        return folder
    return snap


def with_depths(row: dict, out: Path) -> dict:
    """``row`` with the run's depths from its summary."""
    summary = json.loads((out / "summary.json").read_text())
    return {**row, **{k: summary.get(k) for k in DEPTHS}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=0.6)
    ap.add_argument("--sinker", type=float, default=78.5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" /
                                         "egg_net_from_cage.json"))
    args = ap.parse_args(argv)
    speed = [f"current.speed_m_s={args.speed}"]
    egg_sets = speed + [f"egg_net.sinker_weight_N={args.sinker}"]
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs["cage alone, from rest"] = run_scene(CAGE, speed, str(tmp / "cage"))
        runs["egg-net cage, from rest"] = with_depths(run_scene(EGG, egg_sets,
                                                                str(tmp / "rest")), tmp / "rest")
        rest = read_snapshot(tmp / "rest" / "snapshots" / "final.vtu").points
        for keep, name in ((False, "first pseudo step as from rest"),
                           (True, "the cage alone's pseudo step")):
            start = combined_start(tmp / "cage", egg_sets, tmp / f"start_{keep}", keep)
            out = tmp / f"from_cage_{keep}"
            row = with_depths(run_scene(EGG, egg_sets + [f"solver.initial_shape={start}"],
                                        str(out)), out)
            x = read_snapshot(out / "snapshots" / "final.vtu").points
            row["largest_distance_from_rest_balance_m"] = float(
                np.linalg.norm(x - rest, axis=1).max())
            runs[f"egg-net cage from the cage alone's balance, {name}"] = row
    result = {"machine": machine_info(), "speed_m_s": args.speed, "sinker_N": args.sinker,
              "runs": runs}
    write_text(Path(args.out), json.dumps(result, indent=2) + "\n")
    print("| run | converged | factorisations | solve (s) | volume ratio | "
          "largest distance from the balance from rest (m) |\n|---|---|---|---|---|---|")
    for name, r in runs.items():
        print(f"| {name} | {r['converged']} | {r['solver_factorisations']} | "
              f"{r['wall_time_s']:.1f} | {r['volume_ratio']:.6f} | "
              f"{r.get('largest_distance_from_rest_balance_m', '')} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
