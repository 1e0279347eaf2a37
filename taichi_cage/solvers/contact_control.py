"""Newton's step control where nets touch (:class:`~.newton.NewtonSolver` with a contact
system): the cap on the step of contact nodes that may meet the other net, the Δτ shrink on a
rise of ‖F‖, and the secant retry of a rejected step whose rise sits on a few contact pairs
(``solver.contact_secant``). Derivations: docs/physics.md §13.7.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

#: where nets touch, an accepted step that raised ‖F‖ more than this factor shrinks Δτ by
#: ‖F_old‖/‖F_new‖ (switched evolution relaxation for large rises only: a structure
#: accelerating into the current raises ‖F‖ a little on the way). Without contact the rule
#: is off: there it held Δτ small for hundreds of steps while slack netting crawled
#: (docs/solvers.md)
SHRINK_GROWTH = 2.0
#: ``solver.contact_secant``: a rejected step whose rise sits on a few contact nodes (at
#: most this fraction of the free nodes) is solved again once, with the pairs it drove into
#: the penalty layer on their law's secant over the trial (the push sets in quadratically,
#: so a pair just touching has little stiffness in the tangent and the step drives it far
#: in), before Δτ is halved
SECANT_NODES = 0.01


class ContactStepControl:
    """The contact parts of Newton's step control for the system ``sim`` (which has a contact
    system), its free DOFs ``tangent`` and the solver's trust region ``max_node_step`` [m]."""

    def __init__(self, sim, tangent, max_node_step: float):
        self.sim, self.tangent, self.max_node_step = sim, tangent, max_node_step
        free = tangent.free
        tagged = np.zeros(sim.n, bool)
        tagged[sim.contact.contact_nodes] = True
        tagged |= sim.model.contact_side != 0
        self.contact_nodes = tagged[free]
        #: nodes of the nets in contact move at most a quarter of the contact's search depth
        #: in a step: a node and the panel it meets, moving towards each other, then close
        #: by at most half the depth, so a node cannot pass through a panel in one step (the
        #: penalty holds a node that crossed only while it is within that depth behind the
        #: panel)
        self.contact_step = 0.25 * sim.contact.depth
        group = sim.contact.group.to_numpy()
        self.net_of = group[free]  # 1 cage net, 2 egg net, 0 neither (or fixed)
        self.contact_panels = sim.contact.tri.to_numpy()[:sim.contact.nt]

    def dtau_factor(self, norm: float, norm_new: float) -> float:
        """The factor on Δτ after an accepted step that took ‖F‖ from ``norm`` to
        ``norm_new``: ‖F_old‖/‖F_new‖ (at least 0.5) where it more than doubled, else 1."""
        if norm_new > SHRINK_GROWTH * norm:
            return max(0.5, norm / norm_new)
        return 1.0

    def rise(self, f_new: np.ndarray, norm: float, growth: float) -> np.ndarray | None:
        """The nodes (a mask over all nodes) a rejected trial's rise sits on, where they are a
        few nodes of the nets in contact: each with a residual above the whole old ‖F‖, at
        most SECANT_NODES of the free nodes, the rest within ``growth`` × ‖F‖; else None."""
        r = np.linalg.norm(f_new.reshape(-1, 3), axis=1)
        hot = r > norm
        if not np.all(np.isfinite(r)) or not np.any(hot) or \
                hot.sum() > SECANT_NODES * len(r) or not np.all(self.contact_nodes[hot]) or \
                float(np.sqrt((r[~hot] ** 2).sum())) > growth * norm:
            return None
        nodes = np.zeros(self.sim.n, bool)
        nodes[np.flatnonzero(self.tangent.free)[hot]] = True
        return nodes

    def trial_secant(self, trial: np.ndarray, hot: np.ndarray) -> sp.csr_matrix | None:
        """The step matrix's change that gives each contact pair of the rise's nodes, which
        the rejected ``trial`` (per-node displacements) drove deeper into the penalty layer,
        the secant of its law over the trial, k (ψ(p_t) − ψ(p₀))/(p_t − p₀), instead of its
        tangent k ψ′(p₀) (``solver.contact_secant``; docs/physics.md §13.7); ``hot``: the
        rise's nodes (:meth:`rise`). None where no such pair is found."""
        cs = self.sim.contact
        cs.approach(self.sim.state.x)
        k_near = cs.near_k.to_numpy()
        q, slot = np.nonzero(k_near > 0.0)
        if not len(q):
            return None
        n, _, lam, verts = cs.pair_geometry(q, slot)
        mine = hot[q] | hot[verts].any(axis=1)
        q, slot, verts, n, lam = q[mine], slot[mine], verts[mine], n[mine], lam[mine]
        if not len(q):
            return None
        d0 = cs.near_d.to_numpy()[q, slot]
        # the signed distance's change: the node's move less the plane's at the projection
        rel = trial[q] - np.einsum("pv,pvc->pc", lam, trial[verts])
        p0 = cs.thickness - d0
        p1 = p0 - self.sim.model.contact_side[q] * np.einsum("pc,pc->p", n, rel)
        deeper = (p1 > p0) & (p1 > 0.0)
        if not np.any(deeper):
            return None
        from ..physics.forces.contact import ONSET, onset_array  # loaded with the contact set

        width = ONSET * cs.thickness
        k = k_near[q, slot]
        push0, slope0 = onset_array(p0, width)
        push1, _ = onset_array(p1, width)
        more = np.where(deeper, k * (push1 - push0) / np.where(deeper, p1 - p0, 1.0)
                        - k * slope0, 0.0)
        use = more > 0.0
        if not np.any(use):
            return None
        rows, cols, vals = self.tangent.pair_entries(q[use], slot[use], more[use])
        n_dof = self.tangent.n_dof
        return -sp.csr_matrix((vals, (rows, cols)), shape=(n_dof, n_dof))

    def limit_step(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """Shorten the step of each contact node that may meet the other net in this step to
        at most ``contact_step``. A node may not where its nearest node of the other net is
        farther than two trust-region moves (``max_node_step``: the step is scaled so that no
        node moves more) plus the search depth plus the longest contact panel edge: neither
        it nor a panel it is a vertex of can come within the depth of the other net (a cap
        on every contact node would hold a net far below the other to the cap)."""
        d = dx.reshape(-1, 3).copy()
        length = np.linalg.norm(d, axis=1)
        cut = self.contact_nodes & (length > self.contact_step)
        if np.any(cut) and math.isfinite(self.max_node_step):
            cut &= self._near_the_other_net(x, cut)
        d[cut] *= (self.contact_step / length[cut])[:, None]
        return d.ravel()

    def _near_the_other_net(self, x: np.ndarray, asked: np.ndarray) -> np.ndarray:
        """Of the free nodes ``asked``, those within reach of the other net this step (see
        :meth:`limit_step`); a node of neither net counts as near."""
        tri = x[self.contact_panels]  # x: every node's position
        edge = float(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(initial=0.0))
        pos = x[self.tangent.free]
        reach = 2.0 * self.max_node_step + self.sim.contact.depth + edge
        near = np.ones(len(asked), bool)
        for net, other in ((1, 2), (2, 1)):
            mine = asked & (self.net_of == net)
            theirs = self.net_of == other
            if not np.any(mine):
                continue
            if not np.any(theirs):
                near[mine] = False
                continue
            from scipy.spatial import cKDTree  # here: only nets in contact need its slow import

            dist, _ = cKDTree(pos[theirs]).query(pos[mine], distance_upper_bound=reach)
            near[np.flatnonzero(mine)] = np.isfinite(dist)
        return near
