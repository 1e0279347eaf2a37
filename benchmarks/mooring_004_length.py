"""004's line-length study (§5.4, Fig. 21): upwind fairlead tension for 880 / 924 / 968 m chains.

004 runs case 3 (turbulent wind, mean 18 m/s at the hub; JONSWAP sea Hs 4.1 m, Tp 10.5 s) for
4000 s in coupled FAST + AQWA and reports the upwind line's fairlead tension: +5 % length
(924 m) lowers its maximum by 45.7 % and its mean by 47.7 %; +10 % (968 m) by 52.9 % and 54.2 %.
Fairleads and anchors stay put and the chain's cross-section scales as 1/length (the line's
total mass is unchanged), so the weight in water per metre and EA scale as 880 / L.

Why a quasi-static offset under the mean load, not a time-domain run: the max and the mean
change by nearly the same fraction while 004 finds the standard deviation of the tension
"less affected" by the length: what the length changes is the mean offset the catenary
stiffness allows under the mean thrust, and with it the mean tension. That mechanism is a
static one, and the steady solver finds it in seconds. What this leaves out is the dynamic
part of the maximum (wave-frequency and slow-drift surge, turbulence): our point body has no
wave diffraction, radiation damping or rotor, so a transient here would not be 004's dynamics
either. So the comparison is: our upwind fairlead tension at the mean offset vs 004's mean
(−47.7 %) and maximum (−45.7 %) changes.

The mean load is not given in 004. It is taken from 004 itself: §5.2 reports a mean surge of
about 2.7 m under a uniform 18 m/s wind with the irregular sea for the 880 m lines, so the mean
load is our 880 m model's horizontal restoring force at 2.7 m (the body held there, the lines
relaxed). The same load then acts on the 924 m and 968 m moorings (``moorings.body.
steady_load_N``, with the body free). Nothing is fitted to the tensions.

    PYTHONPATH=. python benchmarks/mooring_004_length.py [--out DIR] [--keep-section]

writes ``DIR/L{880,924,968}/`` (a run directory each) and ``DIR/mooring_004_length.json``,
and prints the table. ``--keep-section``: keep 447 kg/m and EA for the longer lines
(sensitivity to 004's scaling of the cross-section).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from taichi_cage.builders import build_structure  # noqa: E402
from taichi_cage.physics.catenary import line_with_touchdown  # noqa: E402
from taichi_cage.run import run_scene  # noqa: E402
from taichi_cage.scene import load_scene  # noqa: E402
from taichi_cage.scene.options import physics_options  # noqa: E402

SCENE = ROOT / "scenes" / "chain_mooring_004.yaml"
LENGTHS = (880.0, 924.0, 968.0)
#: 004 §5.2: mean surge under uniform 18 m/s wind + irregular waves (Hs 4.1 m, Tp 10.5 s)
MEAN_SURGE_880_M = 2.7
#: 004 §5.4 / abstract: change of the upwind fairlead tension vs 880 m (max, mean)
PAPER = {924.0: (-45.7, -47.7), 968.0: (-52.9, -54.2)}
LINES = ("downwind", "side90", "upwind", "side270")


def overrides(length: float, keep_section: bool) -> list[str]:
    scale = 1.0 if keep_section else 880.0 / length
    sets = [f"moorings.line_types.chain004.submerged_mass_kg_m={447.0 * scale!r}",
            f"moorings.line_types.chain004.axial_stiffness_N={2.1e9 * scale!r}"]
    sets += [f"moorings.lines.{k}.length_m={length!r}" for k in range(len(LINES))]
    return sets


def mean_load_N() -> float:
    """Horizontal pull of the 880 m lines on the body held at MEAN_SURGE_880_M."""
    from taichi_cage.physics import runtime

    scene = load_scene(SCENE, [f"moorings.body.position_m=[{MEAN_SURGE_880_M}, 0.0, -35.0]",
                               "moorings.body.fixed=true"])
    model = build_structure(scene)
    runtime.init(threads=1)
    from taichi_cage.physics.system import make_simulation
    from taichi_cage.solvers import Monitor, make_solver

    s = make_simulation(model, physics_options(scene))
    res = make_solver(scene.solver).run(s, Monitor(s, scene, quiet=True))
    if not res.converged:
        raise SystemExit(f"calibration did not converge: {res.message}")
    s.evaluate_forces(1.0, 0)
    body = int(model.node_sets["moorings.body"][0])
    return -float(s.force.to_numpy()[body, 0])  # minus the lines' pull = the mean load


def catenary_check(length: float, surge: float, heave: float, keep_section: bool) -> float:
    """Upwind fairlead tension of the elastic catenary at the body's offset (a check)."""
    scale = 1.0 if keep_section else 880.0 / length
    w, ea = 447.0 * 9.81 * scale, 2.1e9 * scale
    return line_with_touchdown(length, w, ea, 829.6 + surge, 165.0 + heave).fairlead_tension_N


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="/tmp/moor_runs/mooring_004_length")
    p.add_argument("--keep-section", action="store_true")
    args = p.parse_args(argv)
    out = Path(args.out)
    load = mean_load_N()
    print(f"mean load (880 m lines at {MEAN_SURGE_880_M} m surge): {load / 1e3:.1f} kN")
    rows = []
    for length in LENGTHS:
        sets = overrides(length, args.keep_section)
        sets.append(f"moorings.body.steady_load_N=[{load!r}, 0.0, 0.0]")
        scene = load_scene(SCENE, sets)
        summary = run_scene(scene, out / f"L{length:.0f}", quiet=True, threads=1)
        if not summary["converged"]:
            raise SystemExit(f"L = {length}: {summary['message']}")
        m = summary["moorings"]
        surge, heave = m["body_x_m"], m["body_z_m"] + 35.0
        up = m["lines"]["upwind"]["fairlead_tension_N"]
        rows.append(dict(length_m=length, surge_m=surge, heave_m=heave,
                         upwind_fairlead_tension_N=up,
                         downwind_fairlead_tension_N=m["lines"]["downwind"][
                             "fairlead_tension_N"],
                         catenary_upwind_fairlead_tension_N=catenary_check(
                             length, surge, heave, args.keep_section),
                         wall_time_s=summary["wall_time_s"]))
    base = rows[0]["upwind_fairlead_tension_N"]
    print(f"{'L [m]':>6} {'surge [m]':>10} {'T_up [kN]':>10} {'catenary':>10} "
          f"{'change':>8} {'004 max':>8} {'004 mean':>9}")
    for r in rows:
        r["change_pct"] = 100.0 * (r["upwind_fairlead_tension_N"] / base - 1.0)
        pmax, pmean = PAPER.get(r["length_m"], (0.0, 0.0))
        r["paper_max_change_pct"], r["paper_mean_change_pct"] = pmax, pmean
        print(f"{r['length_m']:6.0f} {r['surge_m']:10.2f} "
              f"{r['upwind_fairlead_tension_N'] / 1e3:10.1f} "
              f"{r['catenary_upwind_fairlead_tension_N'] / 1e3:10.1f} "
              f"{r['change_pct']:7.1f}% {pmax:7.1f}% {pmean:8.1f}%")
    result = {"scene": str(SCENE.relative_to(ROOT)), "mean_load_N": load,
              "mean_surge_880_m": MEAN_SURGE_880_M, "keep_section": args.keep_section,
              "rows": rows}
    out.mkdir(parents=True, exist_ok=True)
    (out / "mooring_004_length.json").write_text(json.dumps(result, indent=2) + "\n")
    assert all(math.isfinite(r["upwind_fairlead_tension_N"]) for r in rows)
    assert np.all(np.diff([r["upwind_fairlead_tension_N"] for r in rows]) < 0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
