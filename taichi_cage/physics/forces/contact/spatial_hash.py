"""Broad phase of the contact: each contact panel's bounding box, inflated by the skin
``depth``, is binned by counting sort into a hashed uniform grid (count → serial prefix scan →
serial fill, so every list has a fixed order); each node takes the candidate panels of its own
cell, and each panel the list of its candidate nodes in node order (what the gather of the
reactions reads)."""

import taichi as ti

from .law import EDGE_BLEND

MAX_CANDIDATES = 48  # panels a node may be near at once (boxes cover the blend fringe)


def _hash_table_size(n_items: int) -> int:
    size = 1024
    while size < 4 * n_items:
        size *= 2
    return size


@ti.func
def _offsets(count: ti.template(), start: ti.template(), fill: ti.template(), n):
    """The counting sort's scan: start[i] = Σ count[<i] (start[n] the total) and the fill
    cursors at the starts, in one serial loop so that every list keeps a fixed order."""
    ti.loop_config(serialize=True)
    for i in range(n):
        if i == 0:
            start[0] = 0
        start[i + 1] = start[i] + count[i]
        fill[i] = start[i]


@ti.data_oriented
class SpatialHash:
    """The hash's part of :class:`~.contact_set.ContactSet`: its grid and candidate lists
    over the set's panels (``tri``, ``tri_group``) and nodes (``group``)."""

    def _allocate_hash(self, n: int, nt: int, extent: float):
        """The grid (cells of the largest inflated panel box, ``extent`` its largest side, so
        a box spans at most 2 cells per axis), the node → panel candidates and the panel →
        node lists, for ``n`` nodes and ``nt`` panels (at least 1)."""
        i32 = ti.i32
        self.cell = float((1.0 + 3 * EDGE_BLEND) * extent + 2 * self.reach)
        self.table = _hash_table_size(8 * nt)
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

    @ti.func
    def _bin_panels(self, X, fill: ti.template()):
        """Each panel into every cell its box spans, in panel order: counted into
        ``cell_count`` or, with ``fill``, listed in ``cell_items`` at the cells' cursors."""
        ti.loop_config(serialize=True)
        for t in range(self.nt):
            lo, hi = self.box(X, t)
            c0 = self.cell_of(lo)
            c1 = self.cell_of(hi)
            for ix, iy, iz in ti.ndrange((c0[0], c1[0] + 1), (c0[1], c1[1] + 1),
                                         (c0[2], c1[2] + 1)):
                h = self.bucket(ti.Vector([ix, iy, iz]))
                if ti.static(fill):
                    slot = self.cell_fill[h]
                    if slot < 27 * self.nt:
                        self.cell_items[slot] = t
                    else:
                        self.overflow[None] = 1  # boxes stretched over > 3 cells an axis
                    self.cell_fill[h] = slot + 1
                else:
                    self.cell_count[h] += 1

    @ti.kernel
    def build(self, X: ti.template()):
        """Rebuild the candidate lists (counting sort of panels into hashed cells)."""
        for h in range(self.table):
            self.cell_count[h] = 0
        self._bin_panels(X, False)
        _offsets(self.cell_count, self.cell_start, self.cell_fill, self.table)
        self._bin_panels(X, True)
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
        _offsets(self.rt_count, self.rt_off, self.rt_fill, self.nt)
        ti.loop_config(serialize=True)
        for q in range(self.n):
            for k in range(self.cand_n[q]):
                t = self.cand[q, k]
                self.rt_q[self.rt_fill[t]] = q
                self.rt_fill[t] += 1
