"""Flow shielding: the velocity a node sees after the net layers upstream of it.

For each node we cast a ray from it against the current and find every net panel (triangle)
it crosses, using the present deformed geometry. Each crossed layer multiplies the velocity by
its reduction factor (002 eq. 10 after Kim 2009: ``r = 1 - 1.54 Sn^1.47`` with the crossed
net's solidity; or a constant factor per layer, 000: 0.85 model scale / 0.93 full scale). In
002's egg-net band the current so crosses egg → cage → cage → egg, each layer seeing what the
layers upstream of it left. A ray at the free edge of a net is partly covered: the shadow
fades over a fringe of a quarter of a panel (``SHADOW_EDGE_BLEND``), so the load of a node
moving across a shadow's edge changes continuously; a panel turned edge-on to the flow fades
out below 1° of inclination (``EDGE_ON_SIN``), so a flat net in the plane of the current
does not shield by round-off. Along the ray each crossing stands for a slab of its net two
virtual meshes thick (:func:`_slab_shares`): crossings whose slabs overlap are one layer,
and a fold of the node's own net fades in as a layer of its own over those two meshes, so no
factor jumps as crossings move along the flow either. With ``hydrodynamics.wake: recovering``
each layer's deficit spreads and recovers with the distance behind it relative to its depth
(:func:`wake_recovery`). Numpy only; recomputed every ``solver.shielding_interval`` steps.

Broad phase: triangles are binned on a 2-D grid in the plane normal to the current (by their
bounding boxes grown by the fringe, cells half a panel wide), sorted in each cell by the
lowest coordinate along the flow a crossing of theirs can have; each node tests only the
triangles of its own cell that can lie upstream of it. Panels that cannot count (degenerate
in projection, exactly edge-on) are not binned.
"""

from __future__ import annotations

import numpy as np

from ..components import NET_COMPONENTS, Component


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


#: shadow edges: a ray that passes a panel within this barycentric distance outside it still
#: counts with a weight falling linearly to zero (as the contact blend does, see
#: physics/forces/contact/pairs.py). A net's wake has no sharp edge, and a hard one makes the
#: load of a node at the edge of a shadow (the downstream egg net's lower edge) jump as it
#: moves, which a relaxation cannot settle and which amplifies round-off into asymmetric
#: shapes.
SHADOW_EDGE_BLEND = 0.25
#: panels turned edge-on to the flow: a panel inclined at α to the current counts with a
#: weight sin α / sin 1° below 1° (full above). A net parallel to the flow leaves no wake to
#: cross, and without the fade a net lying in the plane of the current (the flat bottom of a
#: cage as built) is skipped in its exact shape but counted once round-off tilts its panels,
#: so the factors would hang on round-off (docs/physics.md §6.3). 1° keeps the fade to panels
#: whose projection across the flow is below 1.7 % of their area.
EDGE_ON_SIN = float(np.sin(np.radians(1.0)))


def crossed_layers(positions, triangles, direction, query_nodes=None, min_gap=0.0,
                   node_net=None, triangle_net=None, edge_blend=SHADOW_EDGE_BLEND):
    """Net layers the ray from each node against the current crosses upstream of the node:
    returns (node, triangle, coverage) per layer, the crossings of one net closer than
    ``min_gap`` along the ray one layer, its triangle the most covered one. A layer's coverage
    is 1 inside a net, fading to 0 across its free edges; crossings of one net that part by
    up to 2 ``min_gap`` count between 1 and 2 (:func:`_layers`)."""
    pn, pt, share, _, layer = _layers(positions, triangles, direction, query_nodes, min_gap,
                                      node_net, triangle_net, edge_blend)
    if len(pn) == 0:
        return pn, pt, share
    coverage = np.bincount(layer, weights=share)
    best = np.lexsort((-share, layer))
    first = best[np.r_[True, layer[best][1:] != layer[best][:-1]]]
    return pn[first], pt[first], coverage


