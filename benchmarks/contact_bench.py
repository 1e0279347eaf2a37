"""Contact broad phase: spatial-hash build + query against a brute-force search.

    .venv/bin/python benchmarks/contact_bench.py [--out benchmarks/results/contact_hash.json]

Two concentric cylindrical nets (the cage net and an egg net 0.4 m outside it, as in 002),
randomly deformed so that they interpenetrate, with 1e3 to 1e5 nodes per net. For each size:
the time of ``ContactSet.build`` (counting sort of panels into hashed cells, candidate lists,
panel → node lists; one thread, f64, after a warm-up; median and min of repeats with
``ti.sync()`` around each) and of an all-pairs numpy search for the same candidate pairs (up to
the size where it stays affordable), whether the two agree exactly, and the scaling exponent of
the hash (least-squares slope of log time vs log nodes).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the hash's all-pairs reference

from contact_oracles import brute_force_pairs, hashed_pairs  # noqa: E402

from taichi_cage.output.files import write_text  # noqa: E402

BRUTE_LIMIT = 3_000  # egg-net nodes above which the all-pairs search is not timed


def two_nets(n_per_net: int, seed: int = 0):
    from taichi_cage.builders import build_structure
    from taichi_cage.scene import scene_from_dict

    # columns and rows of virtual meshes with about n_per_net nodes in the egg net (4 rows per
    # metre of its 2.6 m height) and a cage net of the same column count
    na = max(8, int(round(math.sqrt(n_per_net * 2 * math.pi * 12.9 / 2.6))))
    nd_egg = max(3, n_per_net // na - 1)
    scene = scene_from_dict({
        "cage": {"meshes_around": na, "meshes_deep": max(3, int(nd_egg * 15 / 2.6)),
                 "bottom_meshes_radial": 3, "lower_rim": {"enabled": False},
                 "side_ropes": {"count": 0}, "upper_rim": {"tubes": []}},
        "egg_net": {"enabled": True, "meshes_deep": nd_egg},
    })
    model = build_structure(scene)
    rng = np.random.default_rng(seed)
    x = model.position_m + rng.normal(0, 0.1, model.position_m.shape)
    return scene, model, x


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "contact_hash.json"))
    ap.add_argument("--sizes", type=int, nargs="*", default=[300, 1000, 3000, 10000, 30000])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)

    import taichi as ti

    from taichi_cage.physics import runtime
    from taichi_cage.physics.system import make_simulation
    from taichi_cage.scene.options import physics_options

    runtime.init(threads=1)
    rows = []
    for n in args.sizes:
        scene, model, x = two_nets(n)
        sysm = make_simulation(model, physics_options(scene))
        sysm.set_state(x)
        cs = sysm.contact
        t0 = time.perf_counter()
        cs.build(sysm.x)
        ti.sync()
        compile_s = time.perf_counter() - t0
        times = []
        for _ in range(args.repeats):
            ti.sync()
            t0 = time.perf_counter()
            cs.build(sysm.x)
            ti.sync()
            times.append(time.perf_counter() - t0)
        hashed = hashed_pairs(cs)
        n_nodes = int((cs.group.to_numpy() > 0).sum())
        row = {"nodes_per_net": n, "contact_nodes": n_nodes, "panels": cs.nt,
               "candidate_pairs": len(hashed), "hash_build_s_median": float(np.median(times)),
               "hash_build_s_min": float(np.min(times)), "first_call_s": compile_s}
        if n <= BRUTE_LIMIT:
            t0 = time.perf_counter()
            brute = brute_force_pairs(cs, x)
            row["brute_force_s"] = time.perf_counter() - t0
            row["same_pairs"] = brute == hashed
        rows.append(row)
        print(f"  {n_nodes:>7d} contact nodes, {cs.nt:>7d} panels: hash "
              f"{row['hash_build_s_median'] * 1e3:8.2f} ms"
              + (f", brute force {row['brute_force_s']:8.2f} s, same pairs "
                 f"{row['same_pairs']}" if "brute_force_s" in row else ""), flush=True)
    logn = np.log([r["contact_nodes"] for r in rows])
    logt = np.log([r["hash_build_s_min"] for r in rows])
    slope = float(np.polyfit(logn, logt, 1)[0]) if len(rows) > 1 else math.nan
    result = {"benchmark": "contact broad phase (hash build + query) vs brute force",
              "machine": {"node": platform.node(), "cpu_count": os.cpu_count(), "threads": 1,
                          "precision": "f64"},
              "rows": rows, "hash_scaling_exponent": slope}
    out = Path(args.out)
    write_text(out, json.dumps(result, indent=2) + "\n")
    print(f"hash scaling exponent {slope:.3f} -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
