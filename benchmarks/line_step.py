"""The line step against the general step on the benchmark's chains, side by side in one process.

    .venv/bin/python benchmarks/line_step.py [--nodes 10000 100000] [--rounds 3]

For each thread count (1 and 2, each in a fresh process) and chain size: the library's
symplectic Euler on one simulation with two integrators, ``SymplecticEulerIntegrator(sim)``
(a line alone takes the line step: one parallel loop over blocks of nodes) and
``SymplecticEulerIntegrator(sim, line_path=False)`` (the general step: spring pass, then
gather and update), timed alternately, ``rounds`` times each, in both modes (one launch a
step with ping-pong buffers; the serial batch). Each figure is the best over the rounds of
:func:`bench_common.measure`'s best. Side by side in one process, so the ratios are the
figure; the shared machine moves absolute times between processes. Writes
``benchmarks/results/line_step.json`` (machine, threads, precision) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_common import machine_info  # noqa: E402

from taichi_cage.output.files import write_text  # noqa: E402

MODES = ("one launch a step", "serial batch")


def _runners(ti, sim, se, dt):
    """``run(k)`` for both modes of the integrator ``se`` on ``sim``: k steps with one launch
    a step (ping-pong between the state and the scratch state), and k in one serial batch."""
    parity = [0]
    a = se.scratch

    def pingpong(k):
        for _ in range(k):
            if parity[0] % 2 == 0:
                se.step(sim.x, sim.v, a.x, a.v, dt, 1.0)
            else:
                se.step(a.x, a.v, sim.x, sim.v, dt, 1.0)
            parity[0] += 1
        ti.sync()

    def batch(k):
        se.steps_serial(k, dt, 0.0, 0.0, 0)
        ti.sync()

    return pingpong, batch


def child(threads: int, nodes: list[int], rounds: int) -> dict:
    """Times in ms, {nodes: {step kind: {mode: best}}}, measured in this process."""
    from taichi_cage.physics import runtime

    runtime.init("cpu", threads=threads, precision="f64")
    import taichi as ti
    from bench_common import chain_dt, chain_model, measure
    from bench_workers import _make_system

    from taichi_cage.solvers.explicit import SymplecticEulerIntegrator

    out = {}
    for n in nodes:
        model, dt = chain_model(n), chain_dt(n)
        sim = _make_system(model)
        sim.set_current((0.0, 0.0, 0.0))
        steps = {"line": SymplecticEulerIntegrator(sim),
                 "general": SymplecticEulerIntegrator(sim, line_path=False)}
        if not steps["line"].line or steps["general"].line:
            raise SystemExit("the chain did not take the line step")
        best = {k: {m: float("inf") for m in MODES} for k in steps}
        for _ in range(rounds):
            for kind, se in steps.items():
                for mode, run in zip(MODES, _runners(ti, sim, se, dt), strict=True):
                    t = measure(run, 5, 0.3)["min_s"] * 1e3
                    best[kind][mode] = min(best[kind][mode], t)
        out[str(n)] = best
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, nargs="+", default=[10000, 100000])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        print("RESULT " + json.dumps(child(args.child, args.nodes, args.rounds)))
        return 0
    results = {}
    for threads in args.threads:
        cmd = [sys.executable, __file__, "--child", str(threads), "--rounds",
               str(args.rounds), "--nodes", *map(str, args.nodes)]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=True)
        line = [x for x in done.stdout.splitlines() if x.startswith("RESULT ")][-1]
        results[str(threads)] = json.loads(line[7:])
    write_text(ROOT / "benchmarks" / "results" / "line_step.json",
               json.dumps({"machine": machine_info(max(args.threads), "f64"),
                           "threads": args.threads, "precision": "f64",
                           "rounds": args.rounds, "ms": results}, indent=2) + "\n")
    print("| chain nodes | threads | mode | line step (ms) | general step (ms) | general / line |")
    print("|---|---|---|---|---|---|")
    for threads, per in results.items():
        for n, kinds in per.items():
            for mode in MODES:
                line, general = kinds["line"][mode], kinds["general"][mode]
                print(f"| {int(n):,} | {threads} | {mode} | {line:.3f} | {general:.3f} "
                      f"| {general / line:.2f}× |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
