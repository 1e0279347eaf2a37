"""Net-to-net penalty contact and its spatial hash (002 §2.2), and the egg collection net."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from contact_oracles import brute_force_pairs, hashed_pairs
from sim_helpers import simulation

from taichi_cage.builders import build_structure
from taichi_cage.builders.model import ModelBuilder
from taichi_cage.components import Component
from taichi_cage.physics.forces.contact import (
    BLEND_ROUNDING,
    EDGE_BLEND,
    ONSET,
    SLIVER_QUALITY,
)
from taichi_cage.physics.forces.springs import spring_tensions
from taichi_cage.physics.system import make_simulation
from taichi_cage.run import run_scene
from taichi_cage.scene import load_scene, scene_from_dict
from taichi_cage.scene.options import physics_options
from taichi_cage.solvers import Monitor, make_solver
from taichi_cage.solvers.explicit import SymplecticEulerIntegrator

ROOT = Path(__file__).resolve().parents[1]
EGG_SCENE = ROOT / "scenes" / "tuna_cage_egg_net.yaml"
#: a coarse 002 cage with its egg net (fast enough for the suite)
COARSE_EGG = ["cage.meshes_around=24", "cage.meshes_deep=6", "cage.bottom_meshes_radial=4",
              "egg_net.meshes_deep=3", "output.snapshots=0", "output.render=false"]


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
    _add_panels(b, ids, comp)
    return ids


def _add_panels(b, ids, comp):
    """Two contact panels per mesh of a node grid ``ids`` (x index first, y second), wound so
    that −(b−a)×(c−a) points up: (a, b, c) = (i,j), (i,j+1), (i+1,j+1) has (b−a) = +y,
    (c−a) = +x+y, so (b−a)×(c−a) = −z on a flat grid."""
    ni, nj = ids.shape
    quads = np.array([(ids[i, j], ids[i, j + 1], ids[i + 1, j + 1], ids[i + 1, j])
                      for i in range(ni - 1) for j in range(nj - 1)])
    b.add_triangles(np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]), 0.3, comp)


def _two_panels(gap, lower_fixed=True, mass=0.2, n=6, size=2.0):
    """Lower panel (cage net) at z = −5, upper panel (egg net) ``gap`` above it, offset by a
    third of a mesh so its nodes project inside the lower panel's triangles."""
    b = ModelBuilder(1025.0, 1.0)
    low = _grid(b, Component.CAGE_NET, -5.0, n, size, fixed=lower_fixed, mass=0.2)
    up = _grid(b, Component.EGG_NET, -5.0 + gap, n - 1, size * (n - 2) / (n - 1),
               offset=size / (n - 1) / 3, mass=mass)
    b.set_contact_side(up.ravel(), +1.0)  # the upper panel keeps above the lower one
    b.set_contact_side(low.ravel(), -1.0)  # and the lower one below the upper one
    return b.finish(), low, up


def _system(model, thickness=0.05, depth=0.3, stiffness=2e4, gravity=9.81):
    return simulation(model, g=gravity,
                      contact={"thickness_m": thickness, "depth_m": depth,
                               "stiffness": stiffness, "rebuild_interval": 1})


def test_contact_forces_sum_to_zero():
    """Newton's third law: on deformed, interpenetrating panels the contact forces on all
    nodes add up to zero (springs' internal forces do too; no gravity, no current)."""
    model, low, up = _two_panels(0.02, lower_fixed=False)
    sysm = _system(model, gravity=0.0)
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
    model, low, up = _two_panels(0.3, mass=m)
    sysm = _system(model, thickness=thickness, stiffness=k)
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
    model, low, up = _two_panels(thickness + 0.003, mass=0.2)
    sysm = _system(model, thickness=thickness, depth=depth, stiffness=2e4)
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


