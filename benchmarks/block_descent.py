"""How a per-node block method would converge on the Newton solvers' own step matrices.

    .venv/bin/python benchmarks/block_descent.py [--sweeps 5000]

Vertex Block Descent (Chen et al., SIGGRAPH 2024) needs no global factorisation: it visits
the nodes in graph-colour order and takes, for each, a 3×3 Newton step on that node's block
of the step's energy with its neighbours held. On a linearised step that is one sweep of
node-block Gauss–Seidel on the step matrix A (the colour order is another ordering of the
same sweep). So its cost per solve is (sweeps needed) × (one pass over every node's force
and 3×3 block, at least a force evaluation), against one sparse LU and its solve.

The matrices are the ones the solvers factorise, captured from real runs:

- ``cage_first`` / ``cage_balance``: the first and the last pseudo step of Newton statics on
  the 002 cage alone at 0.6 m/s (``scenes/tuna_cage_egg_net.yaml`` with the egg net off,
  2305 nodes), −∂F/∂x + C/Δτ + M/Δτ² at Δτ = 0.05 s and at the balance (Δτ in the hundreds
  of seconds);
- ``g20_implicit``: the implicit generalized-α step matrix of the 001 1:20 cage in waves
  (H 0.25 m, T 1.6 s, Δt 5 ms) at t = 0.5 s.

For each: the relative residual ‖b − A x‖/‖b‖ after 1, 10, 100, 1000 and ``--sweeps`` node-block
Gauss–Seidel sweeps from x = 0 (b a seeded random vector; the solvers stop GMRES at 1e-3 of
‖b‖, ``linear.KRYLOV_RTOL``), SuperLU's factorisation and solve as the solvers call them
(best of 3), and one force evaluation of that model (best of 20) as a floor for a sweep's
cost. Writes ``benchmarks/results/block_descent.json`` (machine, threads, precision) and
prints a Markdown table.
"""

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_common import best_of, machine_info, rows_from_children  # noqa: E402

from taichi_cage.output.files import write_text  # noqa: E402

CASES = {
    "cage_first": ("tuna_cage_egg_net.yaml", "steady",
                   ["egg_net.enabled=false", "current.speed_m_s=0.6"], "first"),
    "cage_balance": ("tuna_cage_egg_net.yaml", "steady",
                     ["egg_net.enabled=false", "current.speed_m_s=0.6"], "last"),
    "g20_implicit": ("gravity_cage_1to20_waves.yaml", "implicit",
                     ["waves.height_m=0.25", "waves.period_s=1.6", "solver.kind=implicit",
                      "solver.dt_s=5e-3", "solver.t_end_s=0.5"], "last"),
}
MARKS = (1, 10, 100, 1000)


def captured_matrix(scene_file: str, module: str, overrides: list[str], which: str):
    """(the step matrix the solver factorised first or last in a run of the scene, the
    simulation's force-evaluation time)."""
    from taichi_cage.run import simulate
    from taichi_cage.scene import load_scene
    from taichi_cage.solvers import implicit, newton

    solver_module = {"steady": newton, "implicit": implicit}[module]
    real = solver_module.factorise
    seen = []

    def factorise(a):
        seen.append(a.copy())
        return real(a)

    solver_module.factorise = factorise
    try:
        scene = load_scene(ROOT / "scenes" / scene_file,
                           overrides + ["output.snapshots=0", "output.render=false"])
        outcome = simulate(scene, None, quiet=True, threads=1)
    finally:
        solver_module.factorise = real
    matrix = seen[0] if which == "first" else seen[-1]
    return matrix.tocsr(), outcome


def block_gauss_seidel(a: sp.csr_matrix, b: np.ndarray, sweeps: int) -> dict:
    """Relative residuals of node-block (3×3) Gauss–Seidel sweeps x ← x + L⁻¹(b − A x), L the
    block lower triangle of A (its diagonal blocks whole), at the sweeps of MARKS and the
    last."""
    coo = a.tocoo()
    keep = coo.row // 3 >= coo.col // 3
    lower = sp.csc_matrix((coo.data[keep], (coo.row[keep], coo.col[keep])), shape=a.shape)
    # block lower triangular in this order: its LU without reordering has no fill
    lu = spla.splu(lower, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                   options={"SymmetricMode": True})
    x = np.zeros_like(b)
    norm = float(np.linalg.norm(b))
    out = {}
    for k in range(1, sweeps + 1):
        x += lu.solve(b - a @ x)
        if k in MARKS or k == sweeps:
            out[str(k)] = float(np.linalg.norm(b - a @ x) / norm)
    return out


def measure(name: str, sweeps: int) -> dict:
    from taichi_cage.physics import runtime
    from taichi_cage.physics.system import make_simulation
    from taichi_cage.solvers.linear import factorise

    scene_file, module, overrides, which = CASES[name]
    a, outcome = captured_matrix(scene_file, module, overrides, which)
    b = np.random.default_rng(2024).standard_normal(a.shape[0])
    factor, lu = best_of(lambda: factorise(a), 3)
    solve, _ = best_of(lambda: lu.solve(b), 3)
    # one force evaluation of the same model at the run's last state
    runtime.init("cpu", 1, "f64")
    from taichi_cage.scene.options import physics_options

    sim = make_simulation(outcome.model, physics_options(outcome.scene))
    sim.set_state(outcome.positions)
    sim.evaluate_forces(1.0, 0)
    force, _ = best_of(lambda: (sim.evaluate_forces(1.0, 0), sim.force.to_numpy()), 20)
    return {"case": name, "nodes": int(outcome.model.n_nodes), "dof": int(a.shape[0]),
            "nonzeros": int(a.nnz), "superlu_factorise_s": factor, "superlu_solve_s": solve,
            "force_evaluation_s": force,
            "block_gauss_seidel_relative_residual": block_gauss_seidel(a, b, sweeps)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--sweeps", type=int, default=5000)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "block_descent.json"))
    args = ap.parse_args(argv)
    if args.child:  # one case per process: a fresh Taichi runtime
        print(json.dumps(measure(args.child, args.sweeps)))
        return 0
    rows = rows_from_children(__file__, [["--child", name, "--sweeps", str(args.sweeps)]
                                         for name in args.cases], ROOT)
    write_text(Path(args.out), json.dumps({"machine": machine_info(), "sweeps": args.sweeps,
                                           "rows": rows}, indent=2) + "\n")
    marks = [str(k) for k in MARKS if k < args.sweeps] + [str(args.sweeps)]
    print("| matrix | nodes | DOF | SuperLU factorise / solve (ms) | force evaluation (ms) | "
          + " | ".join(f"residual after {k} sweeps" for k in marks) + " |")
    print("|---|---|---|---|---|" + "---|" * len(marks))
    for r in rows:
        res = r["block_gauss_seidel_relative_residual"]
        print(f"| {r['case']} | {r['nodes']} | {r['dof']} | "
              f"{1e3 * r['superlu_factorise_s']:.1f} / {1e3 * r['superlu_solve_s']:.2f} | "
              f"{1e3 * r['force_evaluation_s']:.2f} | "
              + " | ".join(f"{res[k]:.2g}" for k in marks) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
