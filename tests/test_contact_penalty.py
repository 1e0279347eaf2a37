"""The net-to-net penalty contact (002 §2.2) on hand-built panels: contact forces that sum to
zero, panels resting one contact thickness apart, a force without kinks (the push's onset, a
free edge's blend fringe, the side memory's fade, a fold), the side memory against tunnelling
and at a fold, sliver panels that hold nothing, and the candidate box reaching into a sharp
corner's fringe."""

from __future__ import annotations

import math

import numpy as np
import pytest
from contact_panels import add_panels, contact_force_along, contact_system, two_panels

from taichi_cage.builders.model import ModelBuilder
from taichi_cage.components import Component
from taichi_cage.physics.forces.contact import (
    BLEND_ROUNDING,
    EDGE_BLEND,
    ONSET,
    SLIVER_QUALITY,
)
from taichi_cage.scene import scene_from_dict
from taichi_cage.solvers import Monitor, make_solver
from taichi_cage.solvers.explicit import SymplecticEulerIntegrator


def test_contact_forces_sum_to_zero():
    """Newton's third law: on deformed, interpenetrating panels the contact forces on all
    nodes add up to zero (springs' internal forces do too; no gravity, no current)."""
    model, low, up = two_panels(0.02, lower_fixed=False)
    sysm = contact_system(model, gravity=0.0)
    rng = np.random.default_rng(3)
    x = model.position_m + rng.normal(0, 0.01, model.position_m.shape)
    sysm.set_state(x)
    sysm.evaluate_forces(1.0, 0)
    f = sysm.force.to_numpy()
    stats = sysm.contact_stats()
    assert stats["contacts"] > 10
    assert not stats["contact_overflow"]
    contact_part = np.abs(f).sum()
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * contact_part


def test_panels_pushed_together_rest_at_contact_thickness():
    """An upper panel pressed by its weight onto a fixed lower one comes to rest one contact
    thickness above it, less the penalty's give, never passing through. Contact works both
    ways (upper nodes against lower panels and lower nodes against upper panels), so the
    penalty's measure of the give (quadratic over the onset width, then linear) lies between
    W/(2k) and W/k."""
    thickness, k, m = 0.05, 2e4, 0.2
    model, low, up = two_panels(0.3, mass=m)
    sysm = contact_system(model, thickness=thickness, stiffness=k)
    scene = scene_from_dict({"hydrodynamics": {"shielding": "none"},
                             "solver": {"residual_tol_N": 1e-4},
                             "output": {"progress_interval_s": 1e9}})
    result = make_solver(scene.solver).run(sysm, Monitor(sysm, scene, quiet=True))
    assert result.converged, result.message
    assert not sysm.contact_stats()["contact_overflow"]
    x = sysm.positions()
    gap = x[up.ravel(), 2] - (-5.0)
    w = model.mass_kg[up.ravel()] * 9.81  # weight of each upper node (no volume: no buoyancy)
    assert np.all(gap > 0), "passed through"
    give = thickness - gap
    width = ONSET * thickness

    def give_for(push):  # the inverse of contact.onset
        return np.where(push < width / 2, np.sqrt(2 * width * push), push + width / 2)

    assert np.all(give > give_for(w / (2 * k)) * 0.99), (give.min(), give_for(w[0] / k))
    assert np.all(give < give_for(w / k) * 1.01), (give.max(), give_for(w[0] / k))


def _throw(depth):
    """An upper panel 3 mm above its contact layer (thickness 5 mm) thrown down at 30 mm a
    step (symplectic Euler at 0.9 of the stable step): in its first step every node jumps
    from outside the layer, where no force acts, to 22 mm behind the lower panel. Returns
    the upper nodes' heights after each of 400 steps."""
    thickness = 0.005
    model, low, up = two_panels(thickness + 0.003, mass=0.2)
    sysm = contact_system(model, thickness=thickness, depth=depth, stiffness=2e4)
    dt = 0.9 * sysm.stable_dt()
    v = np.zeros_like(model.position_m)
    v[up.ravel(), 2] = -0.03 / dt
    sysm.set_state(model.position_m, v)
    se = SymplecticEulerIntegrator(sysm)
    z = []
    for _ in range(400):
        sysm.contact.build(sysm.x)
        se.step(sysm.x, sysm.v, se.scratch.x, se.scratch.v, dt, 1.0)
        sysm.state.copy_from(se.scratch)
        z.append(sysm.positions()[up.ravel(), 2])
        assert not sysm.contact.overflow[None]
    return np.array(z)