def _contact_force_along(sysm, model, node, start, end, samples):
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
    model, low, up = _two_panels(0.3)
    sysm = _system(model, thickness=thickness, depth=depth, gravity=0.0)
    node = int(up[2, 2]) if path != "edge_blend" else int(up[-1, 2])
    p = model.position_m[node]
    z0 = -5.0
    start, end = {"onset": ((p[0], p[1], z0 + 0.065), (p[0], p[1], z0 + 0.035)),
                  "edge_blend": ((0.85, p[1], z0 + 0.03), (1.25, p[1], z0 + 0.03)),
                  "depth_fade": ((p[0], p[1], z0 - 0.12), (p[0], p[1], z0 - 0.33))}[path]
    coarse = _contact_force_along(sysm, model, node, start, end, 41)
    fine = _contact_force_along(sysm, model, node, start, end, 81)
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
    _add_panels(b, ids, Component.CAGE_NET)
    node = b.add_nodes([node_at], Component.EGG_NET)
    b.add_point_mass(node, 0.2, 0.0, added_mass_coefficient=0.0)
    b.set_contact_side(node, +1.0)
    b.set_contact_side(ids.ravel(), -1.0)
    model = b.finish()
    return _system(model, thickness=0.05, depth=0.3, gravity=0.0), model, int(node[0])


def test_blend_has_no_jump_where_a_fold_panel_reaches_a_node():
    """A node 2 cm into the layer of a flat panel slides towards a valley fold (the net rises
    at 11° past x = 0): on the way it enters the layer of the rising panel, whose blend fringe
    it is in. The force stays C¹ (the slope's largest jump halves with the spacing): the
    normaliser counts that panel by its push, which starts at zero. Counting its edge weight
    alone, the node's force jumped the moment it entered that layer."""
    sysm, model, node = _folded_net(-0.2, (-0.2, 0.1, -4.97))
    start, end = (-0.2, 0.1, -4.97), (-0.02, 0.1, -4.97)
    coarse = _contact_force_along(sysm, model, node, start, end, 41)
    fine = _contact_force_along(sysm, model, node, start, end, 81)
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
    return _system(b.finish(), thickness=0.05, depth=0.3, gravity=0.0), int(node[0])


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


def test_hash_finds_exactly_the_brute_force_pairs():
    """Candidate (node, panel) pairs from the spatial hash equal an all-pairs search
    (other net, not a vertex, node inside the panel's box inflated by the search depth) on a
    randomly deformed cage with egg net."""
    scene = load_scene(EGG_SCENE, COARSE_EGG)
    model = build_structure(scene)
    sysm = make_simulation(model, physics_options(scene))
    rng = np.random.default_rng(7)
    x = model.position_m + rng.normal(0, 0.15, model.position_m.shape)
    sysm.set_state(x)
    cs = sysm.contact
    cs.build(sysm.x)
    got = hashed_pairs(cs)
    want = brute_force_pairs(cs, x)
    assert len(want) > 50
    assert got == want
    assert not cs.overflow[None]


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
    sysm = _system(b.finish(), thickness=thickness, depth=depth, stiffness=k, gravity=0.0)
    sysm.evaluate_forces(1.0, 0)
    force = sysm.force.to_numpy()[int(node[0])]
    u = 1.0 - t / EDGE_BLEND
    s = (u * u * (3.0 - 2.0 * u)) ** 2  # two edge fades at 1 - t/EDGE_BLEND, the third 1
    width = ONSET * thickness
    push = (thickness - 0.01) - 0.5 * width
    assert force[2] == pytest.approx(k * push * s, rel=1e-9)
    assert abs(force[0]) < 1e-9 * abs(force[2]) and abs(force[1]) < 1e-9 * abs(force[2])


@pytest.fixture(scope="module")
def coarse_egg_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("egg")
    runs = {}
    for name, extra in {"still": ["current.speed_m_s=0"],
                        "still_sinkers": ["current.speed_m_s=0",
                                          "egg_net.sinker_weight_N=78.5"],
                        # mirror-symmetric panels (no column offset) for the symmetry check
                        "current": ["current.speed_m_s=0.2", "egg_net.column_offset=0"]}.items():
        scene = load_scene(EGG_SCENE, COARSE_EGG + extra)
        runs[name] = (scene, run_scene(scene, out / name, quiet=True, threads=1), out / name)
    return runs


