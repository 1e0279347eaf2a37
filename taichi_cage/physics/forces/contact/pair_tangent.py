"""What Newton's solver reads of the contact beyond the force: each active pair's
stiffness, normal and weights for the assembled tangent (docs/physics.md §13.7), and the pairs
a step may drive into the layer (:meth:`PairTangent.approach`, for the step's secant)."""

import numpy as np
import taichi as ti

from .law import DEPTH_FADE, smoothstep, soft_at_least_one
from .spatial_hash import MAX_CANDIDATES


@ti.data_oriented
class PairTangent:
    """The tangent's part of :class:`~.contact_set.ContactSet` (its narrow phase,
    :class:`~.pairs.NarrowPhase`, gives the pairs' laws)."""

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
        (solvers/contact_control.py, ``trial_secant``). The fold rule's weight behind a plane is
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
