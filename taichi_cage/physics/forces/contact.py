"""Penalty contact between two nets (002 §2.2), found by a spatial hash.

Node against panel, both ways: every tagged node of one net is kept on its own side of the
other net's panels (``Model.contact_side``: +1 outside = along the panels' outward normal, −1
inside). For a node at signed distance ``d`` on its side of a panel (``d < thickness``, not
deeper than ``depth`` on the wrong side, its projection inside the triangle) the penalty
force ``k (thickness − d)`` pushes it back along the normal, and the panel's three nodes get
the opposite force split by the barycentric weights of the projection (Newton's third law).
The side memory is what stops tunnelling: a node that crossed a panel between two steps is
still within ``depth`` of it and is pushed back to its own side.

Broad phase: each contact panel's bounding box, inflated by the skin ``depth``, is binned by
counting sort into a hashed uniform grid (count → serial prefix scan → serial fill, so every
list has a fixed order); each node takes the candidate panels of its own cell. Rebuilt every
``rebuild_interval`` evaluations; the narrow phase runs on the candidates at every force
evaluation. Forces are gathered: a node sums its own pairs and, through a panel → pairs list,
the reactions of the panels it is a vertex of, so sums are bit-reproducible.
"""

import math

import numpy as np
import taichi as ti

from ...components import Component
from .. import runtime


@ti.func
def vec3(a, b, c):
    """A 3-vector in the runtime's float type (see ``runtime.real``)."""
    return ti.Vector([a, b, c])

MAX_CANDIDATES = 48  # panels a node may be near at once (boxes cover the blend fringe)
EDGE_BLEND = 0.25  # barycentric distance over which a panel's contact fades at its edges
#: fraction of the search depth over which the push on a node that crossed a panel fades out
#: at the depth's end (a force that stops dead there is a jump Newton can stall on)
DEPTH_FADE = 0.5


#: fraction of the layer's thickness over which the push sets in quadratically (a penalty
#: that switches on with its full stiffness at the layer's edge is a kink Newton cycles on)
ONSET = 0.25
#: half-width of the rounding of the edge-blend normaliser max(Σ s, 1)
BLEND_ROUNDING = 0.25
#: shape quality q = 4√3 area / Σ edge² (1 equilateral, 0 flat) below which a panel's
#: contact fades out: a sliver's barycentric coordinates change by ~1/(q × size) per metre a
#: vertex moves, so a fold's flattened panel (q ~ 1e-3) turned a cover of 1.05 into 0.05 for
#: a micrometre's move of the other net; smoothstep(q / SLIVER_QUALITY) keeps the cover's
#: slope below ~40/(SLIVER_QUALITY × size). The 002 cage net's panels keep q ≥ 0.27; see
#: docs/physics.md §11.3 (Slivers)
SLIVER_QUALITY = 0.05
QUALITY_SCALE = 2.0 * math.sqrt(3.0)  # q = QUALITY_SCALE |(b−a)×(c−a)| / Σ edge²


@ti.func
def smoothstep(t):
    """0 below 0, 1 above 1, 3t² − 2t³ between: a C¹ switch."""
    u = ti.min(1.0, ti.max(0.0, t))
    return u * u * (3.0 - 2.0 * u)


@ti.func
def smoothstep_slope(t):
    u = ti.min(1.0, ti.max(0.0, t))
    return 6.0 * u * (1.0 - u)


@ti.func
def onset(pen, width):
    """The penalty's penetration measure and its slope: pen²/(2 width) over the first
    ``width`` of the layer, then pen − width/2 (C¹; the force law k × this)."""
    push = 0.0
    slope = 0.0
    if pen > width:
        push = pen - 0.5 * width
        slope = 1.0
    elif pen > 0.0:
        push = 0.5 * pen * pen / width
        slope = pen / width
    return push, slope