@pytest.mark.parametrize("case", ["still", "still_sinkers"])
def test_egg_net_hangs_at_its_height_in_still_water(coarse_egg_runs, case):
    scene, s, _ = coarse_egg_runs[case]
    assert s["converged"], s["message"]
    h = scene.egg_net.height_m
    assert abs(s["egg_net_bottom_depth_upstream_m"] - h) < 0.01 * h
    assert abs(s["egg_net_bottom_depth_downstream_m"] - h) < 0.01 * h
    assert s["contacts"] == 0
    assert not s["contact_overflow"]


def segment_crossings(p0, p1, tri_xyz):
    """How many of the triangles (M, 3, 3) each segment p0[i] → p1[i] passes through
    (Möller–Trumbore, 0 < t < 1, inside the triangle), independent of the contact code."""
    a, b, c = tri_xyz[:, 0], tri_xyz[:, 1], tri_xyz[:, 2]
    e1, e2 = b - a, c - a  # (M, 3)
    d = p1 - p0  # (N, 3)
    h = np.cross(d[:, None, :], e2[None, :, :])  # (N, M, 3)
    det = np.einsum("nmk,mk->nm", h, e1)
    ok = np.abs(det) > 1e-14
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p0[:, None, :] - a[None, :, :]
    u = np.einsum("nmk,nmk->nm", s, h) * inv
    q = np.cross(s, e1[None, :, :])
    v = np.einsum("nk,nmk->nm", d, q) * inv
    t = np.einsum("mk,nmk->nm", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < 1)
    return hit.sum(axis=1)


def net_crossings(model, x):
    """Geometric penetration check of the egg net against the cage net, not trusting the
    contact module: a horizontal segment from a point near the cage's axis to each free node
    crosses the cage net once when the node is outside it and the egg net never when the
    node is inside it. So a free egg-net node beside the cage net must cross the cage net's
    panels an odd number of times and a free cage-net node in the egg net's band the egg
    net's panels zero times.
    Returns (egg nodes inside the cage net, cage nodes outside the egg net)."""
    comp = model.node_component
    tri_c = model.triangle_component
    cage_tris = x[model.triangles[tri_c == Component.CAGE_NET]]
    egg_tris = x[model.triangles[tri_c == Component.EGG_NET]]
    free = ~model.fixed
    # egg-net nodes lifted above the cage net's top ring (near its flanks) are not beside it
    below_top = x[:, 2] < x[comp == Component.CAGE_NET, 2].max()
    egg = np.flatnonzero(free & (comp == Component.EGG_NET) & below_top)
    egg_bottom = x[comp == Component.EGG_NET, 2].min()
    cage = np.flatnonzero(free & (comp == Component.CAGE_NET) & (x[:, 2] > egg_bottom))
    # start off the axis by an odd amount so no segment runs through a vertex or an edge
    start = lambda p: np.column_stack([np.full(len(p), 0.0123), np.full(len(p), 0.0071),  # noqa: E731
                                       p[:, 2]])
    inside = egg[segment_crossings(start(x[egg]), x[egg], cage_tris) % 2 == 0]
    outside = cage[segment_crossings(start(x[cage]), x[cage], egg_tris) > 0]
    return inside, outside


def test_geometric_penetration_check_finds_a_crossed_node():
    """The check above on the undeformed coarse egg-net cage: nothing crossed; an egg-net node
    moved 0.5 m inwards is found inside the cage net, a cage-net node moved 0.5 m outwards
    outside the egg net."""
    model = build_structure(load_scene(EGG_SCENE, COARSE_EGG))
    x = model.position_m.copy()
    inside, outside = net_crossings(model, x)
    assert len(inside) == 0 and len(outside) == 0
    comp = model.node_component
    e = np.flatnonzero(~model.fixed & (comp == Component.EGG_NET))[5]
    band = x[:, 2] > x[comp == Component.EGG_NET, 2].min()
    c = np.flatnonzero(~model.fixed & (comp == Component.CAGE_NET) & band)[7]
    moved = []
    for i, sign in ((e, -1.0), (c, +1.0)):
        y = x.copy()
        r = np.hypot(y[i, 0], y[i, 1])
        y[i, :2] *= (r + sign * 0.5) / r
        moved.append(net_crossings(model, y))
    assert moved[0][0].tolist() == [e] and len(moved[0][1]) == 0
    # (the bulge of the cage net around the moved cage node may also put egg nodes inside it)
    assert moved[1][1].tolist() == [c]


