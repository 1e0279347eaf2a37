"""The tangent ∂F/∂x of the static force on the free nodes, assembled as a sparse matrix.

The components write 3×3 blocks in a kernel (:meth:`Simulation.compute_tangent`: springs'
axial and drag blocks per spring, each node's own-load and seabed block, contact pairs); here
they are scattered into one CSR matrix over the free degrees of freedom (3 per free node,
fixed nodes eliminated). The springs' and nodes' sparsity pattern is built once; contact pairs
(which change as the nets move) are appended per assembly. Non-symmetric in general (drag is
a follower load). Derivation of every block: docs/physics.md §13.7.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class Tangent:
    def __init__(self, sim):
        self.sim = sim
        m = sim.model
        self.free = ~m.fixed
        dof = -np.ones(m.n_nodes, np.int64)
        dof[self.free] = np.arange(int(self.free.sum()))
        self.node_dof = dof  # first DOF of each free node / 3, −1 for a fixed node
        self.n_dof = 3 * int(self.free.sum())
        i, j = m.springs[:, 0], m.springs[:, 1]
        # each spring's four 3×3 blocks: (i, j), (i, i), (j, j), (j, i)
        rows_sp, cols_sp, keep_sp = self._blocks(
            np.stack([i, i, j, j], axis=1), np.stack([j, i, j, i], axis=1))
        nodes = np.arange(m.n_nodes)
        rows_nd, cols_nd, keep_nd = self._blocks(nodes[:, None], nodes[:, None])
        # the CSR pattern of the springs' and nodes' blocks, built once: each entry's slot
        # in the CSR data array (sorted unique (row, col)), so an assembly is one bincount
        rows = np.concatenate([rows_sp[keep_sp], rows_nd[keep_nd]])
        cols = np.concatenate([cols_sp[keep_sp], cols_nd[keep_nd]])
        keys, self._slot = np.unique(rows * self.n_dof + cols, return_inverse=True)
        self._indices = (keys % self.n_dof).astype(np.int32)
        self._indptr = np.searchsorted(keys // self.n_dof,
                                       np.arange(self.n_dof + 1)).astype(np.int32)
        self._diagonal = np.searchsorted(keys, np.arange(self.n_dof) * (self.n_dof + 1))
        # each kept entry's source in the flattened blocks, so an assembly gathers them by
        # index instead of masking the stacked (S, 4, 3, 3) blocks each time; the values and
        # their summation order are the masked ones'
        s_i, b_i, a_i, c_i = np.nonzero(keep_sp)
        self._src_sp = 9 * s_i + 3 * a_i + c_i
        # blocks (i, j), (i, i), (j, j), (j, i): ka + kd, −(ka + kd), −(ka − kd), ka − kd
        # +1 where a drag block adds to the axial one, −1 where it is taken away (a − d and
        # a + (−1)·d are the same number)
        self._drag_sign_sp = np.where(np.isin(b_i, (0, 1)), 1.0, -1.0)
        self._sign_sp = np.array([1.0, -1.0, -1.0, 1.0])[b_i]
        n_i, _, a_n, c_n = np.nonzero(keep_nd)
        self._src_nd = 9 * n_i + 3 * a_n + c_n

    def _blocks(self, row_nodes: np.ndarray, col_nodes: np.ndarray):
        """Row/column indices of the 9 entries of 3×3 blocks at (row_nodes, col_nodes) of
        shape (k, b), and which entries fall on free rows and columns."""
        r = self.node_dof[row_nodes]
        c = self.node_dof[col_nodes]
        keep = (r >= 0) & (c >= 0)
        a = np.arange(3)
        rows = (3 * r)[..., None, None] + a[:, None]
        cols = (3 * c)[..., None, None] + a[None, :]
        rows = np.broadcast_to(rows, r.shape + (3, 3))
        cols = np.broadcast_to(cols, c.shape + (3, 3))
        return rows, cols, np.broadcast_to(keep[..., None, None], rows.shape)

    def matrix(self, ramp: float = 1.0, axial_extra: np.ndarray | None = None
               ) -> sp.csr_matrix:
        """∂F/∂x at the simulation's present positions (free DOFs); ``axial_extra`` (S, 3, 3),
        if given, is added to every spring's axial block (the implicit solver's stiffness of
        slack springs)."""
        return -self.step_matrix(np.zeros(self.n_dof), ramp, axial_extra)

    def step_matrix(self, diagonal: np.ndarray, ramp: float = 1.0,
                    axial_extra: np.ndarray | None = None) -> sp.csr_matrix:
        """−∂F/∂x + diag(``diagonal``) at the present positions: the matrix of a Newton or
        implicit step (pseudo-time or time-step terms on the diagonal)."""
        s = self.sim
        ka, kd, kn = np.empty((s.s, 3, 3)), np.empty((s.s, 3, 3)), np.empty((s.n, 3, 3))
        s.compute_tangent(s.state.x, ramp, ka, kd, kn)
        if axial_extra is not None:
            ka += axial_extra
        a = self._assemble(ka, kd, kn, diagonal)
        if s.contact is not None:
            r, c, v = self._contact_entries()
            if len(v):
                a = a - sp.csr_matrix((v, (r, c)), shape=(self.n_dof, self.n_dof))
        return a

    def _assemble(self, ka, kd, kn, diagonal) -> sp.csr_matrix:
        """−(springs' axial ka and drag kd blocks, nodes' kn blocks) + diag(diagonal); kd or
        kn None: none."""
        # force on i: +T e + F_bar; on j: −T e + F_bar (d = x_j − x_i)
        a = np.ravel(ka)[self._src_sp]
        if kd is not None:
            a = a + self._drag_sign_sp * np.ravel(kd)[self._src_sp]
        vals, slot = self._sign_sp * a, self._slot[:len(a)]  # the springs' entries come first
        if kn is not None:
            vals, slot = np.concatenate([vals, np.ravel(kn)[self._src_nd]]), self._slot
        data = -np.bincount(slot, weights=vals, minlength=len(self._indices))
        data[self._diagonal] += diagonal
        return sp.csr_matrix((data, self._indices, self._indptr),
                             shape=(self.n_dof, self.n_dof))

    def _contact_entries(self):
        cs = self.sim.contact
        k = cs.pair_k.to_numpy()
        q, slot = np.nonzero(k != 0.0)
        if not len(q):
            z = np.zeros(0)
            return z.astype(np.int64), z.astype(np.int64), z
        return self.pair_entries(q, slot, k[q, slot])

    def pair_entries(self, q: np.ndarray, slot: np.ndarray, kq: np.ndarray):
        """(rows, cols, values) of ∂F/∂x of contact pairs (node q, candidate ``slot``) with
        stiffness ``kq``, their normal and weights as the contact set holds them."""
        n, w, lam, verts = self.sim.contact.pair_geometry(q, slot)
        nn = kq[:, None, None] * n[:, :, None] * n[:, None, :]  # k_eff n nᵀ
        nodes = np.concatenate([q[:, None], verts], axis=1)  # (pairs, 4): q, v0, v1, v2
        # forces on (q, v) carry (1, −w) × f_q; f_q depends on (x_q, x_v) through −d with
        # coefficients (1, −λ): ∂f_a/∂x_b = −r_a c_b N, r = (1, −w), c = (1, −λ):
        # (q,q) −N, (q,v) +λ_v N, (v,q) +w_v N, (v,u) −w_v λ_u N
        ones = np.ones((len(q), 1))
        r = np.concatenate([ones, -w], axis=1)
        c = np.concatenate([ones, -lam], axis=1)
        cc = -r[:, :, None] * c[:, None, :]
        blocks = cc[:, :, :, None, None] * nn[:, None, None]
        rows, cols, keep = self._blocks(np.repeat(nodes[:, :, None], 4, axis=2),
                                        np.repeat(nodes[:, None, :], 4, axis=1))
        return rows[keep], cols[keep], blocks[keep]

    def spring_columns(self, which: np.ndarray, e: np.ndarray) -> sp.csr_matrix:
        """B (DOFs × springs): one column per spring of ``which``, +e on its first node's
        DOFs and −e on its second's (none on a fixed end), ``e`` its unit vectors (S, 3):
        B diag(k) Bᵀ is k e eᵀ on the springs' four blocks, a change of their axial
        stiffness."""
        ends = self.sim.model.springs[which]
        rows, cols, vals = [], [], []
        for end, sign in ((0, 1.0), (1, -1.0)):
            dof = self.node_dof[ends[:, end]]
            held = dof >= 0  # a fixed end has no DOFs
            for axis in range(3):
                rows.append(3 * dof[held] + axis)
                cols.append(np.flatnonzero(held))
                vals.append(sign * e[which[held], axis])
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                     np.concatenate(cols))),
                             shape=(self.n_dof, len(which)))

    def free_vector(self, per_node: np.ndarray) -> np.ndarray:
        """Per-node 3-vectors → the free-DOF vector."""
        return per_node[self.free].ravel()

    def node_array(self, vec: np.ndarray) -> np.ndarray:
        """Free-DOF vector → per-node 3-vectors (zeros on fixed nodes)."""
        out = np.zeros((self.sim.n, 3))
        out[self.free] = vec.reshape(-1, 3)
        return out
