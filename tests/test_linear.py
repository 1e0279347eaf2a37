"""The steady step's linear algebra (taichi_cage.solvers.linear.SymmetricPartSolver): the step
solved to its stated tolerance, the symbolic analysis kept for a pattern, and the LU where the
symmetric part cannot serve (not positive definite, too asymmetric, cvxopt missing)."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import scipy.sparse as sp

from taichi_cage.solvers import linear


def _bar_chain(n: int, asymmetry: float, shift: float) -> sp.csc_matrix:
    """A chain of n 3-DOF nodes joined by springs (the tangent's block pattern, structurally
    symmetric) plus a skew part (the drag's follower terms) of ``asymmetry`` × the bars'
    stiffness and ``shift`` × I on the diagonal (the pseudo-time terms; negative: indefinite)."""
    rng = np.random.default_rng(3)
    blocks = []
    for _ in range(n - 1):
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        blocks.append(1e4 * np.outer(e, e) + 10.0 * np.eye(3))
    k = sp.lil_matrix((3 * n, 3 * n))
    for i, b in enumerate(blocks):
        for r, c, s in ((i, i, 1.0), (i + 1, i + 1, 1.0), (i, i + 1, -1.0), (i + 1, i, -1.0)):
            k[3 * r:3 * r + 3, 3 * c:3 * c + 3] += s * b
    k = k.tocsc()
    skew = k.copy()
    skew.data = rng.normal(size=skew.nnz)
    skew = skew - skew.T
    a = k + asymmetry * 1e4 * skew + shift * sp.identity(3 * n, format="csc")
    a = sp.csc_matrix(a)
    a.sort_indices()
    return a


def test_the_step_is_solved_to_its_tolerance_without_the_lu():
    a = _bar_chain(200, 1e-5, 1e3)
    solver = linear.SymmetricPartSolver()
    b = np.random.default_rng(4).normal(size=a.shape[0])
    x = solver.factorise(a).solve(b)
    assert np.linalg.norm(a @ x - b) <= linear.STEP_RTOL * np.linalg.norm(b)
    assert solver.lu_fallbacks == 0
    assert 0 < solver.iterations <= linear.STEP_ITERATIONS


def test_the_analysis_is_done_once_for_a_pattern():
    a = _bar_chain(50, 1e-5, 1e3)
    solver = linear.SymmetricPartSolver()
    solver.factorise(a)
    b = a.copy()
    b.data = b.data * 1.5  # same pattern, new values
    x = solver.factorise(b).solve(np.ones(b.shape[0]))
    assert solver.analyses == 1
    assert np.linalg.norm(b @ x - 1.0) <= linear.STEP_RTOL * np.sqrt(b.shape[0])


@pytest.mark.parametrize("asymmetry, shift", [
    (1e-5, -50.0),  # symmetric part indefinite (CHOLMOD refuses)
    (1.0, 1e3),  # symmetric part definite, A far from symmetric: GMRES cannot keep up
])
def test_the_lu_takes_the_step_where_the_symmetric_part_cannot(asymmetry, shift):
    a = _bar_chain(200, asymmetry, shift)
    solver = linear.SymmetricPartSolver()
    b = np.random.default_rng(5).normal(size=a.shape[0])
    x = solver.factorise(a).solve(b)
    assert solver.lu_fallbacks == 1
    assert np.linalg.norm(a @ x - b) <= 1e-10 * np.linalg.norm(b)


def test_without_cvxopt_the_step_is_the_lus(monkeypatch):
    monkeypatch.setitem(sys.modules, "cvxopt", None)  # import cvxopt raises ImportError
    a = _bar_chain(50, 1e-5, 1e3)
    solver = linear.SymmetricPartSolver()
    step = solver.factorise(a)
    b = np.ones(a.shape[0])
    assert step.direct and solver.lu_fallbacks == 1
    assert np.linalg.norm(a @ step.solve(b) - b) <= 1e-10 * np.linalg.norm(b)


def test_a_pattern_that_is_not_structurally_symmetric_keeps_the_cholesky_step():
    # a contact pair's block whose one side is zero (a weight of 0): its entries are absent
    # from A's pattern while their mirrors are present; the symmetric part still exists
    a = _bar_chain(200, 1e-5, 1e3)
    n = a.shape[0]
    rows = np.arange(0, n - 30, 7)
    one_side = sp.csc_matrix((np.full(len(rows), 1e-1), (rows, rows + 30)), shape=a.shape)
    a = (a + one_side).tocsr()  # entries outside the bars' blocks, on one side only
    assert (abs(a) != abs(a.T)).nnz > 0  # not structurally symmetric
    solver = linear.SymmetricPartSolver()
    b = np.random.default_rng(6).normal(size=a.shape[0])
    x = solver.factorise(a).solve(b)
    assert solver.lu_fallbacks == 0
    assert np.linalg.norm(a @ x - b) <= linear.STEP_RTOL * np.linalg.norm(b)


def test_each_slot_keeps_its_factorisation():
    a = _bar_chain(60, 1e-5, 1e3)
    b = a + 5e3 * sp.identity(a.shape[0], format="csc")
    solver = linear.SymmetricPartSolver()
    step_a = solver.factorise(a, slot=0)
    solver.factorise(b, slot=1)  # a second matrix beside the first
    r = np.ones(a.shape[0])
    assert np.linalg.norm(a @ step_a.solve(r) - r) <= linear.STEP_RTOL * np.linalg.norm(r)
    assert solver.lu_fallbacks == 0 and solver.analyses == 2