def test_egg_net_in_current_is_symmetric_and_does_not_penetrate(coarse_egg_runs, mirror_error):
    from taichi_cage.output.snapshots import read_snapshot

    scene, s, out = coarse_egg_runs["current"]
    assert s["converged"], s["message"]
    assert s["contacts"] > 0
    assert not s["contact_overflow"]
    assert s["max_penetration_m"] < s["contact_thickness_m"]
    x = read_snapshot(out / "snapshots" / "final.vtu").points
    model = build_structure(scene)
    inside, outside = net_crossings(model, x)
    assert len(inside) == 0, f"egg-net nodes inside the cage net: {inside}"
    assert len(outside) == 0, f"cage-net nodes outside the egg net: {outside}"
    err = mirror_error(model.position_m, x)
    # slack cage netting pressed by the egg net is nearly singular: round-off grows into
    # ~1e-3 D of asymmetry at the worst node (the cage alone stays within 1e-4 D)
    assert err < 2e-3 * scene.cage.diameter_m, err


def test_shielding_through_all_layers_of_both_nets():
    """Undeformed, current along +x: in the egg-net band the upstream cage net sits behind the
    egg net (Kim's factor for Sn 0.6768), the downstream egg net behind egg → cage → cage;
    with ``hydrodynamics.egg_net_shields: false`` only the cage net's layers count."""
    from taichi_cage.physics.shielding import kim2009_factor, shielding_for

    for shields in (True, False):
        scene = load_scene(EGG_SCENE, COARSE_EGG + [f"hydrodynamics.egg_net_shields={shields}"])
        m = build_structure(scene)
        sn = {c: m.triangle_solidity[m.triangle_component == c] for c in
              (Component.EGG_NET, Component.CAGE_NET)}
        assert np.allclose(sn[Component.EGG_NET], 0.6768, atol=2e-4)  # 002 Table 1
        assert np.allclose(sn[Component.CAGE_NET], 0.2135, atol=2e-4)
        r_egg = kim2009_factor(sn[Component.EGG_NET][0])
        r_cage = kim2009_factor(sn[Component.CAGE_NET][0])
        assert np.isclose(r_egg, 0.13, atol=3e-3)  # docs/physics.md §6.1: 0.13 for the egg net
        cage_layers, egg_layers = ([r_egg], [r_egg, r_cage, r_cage]) if shields else \
            ([], [r_cage, r_cage])
        x = m.position_m
        f = shielding_for(m, physics_options(scene), x)
        band = (x[:, 2] < -0.1) & (x[:, 2] > -scene.egg_net.height_m + 0.05)
        axis = np.abs(x[:, 1]) < 0.3 * scene.cage.diameter_m
        cage_up = band & axis & (x[:, 0] < 0) & (m.node_component == Component.CAGE_NET)
        egg_down = band & axis & (x[:, 0] > 0) & (m.node_component == Component.EGG_NET)
        assert cage_up.sum() >= 2 and egg_down.sum() >= 2
        # each layer to 1 % of a layer: a ray beside the fold line between two panels of the
        # curved egg net counts both panels' fringes, whose crossings lie a few centimetres
        # apart along the flow against slabs two meshes thick (docs/physics.md §6.2)
        for nodes, layers in ((cage_up, cage_layers), (egg_down, egg_layers)):
            excess = np.abs(np.log(f[nodes]) - np.log(np.prod(layers)))
            assert np.all(excess <= 0.01 * np.abs(np.log(layers)).sum() + 1e-12), \
                (shields, f[nodes])