def _slope_jump(f):
    """Largest change of the slope (per unit of the path) between neighbouring samples."""
    slope = np.diff(f, axis=0) * (len(f) - 1)
    return float(np.abs(np.diff(slope, axis=0)).max())


@pytest.mark.parametrize("path", ["onset", "edge_blend", "depth_fade"])
def test_contact_force_has_no_kink(path):
    """The contact force is C¹ along a node's path (what Newton's steps need; a kink made
    them cycle): across the layer's outer face (the push's quadratic onset), off a panel's
    free edge through its blend fringe, and where the side memory fades at the search depth.
    For a C¹ force the slope's largest jump between samples halves when the spacing does;
    at a kink it stays the size of the stiffness."""
    thickness, depth = 0.05, 0.3
    model, low, up = two_panels(0.3)
    sysm = contact_system(model, thickness=thickness, depth=depth, gravity=0.0)
    node = int(up[2, 2]) if path != "edge_blend" else int(up[-1, 2])
    p = model.position_m[node]
    z0 = -5.0
    start, end = {"onset": ((p[0], p[1], z0 + 0.065), (p[0], p[1], z0 + 0.035)),
                  "edge_blend": ((0.85, p[1], z0 + 0.03), (1.25, p[1], z0 + 0.03)),
                  "depth_fade": ((p[0], p[1], z0 - 0.12), (p[0], p[1], z0 - 0.33))}[path]
    coarse = contact_force_along(sysm, model, node, start, end, 41)
    fine = contact_force_along(sysm, model, node, start, end, 81)
    assert np.abs(coarse).max() > 10.0  # the path does meet the contact
    assert _slope_jump(fine) < 0.7 * _slope_jump(coarse), (_slope_jump(coarse),
                                                           _slope_jump(fine))


def test_side_memory_stops_tunnelling():
    """A node that crossed the other net within one step is still pushed back to its own
    side: the side memory (``depth`` 0.2 m behind the panel) catches the 22 mm crossing.
    Control: with a memory of only 10 mm (still twice the contact layer, so the broad phase
    sees the panel), the same throw tunnels through and keeps going."""
    z = _throw(depth=0.2)
    assert np.all(z[0] < -5.0 - 0.02), "the throw did not cross in one step"
    assert np.all(z[-1] > -5.0), "tunnelled through with the side memory"
    assert z.min() > -5.0 - 0.2
    control = _throw(depth=0.01)
    assert np.all(control[0] < -5.0 - 0.02)
    assert np.all(control[-1] < -5.0 - 1.0), "the control run without memory did not tunnel"


def _folded_net_and_node(slope, node_at):
    """The contact force on the node of :func:`_folded_net` at ``node_at``."""
    sysm, _model, node = _folded_net(slope, node_at)
    sysm.evaluate_forces(1.0, 0)
    return sysm.force.to_numpy()[node]


def _folded_net(slope, node_at):
    """A fixed cage-net strip of 1 m panels, flat (z = −5) for x ≤ 0 and, for x > 0, at
    z = −5 − slope·x (a ridge for slope > 0), and one free egg-net node (kept on the net's
    upper side) at ``node_at``; no gravity. Returns (system, model, node)."""
    b = ModelBuilder(1025.0, 1.0)
    u = np.arange(-2.0, 2.01, 1.0)
    xx, yy = np.meshgrid(u, u, indexing="ij")
    zz = -5.0 - slope * np.maximum(xx, 0.0)
    ids = b.add_nodes(np.stack([xx.ravel(), yy.ravel(), zz.ravel()], axis=1),
                      Component.CAGE_NET, fixed=True).reshape(len(u), len(u))
    add_panels(b, ids, Component.CAGE_NET)
    node = b.add_nodes([node_at], Component.EGG_NET)
    b.add_point_mass(node, 0.2, 0.0, added_mass_coefficient=0.0)
    b.set_contact_side(node, +1.0)
    b.set_contact_side(ids.ravel(), -1.0)
    model = b.finish()
    return contact_system(model, thickness=0.05, depth=0.3, gravity=0.0), model, int(node[0])