def _layers(positions, triangles, direction, query_nodes=None, min_gap=0.0,
            node_net=None, triangle_net=None, edge_blend=SHADOW_EDGE_BLEND):
    """(node, triangle, share, distance, layer) per crossing: the crossing's share of a layer
    (its coverage), the distance [m] along the flow from the crossing to the node, and the
    report's layer it belongs to (crossings of one net and ray closer than ``min_gap``).

    Panels are tested in the plane normal to the flow; a ray inside a panel counts fully, one
    within ``edge_blend`` (barycentric units) outside it with a weight falling to zero, and a
    panel within 1° of edge-on to the flow in part (:func:`_facing`). Triangles having the
    node as a vertex are skipped. Along the ray each crossing of weight w stands for a slab
    of its net 2 g thick (g = ``min_gap``, a virtual mesh in the solvers) centred on it, and
    the crossings of one net share ∫ min(1, Σ w) ds / 2 g (:func:`_slab_shares`): crossings
    at one place (a ray through shared edges, the blend fringes of neighbouring panels) are
    one layer, fading to 0 across a net's free edges; two that part along the flow count
    1 + d / 2 g up to two layers at d = 2 g, one at g counting 1½.

    The node's own net is not counted within g upstream of the node (its slabs are cut
    there): a fold of the node's own netting is not a separate screen, Kim's reduction being
    for the wake of a distinct layer, and it fades in as one from 0 to 2 g upstream, half a
    layer at g. With ``node_net`` and ``triangle_net`` (net ids) that applies only to panels
    of the node's own net: a different net is a layer however close (the egg net 0.4 m
    outside the cage net)."""
    x = np.asarray(positions, float)
    tris = np.asarray(triangles, np.int64)
    empty = np.zeros(0, np.int64)
    if len(tris) == 0:
        return empty, empty, np.zeros(0), np.zeros(0), empty
    nodes = np.arange(len(x)) if query_nodes is None else np.asarray(query_nodes, np.int64)
    u, e1, e2 = _basis(direction)
    y, z = x @ e1, x @ e2  # projection on the plane normal to the flow
    s = x @ u  # coordinate along the flow
    panel = _panel_frames(y, z, s, tris, edge_blend)
    h = panel["h"]
    facing = _facing(x, tris, u)
    # broad phase: only panels that can count (not degenerate in projection, not edge-on)
    qy, qz = y[nodes], z[nodes]
    pq, pt = _candidates(qy, qz, s[nodes], panel, np.flatnonzero(panel["ok"] & (facing > 0)),
                         h / GRID_CELLS_PER_PANEL)
    # narrow phase: barycentric coordinates in the projected triangle
    ay, az = np.take(panel["ay"], pt), np.take(panel["az"], pt)
    v0y, v0z = np.take(panel["v0y"], pt), np.take(panel["v0z"], pt)
    v1y, v1z = np.take(panel["v1y"], pt), np.take(panel["v1z"], pt)
    den = np.take(panel["den"], pt)
    v2y, v2z = np.take(qy, pq) - ay, np.take(qz, pq) - az
    l1 = (v2y * v1z - v1y * v2z) / den
    l2 = (v0y * v2z - v2y * v0z) / den
    l0 = 1.0 - l1 - l2
    low = np.minimum(l0, np.minimum(l1, l2))
    weight = np.clip(1.0 + low / edge_blend, 0.0, 1.0) if edge_blend > 0 else \
        (low >= 0).astype(float)
    hit = np.flatnonzero(weight > 0)  # the rest only for rays through a panel or fringe
    pq, pt, l0, l1, l2, weight = pq[hit], pt[hit], l0[hit], l1[hit], l2[hit], weight[hit]
    pair_node = nodes[pq]
    t = tris[pt]
    not_vertex = np.all(t != pair_node[:, None], axis=1)
    weight = weight * facing[pt]
    s_hit = l0 * s[t[:, 0]] + l1 * s[t[:, 1]] + l2 * s[t[:, 2]]
    same_net = np.ones(len(pair_node), bool)
    if node_net is not None and triangle_net is not None:
        same_net = np.asarray(node_net)[pair_node] == np.asarray(triangle_net)[pt]
    g = max(min_gap, 1e-3 * h)  # half a slab's thickness (see the docstring)
    ahead = s[pair_node] - s_hit  # how far upstream of the node the crossing is
    keep = not_vertex & (weight > 0) & np.where(same_net, ahead > 0, ahead > 1e-6 * h)
    # the crossings by query node, then panel (the order the sums below run in)
    keep = keep.nonzero()[0]
    keep = keep[np.lexsort((pt[keep], pq[keep]))]
    pn, pt, w, sh, own = (pair_node[keep], pt[keep].astype(np.int64), weight[keep], s_hit[keep],
                          same_net[keep])
    net = (np.asarray(triangle_net)[pt] if triangle_net is not None
           else np.zeros(len(pt), np.int64))
    # each crossing a slab of its net 2 g thick along the flow, the node's own net's cut at g
    # upstream of the node
    top = np.where(own, np.minimum(sh + g, s[pn] - g), sh + g)
    share = _slab_shares(pn * (int(np.max(net, initial=0)) + 1) + net, sh - g, top, w) / (2 * g)
    order = np.lexsort((sh, net, pn))
    pn, pt, share, sh, net = pn[order], pt[order], share[order], sh[order], net[order]
    same = (pn[1:] == pn[:-1]) & (net[1:] == net[:-1])
    layer = np.cumsum(np.r_[True, ~(same & (sh[1:] - sh[:-1] <= g))]) - 1  # the report's
    return pn, pt, share, s[pn] - sh, layer


