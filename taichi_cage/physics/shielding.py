"""Flow shielding: the velocity a node sees after the net layers upstream of it.

For each node we cast a ray from it against the current and find every net panel (triangle)
it crosses, using the present deformed geometry. Each crossed layer multiplies the velocity by
its reduction factor (002 eq. 10 after Kim 2009: ``r = 1 - 1.54 Sn^1.47`` with the crossed
net's solidity; or a constant factor per layer, 000: 0.85 model scale / 0.93 full scale). In
002's egg-net band the current so crosses egg → cage → cage → egg, each layer seeing what the
layers upstream of it left. Numpy only; recomputed every ``solver.shielding_interval`` steps.

Broad phase: triangles are binned on a 2-D grid in the plane normal to the current (by their
bounding boxes); each node tests only the triangles in its own cell.
"""

from __future__ import annotations

import numpy as np


def kim2009_factor(solidity) -> np.ndarray:
    """Velocity ratio behind one net layer, 002 eq. 10 (Kim 2009)."""
    return np.clip(1.0 - 1.54 * np.asarray(solidity, float) ** 1.47, 0.0, 1.0)


def _basis(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u = np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(helper, u)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    return u, e1, e2


def crossed_layers(positions, triangles, direction, query_nodes=None, min_gap=0.0,
                   node_net=None, triangle_net=None):
    """Pairs (node, triangle) where the ray from the node against the current crosses the
    triangle upstream of the node (triangles having the node as a vertex are skipped).
    Crossings of one net at one point (a ray through a shared edge) count once.

    ``min_gap`` (a virtual mesh length in the solvers) keeps a fold of the node's own netting
    from counting as a separate screen: Kim's reduction is for the wake of a distinct layer,
    and a fold's panels flip in and out of a node's ray as the fold moves. With ``node_net``
    and ``triangle_net`` (net ids) the gap applies only to panels of the node's own net: a
    different net is a layer however close (the egg net 0.4 m outside the cage net)."""
    x = np.asarray(positions, float)
    tris = np.asarray(triangles, np.int64)
    if len(tris) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    nodes = np.arange(len(x)) if query_nodes is None else np.asarray(query_nodes, np.int64)
    u, e1, e2 = _basis(direction)
    p = np.stack([x @ e1, x @ e2], axis=1)  # projection on the plane normal to the flow
    s = x @ u  # coordinate along the flow
    tp = p[tris]  # (T, 3, 2)
    lo, hi = tp.min(axis=1), tp.max(axis=1)
    size = np.median(np.max(hi - lo, axis=1))
    h = max(float(size), 1e-9)
    origin = p.min(axis=0) - h
    c_lo = np.floor((lo - origin) / h).astype(np.int64)
    c_hi = np.floor((hi - origin) / h).astype(np.int64)
    ncol = int(np.max(c_hi[:, 1])) + 2
    # expand each triangle over the cells its bounding box covers
    span = (c_hi - c_lo + 1)
    counts = span[:, 0] * span[:, 1]
    tri_rep = np.repeat(np.arange(len(tris)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    cx = c_lo[tri_rep, 0] + local // span[tri_rep, 1]
    cy = c_lo[tri_rep, 1] + local % span[tri_rep, 1]
    cell_of_tri = cx * ncol + cy
    order = np.argsort(cell_of_tri, kind="stable")
    cell_sorted = cell_of_tri[order]
    tri_sorted = tri_rep[order]
    qc = np.floor((p[nodes] - origin) / h).astype(np.int64)
    qcell = qc[:, 0] * ncol + qc[:, 1]
    start = np.searchsorted(cell_sorted, qcell, side="left")
    stop = np.searchsorted(cell_sorted, qcell, side="right")
    n_cand = stop - start
    pair_node = np.repeat(nodes, n_cand)
    offs = np.arange(n_cand.sum()) - np.repeat(np.cumsum(n_cand) - n_cand, n_cand)
    pair_tri = tri_sorted[np.repeat(start, n_cand) + offs]
    # narrow phase: point in projected triangle, and the crossing lies upstream
    t = tris[pair_tri]
    not_vertex = np.all(t != pair_node[:, None], axis=1)
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    q = p[pair_node]
    v0, v1, v2 = b - a, c - a, q - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-14 * h * h
    den = np.where(ok, den, 1.0)
    l1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    l2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    l0 = 1.0 - l1 - l2
    inside = ok & not_vertex & (l0 >= 0) & (l1 >= 0) & (l2 >= 0)
    s_hit = l0 * s[t[:, 0]] + l1 * s[t[:, 1]] + l2 * s[t[:, 2]]
    gap = np.full(len(pair_node), max(min_gap, 1e-6 * h))
    if node_net is not None and triangle_net is not None:
        other = np.asarray(node_net)[pair_node] != np.asarray(triangle_net)[pair_tri]
        gap[other] = 1e-6 * h
    upstream = s_hit < s[pair_node] - gap
    keep = inside & upstream
    pn, pt, sh = pair_node[keep], pair_tri[keep], s_hit[keep]
    # one crossing per (node, point along the ray): rays through shared edges hit twice
    key = np.stack([pn, np.round(sh / (1e-3 * h)).astype(np.int64)], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    return pn[first], pt[first]


def shielding_factors(positions, triangles, triangle_solidity, direction, mode="kim2009",
                      constant_factor=0.85, min_gap=0.0, node_net=None,
                      triangle_net=None) -> np.ndarray:
    """Per-node velocity factor (1 = free stream) from the layers crossed upstream."""
    n = len(positions)
    if mode == "none" or len(triangles) == 0 or not np.any(direction):
        return np.ones(n)
    pn, pt = crossed_layers(positions, triangles, direction, min_gap=min_gap,
                            node_net=node_net, triangle_net=triangle_net)
    if mode == "kim2009":
        r = kim2009_factor(np.asarray(triangle_solidity)[pt])
    elif mode == "constant":
        r = np.full(len(pt), float(constant_factor))
    else:
        raise ValueError(f"unknown shielding mode {mode!r}")
    log_f = np.zeros(n)
    np.add.at(log_f, pn, np.log(np.maximum(r, 1e-12)))
    return np.exp(log_f)