def test_blend_has_no_jump_where_a_fold_panel_reaches_a_node():
    """A node 2 cm into the layer of a flat panel slides towards a valley fold (the net rises
    at 11° past x = 0): on the way it enters the layer of the rising panel, whose blend fringe
    it is in. The force stays C¹ (the slope's largest jump halves with the spacing): the
    normaliser counts that panel by its push, which starts at zero. Counting its edge weight
    alone, the node's force jumped the moment it entered that layer."""
    sysm, model, node = _folded_net(-0.2, (-0.2, 0.1, -4.97))
    start, end = (-0.2, 0.1, -4.97), (-0.02, 0.1, -4.97)
    coarse = contact_force_along(sysm, model, node, start, end, 41)
    fine = contact_force_along(sysm, model, node, start, end, 81)
    assert np.abs(coarse[:, 2]).min() > 100.0  # pressed all the way (k × 0.014 m ≈ 275 N)
    assert _slope_jump(fine) < 0.7 * _slope_jump(coarse), (_slope_jump(coarse),
                                                           _slope_jump(fine))


def test_side_memory_leaves_a_node_at_a_fold_alone():
    """A node 0.15 m below the plane of the flat panels, 0.2 m past their edge, where the net
    folds down at 63° (a ridge): it is 0.11 m above the sloping panel, on its own side of the
    net, so no force acts (it has crossed nothing; before this rule the flat panels' blend
    fringe pushed it with 2.4 kN here, and Newton stalled on such a node at a fold of the
    egg net). Control: where the net stays flat the same node is
    behind both panels and the side memory pushes it back up with about k × 0.2 m."""
    at = (0.2, 0.1, -5.15)
    fold = _folded_net_and_node(2.0, at)
    flat = _folded_net_and_node(0.0, at)
    assert np.linalg.norm(fold) < 1.0, fold
    k, reach = 2e4, 0.05 * (1 - ONSET / 2) + 0.15
    assert flat[2] == pytest.approx(k * reach, rel=0.05) and abs(flat[0]) < 1e-6 * flat[2]


def _panel_and_node(height, node_y):
    """One fixed egg-net panel in z = −5 with a 1 m base on the x axis and its apex at
    (0.5, ``height``), and a free cage-net node 1 cm below it (inside its layer, kept below)
    at (0.5, ``node_y``); no gravity. Returns (system, node)."""
    b = ModelBuilder(1025.0, 1.0)
    ids = b.add_nodes([(0.0, 0.0, -5.0), (1.0, 0.0, -5.0), (0.5, height, -5.0)],
                      Component.EGG_NET, fixed=True)
    b.add_triangles(np.array([ids]), 0.3, Component.EGG_NET)  # outward normal −z
    node = b.add_nodes([(0.5, node_y, -5.01)], Component.CAGE_NET)
    b.add_point_mass(node, 0.2, 0.0, added_mass_coefficient=0.0)
    b.set_contact_side(node, +1.0)
    b.set_contact_side(ids, -1.0)
    return contact_system(b.finish(), thickness=0.05, depth=0.3, gravity=0.0), int(node[0])


def _cover_and_force(height, node_ys):
    sysm, node = _panel_and_node(height, node_ys[0])
    cover, force = [], []
    for y in node_ys:
        x = sysm.positions()
        x[node, 1] = y
        sysm.set_state(x)
        sysm.evaluate_forces(1.0, 0)
        cover.append(float(sysm.contact.cover.to_numpy()[node]))
        force.append(float(sysm.force.to_numpy()[node, 2]))
    return np.array(cover), np.array(force)