#: broad phase: grid cells of half the median panel's size, so the cells a panel's box
#: covers reach little beyond the box (a coarser grid tests many more pairs, a finer one
#: lists each panel in many more cells)
GRID_CELLS_PER_PANEL = 2


def _panel_frames(y, z, s, tris, edge_blend) -> dict:
    """Each panel's projected frame (corner a, edges v0 = b - a and v1 = c - a, their cross
    product ``den``, ``ok`` where not degenerate), the bounding box of its blend fringe (the
    triangle scaled about its centroid by 1 + 3 ``edge_blend``), the lowest coordinate along
    the flow a crossing inside that fringe can have, and ``h``, the median panel's size."""
    ya, yb, yc = y[tris[:, 0]], y[tris[:, 1]], y[tris[:, 2]]
    za, zb, zc = z[tris[:, 0]], z[tris[:, 1]], z[tris[:, 2]]
    y_lo, y_hi = np.minimum(np.minimum(ya, yb), yc), np.maximum(np.maximum(ya, yb), yc)
    z_lo, z_hi = np.minimum(np.minimum(za, zb), zc), np.maximum(np.maximum(za, zb), zc)
    h = max(float(np.median(np.maximum(y_hi - y_lo, z_hi - z_lo))), 1e-9)
    v0y, v0z, v1y, v1z = yb - ya, zb - za, yc - ya, zc - za
    den = v0y * v1z - v1y * v0z
    ok = np.abs(den) > 1e-14 * h * h
    grow = 1 + 3 * max(edge_blend, 0.0)
    margin = 1e-6 * h  # the boxes a little larger than the fringe: no ray lost to round-off
    cy, cz = (ya + yb + yc) / 3, (za + zb + zc) / 3
    lo = np.stack([cy + grow * (y_lo - cy), cz + grow * (z_lo - cz)]) - margin
    hi = np.stack([cy + grow * (y_hi - cy), cz + grow * (z_hi - cz)]) + margin
    # inside the fringe every barycentric coordinate is above -edge_blend (so each below
    # 1 + 2 edge_blend), and a crossing lies at most (1 + 2 edge_blend) times the panel's
    # extent along the flow below its most downstream corner; less a margin for round-off
    sa, sb, sc = s[tris[:, 0]], s[tris[:, 1]], s[tris[:, 2]]
    s_lo, s_hi = np.minimum(np.minimum(sa, sb), sc), np.maximum(np.maximum(sa, sb), sc)
    lowest = (s_hi - (1 + 2 * max(edge_blend, 0.0)) * (s_hi - s_lo)
              - 1e-9 * (np.abs(s_hi) + (s_hi - s_lo) + h))
    return dict(ay=ya, az=za, v0y=v0y, v0z=v0z, v1y=v1y, v1z=v1z,
                den=np.where(ok, den, 1.0), ok=ok, lo=lo, hi=hi, lowest=lowest, h=h)


