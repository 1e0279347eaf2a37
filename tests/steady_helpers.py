"""Solve a scene's structure to its steady state (the steady solver, no files): what the
mooring, 001 and 000 scene tests share."""

from __future__ import annotations

from taichi_cage.builders import build_structure
from taichi_cage.physics.system import make_simulation
from taichi_cage.scene.options import physics_options
from taichi_cage.solvers import Monitor, make_solver


def relax_scene(scene):
    """(model, simulation) at the steady state of ``scene`` (asserts that it converged)."""
    model = build_structure(scene)
    s = make_simulation(model, physics_options(scene))
    res = make_solver(scene.solver).run(s, Monitor(s, scene, quiet=True))
    assert res.converged, res.message
    return model, s
