"""The contact set: the two nets' contact nodes and panels, with the spatial hash
(:mod:`.spatial_hash`), the narrow phase (:mod:`.pairs`) and the pairs' tangent
(:mod:`.pair_tangent`) over them."""

import numpy as np
import taichi as ti

from ....components import Component
from ... import runtime
from .pair_tangent import PairTangent
from .pairs import NarrowPhase
from .spatial_hash import MAX_CANDIDATES, SpatialHash


@ti.data_oriented
class ContactSet(SpatialHash, NarrowPhase, PairTangent):
    """Node-against-panel penalty contact between the cage net and the egg net of ``model``
    (docs/physics.md §11)."""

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
        # the largest panel extent: the hash's cells are the largest inflated panel box
        x = model.position_m
        if len(tris):
            ext = (x[tris].max(axis=1) - x[tris].min(axis=1)).max()
        else:
            ext = 1.0
        #: how far from its plane a panel reaches a node (``box``)
        self.reach = max(self.depth, self.thickness)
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
        self._allocate_hash(n, nt, ext)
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