def _candidates(qy, qz, qs, panel, panels, cell):
    """(query, panel) pairs to test: each query point (``qy``, ``qz`` across the flow, ``qs``
    along it) against the ``panels`` whose fringe's box covers its grid cell (of size
    ``cell``) and that can be crossed upstream of it (their lowest crossing below ``qs``).
    Pairs come grouped by query in query order.

    The panels are listed in every cell their box covers, sorted by cell and, within a
    cell, by their lowest crossing, so a query's candidates are one run of that list."""
    empty = np.zeros(0, np.int64)
    if len(panels) == 0 or len(qy) == 0:
        return empty, empty
    by_lowest = panels[np.argsort(panel["lowest"][panels], kind="stable")]
    lowest = panel["lowest"][by_lowest]
    lo, hi = panel["lo"][:, by_lowest], panel["hi"][:, by_lowest]
    origin = lo.min(axis=1, keepdims=True)
    c_lo = np.floor((lo - origin) / cell).astype(np.int64)
    c_hi = np.floor((hi - origin) / cell).astype(np.int64)
    n_y, n_z = int(c_hi[0].max()) + 1, int(c_hi[1].max()) + 1
    n = len(by_lowest)
    # each panel over the cells its box covers, keyed by (cell, rank by lowest crossing)
    span_z = c_hi[1] - c_lo[1] + 1
    counts = (c_hi[0] - c_lo[0] + 1) * span_z
    rank = np.repeat(np.arange(n), counts)
    local = np.arange(len(rank)) - np.repeat(np.cumsum(counts) - counts, counts)
    cells = (c_lo[0][rank] + local // span_z[rank]) * n_z + c_lo[1][rank] + local % span_z[rank]
    keys = np.sort(cells * n + rank)
    listed = by_lowest[keys % n].astype(np.int32)
    # each query's cell; a query outside the grid is outside every box
    qcy = np.floor((qy - origin[0]) / cell)
    qcz = np.floor((qz - origin[1]) / cell)
    inside = (qcy >= 0) & (qcy < n_y) & (qcz >= 0) & (qcz < n_z)
    base = np.where(inside, qcy * n_z + qcz, 0).astype(np.int64) * n
    start = np.searchsorted(keys, base)
    stop = np.searchsorted(keys, base + np.searchsorted(lowest, qs))
    n_cand = np.where(inside, stop - start, 0)
    pair_q = np.repeat(np.arange(len(qy), dtype=np.int32), n_cand)
    # the k-th pair of a query is entry start + k of the list
    entry = np.arange(len(pair_q)) + np.repeat(start - (np.cumsum(n_cand) - n_cand), n_cand)
    return pair_q, np.take(listed, entry)


def _slab_shares(group, lo, hi, w) -> np.ndarray:
    """Each crossing's share [m] of the layers of its ray and net: crossing k covers
    [lo_k, hi_k] along the ray with weight w_k, and where the weights of one ``group`` add up
    to c > 1 each keeps w_k / c of the length. A group's shares add up to ∫ min(1, c) ds:
    slabs that overlap (a ray through a shared edge, the fringes of neighbouring panels) are
    one layer, slabs apart one each, and every share moves continuously with the slabs and
    the weights (a crossing of weight near 0 changes nothing)."""
    n = len(w)
    if n == 0:
        return np.zeros(0)
    hi = np.maximum(hi, lo)
    pos = np.concatenate([lo, hi])
    step = np.concatenate([w, -w])
    key = np.concatenate([group, group])
    order = np.lexsort((pos, key))
    key = key[order]
    begin = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    size = np.diff(begin, append=2 * n)  # events a group
    pos, step = pos[order], step[order]
    at = np.empty(2 * n)
    # one row a group, so every sum runs within its group from its own first event; rows
    # padded to the next power of two of their length, each such width a block of its own
    width = 2 ** np.frexp(size - 1)[1]  # size ≥ 2: a slab's two ends
    for w_block in np.unique(width):
        rows = np.flatnonzero(width == w_block)
        col = np.arange(w_block)
        valid = col < size[rows, None]
        event = np.where(valid, begin[rows, None] + col, 0)
        p2 = np.maximum.accumulate(np.where(valid, pos[event] - pos[begin[rows], None],
                                            -np.inf), axis=1)
        c = np.cumsum(np.where(valid, step[event], 0.0), axis=1)  # the weights after each
        length = np.diff(p2, axis=1, append=p2[:, -1:])
        rho = np.where(c > 0, np.minimum(1.0, c) / np.where(c > 0, c, 1.0), 0.0)
        run = np.cumsum(rho * length, axis=1) - rho * length  # ∫ min(1, c)/c ds to each event
        at[order[event[valid]]] = run[valid]
    return w * (at[n:] - at[:n])


def _facing(x: np.ndarray, tris: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Each panel's weight as a screen across the flow ``u``: sin α / sin 1° capped at 1, α
    its inclination to the flow (:data:`EDGE_ON_SIN`)."""
    normal = np.cross(x[tris[:, 1]] - x[tris[:, 0]], x[tris[:, 2]] - x[tris[:, 0]])
    sin_incl = np.abs(normal @ u) / np.maximum(np.linalg.norm(normal, axis=1), 1e-300)
    return np.clip(sin_incl / EDGE_ON_SIN, 0.0, 1.0)


#: eddy viscosity of a plane turbulent wake, ε = κ U C_D L (Schlichting, Boundary-Layer
#: Theory, the plane wake, from Reichardt's measurements): κ
WAKE_EDDY_VISCOSITY = 0.0222
#: Løland's relation between the velocity ratio behind a net and its drag coefficient,
#: r = 1 − 0.46 C_D (docs/physics.md §6.1), read backwards for a layer's C_D
LOLAND_WAKE_SLOPE = 0.46


def wake_recovery(distance, depth, top, bottom, r) -> np.ndarray:
    """Fraction of a layer's velocity deficit 1 − r left ``distance`` [m] downstream of it at
    ``depth`` [m] below the surface, the layer spanning depths ``top``…``bottom`` in the
    node's column (docs/physics.md §6.4).

    The deficit is a top hat over the layer's depths just behind it (Kim's or the constant
    factor: the shielding of the chained reading) and spreads by an eddy viscosity ε =
    κ U C_D L, the linearised free-wake equation U ∂u/∂x = ε ∂²u/∂z² (Løland 1991's free
    wake; Schlichting's plane wake), mirrored at the free surface:

        R = ½ [erf((b − ζ)/w) − erf((a − ζ)/w) + erf((b + ζ)/w) − erf((a + ζ)/w)],
        w = 2 √(ε x / U) = 2 √(κ C_D L x)

    with C_D = (1 − r)/0.46 (Løland's r = 1 − 0.46 C_D) and L the wake's width: twice the
    layer's depth for a net hanging from the surface (its mirror image is the other half),
    its own height for one deep below it. R = 1 inside the layer's span at x = 0; far
    downstream the deficit falls as (C_D L / x)^½, Schlichting's self-similar plane wake."""
    from scipy.special import erf

    x = np.maximum(np.asarray(distance, float), 0.0)
    zeta = np.asarray(depth, float)
    a = np.maximum(np.asarray(top, float), 0.0)
    b = np.maximum(np.asarray(bottom, float), a)
    height = np.maximum(b - a, 1e-9)
    width = height * (2.0 - np.minimum(1.0, a / height))
    cd = (1.0 - np.asarray(r, float)) / LOLAND_WAKE_SLOPE
    w = np.maximum(2.0 * np.sqrt(WAKE_EDDY_VISCOSITY * cd * width * x), 1e-9)
    return np.clip(0.5 * (erf((b - zeta) / w) - erf((a - zeta) / w)
                          + erf((b + zeta) / w) - erf((a + zeta) / w)), 0.0, 1.0)


def layer_spans(positions, triangles, triangle_net, direction, nets, coord):
    """(top, bottom) depths [m] below z = 0 of net ``nets[k]``'s panels in the column at
    ``coord[k]`` (coordinate along the horizontal normal to the flow): each net's panel
    nodes binned by that coordinate at one panel's width, each bin's shallowest and deepest
    node (with its neighbours', so no column falls between two bins), interpolated linearly
    between bin centres."""
    x = np.asarray(positions, float)
    tris = np.asarray(triangles, np.int64)
    y = lateral_coordinate(x, direction)
    depth = -x[:, 2]
    tnet = np.asarray(triangle_net, np.int64)
    edge = np.linalg.norm(x[tris[:, 1]] - x[tris[:, 0]], axis=1)
    h = max(float(np.median(edge)), 1e-6)
    top = np.zeros(len(coord))
    bottom = np.zeros(len(coord))
    for net in np.unique(tnet):
        members = np.unique(tris[tnet == net].ravel())
        lo = float(y[members].min())
        n_bins = int((float(y[members].max()) - lo) / h) + 1
        bins = np.minimum(((y[members] - lo) / h).astype(np.int64), n_bins - 1)
        shallow = np.full(n_bins, np.inf)
        deep = np.full(n_bins, -np.inf)
        np.minimum.at(shallow, bins, depth[members])
        np.maximum.at(deep, bins, depth[members])
        pad_s = np.pad(shallow, 1, constant_values=np.inf)
        pad_d = np.pad(deep, 1, constant_values=-np.inf)
        shallow = np.minimum(np.minimum(pad_s[:-2], pad_s[1:-1]), pad_s[2:])
        deep = np.maximum(np.maximum(pad_d[:-2], pad_d[1:-1]), pad_d[2:])
        shallow = np.where(np.isfinite(shallow), shallow, float(depth[members].min()))
        deep = np.where(np.isfinite(deep), deep, float(depth[members].max()))
        centres = lo + (np.arange(n_bins) + 0.5) * h
        mine = nets == net
        top[mine] = np.interp(coord[mine], centres, shallow)
        bottom[mine] = np.interp(coord[mine], centres, deep)
    return top, bottom


def lateral_coordinate(positions, direction) -> np.ndarray:
    """Each point's coordinate across the flow: along the rays' first in-plane axis
    (:func:`_basis`; the horizontal normal to a horizontal current)."""
    return np.asarray(positions, float) @ _basis(direction)[1]


def shielding_factors(positions, triangles, triangle_solidity, direction, mode="kim2009",
                      constant_factor=0.85, min_gap=0.0, node_net=None,
                      triangle_net=None, wake="chained") -> np.ndarray:
    """Per-node velocity factor (1 = free stream) from the layers crossed upstream.
    ``wake``: ``chained`` (each layer's factor undiminished however far downstream, 002's
    reading) or ``recovering`` (each layer's deficit spreading and recovering with the
    distance behind it relative to its depth, :func:`wake_recovery`)."""
    n = len(positions)
    if mode == "none" or len(triangles) == 0 or not np.any(direction):
        return np.ones(n)
    pn, pt, cover, dist, _ = _layers(positions, triangles, direction, min_gap=min_gap,
                                     node_net=node_net, triangle_net=triangle_net)
    if mode == "kim2009":
        r = kim2009_factor(np.asarray(triangle_solidity)[pt])
    elif mode == "constant":
        r = np.full(len(pt), float(constant_factor))
    else:
        raise ValueError(f"unknown shielding mode {mode!r}")
    if wake == "recovering" and len(pn):
        x = np.asarray(positions, float)
        tnet = (np.asarray(triangle_net, np.int64) if triangle_net is not None
                else np.zeros(len(triangles), np.int64))
        top, bottom = layer_spans(x, triangles, tnet, direction, tnet[pt],
                                  lateral_coordinate(x[pn], direction))
        r = 1.0 - (1.0 - r) * wake_recovery(dist, -x[pn, 2], top, bottom, r)
    elif wake != "chained":
        raise ValueError(f"unknown wake model {wake!r}")
    # a partly covered layer (a ray at the edge of a net) reduces by r^coverage
    log_f = np.zeros(n)
    np.add.at(log_f, pn, cover * np.log(np.maximum(r, 1e-12)))
    return np.exp(log_f)


def shielding_gap(model) -> float:
    """Smallest upstream distance at which a crossed net panel counts as a separate layer:
    the median length of the netting's virtual bars (one virtual mesh)."""
    net = model.drag_width_m > 0
    net &= np.isin(model.spring_component, [int(c) for c in NET_COMPONENTS])
    return float(np.median(model.rest_length_m[net])) if np.any(net) else 0.0


def shielding_for(model, options, x: np.ndarray) -> np.ndarray:
    """Per-node shielding factors for geometry ``x`` under ``options.shielding`` (a
    :class:`~taichi_cage.physics.options.PhysicsOptions`), rays against the current's
    direction (a profile's mean direction over the structure, ``shielding.direction_deg``).
    The factors multiply the local current, whatever the profile gives at the node."""
    sh = options.shielding
    tris, solidity = model.triangles, model.triangle_solidity
    tri_comp = model.triangle_component
    if not sh.egg_net_shields:
        keep = tri_comp != int(Component.EGG_NET)
        tris, solidity, tri_comp = tris[keep], solidity[keep], tri_comp[keep]
    # net ids: the egg net, and the cage net with everything mounted on it
    egg = int(Component.EGG_NET)
    node_net = np.where(model.node_component == egg, 2, 1)
    triangle_net = np.where(tri_comp == egg, 2, 1)
    direction = options.current_direction
    if sh.direction_deg is not None:
        d = np.radians(sh.direction_deg)
        direction = np.array([np.cos(d), np.sin(d), 0.0])
    args = (direction, sh.kind, sh.factor)
    kw = dict(min_gap=shielding_gap(model), node_net=node_net, wake=sh.wake)
    groups = model.info.get("shielding_groups")
    if groups is None:
        return shielding_factors(x, tris, solidity, *args, triangle_net=triangle_net, **kw)
    # a farm without wakes: each group's (cage's) nodes behind its own nets only
    f = np.ones(len(x))
    tri_group = groups[tris[:, 0]] if len(tris) else np.zeros(0, np.int64)
    for g in np.unique(groups[groups >= 0]):
        mine, own = groups == g, tri_group == g
        f[mine] = shielding_factors(x, tris[own], solidity[own], *args,
                                    triangle_net=triangle_net[own], **kw)[mine]
    return f


def update_shielding(sim) -> np.ndarray:
    """Recompute a simulation's per-node shielding factors from its present geometry."""
    f = shielding_for(sim.model, sim.options, sim.positions())
    sim.set_shielding(f)
    return f
