"""Newton's linear algebra (solvers/newton.py, docs/physics.md §13.7): the tangent of every
force component against finite differences of the force kernel, the spring law's one
definition (the numpy reporter equals the kernel's stored spring forces, damping included),
the Krylov product on a nearly taut bar's branch, the taut-branch solve, GMRES on a product
that is not finite, and the contact secant over a trial."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from contact_panels import contact_force_along, contact_system, two_panels
from sim_helpers import net_in_current, simulation

from taichi_cage.builders.primitives import chain, net_panel
from taichi_cage.physics.forces.springs import spring_geometry, spring_tensions
from taichi_cage.physics.tangent import Tangent
from taichi_cage.scene.run_schema import SteadyOptions
from taichi_cage.scene.schema import Twine


def _soft_net_in_current():
    """The net of ``net_in_current`` with a twine modulus of 1 MPa: its springs are as soft as
    the drag's own dependence on the bars' orientation, so the drag blocks (Choo &
    Casarella's slope included) dominate the tangent instead of hiding behind EA/l."""
    model = net_panel(3.0, 2.0, 6, 4, Twine(youngs_modulus_Pa=1e6), centre=(0.0, 0.0, -3.0),
                      fixed="edges", reynolds_cd=True)
    sim = simulation(model)
    sim.set_current([0.4, 0.15, 0.0])
    x = model.position_m + np.random.default_rng(9).normal(0, 0.05, model.position_m.shape)
    return sim, np.where(model.fixed[:, None], model.position_m, x)


def _line_on_the_seabed():
    """A chain with the 001 quadratic line law, stretched, half of it pressed into a seabed."""
    base = chain([0.0, 0.0, -20.2], [30.0, 0.0, -5.0], 12, 32.0, 5e6, 20.0, 20.0 / 7850.0,
                 drag_width_m=0.05)
    model = dataclasses.replace(base, quadratic_stiffness_N=np.full(base.n_springs, 4e6))
    sim = simulation(model, seabed={"depth_m": 20.0, "stiffness_Pa_m": 3e6,
                                    "damping_Pa_s_m": 3e5})
    sim.set_current([0.3, 0.0, 0.0])
    x = model.position_m.copy()
    x[:, 0] *= 1.12  # stretched (quadratic law active)
    x[1:-1, 2] += np.random.default_rng(4).normal(0, 0.05, len(x) - 2)
    x[1:5, 2] = -20.0 - np.random.default_rng(6).uniform(0.01, 0.05, 4)  # on the seabed
    return sim, x


def _nets_in_contact():
    """The egg-net panel 1 cm above the cage-net panel (inside the 5 cm contact layer), both
    free to move, jiggled by 0.2 mm: node-panel pairs active both ways with their reactions."""
    model, _, _ = two_panels(0.01, lower_fixed=False)
    sim = simulation(model, contact={"thickness_m": 0.05, "depth_m": 0.3,
                                     "stiffness": 2e4, "rebuild_interval": 1})
    x = model.position_m + np.random.default_rng(5).normal(0, 2e-4, model.position_m.shape)
    return sim, x


@pytest.mark.parametrize("case", [net_in_current, _soft_net_in_current, _line_on_the_seabed,
                                  _nets_in_contact],
                         ids=["net in current", "soft net in current", "line on the seabed",
                              "nets in contact"])
def test_tangent_matches_finite_differences(case):
    """∂F/∂x assembled from the components' blocks equals central differences of the force
    kernel (h = 1e-6 m: truncation ~h² × F''' and round-off ~1e-16 |F| / h, both far below
    the 1e-5 of the largest entry allowed)."""
    sim, x = case()
    sim.set_state(x)
    tangent = Tangent(sim)
    sim.evaluate_forces(1.0, 0)
    k = tangent.matrix().toarray()
    if sim.contact is not None:
        assert np.count_nonzero(sim.contact.pair_k.to_numpy()) > 10  # contact really active
    if sim.seabed is not None:
        assert np.count_nonzero(x[:, 2] < -20.0) >= 3  # some nodes pressed into the seabed

    def force(y):
        sim.set_state(y)
        sim.evaluate_forces(1.0, 0)
        return tangent.free_vector(sim.force.to_numpy())

    free = np.flatnonzero(tangent.free)
    h = 1e-6
    fd = np.zeros_like(k)
    for c in range(tangent.n_dof):
        xp, xm = x.copy(), x.copy()
        xp[free[c // 3], c % 3] += h
        xm[free[c // 3], c % 3] -= h
        fd[:, c] = (force(xp) - force(xm)) / (2 * h)
    if sim.contact is not None:
        # docs/physics.md §13.7: the panel's normal and the edge-blend weights are held fixed.
        # For nearly parallel panels the normal-normal (here z-z) part is then what they
        # carry; the blend weights' change as a tilting panel moves a node's projection is
        # left out, a term of relative size pen · gap / (EDGE_BLEND h²) (pen 4 cm into the
        # layer, gap 1 cm, h the 0.4 m mesh: 1 %); a missing penalty block would be 100 %
        from taichi_cage.physics.forces.contact import EDGE_BLEND

        zz = np.arange(2, tangent.n_dof, 3)
        k, fd = k[np.ix_(zz, zz)], fd[np.ix_(zz, zz)]
        scale = np.abs(fd).max()
        assert scale > 1e3  # the penalty's stiffness dominates these entries
        held = 0.04 * 0.01 / (EDGE_BLEND * 0.4**2)
        assert np.abs(k - fd).max() / scale < 2 * held
        return
    err = np.abs(k - fd).max() / np.abs(fd).max()
    assert err < 1e-5, err


def test_numpy_spring_tensions_are_the_kernels_with_damping():
    """The one tension law: the numpy reporter (``spring_tensions`` with velocities) equals
    the tension the kernel applies, for a line with internal damping moving, slack segments
    included."""
    base = chain([0.0, 0.0, -10.0], [8.0, 0.0, -12.0], 10, 10.0, 5e5, 2.0, 0.0)
    model = dataclasses.replace(base, axial_damping_Ns=np.full(base.n_springs, 300.0))
    sim = simulation(model, 1e-3)
    rng = np.random.default_rng(8)
    x = model.position_m + rng.normal(0, 0.2, model.position_m.shape)
    v = rng.normal(0, 0.5, model.position_m.shape)
    v[model.fixed] = 0.0
    sim.set_state(x, v)
    sim.evaluate_forces(1.0, 1)
    d = x[model.springs[:, 1]] - x[model.springs[:, 0]]
    e = d / np.linalg.norm(d, axis=1)[:, None]
    kernel = np.einsum("ij,ij->i", sim.springs.tension.to_numpy(), e)
    numpy_t = spring_tensions(model, x, v, sim.slack)
    assert np.any(numpy_t < 0) and np.any(numpy_t > 0)  # slack and taut segments
    damping = spring_tensions(model, x, v, sim.slack) - spring_tensions(model, x, None,
                                                                         sim.slack)
    assert np.abs(damping).max() > 10.0  # the damping term is really in play
    assert np.allclose(kernel, numpy_t, rtol=1e-12, atol=1e-9 * np.abs(numpy_t).max())


@pytest.mark.parametrize("slack_by_m", [1e-6, 1e-7])
def test_krylov_product_stays_on_a_nearly_taut_bars_branch(slack_by_m):
    """Newton–Krylov's force-difference product p ↦ A p (nets in contact) is the tangent of
    the branch a tension-only bar is on, for a bar slack by only 1e-6 or 1e-7 m at the cage's
    coordinates (25 m from the origin): the difference step must not cross the bar's
    slack/taut switch, or the product carries up to EA/l of the taut branch against the slack
    branch's 1e-5 EA/l (with the former step, ~3 µm there, the egg-net cage at 0.2 m/s /
    78.5 N crawled for 4000 steps on bottom-net bars 0.1-2 µm from zero strain). Tolerance:
    1 % of the slack branch's stiffness, 2e-7 of the taut one's."""
    from taichi_cage.solvers.newton_step import difference_product

    ea, slack = 1e6, 1e-5
    chord = 2.0 - 2 * slack_by_m  # two 1 m segments, each slack by slack_by_m
    model = chain([25.0, 0.0, -5.0], [25.0 + chord, 0.0, -5.0], 2, 2.0, ea, 1.0, 0.0)
    model = dataclasses.replace(model, position_m=np.array(
        [[25.0, 0.0, -5.0], [25.0 + chord / 2, 0.0, -5.0], [25.0 + chord, 0.0, -5.0]]))
    sim = simulation(model, slack)
    tangent = Tangent(sim)
    x = model.position_m.copy()
    sim.set_state(x)
    sim.evaluate_forces(1.0, 0)
    f = tangent.free_vector(sim.force.to_numpy())
    product = difference_product(sim, tangent, x, f, np.zeros(3), None)
    along = np.array([1.0, 0.0, 0.0])  # stretches the first bar towards its switch
    slack_branch = 2 * slack * ea / 1.0  # both bars slack: [-K p]_x = 2 s EA / l
    assert abs(product(along)[0] - slack_branch) < 0.01 * slack_branch


@pytest.mark.parametrize("low_rank_limit, cholesky", [(1000, False), (0, False), (1000, True)])
def test_the_taut_branch_solve_is_that_of_the_corrected_matrix(monkeypatch, low_rank_limit,
                                                               cholesky):
    """The preconditioner of a step that pulls slack bars taut solves the step matrix with
    those bars' taut stiffness added, (A + B diag(k) Bᵀ) y = r, whether from A's factors by
    the Woodbury identity (few bars, nets touching) or by factorising the corrected matrix
    (many; or its symmetric part's Cholesky, the step without contact): on the
    jiggled net panel, whose slack bars a random step pulls taut, to 1e-9 of ‖r‖ (the
    factorisations' round-off on a matrix whose entries span EA/l to the pseudo-time
    diagonal is ~1e-12). B diag(k) Bᵀ is also the taut bars' axial blocks k e eᵀ assembled
    on the step matrix's pattern."""
    import scipy.sparse as sps

    from taichi_cage.solvers import linear, newton, newton_step

    monkeypatch.setattr(newton, "LOW_RANK_SPRINGS", low_rank_limit)
    sim, x = net_in_current()
    solver = newton.NewtonSolver(SteadyOptions())
    solver.sim, solver.tangent = sim, Tangent(sim)
    solver.factorisations = 0
    solver.step_solver = linear.SymmetricPartSolver() if cholesky else None
    sim.set_state(x)
    step = np.where(sim.model.fixed[:, None], 0.0,
                    np.random.default_rng(5).normal(0.0, 0.05, x.shape))
    columns, k, _offset = newton_step.taut_branch(sim, solver.tangent, x, step)
    assert 0 < len(k) < 0.5 * sim.model.n_springs  # some bars, not all, change branch
    diag = np.full(solver.tangent.n_dof, 1e3)
    base = solver.tangent.step_matrix(diag)
    extra = (columns @ sps.diags(k) @ columns.T).tocsr()
    m = sim.model
    strain, e = spring_geometry(m, x)
    which = np.flatnonzero((m.tension_only != 0) & (strain < 0.0)
                           & (spring_geometry(m, x + step)[0] > 0.0))
    blocks = np.zeros((m.n_springs, 3, 3))
    blocks[which] = k[:, None, None] * e[which, :, None] * e[which, None, :]
    assembled = solver.tangent._assemble(blocks, None, None, np.zeros(solver.tangent.n_dof))
    assert abs(extra - assembled).max() <= 1e-9 * abs(extra).max()
    lu = solver.step_solver.factorise(base) if cholesky else linear.factorise(base)
    solve = solver._taut_solver(base, lu, columns, k, extra)
    r = np.random.default_rng(6).normal(size=solver.tangent.n_dof)
    y = solve(r)
    woodbury = len(k) <= low_rank_limit and not cholesky
    # the corrected matrix's own step is solved to the step solver's tolerance
    rtol = linear.STEP_RTOL if cholesky else 1e-9
    assert np.linalg.norm((base + extra) @ y - r) < rtol * np.linalg.norm(r)
    assert solver.factorisations == (0 if woodbury else 1)


def test_gmres_keeps_its_corrections_when_a_product_is_not_finite():
    """A Krylov product at a state the force cannot take (NaN: a trial that overflows) ends the
    linear solve with the corrections made so far, finite, instead of an SVD failure in the
    least-squares step that stopped a 000 implicit run with a traceback."""
    from taichi_cage.solvers.linear import gmres

    a = np.diag(np.linspace(1.0, 10.0, 8))
    rhs = np.ones(8)
    calls = []

    def product(p):
        calls.append(1)
        return a @ p if len(calls) <= 3 else np.full_like(p, np.nan)

    x, converged, used = gmres(product, lambda r: r, rhs, np.zeros(8), 10)
    assert not converged and used == 2 and np.all(np.isfinite(x))
    assert np.linalg.norm(rhs - a @ x) < np.linalg.norm(rhs)


@pytest.mark.parametrize("start_mm,end_mm", [(-3.0, 6.0), (-3.0, 20.0), (1.0, 9.0)])
def test_the_contact_secant_sees_the_force_at_a_trials_end(start_mm, end_mm):
    """A node of the upper (egg) panel moved straight down from ``start_mm`` to ``end_mm``
    of penetration into the lower panel's 50 mm layer (onset 12.5 mm: inside it, past it,
    and from a light press), as a rejected trial would: the step matrix with the trial's
    secant (``solver.contact_secant``, ``ContactStepControl.trial_secant``) predicts the
    change of the contact force on the node over the trial (the law's secant, normal and
    blend held: exact on a flat panel), where the tangent at the start predicts nothing (outside the
    layer) or a fraction of it."""
    import scipy.sparse as sp

    from taichi_cage.solvers.contact_control import ContactStepControl

    thickness = 0.05
    model, low, up = two_panels(0.5, mass=0.2)
    node = int(up[2, 2])
    sysm = contact_system(model, thickness=thickness, depth=0.3, stiffness=2e4, gravity=0.0)
    top = float(model.position_m[low.ravel(), 2].max())
    start = model.position_m[node].copy()
    start[2] = top + thickness - 1e-3 * start_mm
    end = start.copy()
    end[2] = top + thickness - 1e-3 * end_mm
    f0, f1 = contact_force_along(sysm, model, node, start, end, 2)
    x0 = model.position_m.copy()
    x0[node] = start
    sysm.set_state(x0)
    sysm.contact.build(sysm.x)
    solver = ContactStepControl(sysm, Tangent(sysm), float("inf"))
    tangent = solver.tangent.step_matrix(np.zeros(solver.tangent.n_dof))
    trial = np.zeros_like(x0)
    trial[node] = end - start
    r, c, v = solver.tangent._contact_entries()
    contact = -sp.csr_matrix((v, (r, c)), shape=tangent.shape)
    dof = 3 * int(solver.tangent.node_dof[node])
    hot = np.zeros(sysm.n, bool)
    hot[node] = True  # the rise sits on this node
    secant = solver.trial_secant(trial, hot)
    assert secant is not None
    s = solver.tangent.free_vector(trial)
    predicted = -((contact + secant) @ s)[dof:dof + 3]
    tangent_only = -(contact @ s)[dof:dof + 3]
    change = f1 - f0
    assert abs(change[2]) > 1.0  # the push is really in play
    assert np.allclose(predicted, change, rtol=1e-6, atol=1e-9 * abs(change[2]))
    assert abs(tangent_only[2]) < 0.9 * abs(change[2])

