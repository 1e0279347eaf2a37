"""The rays of the flow's shielding (physics/shielding.py) against every panel: the grid and
along-flow sorting that pick the pairs to test lose none. A reference tests every (node,
panel) pair by the stated rule, intersecting the ray with each panel's plane in 3-D (an
independent formulation of the projected barycentric coordinates), on crumpled random nets
that a tilted current crosses at every inclination."""

import numpy as np
import pytest

from taichi_cage.physics.shielding import (
    EDGE_ON_SIN,
    SHADOW_EDGE_BLEND,
    _slab_shares,
    crossed_layers,
    shielding_factors,
)

R = 0.85  # a constant factor per layer (000's model scale)
GAP = 0.4  # min_gap: the solvers' virtual mesh, here about half a panel


def crumpled_nets(rng, n_sheets=4, m=9):
    """``n_sheets`` square nets of m x m nodes (spacing 1 m, two panels a mesh), each turned at
    random, crumpled by random displacements of 0.35 m and placed at random in a 10 m box;
    with 150 free probe points in and around that box (nodes of no panel). Returns
    (positions, triangles, node_net, triangle_net); nets 1 and 2 alternate."""
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    quad = (i[:-1, :-1] * m + j[:-1, :-1]).ravel()
    local = np.concatenate([np.stack([quad, quad + m, quad + m + 1], 1),
                            np.stack([quad, quad + m + 1, quad + 1], 1)])
    points, tris, node_net, tri_net = [], [], [], []
    for k in range(n_sheets):
        flat = np.stack([i.ravel(), j.ravel(), np.zeros(m * m)], 1) - (m - 1) / 2
        turn, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        sheet = (flat + rng.normal(scale=0.35, size=flat.shape)) @ turn.T
        tris.append(local + sum(len(p) for p in points))
        points.append(sheet + rng.uniform(-3, 3, 3))
        node_net += [1 + k % 2] * (m * m)
        tri_net += [1 + k % 2] * len(local)
    points.append(rng.uniform(-8, 8, (150, 3)))
    node_net += list(rng.integers(1, 3, 150))
    return (np.concatenate(points), np.concatenate(tris), np.array(node_net),
            np.array(tri_net))


