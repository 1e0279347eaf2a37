"""Hand-built net panels for the penalty contact's tests (the contact law's, Newton's
tangent and secant): grids of nodes with their contact panels, the contact system on them, and
the contact force on a node moved along a path."""

from __future__ import annotations

import numpy as np
from sim_helpers import simulation

from taichi_cage.builders.model import ModelBuilder
from taichi_cage.components import Component
from taichi_cage.physics.forces.springs import spring_tensions


def _grid(b, comp, z, n, size, offset=0.0, fixed=False, mass=0.1):
    """Horizontal square grid of n × n nodes at height z, wound so that −(b−a)×(c−a) = +z."""
    u = (np.arange(n) - (n - 1) / 2) * size / (n - 1) + offset
    xx, yy = np.meshgrid(u, u, indexing="ij")
    pos = np.stack([xx.ravel(), yy.ravel(), np.full(n * n, z)], axis=1)
    ids = b.add_nodes(pos, comp, fixed=fixed).reshape(n, n)
    h = dict(component=comp, axial_stiffness_N=1e4, tension_only=True)
    b.add_springs(ids[:-1, :].ravel(), ids[1:, :].ravel(), **h)
    b.add_springs(ids[:, :-1].ravel(), ids[:, 1:].ravel(), **h)
    b.add_point_mass(ids.ravel(), mass, 0.0, added_mass_coefficient=0.0)
    add_panels(b, ids, comp)
    return ids


def add_panels(b, ids, comp):
    """Two contact panels per mesh of a node grid ``ids`` (x index first, y second), wound so
    that −(b−a)×(c−a) points up: (a, b, c) = (i,j), (i,j+1), (i+1,j+1) has (b−a) = +y,
    (c−a) = +x+y, so (b−a)×(c−a) = −z on a flat grid."""
    ni, nj = ids.shape
    quads = np.array([(ids[i, j], ids[i, j + 1], ids[i + 1, j + 1], ids[i + 1, j])
                      for i in range(ni - 1) for j in range(nj - 1)])
    b.add_triangles(np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]), 0.3, comp)


def two_panels(gap, lower_fixed=True, mass=0.2, n=6, size=2.0):
    """Lower panel (cage net) at z = −5, upper panel (egg net) ``gap`` above it, offset by a
    third of a mesh so its nodes project inside the lower panel's triangles."""
    b = ModelBuilder(1025.0, 1.0)
    low = _grid(b, Component.CAGE_NET, -5.0, n, size, fixed=lower_fixed, mass=0.2)
    up = _grid(b, Component.EGG_NET, -5.0 + gap, n - 1, size * (n - 2) / (n - 1),
               offset=size / (n - 1) / 3, mass=mass)
    b.set_contact_side(up.ravel(), +1.0)  # the upper panel keeps above the lower one
    b.set_contact_side(low.ravel(), -1.0)  # and the lower one below the upper one
    return b.finish(), low, up


def contact_system(model, thickness=0.05, depth=0.3, stiffness=2e4, gravity=9.81):
    return simulation(model, g=gravity,
                      contact={"thickness_m": thickness, "depth_m": depth,
                               "stiffness": stiffness, "rebuild_interval": 1})


def contact_force_along(sysm, model, node, start, end, samples):
    """The contact force on ``node`` (the total less its springs' tensions: no gravity, no
    current) as it moves from ``start`` to ``end``, every other node where it is."""
    out = []
    i, j = model.springs[:, 0], model.springs[:, 1]
    for t in np.linspace(0.0, 1.0, samples):
        x = model.position_m.copy()
        x[node] = (1 - t) * np.asarray(start) + t * np.asarray(end)
        sysm.set_state(x)
        sysm.evaluate_forces(1.0, 0)
        tension = spring_tensions(model, x)
        e = (x[j] - x[i]) / np.linalg.norm(x[j] - x[i], axis=1)[:, None]
        own = (tension[:, None] * e * (i == node)[:, None]).sum(axis=0) - (
            tension[:, None] * e * (j == node)[:, None]).sum(axis=0)
        out.append(sysm.force.to_numpy()[node] - own)
    return np.array(out)
