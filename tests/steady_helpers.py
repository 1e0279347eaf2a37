"""Relax a scene's structure to its steady state (the steady solver, no files): what the
mooring, 001 and 000 scene tests share."""

from __future__ import annotations

from taichi_cage.build import build_structure
from taichi_cage.physics.system import CageSystem
from taichi_cage.run import seabed_for
from taichi_cage.solvers import Monitor, SteadySolver


def relax_scene(scene):
    """(model, system) at the steady state of ``scene`` (asserts that it converged)."""
    model = build_structure(scene)
    s = CageSystem(model, scene.water.density_kg_m3, scene.water.kinematic_viscosity_m2_s,
                   scene.water.gravity_m_s2, scene.solver.slack_stiffness_fraction,
                   seabed=seabed_for(scene))
    res = SteadySolver().run(s, scene, Monitor(s, scene, quiet=True))
    assert res.converged, res.message
    return model, s
