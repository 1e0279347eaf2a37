"""The egg collection net inside the 002 cage, on a coarse grid: the contact's spatial hash
against an all-pairs search, the net hanging at its height in still water, no node of either
net through the other (a geometric check independent of the contact code), shielding through
all layers of both nets, one-way contact, the egg net's column offset, the contact stiffness
settings, and the downstream depth near 002's."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from contact_oracles import brute_force_pairs, hashed_pairs

from taichi_cage.builders import build_structure
from taichi_cage.components import Component
from taichi_cage.physics.system import make_simulation
from taichi_cage.run import run_scene
from taichi_cage.scene import load_scene
from taichi_cage.scene.options import physics_options

ROOT = Path(__file__).resolve().parents[1]
EGG_SCENE = ROOT / "scenes" / "tuna_cage_egg_net.yaml"
#: a coarse 002 cage with its egg net (fast enough for the suite)
COARSE_EGG = ["cage.meshes_around=24", "cage.meshes_deep=6", "cage.bottom_meshes_radial=4",
              "egg_net.meshes_deep=3", "output.snapshots=0", "output.render=false"]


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
