"""The pieces of a Newton step of the steady solver (:mod:`.newton`) that read the model and
the state but not the solver: the trust region in strain, the taut branch of the slack bars a
step pulls taut, and the products of the force's own derivative (docs/physics.md §13.7)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..physics.forces.springs import spring_geometry, spring_strain
from ..physics.tangent import Tangent
from .linear import FD_STEP

#: largest rise of a spring's tensile strain in one step (a trust region in strain), in
#: every scene: the linearised tension-only law says nothing of a slack bar a step pulls
#: taut, and without the bound such bars ran away (docs/solvers.md)
STRAIN_STEP = 0.03


def strain_trust(model, x: np.ndarray, step: np.ndarray) -> float:
    """Fraction of ``step`` (per-node displacements) that raises no spring's tensile
    strain by more than ``STRAIN_STEP``: the tension-only law's linearisation says nothing
    about a slack bar that the step pulls taut, and such steps run away."""
    m = model
    if not m.n_springs:
        return 1.0
    old, new = spring_strain(m, x), spring_strain(m, x + step)
    rise = float((np.maximum(new, 0.0) - np.maximum(old, 0.0)).max(initial=0.0))
    return min(1.0, STRAIN_STEP / rise) if rise > STRAIN_STEP else 1.0


def taut_branch(sim, tangent: Tangent, x: np.ndarray, step: np.ndarray
                ) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray] | None:
    """For the tension-only springs that are slack at x and taut after ``step``: their
    taut branch, T = EA ε (extended to ε < 0), in place of the slack one — the Newton
    step of the law the step predicts for them (a semi-smooth Newton step): with the
    slack stiffness alone (~1e-5 EA/l) the step overshoots to far too taut, and bars at
    zero strain cycle between the two. Returns (B, k, Δrhs): the step matrix's change is
    B diag(k) Bᵀ (B: one column per such spring, +e on its first node's DOFs, −e on its
    second's; k = EA/l) and the right-hand side's is Δrhs. Where no spring changes branch
    (at a balance) nothing
    changes, so the balance solved for is the law's own. None when no spring changes
    branch."""
    m = sim.model
    if not m.n_springs:
        return None
    strain, e = spring_geometry(m, x)
    after = spring_strain(m, x + step)
    which = np.flatnonzero((m.tension_only != 0) & (strain < 0.0) & (after > 0.0))
    if not len(which):
        return None
    ea = (1.0 - sim.slack) * m.axial_stiffness_N[which]
    # the taut branch's extra (compressive) tension ΔT = EA ε: +ΔT e on i, −ΔT e on j
    pull = np.zeros((m.n_nodes, 3))
    push = (ea * strain[which])[:, None] * e[which]
    ends = m.springs[which]
    np.add.at(pull, ends[:, 0], push)
    np.add.at(pull, ends[:, 1], -push)
    columns = tangent.spring_columns(which, e)
    return columns, ea / m.rest_length_m[which], tangent.free_vector(pull)


def difference_product(sim, tangent: Tangent, x: np.ndarray, f: np.ndarray,
                       diag: np.ndarray, extra: sp.spmatrix | None):
    """p ↦ A p with A = −∂F/∂x + diag + extra, ∂F/∂x p taken from the force kernel itself
    (a forward difference along p on the same contact candidate lists), so the products
    are those of the force being solved: the step is Newton's even where the assembled
    tangent is not exact (docs/physics.md §13.7; a node of one net pressed onto a crease
    of the other made the plain LU step cycle). Leaves the state moved: reset it."""
    scale = 1.0 + float(np.abs(x).max(initial=0.0))

    def product(p: np.ndarray) -> np.ndarray:
        size = float(np.abs(p).max(initial=0.0))
        if size == 0.0:
            return np.zeros_like(p)
        h = FD_STEP * scale / size
        force, _, _ = sim.forces_at(x + tangent.node_array(h * p))
        df = tangent.free_vector(force) - f
        out = -df / h + diag * p
        return out if extra is None else out + extra @ p

    return product
