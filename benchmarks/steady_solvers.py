"""Newton statics against dynamic relaxation, side by side on the same machine.

    .venv/bin/python benchmarks/steady_solvers.py [--speeds 0.2 0.3 0.4 0.5 0.6] [--kinds steady]

For each current speed the 002 cage alone (``scenes/tuna_cage.yaml``, 2305 nodes) is solved by
``solver.kind: relaxation`` and then by ``steady`` (Newton), each in a fresh process on one
thread (wall time includes building and compiling, as a user sees it), back to back so that
both see the same machine. Writes ``benchmarks/results/steady_solvers.json`` (machine,
threads, precision, per run: wall time, iterations or Newton steps, volume ratio, drag,
largest tension, stop message; for Newton its factorisations and the shielding's last change)
and prints a Markdown table.

With ``--cases`` (the default) the default steady solver also runs, each in a fresh process:
the 0.6 m/s cage started from the 0.5 m/s balance (``solver.initial_shape``), the egg-net
cage at 0.6 m/s with 78.5 N sinkers, and ``scenes/example_40m_three_lines.yaml``. Every run
records its process's wall time (``cli_s``: start-up, solve and files, as a user's
``taichi-cage run`` takes it) beside the solve's own.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_common import machine_info  # noqa: E402

from taichi_cage.output.files import write_text  # noqa: E402

SCENE = ROOT / "scenes" / "tuna_cage.yaml"
KINDS = ("relaxation", "steady")


KEEP = ("converged", "message", "steps", "wall_time_s", "volume_ratio", "drag_N",
        "max_tension_N", "solver_max_relative_residual", "solver_rejected_steps",
        "solver_factorisations", "solver_shielding_refreshes", "solver_shielding_last_change",
        "warnings")


def run_scene(scene: Path, sets: list[str], out: str) -> dict:
    """One ``taichi-cage run`` of ``scene`` in a fresh process on one thread into ``out``."""
    cmd = [sys.executable, "-m", "taichi_cage.cli", "run", str(scene), "--out", out,
           "--quiet", "--set", "output.snapshots=0", "--set", "output.render=false",
           "--set", "solver.threads=1", *sum((["--set", e] for e in sets), [])]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    cli_s = time.perf_counter() - start
    summary = json.loads((Path(out) / "summary.json").read_text())
    return {"exit_code": proc.returncode, "cli_s": cli_s, **{k: summary.get(k) for k in KEEP}}


def run(kind: str, speed: float, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        return run_scene(SCENE, [f"solver.kind={kind}", f"current.speed_m_s={speed}", *extra],
                         tmp)


def cases(extra: list[str]) -> list[dict]:
    """The other runs of the table, with the default steady solver."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        before = str(Path(tmp) / "at_0.5")
        run_scene(SCENE, ["current.speed_m_s=0.5", *extra], before)
        out.append({"case": "002 cage 0.6 m/s from the 0.5 m/s balance",
                    **run_scene(SCENE, ["current.speed_m_s=0.6",
                                        f"solver.initial_shape={before}", *extra],
                                str(Path(tmp) / "from_0.5"))})
        out.append({"case": "egg-net cage 0.6 m/s, 78.5 N sinkers",
                    **run_scene(ROOT / "scenes" / "tuna_cage_egg_net.yaml",
                                ["current.speed_m_s=0.6", "egg_net.sinker_weight_N=78.5",
                                 *extra], str(Path(tmp) / "egg"))})
        out.append({"case": "40 m example, three lines",
                    **run_scene(ROOT / "scenes" / "example_40m_three_lines.yaml", extra,
                                str(Path(tmp) / "example"))})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.5, 0.6])
    ap.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    ap.add_argument("--set", action="append", default=[], help="extra scene overrides")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" /
                                         "steady_solvers.json"))
    ap.add_argument("--no-cases", dest="cases", action="store_false",
                    help="only the speed table of the 002 cage")
    args = ap.parse_args(argv)
    rows = []
    for speed in args.speeds:
        row = {"speed_m_s": speed}
        for kind in args.kinds:
            row[kind] = run(kind, speed, args.set)
            r = row[kind]
            print(f"{speed} m/s {kind:10s} converged={r['converged']} steps={r['steps']} "
                  f"wall={r['wall_time_s']:.1f} s volume ratio={r['volume_ratio']:.5f}",
                  flush=True)
        rows.append(row)
    other = cases(args.set) if args.cases else []
    result = {"machine": machine_info(),
              "scene": str(SCENE.relative_to(ROOT)), "overrides": args.set, "rows": rows,
              "cases": other}
    write_text(Path(args.out), json.dumps(result, indent=2) + "\n")
    print("\n| speed (m/s) | " + " | ".join(f"{k}: steps, factorisations, wall (s), volume ratio"
                                          for k in args.kinds) + " |\n|---|"
          + "---|" * len(args.kinds))
    for row in rows:
        cells = [f"{r['steps']}, {r.get('solver_factorisations') or '-'}, "
                 f"{r['wall_time_s']:.1f}, {r['volume_ratio']:.7f}"
                 for r in (row[k] for k in args.kinds)]
        print(f"| {row['speed_m_s']} | " + " | ".join(cells) + " |")
    if other:
        print("\n| case | converged | factorisations | solve (s) | CLI run (s) | volume ratio |"
              " shielding's last change |\n|---|---|---|---|---|---|---|")
    for c in other:
        print(f"| {c['case']} | {c['converged']} | {c['solver_factorisations']} | "
              f"{c['wall_time_s']:.1f} | {c['cli_s']:.1f} | {c['volume_ratio']:.7f} | "
              f"{c['solver_shielding_last_change']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