def onset_array(pen: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`onset` on arrays (the Newton step's secant of the law, solvers/newton.py)."""
    push = np.where(pen > width, pen - 0.5 * width,
                    np.where(pen > 0.0, 0.5 * pen * pen / width, 0.0))
    slope = np.where(pen > width, 1.0, np.where(pen > 0.0, pen / width, 0.0))
    return push, slope


@ti.func
def soft_at_least_one(total):
    """max(total, 1) rounded off over ±BLEND_ROUNDING (C¹): the blend normaliser, so that a
    node sliding from one panel onto the next sees no kink where its weights reach one."""
    w = BLEND_ROUNDING
    out = total
    if total <= 1.0 - w:
        out = 1.0
    elif total < 1.0 + w:
        out = 1.0 + (total - 1.0 + w) ** 2 / (4.0 * w)
    return out


def hertz_alpha(r_i, e_i, nu_i, r_j, e_j, nu_j) -> float:
    """002 eqs. 12-13: α = (4/3)(1/σ) sqrt(R_i R_j / (R_i + R_j)),
    σ = (1 − ν_i²)/E_i + (1 − ν_j²)/E_j. In Hertz's law α has units N/m^1.5 (F = α δ^1.5);
    002 applies it linearly, F = α δ, which is what is done here (N/m per virtual contact)."""
    sigma = (1 - nu_i**2) / e_i + (1 - nu_j**2) / e_j
    return 4.0 / 3.0 / sigma * math.sqrt(r_i * r_j / (r_i + r_j))


def _hash_table_size(n_items: int) -> int:
    size = 1024
    while size < 4 * n_items:
        size *= 2
    return size


@ti.data_oriented
class ContactSet:
    def __init__(self, model, thickness: float, depth: float, stiffness_per_node: np.ndarray,
                 two_way: bool = True):
        n = model.n_nodes
        side = np.asarray(model.contact_side, float)
        group = np.zeros(n, np.int32)
        if two_way:  # else the cage net's nodes do not look for the egg net's panels
            group[(side != 0) & (model.node_component == Component.CAGE_NET)] = 1
        group[(side != 0) & (model.node_component == Component.EGG_NET)] = 2
        # nodes held fixed (both nets' top rings, laced to the rim 0.4 m apart) cannot answer a
        # contact: against the other net's tilted top panels they only lock those panels
        group[model.fixed] = 0
        tri_group = np.zeros(len(model.triangles), np.int32)
        tri_group[model.triangle_component == Component.CAGE_NET] = 1
        tri_group[model.triangle_component == Component.EGG_NET] = 2
        sel = np.flatnonzero(tri_group > 0)
        tris = model.triangles[sel].astype(np.int32)
        tgroup = tri_group[sel]
        nt = max(len(tris), 1)
        self.n, self.nt = n, len(tris)
        self.thickness, self.depth = float(thickness), float(depth)
        # cell size: the largest inflated panel box, so a box spans at most 2 cells per axis
        x = model.position_m
        if len(tris):
            ext = (x[tris].max(axis=1) - x[tris].min(axis=1)).max()
        else:
            ext = 1.0
        #: how far from its plane a panel reaches a node (``box``)
        self.reach = max(self.depth, self.thickness)
        self.cell = float((1.0 + 3 * EDGE_BLEND) * ext + 2 * self.reach)
        self.table = _hash_table_size(8 * nt)
        # node → contact panel CSR with the node's vertex slot (0, 1, 2)
        ends = tris.ravel()
        slots = np.tile(np.arange(3), len(tris))
        tid = np.repeat(np.arange(len(tris)), 3)
        order = np.lexsort((tid, ends))
        counts = np.bincount(ends, minlength=n)
        off = np.zeros(n + 1, np.int32)
        np.cumsum(counts, out=off[1:])

        real, i32 = runtime.real(), ti.i32
        self.side = ti.field(real, n)
        self.group = ti.field(i32, n)
        self.k = ti.field(real, n)
        self.tri = ti.Vector.field(3, i32, nt)
        self.tri_group = ti.field(i32, nt)
        self.nt_off = ti.field(i32, n + 1)
        self.nt_tri = ti.field(i32, max(len(ends), 1))
        self.nt_slot = ti.field(i32, max(len(ends), 1))
        self.cell_count = ti.field(i32, self.table)
        self.cell_start = ti.field(i32, self.table + 1)
        self.cell_fill = ti.field(i32, self.table)
        self.cell_items = ti.field(i32, 27 * nt)
        self.cand = ti.field(i32, (n, MAX_CANDIDATES))
        self.cand_n = ti.field(i32, n)
        self.rt_count = ti.field(i32, nt)
        self.rt_off = ti.field(i32, nt + 1)
        self.rt_fill = ti.field(i32, nt)
        self.rt_q = ti.field(i32, max(n * MAX_CANDIDATES, 1))
        self.overflow = ti.field(i32, ())
        self.n_active = ti.field(i32, ())
        self.max_pen = ti.field(real, ())
        self.blend = ti.field(real, n)  # per-node normaliser of the edge-blend weights
        self.cover = ti.field(real, n)  # per-node Σ of the panels holding it on its side
        # tangent (Newton): per candidate slot, the pair's effective stiffness (0 if inactive),
        # the panel's outward normal and the reaction weights of its three vertices
        self.pair_k = ti.field(real, (n, MAX_CANDIDATES))
        self.pair_n = ti.Vector.field(3, real, (n, MAX_CANDIDATES))
        self.pair_w = ti.Vector.field(3, real, (n, MAX_CANDIDATES))
        self.pair_l = ti.Vector.field(3, real, (n, MAX_CANDIDATES))
        # step prediction (Newton, :meth:`approach`): per candidate slot, in front of the
        # panel or within the search depth behind it, the signed distance on q's side and
        # the stiffness k × fade × s / blend the pair's push would have (0 elsewhere)
        self.near_d = ti.field(real, (n, MAX_CANDIDATES))
        self.near_k = ti.field(real, (n, MAX_CANDIDATES))

        runtime.upload(self.side, side)
        runtime.upload(self.group, group)
        runtime.upload(self.k, np.asarray(stiffness_per_node, float))
        if len(tris):
            runtime.upload(self.tri, tris)
            runtime.upload(self.tri_group, tgroup)
        runtime.upload(self.nt_off, off)
        if len(ends):
            runtime.upload(self.nt_tri, tid[order].astype(np.int32))
            runtime.upload(self.nt_slot, slots[order].astype(np.int32))
        self.contact_nodes = np.flatnonzero(group > 0)

    # ------------------------------------------------------------- hashing
    @ti.func
    def cell_of(self, p):
        return ti.cast(ti.floor(p / self.cell), ti.i32)

    @ti.func
    def bucket(self, c):
        h = (c[0] * 73856093) ^ (c[1] * 19349663) ^ (c[2] * 83492791)
        return h & (self.table - 1)

    @ti.func
    def box(self, X, t):
        """The region where panel t can push or cover a node: the panel grown to its
        edge-blend fringe (barycentric coordinates ≥ −EDGE_BLEND: the triangle scaled by
        1 + 3 EDGE_BLEND about its centroid, corners a + EDGE_BLEND (2a − b − c)), boxed and
        padded by the reach along the normal (the search depth behind it, the layer's
        thickness in front). A node that the panel pushes is always among its candidates,
        so the force has no jump where a node enters the box. (Padding the panel's own box
        by EDGE_BLEND × its largest extent missed the fringe's corners at a sharp or
        right-angled vertex, where they reach 2 EDGE_BLEND × the extent beyond it.)"""
        a = X[self.tri[t][0]]
        b = X[self.tri[t][1]]
        c = X[self.tri[t][2]]
        ga = a + EDGE_BLEND * (2.0 * a - b - c)
        gb = b + EDGE_BLEND * (2.0 * b - c - a)
        gc = c + EDGE_BLEND * (2.0 * c - a - b)
        pad = self.reach
        return ti.min(ga, ti.min(gb, gc)) - pad, ti.max(ga, ti.max(gb, gc)) + pad

    @ti.kernel
    def build(self, X: ti.template()):
        """Rebuild the candidate lists (counting sort of panels into hashed cells)."""
        for h in range(self.table):
            self.cell_count[h] = 0
        ti.loop_config(serialize=True)
        for t in range(self.nt):
            lo, hi = self.box(X, t)
            c0 = self.cell_of(lo)
            c1 = self.cell_of(hi)
            for ix, iy, iz in ti.ndrange((c0[0], c1[0] + 1), (c0[1], c1[1] + 1),
                                         (c0[2], c1[2] + 1)):
                self.cell_count[self.bucket(ti.Vector([ix, iy, iz]))] += 1
        ti.loop_config(serialize=True)
        for h in range(self.table):
            if h == 0:
                self.cell_start[0] = 0
            self.cell_start[h + 1] = self.cell_start[h] + self.cell_count[h]
            self.cell_fill[h] = self.cell_start[h]
        ti.loop_config(serialize=True)
        for t in range(self.nt):
            lo, hi = self.box(X, t)
            c0 = self.cell_of(lo)
            c1 = self.cell_of(hi)
            for ix, iy, iz in ti.ndrange((c0[0], c1[0] + 1), (c0[1], c1[1] + 1),
                                         (c0[2], c1[2] + 1)):
                h = self.bucket(ti.Vector([ix, iy, iz]))
                slot = self.cell_fill[h]
                if slot < 27 * self.nt:
                    self.cell_items[slot] = t
                else:
                    self.overflow[None] = 1  # boxes stretched over > 3 cells an axis
                self.cell_fill[h] = slot + 1
        for q in range(self.n):
            self.cand_n[q] = 0
            g = self.group[q]
            if g > 0:
                p = X[q]
                h = self.bucket(self.cell_of(p))
                for s in range(self.cell_start[h], self.cell_start[h + 1]):
                    t = self.cell_items[s]
                    tv = self.tri[t]
                    if self.tri_group[t] != g and tv[0] != q and tv[1] != q and tv[2] != q:
                        lo, hi = self.box(X, t)
                        if (p >= lo).all() and (p <= hi).all():
                            dup = 0
                            for k in range(self.cand_n[q]):
                                if self.cand[q, k] == t:
                                    dup = 1
                            if dup == 0:
                                if self.cand_n[q] < MAX_CANDIDATES:
                                    self.cand[q, self.cand_n[q]] = t
                                    self.cand_n[q] += 1
                                else:
                                    self.overflow[None] = 1
        # panel → candidate nodes, in node order
        for t in range(self.nt):
            self.rt_count[t] = 0
        ti.loop_config(serialize=True)
        for q in range(self.n):
            for k in range(self.cand_n[q]):
                self.rt_count[self.cand[q, k]] += 1
        ti.loop_config(serialize=True)
        for t in range(self.nt):
            if t == 0:
                self.rt_off[0] = 0
            self.rt_off[t + 1] = self.rt_off[t] + self.rt_count[t]
            self.rt_fill[t] = self.rt_off[t]
        ti.loop_config(serialize=True)
        for q in range(self.n):
            for k in range(self.cand_n[q]):
                t = self.cand[q, k]
                self.rt_q[self.rt_fill[t]] = q
                self.rt_fill[t] += 1

    # -------------------------------------------------------- narrow phase
    @ti.func
    def _plane(self, q, t, X):
        """Node q against panel t's plane: the signed distance on q's side, the panel's
        outward normal, the projection's barycentric coordinates (unclipped) and the panel's
        shape weight smoothstep(q / SLIVER_QUALITY) (0 for a degenerate panel)."""
        a = X[self.tri[t][0]]
        b = X[self.tri[t][1]]
        c = X[self.tri[t][2]]
        n = (b - a).cross(c - a)
        nn = n.norm()
        dq = 1e30
        n_out = vec3(0.0, 0.0, 0.0)
        lam = vec3(0.0, 0.0, 0.0)
        shape = 0.0
        if nn > 1e-14:
            edges = (b - a).norm_sqr() + (c - b).norm_sqr() + (a - c).norm_sqr()
            shape = smoothstep(QUALITY_SCALE * nn / edges / SLIVER_QUALITY)
            n_out = -n / nn  # builders wind panels so that −(b−a)×(c−a) points outward
            dist = (X[q] - a).dot(n_out)
            dq = dist * self.side[q]
            p = X[q] - dist * n_out
            wa = (b - p).cross(c - p).dot(n) / (nn * nn)
            wb = (c - p).cross(a - p).dot(n) / (nn * nn)
            lam = vec3(wa, wb, 1.0 - wa - wb)
        return dq, n_out, lam, shape

    @ti.func
    def _cover(self, dq, lam, shape):
        """How far a panel holds node q on its own side: the projection's weight inside the
        panel (Π smoothstep(½ + λ_i / EDGE_BLEND): ½ on an edge, so two neighbours of a flat
        net share it) times smoothstep(1 + d / thickness) (1 on q's side of the plane, 0 a
        layer's thickness behind it), fading out in front of the panel over the last
        DEPTH_FADE of the search depth: a panel enters or leaves a node's candidates
        (``box``) only beyond that depth, so the cover has no jump there. A sliver holds
        nothing (``shape``, see SLIVER_QUALITY)."""
        inner = (smoothstep(0.5 + lam[0] / EDGE_BLEND) * smoothstep(0.5 + lam[1] / EDGE_BLEND)
                 * smoothstep(0.5 + lam[2] / EDGE_BLEND))
        front = smoothstep((self.depth - dq) / (DEPTH_FADE * self.depth))
        return shape * inner * smoothstep(1.0 + dq / self.thickness) * front

    @ti.func
    def _raw(self, q, t, X):
        """Penetration force of node q against panel t's plane (before edge blending), the
        barycentric weights of its projection, the edge-blend weight s, the push measure
        m = push × fade (the force is k m n), the signed distance d on q's side (d = 1e30
        when out of range), the pair's stiffness, the panel's outward normal and the
        projection's barycentric coordinates (unclipped)."""
        dq, n_out, lam, shape = self._plane(q, t, X)
        f = vec3(0.0, 0.0, 0.0)
        w = vec3(0.0, 0.0, 0.0)
        s = 0.0
        m = 0.0
        d = 1e30
        k_pair = 0.0
        normal = vec3(0.0, 0.0, 0.0)
        if shape > 0.0 and dq < self.thickness and dq > -self.depth:
            # one C¹ fade per edge, multiplied (a corner has two), and none from a sliver
            s = self._edge_weight(lam, shape)
            if dq < 0.0:
                # behind the plane: the side memory, unless another panel of that net holds
                # the node on its own side — then the node sits at a fold (behind the
                # extended plane of one panel, past its edge, in front of the next) and has
                # crossed nothing. Without this a cage-net node 0.2 m behind a fold of the egg
                # net was pushed with k × 0.22 m as the fringe turned on (100-300 N for a
                # tenth of a millimetre's move) and Newton stalled (docs/physics.md §11)
                others = self.cover[q] - self._cover(dq, lam, shape)
                s *= 1.0 - smoothstep(-dq / self.thickness) * smoothstep(others)
            if s > 0.0:
                # reactions go to the panel's nodes by the weights clipped into the panel
                w = ti.max(lam, 0.0)
                w = w / w.sum()
                k = self._pair_stiffness(q, t)
                # the side memory ends at the search depth: there the push fades out
                # from half the depth, so the force stays smooth
                u = (dq + self.depth) / (DEPTH_FADE * self.depth)
                fade = smoothstep(u)
                dfade = smoothstep_slope(u) / (DEPTH_FADE * self.depth)  # ∂fade/∂d
                push, dpush = onset(self.thickness - dq, ONSET * self.thickness)
                m = push * fade
                f = k * m * self.side[q] * n_out
                d = dq
                # −∂(k push fade)/∂d
                k_pair = k * (dpush * fade - push * dfade)
                normal = n_out
        return f, w, s, m, d, k_pair, normal, lam

    @ti.func
    def _blend_total(self, q, X):
        """The edge-blend normaliser: soft max(N, 1) of the number of panels pushing the node,
        counted by their pushes, N = (Σ s m)² / Σ s m² (Σ s where the pushes are equal: two
        coplanar neighbours of a flat net share one push). Counting Σ s instead made a panel
        that reaches the node at zero push take its whole share at once: a cage-net node
        3e-6 m from the layer of a fold's next egg panel saw its normaliser go 1.84 → 1.01 and
        its force change by 4 N, and Newton cycled at 0.6 N for thousands of steps
        (docs/physics.md §11.3)."""
        first = 0.0
        second = 0.0
        for k in range(self.cand_n[q]):
            f, w, s, m, d, kp, nrm, lam = self._raw(q, self.cand[q, k], X)
            first += s * m
            second += s * m * m
        count = 1.0
        if second > 0.0:
            count = first * first / second
        return soft_at_least_one(count)

    @ti.func
    def prepass(self, X):
        """Each contact node's cover and edge-blend normaliser at state X (before the
        gather), in one loop over the nodes: the normaliser's weights need the node's cover."""
        for q in range(self.n):
            if self.group[q] > 0:
                cover = 0.0
                for k in range(self.cand_n[q]):
                    dq, n_out, lam, shape = self._plane(q, self.cand[q, k], X)
                    cover += self._cover(dq, lam, shape)
                self.cover[q] = cover
                self.blend[q] = self._blend_total(q, X)

    @ti.func
    def pair(self, q, t, X):
        """Penalty force on node q from panel t, the weights that share its reaction among the
        panel's nodes, and the signed distance d on q's side (1e30 when not in contact).

        A projection that leaves the panel by less than EDGE_BLEND (in barycentric units)
        still counts with a weight falling smoothly to zero, and each node's panel weights are
        normalised to sum to at most one: the force stays continuous when a node slides from
        one panel to the next (a hard in/out test makes it jump, and relaxation then stalls)."""
        f, w, s, m, d, kp, nrm, lam = self._raw(q, t, X)
        if s > 0.0:
            f *= s / self.blend[q]
        return f, w, d

    @ti.func
    def node_force(self, i, X):
        """Contact force gathered on node i: its own pairs plus its panels' reactions."""
        f = vec3(0.0, 0.0, 0.0)
        if self.group[i] > 0:
            for k in range(self.cand_n[i]):
                fp, w, d = self.pair(i, self.cand[i, k], X)
                f += fp
            for p in range(self.nt_off[i], self.nt_off[i + 1]):
                t = self.nt_tri[p]
                slot = self.nt_slot[p]
                for r in range(self.rt_off[t], self.rt_off[t + 1]):
                    fp, w, d = self.pair(self.rt_q[r], t, X)
                    f -= w[slot] * fp
        return f

    @ti.func
    def tangent(self, X):
        """Per candidate pair at state X (after :meth:`prepass`): the effective stiffness
        k_eff = −∂(push)/∂d × s / blend of an active pair, its panel's normal, reaction
        weights w and the projection's barycentric coordinates λ. With the normal and the
        blend held fixed (docs/physics.md §13.7), the penalty force f_q on node q and
        −w_v f_q on the panel's vertices have ∂f_q/∂x_q = −k_eff n nᵀ,
        ∂f_q/∂x_v = λ_v k_eff n nᵀ (the plane's height at the projection moves by λ_v),
        ∂f_v/∂x_q = w_v k_eff n nᵀ and ∂f_v/∂x_u = −w_v λ_u k_eff n nᵀ (assembled by the
        Newton solver)."""
        for q in range(self.n):
            for k in range(MAX_CANDIDATES):
                self.pair_k[q, k] = 0.0
            if self.group[q] > 0:
                for k in range(self.cand_n[q]):
                    f, w, s, m, d, kp, nrm, lam = self._raw(q, self.cand[q, k], X)
                    if s > 0.0 and d < 1e29:
                        self.pair_k[q, k] = kp * s / self.blend[q]
                        self.pair_n[q, k] = nrm
                        self.pair_w[q, k] = w
                        self.pair_l[q, k] = lam

    def pair_geometry(self, q: np.ndarray, slot: np.ndarray):
        """(normal, reaction weights w, barycentric λ, panel vertices) of the candidate pairs
        (node q, candidate ``slot``), as :meth:`tangent` or :meth:`approach` left them: only
        the pairs asked for leave the device (the full per-slot fields are 48 slots of every
        node, and reading them whole cost most of a Newton step's assembly)."""
        m = len(q)
        out = [np.zeros((m, 3)) for _ in range(3)] + [np.zeros((m, 3), np.int32)]
        if m:
            self._gather_pairs(np.ascontiguousarray(q, np.int32),
                               np.ascontiguousarray(slot, np.int32), *out)
        return tuple(out)

    @ti.kernel
    def _gather_pairs(self, q: ti.types.ndarray(), slot: ti.types.ndarray(),
                      nrm: ti.types.ndarray(), w: ti.types.ndarray(),
                      lam: ti.types.ndarray(), verts: ti.types.ndarray()):
        for p in range(q.shape[0]):
            i, k = q[p], slot[p]
            t3 = self.tri[self.cand[i, k]]
            for d in ti.static(range(3)):
                nrm[p, d] = self.pair_n[i, k][d]
                w[p, d] = self.pair_w[i, k][d]
                lam[p, d] = self.pair_l[i, k][d]
                verts[p, d] = t3[d]

    @ti.func
    def _edge_weight(self, lam, shape):
        """A panel's edge-blend weight at a projection λ: one C¹ fade per edge, multiplied
        (a corner has two), times the panel's shape weight."""
        return shape * (smoothstep(1.0 + lam[0] / EDGE_BLEND)
                        * smoothstep(1.0 + lam[1] / EDGE_BLEND)
                        * smoothstep(1.0 + lam[2] / EDGE_BLEND))

    @ti.func
    def _pair_stiffness(self, q, t):
        """The softest of node q and panel t's vertices, so that neither side gets a spring
        stiffer than its relaxation mass (Σ k + 2 k_contact, see fields.node_stiffness)
        allows."""
        t3 = self.tri[t]
        return ti.min(self.k[q], ti.min(self.k[t3[0]], ti.min(self.k[t3[1]], self.k[t3[2]])))

    @ti.func
    def _near_weight(self, dq, lam, shape):
        """Edge-blend weight of a panel for a node at signed distance dq in front of it or
        within the search depth behind it (0 elsewhere), whether or not it is in the layer."""
        s = 0.0
        if shape > 0.0 and dq > -self.depth:
            s = self._edge_weight(lam, shape)
        return s

    @ti.kernel
    def approach(self, X: ti.template()):
        """For every candidate pair at state X (after :meth:`tangent`, which leaves the panel's
        normal, weights and barycentric coordinates in ``pair_n``/``pair_w``/``pair_l`` for
        the pairs in the layer): the signed distance ``near_d`` and the stiffness scale
        ``near_k`` (k × fade × s / blend, the factor of the push) also of pairs not yet in
        the layer, whose projection falls on the panel (edge blend included), with their
        normal and weights: what a Newton step needs to see a pair it drives into the layer
        (solvers/newton.py, ``_trial_secant``). The fold rule's weight behind a plane is
        left out: a prediction, not the force."""
        self.prepass(X)  # the normalisers at X (force evaluations elsewhere overwrite them)
        for q in range(self.n):
            for k in range(MAX_CANDIDATES):
                self.near_k[q, k] = 0.0
            if self.group[q] > 0:
                # pairs driven in together share the node's push as coplanar neighbours
                # do (the normaliser of equal pushes, Σ s); pushes already there count by
                # their own normaliser
                total = 0.0
                for k in range(self.cand_n[q]):
                    dq, n_out, lam, shape = self._plane(q, self.cand[q, k], X)
                    s = self._near_weight(dq, lam, shape)
                    self.near_k[q, k] = s  # the weight, until the normaliser is known
                    total += s
                blend = ti.max(self.blend[q], soft_at_least_one(total))
                for k in range(self.cand_n[q]):
                    s = self.near_k[q, k]
                    if s > 0.0:
                        t = self.cand[q, k]
                        dq, n_out, lam, shape = self._plane(q, t, X)
                        fade = smoothstep((dq + self.depth) / (DEPTH_FADE * self.depth))
                        w = ti.max(lam, 0.0)
                        self.near_d[q, k] = dq
                        self.near_k[q, k] = self._pair_stiffness(q, t) * fade * s / blend
                        self.pair_n[q, k] = n_out
                        self.pair_w[q, k] = w / w.sum()
                        self.pair_l[q, k] = lam

    @ti.kernel
    def stats(self, X: ti.template()):
        """Number of active contacts (edge-blended ones included) and the largest penetration
        (thickness − d) of a node whose projection falls inside the panel. In the blend fringe
        just past a panel's edge the extended plane is not the net: at a crease a node there
        can be behind that plane while on its own side of the neighbouring panel, which is
        the one that holds it."""
        self.prepass(X)
        self.n_active[None] = 0
        self.max_pen[None] = 0.0
        for q in range(self.n):
            for k in range(self.cand_n[q]):
                f, w, s, m, d, kp, nrm, lam = self._raw(q, self.cand[q, k], X)
                if d < 1e29:
                    self.n_active[None] += 1
                    if s >= 1.0:
                        ti.atomic_max(self.max_pen[None], self.thickness - d)

    def brute_force_pairs(self, x: np.ndarray) -> set[tuple[int, int]]:
        """Reference for the hash (tests, benchmark): every (node, panel) pair an all-pairs
        search finds — other net, node not a vertex, node inside the panel's box grown by the
        search depth and the edge-blend fringe (see ``box``). O(nodes × panels)."""
        tris = self.tri.to_numpy()
        tgroup = self.tri_group.to_numpy()
        group = self.group.to_numpy()
        corners = x[tris]
        grown = corners + EDGE_BLEND * (3.0 * corners - corners.sum(axis=1, keepdims=True))
        lo, hi = grown.min(axis=1) - self.reach, grown.max(axis=1) + self.reach
        pairs = set()
        for node in np.flatnonzero(group > 0):
            inside = np.all((x[node] >= lo) & (x[node] <= hi), axis=1)
            ok = inside & (tgroup != group[node]) & np.all(tris != node, axis=1)
            pairs |= {(int(node), int(t)) for t in np.flatnonzero(ok)}
        return pairs

    def pairs_numpy(self):
        """Candidate (node, model-independent contact panel index) pairs, for tests."""
        n = self.cand_n.to_numpy()
        c = self.cand.to_numpy()
        q = np.repeat(np.arange(self.n), n)
        t = np.concatenate([c[i, : n[i]] for i in range(self.n)]) if n.sum() else np.zeros(0)
        return q, t.astype(np.int64)
