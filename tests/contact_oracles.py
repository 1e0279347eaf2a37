"""References for the contact's spatial hash (tests, benchmarks/contact_bench.py): what an
all-pairs search finds and the pairs the hash listed, as sets of (node, contact panel)."""

from __future__ import annotations

import numpy as np

from taichi_cage.physics.forces.contact import EDGE_BLEND


def brute_force_pairs(cs, x: np.ndarray) -> set[tuple[int, int]]:
    """Every (node, panel) pair of the contact set ``cs`` an all-pairs search finds at
    positions ``x``: other net, node not a vertex, node inside the panel's box grown by the
    search depth and the edge-blend fringe (see ``SpatialHash.box``). O(nodes × panels)."""
    tris = cs.tri.to_numpy()
    tgroup = cs.tri_group.to_numpy()
    group = cs.group.to_numpy()
    corners = x[tris]
    grown = corners + EDGE_BLEND * (3.0 * corners - corners.sum(axis=1, keepdims=True))
    lo, hi = grown.min(axis=1) - cs.reach, grown.max(axis=1) + cs.reach
    pairs = set()
    for node in np.flatnonzero(group > 0):
        inside = np.all((x[node] >= lo) & (x[node] <= hi), axis=1)
        ok = inside & (tgroup != group[node]) & np.all(tris != node, axis=1)
        pairs |= {(int(node), int(t)) for t in np.flatnonzero(ok)}
    return pairs


def hashed_pairs(cs) -> set[tuple[int, int]]:
    """The candidate (node, contact panel index) pairs of the last ``cs.build``."""
    n = cs.cand_n.to_numpy()
    c = cs.cand.to_numpy()
    q = np.repeat(np.arange(cs.n), n)
    t = np.concatenate([c[i, : n[i]] for i in range(cs.n)]) if n.sum() else np.zeros(0)
    return set(zip(q.tolist(), t.astype(np.int64).tolist(), strict=True))
