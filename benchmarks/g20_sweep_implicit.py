"""The 24-case 001 sweep (scenes/sweeps/gravity_cage_1to20.yaml) run implicitly, beside the
explicit sweep's table.

    taichi-cage sweep scenes/sweeps/gravity_cage_1to20.yaml --out runs/g20_implicit \\
        --workers 2 --set solver.kind=implicit --set solver.dt_s=5e-3 \\
        --set solver.check_interval=2
    PYTHONPATH=. python benchmarks/g20_sweep_implicit.py runs/g20_implicit/results.csv

copies that results.csv to ``benchmarks/results/gravity_cage_1to20_sweep_implicit.csv``,
writes ``gravity_cage_1to20_sweep_implicit.json`` (per case: the upstream anchor peak F_max
and the collar pitch extremes of both schemes, their relative differences, the run times) and
prints the Markdown table of docs/validation.md. The explicit table is
``benchmarks/results/gravity_cage_1to20_sweep.csv`` (symplectic Euler at 4e-5 s).
"""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

from bench_common import machine_info

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
EXPLICIT = RESULTS / "gravity_cage_1to20_sweep.csv"
IMPLICIT = RESULTS / "gravity_cage_1to20_sweep_implicit.csv"
UPSTREAM = ("max_anchor_tension_up_left_N", "max_anchor_tension_up_right_N")


def _rows(path: Path) -> dict[tuple[str, float], dict]:
    with open(path, newline="") as f:
        return {(r["group"], float(r["current.speed_m_s"])): r for r in csv.DictReader(f)}


def _f(row: dict, key: str) -> float:
    return float(row[key])


def main(argv: list[str]) -> int:
    if argv:
        shutil.copyfile(argv[0], IMPLICIT)
    explicit, implicit = _rows(EXPLICIT), _rows(IMPLICIT)
    cases = []
    for key in sorted(explicit):
        e, i = explicit[key], implicit.get(key)
        if i is None or i.get("status") == "failed" or not i.get(UPSTREAM[0]):
            cases.append({"group": key[0], "current_m_s": key[1], "implicit": None})
            continue
        case = {"group": key[0], "current_m_s": key[1]}
        for name, row in (("explicit", e), ("implicit", i)):
            case[name] = {"f_max_N": max(_f(row, k) for k in UPSTREAM),
                          "pitch_max_deg": _f(row, "max_collar_pitch_deg"),
                          "pitch_min_deg": _f(row, "min_collar_pitch_deg"),
                          "wall_s": _f(row, "wall_time_s")}
        for q in ("f_max_N", "pitch_max_deg", "pitch_min_deg"):
            case[f"{q}_rel_diff"] = case["implicit"][q] / case["explicit"][q] - 1.0
        cases.append(case)
    done = [c for c in cases if c["implicit"] is not None]
    summary = {
        "machine": machine_info(),
        "explicit": "symplectic Euler, dt 4e-5 s (the scene's)",
        "implicit": "generalized-α, dt 5e-3 s, rho_inf 0 (solver.kind=implicit)",
        "cases_run": len(done), "cases": cases,
        "largest_abs_rel_diff": {q: max((abs(c[f"{q}_rel_diff"]) for c in done), default=None)
                                 for q in ("f_max_N", "pitch_max_deg", "pitch_min_deg")},
        "wall_s_total": {s: sum(c[s]["wall_s"] for c in done) for s in ("explicit", "implicit")},
    }
    (RESULTS / "gravity_cage_1to20_sweep_implicit.json").write_text(
        json.dumps(summary, indent=2) + "\n")
    print("| No. | current (cm/s) | F_max explicit / implicit (N) | diff | pitch + explicit / "
          "implicit (°) | pitch − explicit / implicit (°) | run time explicit / implicit (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for c in cases:
        no, cm = c["group"][-2:], round(100 * c["current_m_s"])
        if c["implicit"] is None:
            print(f"| {no} | {cm} | not run | | | | |")
            continue
        e, i = c["explicit"], c["implicit"]
        print(f"| {no} | {cm} | {e['f_max_N']:.3f} / {i['f_max_N']:.3f} | "
              f"{100 * c['f_max_N_rel_diff']:+.1f} % | {e['pitch_max_deg']:.1f} / "
              f"{i['pitch_max_deg']:.1f} | {e['pitch_min_deg']:.1f} / {i['pitch_min_deg']:.1f} | "
              f"{e['wall_s']:.0f} / {i['wall_s']:.0f} |")
    big = summary["largest_abs_rel_diff"]
    print(f"\n{len(done)} of {len(cases)} cases; largest differences: F_max "
          f"{100 * (big['f_max_N'] or 0):.2f} %, pitch + {100 * (big['pitch_max_deg'] or 0):.2f} %,"
          f" pitch − {100 * (big['pitch_min_deg'] or 0):.2f} %; run time "
          f"{summary['wall_s_total']['explicit']:.0f} s explicit, "
          f"{summary['wall_s_total']['implicit']:.0f} s implicit")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