def test_shadow_is_mirror_symmetric_and_fades_at_a_free_edge():
    """Shielding factors of the coarse egg-net cage are identical for mirror-image nodes
    (y → −y), and a probe moved down past the upstream egg net's lower edge, behind it, sees
    the egg net's reduction fade out continuously over a fringe (no jump), from Kim's factor
    for the egg net to none."""
    from taichi_cage.physics.shielding import kim2009_factor, shielding_factors, shielding_for

    scene = load_scene(EGG_SCENE, COARSE_EGG)
    m = build_structure(scene)
    x = m.position_m
    f = shielding_for(m, physics_options(scene), x)
    flip = x * np.array([1.0, -1.0, 1.0])
    twin = np.argmin(np.linalg.norm(flip[:, None, :] - x[None, :, :], axis=2), axis=1)
    assert np.allclose(np.linalg.norm(flip - x[twin], axis=1), 0.0, atol=1e-9)
    assert np.allclose(f, f[twin], rtol=0, atol=1e-12)
    # probe: the egg net's panels only, a point 0.5 m behind its upstream side on the axis
    egg = m.triangle_component == Component.EGG_NET
    tris, sn = m.triangles[egg], m.triangle_solidity[egg]
    r_egg = kim2009_factor(sn[0])
    h = scene.egg_net.height_m
    depths = np.linspace(h - 0.5, h + 0.5, 201)
    probes = np.array([[-scene.egg_net.diameter_m / 2 + 0.5, 0.0, -d] for d in depths])
    pts = np.concatenate([x, probes])
    fp = shielding_factors(pts, tris, sn, np.array([1.0, 0.0, 0.0]))[len(x):]
    assert np.isclose(fp[0], r_egg) and np.isclose(fp[-1], 1.0)
    assert np.all(np.diff(fp) >= -1e-12)  # the shadow only lightens going down
    jump = np.abs(np.diff(fp)).max()
    assert jump < 0.15 * (1 - r_egg), jump  # continuous: 201 probes over 1 m, no step
    fading = (fp > r_egg + 1e-9) & (fp < 1 - 1e-9)
    assert 0.05 < np.ptp(depths[fading]) < 0.5  # over a fringe of part of a panel


def test_one_way_contact_leaves_cage_nodes_out():
    """``contact.two_way: false``: only the egg net's nodes look for the other net's panels
    (the cage net still takes their reactions)."""
    scene = load_scene(EGG_SCENE, COARSE_EGG + ["contact.two_way=false"])
    model = build_structure(scene)
    sysm = make_simulation(model, physics_options(scene))
    group = sysm.contact.group.to_numpy()
    cage = (model.node_component == Component.CAGE_NET) & (model.contact_side != 0)
    egg = (model.node_component == Component.EGG_NET) & ~model.fixed
    assert np.all(group[cage] == 0) and np.all(group[egg] == 2)


def test_egg_net_columns_can_face_the_cage_panels():
    """``egg_net.column_offset: 0.5`` turns the egg net by half a column: its nodes sit
    between the cage's columns, at the same height and radius as without the offset."""
    base = build_structure(load_scene(EGG_SCENE, COARSE_EGG + ["egg_net.column_offset=0"]))
    turned = build_structure(load_scene(EGG_SCENE, COARSE_EGG + ["egg_net.column_offset=0.5"]))
    na = 24
    for m, offset in ((base, 0.0), (turned, 0.5)):
        x = m.position_m[m.node_sets["egg_net.all"]]
        theta = np.arctan2(x[:, 1], x[:, 0]) / (2 * np.pi / na) - offset
        assert np.allclose(theta, np.round(theta), atol=1e-9)
    xb = base.position_m[base.node_sets["egg_net.all"]]
    xt = turned.position_m[turned.node_sets["egg_net.all"]]
    assert np.allclose(np.hypot(xb[:, 0], xb[:, 1]), np.hypot(xt[:, 0], xt[:, 1]))
    assert np.array_equal(xb[:, 2], xt[:, 2])


