"""Linear algebra shared by the Newton solvers (steady and implicit): the sparse LU of a step
matrix, its correction for a low-rank change, right-preconditioned GMRES on Jacobian-free
products, and :class:`SymmetricPartSolver`, the steady solver's step on a fixed pattern
(a Cholesky factorisation of the symmetric part, its analysis done once, as GMRES's
preconditioner on the whole matrix, the LU where it cannot serve). Derivations:
docs/physics.md §13.7.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: GMRES's stop: the linear step's residual relative to ‖rhs‖
KRYLOV_RTOL = 1e-3
#: forward-difference step of the Jacobian-free products (steady and implicit solvers),
#: relative to the coordinates' size: the largest node moves 1e-9 × (1 m + the largest
#: coordinate), ~30 nm on the 25 m cage. Small because the force has kinks: a tension-only
#: bar within the step of zero strain is differenced across its slack/taut switch and the
#: product carries part of the wrong branch's stiffness (a larger step stalled the egg-net
#: cage: docs/solver_history.md). Round-off stays far below: ε|F|/h ≈ 1e-16 × 1e4 N / 3e-8 m
#: ≈ 3e-5 N/m against bar stiffnesses of 1e2-1e6 N/m (f64; Newton runs in f64)
FD_STEP = 1e-9


def factorise(a: sp.spmatrix):
    """Sparse LU of the step matrix. Its pattern is symmetric and its diagonal strengthened by
    the pseudo-time terms, so SuperLU's symmetric mode (minimum degree on AᵀA + A, diagonal
    pivots preferred) applies: about a third of COLAMD's fill and time on the cage's
    pattern."""
    return spla.splu(sp.csc_matrix(a), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                     options={"SymmetricMode": True})


def low_rank_corrected(lu, columns: sp.csr_matrix, stiffness: np.ndarray):
    """r ↦ (A + B diag(k) Bᵀ)⁻¹ r from A's factors ``lu`` by the Woodbury identity,
    A⁻¹ − A⁻¹B (diag(1/k) + BᵀA⁻¹B)⁻¹ BᵀA⁻¹: one multi-column solve for A⁻¹B and an
    m × m LU (m the columns of B); None if that m × m matrix is singular."""
    z = lu.solve(columns.toarray())  # A⁻¹ B
    capacitance = np.diag(1.0 / stiffness) + columns.T @ z
    try:
        factors = sla.lu_factor(capacitance, check_finite=True)
    except (np.linalg.LinAlgError, ValueError):
        return None
    columns_t = columns.T.tocsr()

    def solve(r: np.ndarray) -> np.ndarray:
        y = lu.solve(r)
        return y - z @ sla.lu_solve(factors, columns_t @ y)

    return solve


def gmres(product, precondition, rhs: np.ndarray, x0: np.ndarray,
          iterations: int) -> tuple[np.ndarray, bool, int]:
    """(solution, converged, iterations) of A x = rhs by right-preconditioned GMRES(m)
    started from x0 (A P⁻¹ u = r, correction P⁻¹ u), to KRYLOV_RTOL relative to ‖rhs‖ in at
    most ``iterations`` products."""
    r = rhs - product(x0)
    beta = float(np.linalg.norm(r))
    if not math.isfinite(beta):
        return x0, False, 0
    target = KRYLOV_RTOL * float(np.linalg.norm(rhs))
    if beta <= target:
        return x0, True, 0
    basis = [r / beta]
    hess = np.zeros((iterations + 1, iterations))
    zs = []
    y, res = np.zeros(0), beta
    for k in range(iterations):
        z = precondition(basis[k])
        w = product(z)
        if not np.all(np.isfinite(w)):
            break  # a product at a state the force cannot take: keep the corrections so far
        zs.append(z)
        for i, b in enumerate(basis):
            hess[i, k] = float(w @ b)
            w = w - hess[i, k] * b
        hess[k + 1, k] = float(np.linalg.norm(w))
        e1 = np.zeros(k + 2)
        e1[0] = beta
        try:
            y_k, *_ = np.linalg.lstsq(hess[: k + 2, : k + 1], e1, rcond=None)
        except np.linalg.LinAlgError:
            zs.pop()  # an overflowing product: keep the corrections so far
            break
        y = y_k
        res = float(np.linalg.norm(hess[: k + 2, : k + 1] @ y - e1))
        if res <= target or hess[k + 1, k] <= 1e-14 * beta:
            break
        basis.append(w / hess[k + 1, k])
    return x0 + sum(c * z for c, z in zip(y, zs, strict=True)), res <= target, len(zs)


#: :class:`SymmetricPartSolver`'s stop: the step's residual ‖A x − b‖ relative to ‖b‖ (an
#: inexact Newton step, Eisenstat & Walker, SIAM J. Sci. Comput. 17 (1996): its forcing term
#: η; the step's own linearisation error is far larger, and as b → F at the balance the
#: residual still falls by ~η a step, so the strict stop is reached as with the LU). The
#: balance is the root of F, which the linear solve does not change: the 002 cage's volume
#: at 0.2-0.6 m/s agreed with the LU's to 3e-10; the pseudo-time path, and so the number
#: of steps, moves with any change of the steps (docs/solvers.md)
STEP_RTOL = 1e-6
#: its most GMRES iterations before the step falls back to the LU. On the 002 cage the
#: symmetric part's factors take 2-12 (docs/solvers.md, "The steady step on one pattern");
#: more means the drag's asymmetry is not small against the rest of the matrix, and by then
#: the LU is the cheaper step
STEP_ITERATIONS = 30


class SymmetricPartSolver:
    """A x = b for step matrices A (the steady solver's: springs', nodes' and contact pairs'
    blocks, as :class:`~taichi_cage.physics.tangent.Tangent` assembles them): CHOLMOD's
    supernodal Cholesky of the symmetric part ½(A + Aᵀ), its ordering and symbolic analysis
    done once for a pattern and only the numeric factorisation per matrix, preconditions
    GMRES on A itself (A's asymmetry is the drag's follower terms and the contact pairs'
    weights, small against the bars' stiffness). The symmetric part's pattern is that of
    A and Aᵀ together, so a pattern that is not structurally symmetric (a contact pair's
    block whose one side is zero) still has its symmetric part. Where that is not positive
    definite (slack netting with a large pseudo step, compressive terms) or GMRES does not
    reach ``STEP_RTOL`` in ``STEP_ITERATIONS``, the step is SuperLU's (:func:`factorise`), so
    it is always solved. ``lu_fallbacks``, ``iterations`` and ``analyses`` count what it
    did. A factorisation lives in a ``slot`` until the next one in that slot (a step
    matrix and its correction can be held side by side)."""

    def __init__(self):
        self._slots: dict[int, _Analysis | None] = {}
        self.lu_fallbacks, self.iterations, self.analyses = 0, 0, 0

    def factorise(self, a: sp.spmatrix, slot: int = 0) -> _Step:
        """The step of ``a`` (CSR or CSC): ``.solve(b)``. Raises RuntimeError where the LU
        finds ``a`` singular."""
        if a.format == "csr":
            # a CSR matrix's arrays are its transpose's in CSC, and Aᵀ has A's symmetric
            # part (the same sums, a + b = b + a): no conversion; products use A's CSR
            pattern = sp.csc_matrix((a.data, a.indices, a.indptr), shape=a.shape, copy=False)
        else:
            a = pattern = sp.csc_matrix(a)
        analysis = self._analysis(pattern, slot)
        factor = analysis.numeric(pattern.data) if analysis is not None else None
        if factor is None:
            self.lu_fallbacks += 1
            return _Step(self, a, None, factorise(a))
        return _Step(self, a, factor, None)

    def _analysis(self, a: sp.csc_matrix, slot: int) -> _Analysis | None:
        """The symbolic analysis of ``a``'s pattern in ``slot``, made when the pattern
        changes; None where cvxopt is missing."""
        held = self._slots.get(slot)
        if held is not None and held.fits(a):
            return held
        try:
            import cvxopt  # noqa: F401
        except ImportError:
            return None
        self.analyses += 1
        other = next((h for h in self._slots.values() if h is not None and h.fits(a)), None)
        # another slot's pattern: its map and ordering, a factor of this slot's own
        self._slots[slot] = _Analysis(a) if other is None else other.sibling()
        return self._slots[slot]


class _Analysis:
    """CHOLMOD's symbolic analysis of the symmetric part of one CSC pattern: each entry of A
    adds ½ a (a diagonal entry a) to the lower-triangle entry of its pair {(i, j), (j, i)},
    in the entries' order (one bincount, the same sums every run)."""

    def __init__(self, a: sp.csc_matrix):
        from cvxopt import cholmod, matrix, spmatrix

        self.source = a.indptr  # the assembler's own array: the same pattern, no compare
        self.indptr, self.indices = a.indptr.copy(), a.indices.copy()
        n = a.shape[0]
        cols = np.repeat(np.arange(n, dtype=np.int64), np.diff(a.indptr))
        rows = a.indices.astype(np.int64)
        # the lower-triangle entry (max, min) of each entry, keyed in CSC order
        keys, self.slot = np.unique(np.minimum(rows, cols) * n + np.maximum(rows, cols),
                                    return_inverse=True)
        self.weight = np.where(rows == cols, 1.0, 0.5)
        self.size = len(keys)
        self.lower = spmatrix(matrix(np.zeros(len(keys))), matrix(keys % n),
                              matrix(keys // n), (n, n))
        cholmod.options["supernodal"] = 2  # supernodal always (simplicial was 3x slower)
        cholmod.options["postorder"] = True
        self.symbolic = cholmod.symbolic(self.lower, uplo="L")

    def sibling(self) -> _Analysis:
        """The same pattern's map with a factor of its own (CHOLMOD factorises in place)."""
        from cvxopt import cholmod

        twin = object.__new__(_Analysis)
        twin.__dict__.update(self.__dict__)
        twin.symbolic = cholmod.symbolic(self.lower, uplo="L")
        return twin

    def fits(self, a: sp.csc_matrix) -> bool:
        return (a.indptr is self.source or (np.array_equal(a.indptr, self.indptr)
                                            and np.array_equal(a.indices, self.indices)))

    def numeric(self, data: np.ndarray):
        """The factor of the symmetric part of the matrix with values ``data``; None where
        it is not positive definite."""
        from cvxopt import cholmod, matrix

        self.lower.V = matrix(np.bincount(self.slot, weights=self.weight * data,
                                          minlength=self.size))
        try:
            cholmod.numeric(self.lower, self.symbolic)
        except ArithmeticError:  # not positive definite
            return None
        return self.symbolic


class _Step:
    """One factorised step matrix of :class:`SymmetricPartSolver`: ``solve(b)`` by GMRES
    on A preconditioned by the symmetric part's factors, or by A's LU."""

    def __init__(self, owner: SymmetricPartSolver, a: sp.spmatrix, factor, lu):
        self._owner, self._a, self._factor, self._lu = owner, a, factor, lu

    @property
    def direct(self) -> bool:
        """Whether the step is the LU's (the symmetric part could not be factorised)."""
        return self._factor is None

    def _precondition(self, r: np.ndarray) -> np.ndarray:
        from cvxopt import cholmod, matrix

        b = matrix(r)
        cholmod.solve(self._factor, b)
        return np.array(b).ravel()

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """x with ‖A x − rhs‖ ≤ ``STEP_RTOL`` ‖rhs‖ (or A's LU solve)."""
        if self._lu is None and rhs.ndim == 1:
            x, ok, count = krylov(self._a, self._precondition, rhs, STEP_RTOL,
                                  STEP_ITERATIONS)
            self._owner.iterations += count
            if ok:
                return x
        if self._lu is None:
            self._owner.lu_fallbacks += 1
            self._lu = factorise(self._a)
        return self._lu.solve(rhs)


def krylov(a: sp.spmatrix, precondition, rhs: np.ndarray, rtol: float,
           iterations: int) -> tuple[np.ndarray, bool, int]:
    """(x, converged, iterations) of a x = rhs by right-preconditioned GMRES with Givens
    rotations, started from precondition(rhs), to ‖a x − rhs‖ ≤ rtol ‖rhs‖ (the true
    residual, checked at the end) in at most ``iterations`` products."""
    norm_b = float(np.linalg.norm(rhs))
    if norm_b == 0.0:
        return np.zeros_like(rhs), True, 0
    x0 = precondition(rhs)
    r = rhs - a @ x0
    beta = float(np.linalg.norm(r))
    if not math.isfinite(beta):
        return x0, False, 0
    target = rtol * norm_b
    if beta <= target:
        return x0, True, 0
    n = len(rhs)
    basis = np.empty((iterations + 1, n))
    zs = np.empty((iterations, n))
    hess = np.zeros((iterations + 1, iterations))
    cs, sn = np.zeros(iterations), np.zeros(iterations)
    g = np.zeros(iterations + 1)
    basis[0], g[0] = r / beta, beta
    k = 0
    while k < iterations:
        zs[k] = precondition(basis[k])
        w = a @ zs[k]
        for _ in range(2):  # classical Gram-Schmidt, twice (orthogonal to round-off)
            h = basis[: k + 1] @ w
            w = w - h @ basis[: k + 1]
            hess[: k + 1, k] += h
        hess[k + 1, k] = float(np.linalg.norm(w))
        for i in range(k):  # the earlier rotations on the new column
            hi, hj = hess[i, k], hess[i + 1, k]
            hess[i, k], hess[i + 1, k] = cs[i] * hi + sn[i] * hj, -sn[i] * hi + cs[i] * hj
        rho = math.hypot(hess[k, k], hess[k + 1, k])
        if rho == 0.0 or not math.isfinite(rho):
            break
        cs[k], sn[k] = hess[k, k] / rho, hess[k + 1, k] / rho
        subdiagonal = hess[k + 1, k]
        hess[k, k], hess[k + 1, k] = rho, 0.0
        g[k + 1], g[k] = -sn[k] * g[k], cs[k] * g[k]
        k += 1
        if abs(g[k]) <= 0.5 * target or subdiagonal <= 1e-14 * beta:
            break
        basis[k] = w / subdiagonal
    if k == 0:
        return x0, False, 0
    y = sla.solve_triangular(hess[:k, :k], g[:k])
    x = x0 + y @ zs[:k]
    ok = bool(np.all(np.isfinite(x))) and float(np.linalg.norm(rhs - a @ x)) <= target
    return x, ok, k