def test_a_sliver_panel_holds_nothing():
    """A fold of the egg net can flatten a panel into a sliver (seen: 0.4 mm high, 1.1 m long,
    at the unweighted lower edge at 0.6 m/s). Its barycentric coordinates change by 1/height per
    metre of move, so its cover and push swung by O(1) for micrometre moves and Newton's steps
    were rejected by thousands. A node crossing the long edge of a panel 10 µm high, by
    ±2 µm: its cover's slope stays below the bound the shape fade gives — the edge weight's
    largest slope 1.5/EDGE_BLEND = 6 per unit of λ, times |∂λ/∂y| = 1/height, times the fade
    3(q/SLIVER_QUALITY)² with q ≈ √3 height/base, plus the fade's own slope: under
    40/(SLIVER_QUALITY × base) — and so does the push's. Without the fade the cover's slope
    is 6e5 per metre. Control: a well-shaped panel (q = 0.87 → 0.27, as far as the 002 cage's
    panels deform) still holds a node under its middle fully (cover 1) with the full push."""
    ys = np.linspace(-2e-6, 2e-6, 21)
    cover, force = _cover_and_force(1e-5, ys)
    bound = 40.0 / (SLIVER_QUALITY * 1.0)  # per metre of the node's move, base 1 m
    slope = np.abs(np.diff(cover) / np.diff(ys)).max()
    assert slope < bound, slope
    # the push k (thickness − d − onset/2) over the normaliser of one panel, 1 + rounding/4
    k, push = 2e4, (0.04 - ONSET * 0.05 / 2) / (1 + BLEND_ROUNDING / 4)
    assert np.abs(np.diff(force) / np.diff(ys)).max() < k * push * bound
    for height in (math.sqrt(3) / 2, 0.27 * math.sqrt(3) / 2 / 0.87):
        cover, force = _cover_and_force(height, [height / 3])
        assert cover[0] == pytest.approx(1.0, abs=1e-12)
        assert force[0] == pytest.approx(-k * push, rel=1e-9)


def test_a_node_in_a_sharp_panels_corner_fringe_is_a_candidate():
    """The push reaches into the blend fringe beyond a panel's edges (barycentric coordinates
    down to −EDGE_BLEND), which beyond a sharp vertex sticks out by up to 2 EDGE_BLEND × the
    panel's extent. A node there, in the layer, gets k × push × s (s the product of the edge
    fades; alone on the panel, its blend normaliser is 1), so the candidate box must hold it.
    Boxed with the panel's extent × EDGE_BLEND instead, the node was no candidate: no force,
    and a jump when it moved into the box."""
    thickness, depth, k = 0.02, 0.03, 2e4
    b = ModelBuilder(1025.0, 1.0)
    tip = b.add_nodes([(0.0, 0.0, -5.0), (1.0, 0.1, -5.0), (1.0, -0.1, -5.0)],
                      Component.CAGE_NET, fixed=True)
    b.add_triangles(np.array([tip]), 0.3, Component.CAGE_NET)  # −(b−a)×(c−a) = +z
    t = 0.6 * EDGE_BLEND  # λ = (1 + 2t, −t, −t): past the sharp vertex, inside the fringe
    at = np.array([-2.0 * t, 0.0, -5.0 + 0.01])  # 1 cm into the 2 cm layer
    node = b.add_nodes([at], Component.EGG_NET)
    b.add_point_mass(node, 0.2, 0.0, added_mass_coefficient=0.0)
    b.set_contact_side(node, +1.0)
    b.set_contact_side(tip, -1.0)
    sysm = contact_system(b.finish(), thickness=thickness, depth=depth, stiffness=k, gravity=0.0)
    sysm.evaluate_forces(1.0, 0)
    force = sysm.force.to_numpy()[int(node[0])]
    u = 1.0 - t / EDGE_BLEND
    s = (u * u * (3.0 - 2.0 * u)) ** 2  # two edge fades at 1 - t/EDGE_BLEND, the third 1
    width = ONSET * thickness
    push = (thickness - 0.01) - 0.5 * width
    assert force[2] == pytest.approx(k * push * s, rel=1e-9)
    assert abs(force[0]) < 1e-9 * abs(force[2]) and abs(force[1]) < 1e-9 * abs(force[2])