@pytest.mark.parametrize("stiffness", ["auto", "hertz_twines", "1500"])
def test_contact_stiffness_settings(stiffness):
    """The pair stiffness each contact node gets: ``auto`` a quarter of the node's own
    Σ EA/l (its springs, from the model), ``hertz_twines`` 002 eqs. 12–13 for the two twines,
    (4/3)/σ · sqrt(R_c R_e / (R_c + R_e)) with σ = Σ (1 − ν²)/E, a number as given."""
    scene = load_scene(EGG_SCENE, COARSE_EGG + [f"contact.stiffness={stiffness}"])
    model = build_structure(scene)
    sysm = make_simulation(model, physics_options(scene))
    k = sysm.contact.k.to_numpy()
    nodes = sysm.contact.contact_nodes
    assert len(nodes) > 50
    if stiffness == "auto":
        own = np.zeros(model.n_nodes)
        per = model.axial_stiffness_N / model.rest_length_m
        for end in (0, 1):
            np.add.at(own, model.springs[:, end], per)
        want = 0.25 * own[nodes]
    elif stiffness == "hertz_twines":
        cage, egg, nu = scene.cage.net, scene.egg_net.net, scene.contact.poisson_ratio
        rc, re = cage.diameter_m / 2, egg.diameter_m / 2
        sigma = (1 - nu**2) / cage.youngs_modulus_Pa + (1 - nu**2) / egg.youngs_modulus_Pa
        want = np.full(len(nodes), 4.0 / 3.0 / sigma * math.sqrt(rc * re / (rc + re)))
    else:
        want = np.full(len(nodes), 1500.0)
    assert np.allclose(k[nodes], want, rtol=1e-12)


def test_hertz_twines_contact_keeps_the_nets_apart(tmp_path):
    """End to end with ``contact.stiffness: hertz_twines`` (002's pair stiffness, ~100×
    stiffer than ``auto`` on this grid) on the coarse egg-net cage at 0.2 m/s: after 50,000
    relaxation iterations the nets touch, no node of either is through the other (geometric
    check), the contact layer is not crossed and the candidate lists did not overflow. (On this grid
    the relaxation with hertz_twines does not settle within 2e5 iterations, so convergence is
    not asserted.)"""
    from taichi_cage.output.snapshots import read_snapshot

    scene = load_scene(EGG_SCENE, COARSE_EGG + ["current.speed_m_s=0.2",
                                                "egg_net.column_offset=0",
                                                "contact.stiffness=hertz_twines"])
    s = run_scene(scene, tmp_path / "hertz", quiet=True, threads=1)
    assert s["contacts"] > 0 and not s["contact_overflow"]
    assert s["max_penetration_m"] < s["contact_thickness_m"]
    x = read_snapshot(tmp_path / "hertz" / "snapshots" / "final.vtu").points
    inside, outside = net_crossings(build_structure(scene), x)
    assert len(inside) == 0 and len(outside) == 0


def test_coarse_egg_net_downstream_depth_near_002(tmp_path):
    """Fast version of the validation suite's egg-net check: the coarse egg-net cage at
    0.6 m/s with 19.6 N sinkers, the egg net's wake not counted, puts the downstream lower
    edge within docs/validation.md's 0.5 m of 002's 0.533 m, with no node through the other net."""
    from taichi_cage.output.snapshots import read_snapshot

    scene = load_scene(EGG_SCENE, COARSE_EGG + ["current.speed_m_s=0.6",
                                                "egg_net.sinker_weight_N=19.6",
                                                "hydrodynamics.egg_net_shields=false"])
    s = run_scene(scene, tmp_path / "egg", quiet=True, threads=1)
    assert s["converged"], s["message"]
    assert not s["contact_overflow"]
    assert abs(s["egg_net_bottom_depth_downstream_m"] - 0.533) <= 0.5
    x = read_snapshot(tmp_path / "egg" / "snapshots" / "final.vtu").points
    inside, outside = net_crossings(build_structure(scene), x)
    assert len(inside) == 0 and len(outside) == 0
