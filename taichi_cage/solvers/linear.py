"""Linear algebra shared by the Newton solvers (steady and implicit): the sparse LU of a step
matrix, its correction for a low-rank change, and right-preconditioned GMRES on
Jacobian-free products. Derivations: docs/physics.md §13.7.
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
#: product carries part of the wrong branch's stiffness. With 1e-7 (2.6 µm) the egg-net cage
#: at 0.2 m/s / 78.5 N crawled for 4000 steps at 2e-3 N on a bottom-net ring whose bars sit
#: 0.1-2 µm from zero strain; from that state 1e-9 balances in 57 steps. Round-off stays far
#: below: ε|F|/h ≈ 1e-16 × 1e4 N / 3e-8 m ≈ 3e-5 N/m against bar stiffnesses of
#: 1e2-1e6 N/m (f64; Newton runs in f64)
FD_STEP = 1e-9


def factorise(a: sp.spmatrix):
    """Sparse LU of the step matrix. Its pattern is symmetric and its diagonal strengthened by
    the pseudo-time terms, so SuperLU's symmetric mode (minimum degree on AᵀA + A, diagonal
    pivots preferred) applies: about a third of COLAMD's fill and time on the cage's
    pattern."""
    return spla.splu(a.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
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
