"""Every solver kind through the one interface, ``make_solver(options).run(simulation,
monitor)``, on a tiny model (in the style of warp's integrator tests, parametrised over the
schemes): fixed nodes stay fixed for every kind, the two steady solvers find the same
balance, and the three transient schemes agree at small steps."""

from __future__ import annotations

import numpy as np
import pytest

from taichi_cage.builders.primitives import chain
from taichi_cage.physics.options import PhysicsOptions
from taichi_cage.physics.system import make_simulation
from taichi_cage.scene import scene_from_dict
from taichi_cage.scene.run_schema import KINDS
from taichi_cage.solvers import Monitor, make_solver
from taichi_cage.solvers.registry import solver_kind

#: a 2 m rope of 8 segments hung from a fixed top node, its lower end free, in a 0.3 m/s
#: current: it streams downstream at an angle
TOP, SEGMENTS = np.array([0.0, 0.0, -1.0]), 8


def _rope():
    model = chain(TOP, TOP - [0.0, 0.0, 2.0], SEGMENTS, 2.0, axial_stiffness_N=2e3,
                  linear_mass_kg_m=0.2, linear_volume_m3_m=5e-5, drag_width_m=0.01,
                  fix_ends=(True, False), tension_only=False)
    return make_simulation(model, PhysicsOptions(current_speed_m_s=0.3))


#: each kind's keys for the tiny rope: loose enough to be fast, tight enough to compare
SOLVER = {
    "steady": {},
    "relaxation": {"residual_tol_N": 1e-6, "volume_tol": 1e-3, "check_interval": 200,
                   "max_iterations": 200000},
    "rk4": {"dt_s": 2e-4, "t_end_s": 0.2, "ramp_s": 0.0, "check_interval": 50},
    "symplectic_euler": {"dt_s": 2e-4, "t_end_s": 0.2, "ramp_s": 0.0, "check_interval": 50},
    "implicit": {"dt_s": 4e-4, "t_end_s": 0.2, "ramp_s": 0.0, "check_interval": 25,
                 "step_rtol": 1e-8},
}


def _solve(kind: str, **keys):
    scene = scene_from_dict({"hydrodynamics": {"shielding": "none"},
                             "output": {"progress_interval_s": 1e9},
                             "solver": {"kind": kind, **SOLVER[kind], **keys}})
    sim = _rope()
    result = make_solver(scene.solver).run(sim, Monitor(sim, scene, quiet=True))
    return result, sim


@pytest.fixture(scope="module")
def solved():
    return {kind: _solve(kind) for kind in KINDS}


@pytest.mark.parametrize("kind", KINDS)
def test_fixed_nodes_stay_fixed(solved, kind):
    """The rope's top node is where it started, to the bit, and at rest; the free nodes
    moved (the current pushed the rope downstream)."""
    result, sim = solved[kind]
    assert result.converged, result.message
    fixed = sim.model.fixed
    x0 = sim.model.position_m
    assert np.array_equal(sim.positions()[fixed], x0[fixed])
    assert not np.any(sim.velocities()[fixed])
    assert np.abs(sim.positions()[~fixed] - x0[~fixed]).max() > 1e-3


def test_the_steady_solvers_find_the_same_balance(solved):
    """Newton's balance (strict relative stop) and the relaxation's (1e-6 N) agree to 10 µm
    on a rope 2 m long whose lower end moved tens of centimetres downstream."""
    (_, newton), (_, relax) = solved["steady"], solved["relaxation"]
    assert not solver_kind("steady").transient and not solver_kind("relaxation").transient
    lean = newton.positions()[-1, 0] - TOP[0]
    assert lean > 0.05
    assert np.abs(newton.positions() - relax.positions()).max() < 1e-5


def test_the_transient_schemes_agree_at_small_steps(solved):
    """At 0.2 ms (generalized-α 0.4 ms; the explicit limit on this rope is 2.8 ms) over 0.2 s
    from rest, RK4, symplectic Euler and generalized-α follow the same motion: positions
    within 0.1 mm of RK4's (symplectic Euler first order, generalized-α with ρ∞ = 0 damping
    the rope's axial modes), while the lower end has moved centimetres."""
    _, ref = solved["rk4"]
    moved = np.abs(ref.positions()[-1] - ref.model.position_m[-1]).max()
    assert moved > 1e-2
    for kind in ("symplectic_euler", "implicit"):
        _, other = solved[kind]
        assert np.abs(other.positions() - ref.positions()).max() < 1e-4, kind
