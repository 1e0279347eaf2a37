"""Solve to a steady state (the steady solvers, no files): a scene's structure, as the
mooring, 001 and 000 scene tests share, or a hand-built system, as the element tests do."""

from __future__ import annotations

from taichi_cage.builders import build_structure
from taichi_cage.physics.system import make_simulation
from taichi_cage.scene.options import physics_options
from taichi_cage.solvers import Monitor, RelaxationSolver, make_solver


def relax_scene(scene):
    """(model, simulation) at the steady state of ``scene`` (asserts that it converged)."""
    model = build_structure(scene)
    s = make_simulation(model, physics_options(scene))
    res = make_solver(scene.solver).run(s, Monitor(s, scene, quiet=True))
    assert res.converged, res.message
    return model, s


def relax(system, make_scene, residual_tol_N, max_iterations, check_interval):
    """Relax ``system`` in place to its steady state without shielding (``make_scene`` is the
    conftest fixture that makes the solver's scene); asserts it converged."""
    scene = make_scene(solver={"kind": "relaxation", "residual_tol_N": residual_tol_N,
                               "max_iterations": max_iterations,
                               "check_interval": check_interval},
                       hydrodynamics={"shielding": "none"})
    res = RelaxationSolver(scene.solver).run(system, Monitor(system, scene, quiet=True))
    assert res.converged, res.message
    return res