def reference_factors(x, tris, flow, node_net, tri_net, beta=SHADOW_EDGE_BLEND):
    """Every node against every panel: the ray x_n - t u meets the panel's plane at
    a + l1 (b - a) + l2 (c - a); a panel with the node as a vertex is skipped, one crossed
    upstream (t > 0) counts with weight clip(1 + min(l) / beta, 0, 1) times
    min(1, sin(inclination) / sin 1°); each crossing a slab 2 g thick, the node's own net's
    cut g upstream of the node, the crossings of one node and net sharing min(1, sum of
    weights) along the ray (the docstring of physics/shielding.py::_layers)."""
    u = flow / np.linalg.norm(flow)
    n_nodes, n_tri = len(x), len(tris)
    node = np.repeat(np.arange(n_nodes), n_tri)
    tri = np.tile(np.arange(n_tri), n_nodes)
    a, b, c = (x[tris[tri, k]] for k in range(3))
    m = np.stack([b - a, c - a, np.broadcast_to(u, a.shape)], axis=2)
    solvable = np.abs(np.linalg.det(m)) > 1e-12
    sol = np.linalg.solve(np.where(solvable[:, None, None], m, np.eye(3)),
                          (x[node] - a)[:, :, None])[:, :, 0]
    l1, l2, t = sol.T
    low = np.minimum(np.minimum(l1, l2), 1 - l1 - l2)
    normal = np.cross(x[tris[:, 1]] - x[tris[:, 0]], x[tris[:, 2]] - x[tris[:, 0]])
    facing = np.minimum(1.0, np.abs(normal @ u) / np.linalg.norm(normal, axis=1) / EDGE_ON_SIN)
    weight = np.clip(1 + low / beta, 0, 1) * facing[tri]
    vertex = np.any(tris[tri] == node[:, None], axis=1)
    keep = solvable & ~vertex & (weight > 0) & (t > 0)
    node, tri, weight, t = node[keep], tri[keep], weight[keep], t[keep]
    s_node = x[node] @ u
    s_hit = s_node - t
    own = node_net[node] == tri_net[tri]
    top = np.where(own, np.minimum(s_hit + GAP, s_node - GAP), s_hit + GAP)
    share = _slab_shares(node * 3 + tri_net[tri], s_hit - GAP, top, weight) / (2 * GAP)
    log_f = np.zeros(n_nodes)
    np.add.at(log_f, node, share * np.log(R))
    return np.exp(log_f), node, tri, t, weight, tris


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_broad_phase_loses_no_crossing(seed):
    """Factors behind crumpled nets in a tilted current agree with testing every pair, to
    round-off (1e-12 on ln f: the two formulations differ in the last bits only). The
    sample holds the cases a broad phase can lose: crossings in a fringe only, and crossings
    below the most upstream corner of their panel along the flow (the fringe extrapolated
    along a steep panel); missing one of them shifts a factor by up to a layer (0.15)."""
    rng = np.random.default_rng(seed)
    x, tris, node_net, tri_net = crumpled_nets(rng)
    flow = np.array([1.0, 0.3 * rng.normal(), 0.3 * rng.normal()])
    want, node, tri, t, weight, _ = reference_factors(x, tris, flow, node_net, tri_net)
    got = shielding_factors(x, tris, np.full(len(tris), 0.2), flow, mode="constant",
                            constant_factor=R, min_gap=GAP, node_net=node_net,
                            triangle_net=tri_net)
    assert np.max(np.abs(np.log(got) - np.log(want))) <= 1e-12
    # the sample exercises what the broad phase must not lose
    u = flow / np.linalg.norm(flow)
    s_hit = x[node] @ u - t
    below_panel = s_hit < np.min(x[tris[tri]] @ u, axis=1) - 1e-3
    assert np.count_nonzero((weight > 0.05) & (weight < 0.95)) >= 100
    assert np.count_nonzero(below_panel & (weight > 0.05)) >= 20
    assert np.count_nonzero(want < R ** 2) >= 20  # rays through two layers and more


def test_a_fringe_crossing_upstream_of_a_steep_panel_counts():
    """A panel running 10 m along the flow from its upstream corner A to its edge BC, seen
    across the flow as the right triangle A (0, 0), B (1, 0), C (0, 1) (inclined 4° to the
    flow: it counts fully). A ray at (-0.2, -0.2) passes its fringe beyond A, barycentric
    coordinates (1.4, -0.2, -0.2): weight 1 - 0.2 / 0.25 = 0.2, crossed at 0.4 x 10 m = 4 m
    upstream of A, so the probe 3 m upstream of A lies behind it. Taking the lowest crossing
    of a panel as (1 + edge_blend) x its extent along the flow below its downstream corners
    (not 1 + 2 edge_blend) put the panel downstream of the probe and lost the crossing."""
    x = np.array([[0.0, 0.0, 0.0], [10.0, 1.0, 0.0], [10.0, 0.0, 1.0], [-3.0, -0.2, -0.2]])
    flow = np.array([1.0, 0.0, 0.0])
    got = shielding_factors(x, np.array([[0, 1, 2]]), np.full(1, 0.2), flow, mode="constant",
                            constant_factor=R, min_gap=GAP, node_net=np.array([1, 1, 1, 2]),
                            triangle_net=np.array([1]))
    assert SHADOW_EDGE_BLEND == 0.25
    assert got[3] == pytest.approx(R ** 0.2, rel=1e-12)


def test_no_panels_no_layers():
    """Without net panels no ray crosses a layer: empty (node, panel, coverage) arrays."""
    nodes, panels, cover = crossed_layers(np.zeros((3, 3)), np.zeros((0, 3), np.int64),
                                          np.array([1.0, 0.0, 0.0]))
    assert len(nodes) == len(panels) == len(cover) == 0
