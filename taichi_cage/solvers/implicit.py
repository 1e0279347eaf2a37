"""Implicit transient: generalized-α with Newton iterations per step (``solver.kind: implicit``).

Chung & Hulbert 1993 (J. Appl. Mech. 60, 371-375) on M a = F(x, v, t), F every force
component of the kernel (springs, drag, Morison, buoyancy, contact, seabed) and M the nodes'
mass plus added mass:

    M(x_α) a_{n+1-α_m} = F(x_{n+1-α_f}, v_{n+1-α_f}, t_{n+1-α_f})

with y_{n+1-α} = (1 − α) y_{n+1} + α y_n and Newmark's updates
x_{n+1} = x_n + Δt v_n + Δt² ((½ − β) a_n + β a_{n+1}), v_{n+1} = v_n + Δt ((1 − γ) a_n +
γ a_{n+1}). The user's spectral radius at infinite frequency ρ∞ sets the four parameters
(Chung & Hulbert's eqs. 25 and 17, second order, high-frequency dissipation maximal for the
low-frequency error):

    α_m = (2ρ∞ − 1)/(ρ∞ + 1),  α_f = ρ∞/(ρ∞ + 1),  γ = ½ − α_m + α_f,  β = ¼ (1 − α_m + α_f)²

ρ∞ = 1 is the trapezoidal rule (no numerical dissipation), ρ∞ = 0 annihilates the highest
modes in one step. OrcaFlex's implicit integrator is this scheme; Code_Aster's HHT is its
α_m = 0 member.

Each step solves the residual R(a_{n+1}) = F(x_α, v_α, t_α) − M a_{α_m} = 0 by Newton
iterations with an approximate Jacobian (the residual is exact, so the answer is that of the
scheme whatever the Jacobian; only the rate of convergence depends on it):

    S = (1 − α_m) M + (1 − α_f) γ Δt C + (1 − α_f) β Δt² K,   S Δa = R

K = −∂F/∂x the static tangent (:class:`~taichi_cage.physics.tangent.Tangent`) at the iterate
— after a step that failed on it, for ``HOLD_STEPS`` steps, with the slack tension-only
springs that may turn taut within the step held taut (:func:`held_taut_stiffness`) —
plus the seabed's stiffness where a node lands; C the drag linearised in velocity
(diagonal: :func:`~taichi_cage.physics.forces.drag.drag_velocity_sensitivity` at each node's
own relative speed) and the seabed's damping. S is factorised (sparse LU;
with partial pivoting where the symmetric mode meets a zero pivot, and the step cut where S
is singular) and the factors reused over iterations and steps; an iteration that shrinks the
largest relative residual by less than ``REFACTOR_RATE`` factorises again at the present
iterate, so does one whose GMRES took more than ``REFRESH_PRODUCTS`` products, and a step
that took more than ``REUSE_ITERATIONS`` leaves fresh factors at its converged state for the
next. Each iteration's increment is S⁻¹R corrected by GMRES on forward-difference products of
R itself (:meth:`ImplicitSolver._krylov_step`; the products carry the true branch of every
spring), preconditioned by S's factors corrected for the springs whose branch at the iterate
differs from S's (:meth:`ImplicitSolver._branch_corrected`), then tried whole, halved
or quartered until it does not raise the residuals' root sum of squares more than twofold
(``LINE_SEARCH``). Predictor: the last step's displacement. A step converges when every free
node's residual is below ``solver.step_rtol`` × its load scale (weight, buoyancy, fluid
load, inertia force and the tensions of its springs). A step that does not converge in
``solver.max_step_iterations`` is retried as two half steps (down to
1/``solver.max_step_cuts`` of Δt).

Status: exact on smooth problems; on the 001 1:20 cage at Δt = 5 ms the upstream anchor
tension and collar pitch follow the explicit run within 1 % over its 20 s
(tests/test_implicit.py holds its first 0.5 s to 3 %), with about 4 Newton iterations and
11 difference products a step (each one launch of
:meth:`~taichi_cage.physics.system.Simulation.forces_at` and one LU solve, ~0.8 ms on that
520-node cage); per step of simulated time it is still slower than the explicit scheme, whose
whole step is one kernel. Derivations: docs/physics.md §13.8.
"""

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..physics.forces.drag import drag_velocity_sensitivity
from ..physics.forces.flow import ramp_factor
from ..physics.forces.springs import spring_geometry
from ..physics.tangent import Tangent
from .base import Diverged
from .linear import FD_STEP, factorise, gmres, low_rank_corrected
from .transient import TransientSolver

#: an iteration that shrinks the largest relative residual by less than this factor asks for
#: a fresh factorisation at the present iterate
REFACTOR_RATE = 0.5
#: iterations of a step on reused factors before they are refreshed
REUSE_ITERATIONS = 4
#: most GMRES products of one Newton iteration (each a force evaluation and an LU solve):
#: enough that the linear solves reach KRYLOV_RTOL past the netting's slack/taut kinks, which
#: the step matrix S misses (the iteration on S alone can diverge there); measurements:
#: docs/solver_history.md, "The implicit step's constants"
KRYLOV_ITERATIONS = 30
#: springs whose branch at an iterate differs from the step matrix's
#: (:meth:`ImplicitSolver._branch_corrected`): up to this many, S's factors are corrected
#: for them by one multi-column LU solve; beyond, a refactorisation is the cheaper step
LOW_RANK_SPRINGS = 40
#: a Newton iteration whose GMRES took more products than this factorises S again at the
#: next iterate: reused factors drift from the Jacobian, and past a few products a fresh
#: factorisation costs less than the products it saves
REFRESH_PRODUCTS = 4
#: fractions of a Newton increment tried in turn until one raises the merit (the root sum
#: of squares of the nodes' relative residuals) at most LINE_SEARCH_GROWTH-fold; the last
#: is taken whatever it gives: a full increment can overshoot mooring lines' tension-only
#: segments
LINE_SEARCH = (1.0, 0.5, 0.25)
#: a step that fails on the tangent at its iterates (slack springs slack) is retried with
#: the switching springs held taut, and so are the next HOLD_STEPS steps (retrying every
#: failing step costs more than holding taut for a while)
HOLD_STEPS = 20
#: (In those held steps the preconditioner is S's own factors, without the branch correction
#: of :meth:`ImplicitSolver._branch_corrected` or the refresh of REFRESH_PRODUCTS: the held-taut
#: matrix is there to step over the true Jacobian's kinks, which the corrected factors follow.)
#: an increment is taken if it raises the merit by at most this factor: a full Newton
#: increment on slack netting often raises it a little on the way to a balance
LINE_SEARCH_GROWTH = 2.0


def alpha_parameters(rho_inf: float) -> tuple[float, float, float, float]:
    """(α_m, α_f, γ, β) of generalized-α for the spectral radius ρ∞ at infinite frequency
    (Chung & Hulbert 1993, eqs. 17 and 25)."""
    r = float(rho_inf)
    am = (2.0 * r - 1.0) / (r + 1.0)
    af = r / (r + 1.0)
    gamma = 0.5 - am + af
    beta = 0.25 * (1.0 - am + af) ** 2
    return am, af, gamma, beta


class SingularStep(Exception):
    """The step matrix could not be factorised at an iterate (the step is retried cut)."""


class ImplicitSolver(TransientSolver):
    """Generalized-α's step for the transient driver (:mod:`.transient`)."""

    name = "implicit"

    def prepare(self, sim) -> None:
        cfg = self.cfg
        self.sim, self.ramp_s, self.rtol = sim, cfg.ramp_s, cfg.step_rtol
        self.am, self.af, self.gamma, self.beta = alpha_parameters(cfg.spectral_radius)
        self.tangent = Tangent(sim)
        model = sim.model
        free = self.tangent.free
        self.free = free
        o = sim.options
        #: each free node's own static load [N] (the residual's scale, with its fluid load,
        #: inertia force and spring tensions)
        self.own = (o.gravity * (model.mass_kg + o.water_density * model.volume_m3))[free]
        #: drag's sensitivity to velocity per unit relative speed [N·s/m per m/s]
        self.damp_unit = drag_velocity_sensitivity(model, o.water_density, 1.0)
        self.springs = model.springs
        self.has_contact = sim.contact is not None
        self.lu, self.lu_dt = None, None
        self._last = None
        self.iterations = self.factorisations = self.cuts = self.products = 0
        self.backtracks = self.retries = self.steps_done = self.hold_until = 0
        self.singular, self.last_rel = 0, math.nan
        self.hold_taut = False
        self.branch_corrections = 0
        self.stale = False
        self.max_iters = 0
        self.worst_rel = 0.0

    def start(self, sim) -> None:
        self.x = sim.positions()
        self.v = sim.velocities()
        self.v[~self.free] = 0.0
        self.a = self._acceleration(self.x, self.v, 0.0)

    def advance(self, sim, n_steps: int, step: int, dt: float) -> None:
        x, v, a = self.x, self.v, self.a
        for k in range(step, step + n_steps):
            if self.has_contact and k % sim.rebuild_interval == 0:
                sim.contact.build(sim.state.x)
            x, v, a = self._advance(x, v, a, k * dt, dt, 0)
            t = (k + 1) * dt
            if self.tracker is not None and t > self.track_from_s:  # the running extremes
                sim.set_state(x, v)
                self.tracker.track(sim.state.x, sim.state.v, t, ramp_factor(t, self.ramp_s))
        self.x, self.v, self.a = x, v, a

    def sync(self, sim) -> None:
        sim.set_state(self.x, self.v)

    def kinetic_energy(self) -> float:
        return float(0.5 * (self.inertia[:, None] * self.v * self.v).sum())

    def report(self, steps: int, dt: float) -> tuple[str, dict]:
        mean_iters = self.iterations / max(steps, 1)
        return (f" ({mean_iters:.2f} Newton iterations a step, {self.factorisations} "
                "factorisations)",
                {"stable_dt_s": self.sim.stable_dt(),
                 "spectral_radius": self.cfg.spectral_radius,
                 "alpha_m": self.am, "alpha_f": self.af, "gamma": self.gamma,
                 "beta": self.beta, "step_rtol": self.rtol,
                 "newton_iterations": self.iterations,
                 "krylov_products": self.products,
                 "branch_corrections": self.branch_corrections,
                 "line_search_backtracks": self.backtracks,
                 "taut_retries": self.retries,
                 "singular_matrices": self.singular,
                 "mean_newton_iterations": mean_iters,
                 "max_newton_iterations": self.max_iters,
                 "factorisations": self.factorisations, "step_cuts": self.cuts})

    # ------------------------------------------------------------------ one step
    def _advance(self, x, v, a, t, dt, depth):
        """One step of ``dt`` from (x, v, a) at time t; cut into two half steps (recursively)
        when Newton does not converge."""
        # held taut after a step that needed it (HOLD_STEPS), the tangent itself otherwise
        held = self.steps_done < self.hold_until
        if held != self.hold_taut:
            self.hold_taut, self.lu = held, None
        out = self._try_step(x, v, a, t, dt)
        if out is None and not self.hold_taut:
            self.hold_taut, self.lu = True, None
            out = self._try_step(x, v, a, t, dt)
            self.retries += 1
            self.hold_until = self.steps_done + HOLD_STEPS
        if out is not None:
            self.steps_done += 1
            return out
        if 2 ** (depth + 1) > self.cfg.max_step_cuts:
            why = ("its step matrix was singular" if self.last_singular else
                   f"largest relative residual {self.last_rel:.3g}")
            raise Diverged(f"implicit step at t = {t:.6g} s did not converge in "
                           f"{self.cfg.max_step_iterations} Newton iterations even cut to "
                           f"{dt:.3g} s ({why}); try a smaller solver.dt_s or a smaller "
                           "solver.spectral_radius")
        self.cuts += 1
        x, v, a = self._advance(x, v, a, t, 0.5 * dt, depth + 1)
        return self._advance(x, v, a, t + 0.5 * dt, 0.5 * dt, depth + 1)

    def _try_step(self, x, v, a, t, dt):
        """:meth:`_step`, None also where the step matrix was singular at an iterate."""
        self.last_singular = False
        try:
            return self._step(x, v, a, t, dt)
        except SingularStep:
            self.singular += 1
            self.last_singular = True
            return None

    def _step(self, x, v, a, t, dt):
        """Newton iterations on a_{n+1}; (x, v, a) at t + dt, or None if not converged."""
        am, af, gamma, beta = self.am, self.af, self.gamma, self.beta
        free = self.free
        ta = t + (1.0 - af) * dt
        ramp = ramp_factor(ta, self.ramp_s)
        # the parts of x_{n+1}, v_{n+1} known at the start of the step
        x_base = x + dt * v + (dt * dt * (0.5 - beta)) * a
        v_base = v + (dt * (1.0 - gamma)) * a
        # δx_{n+1} = β Δt² δa: the matrix acts on the position increment of the step's end
        cx = beta * dt * dt

        def residual(a1):
            """x_{n+1}, v_{n+1}, v_α, the inertia and R on the free nodes for a_{n+1}."""
            x1 = x_base + cx * a1
            v1 = v_base + (dt * gamma) * a1
            va = (1.0 - af) * v1 + af * v
            force, hydro, m = self.sim.forces_at((1.0 - af) * x1 + af * x, va, ramp=ramp,
                                                 use_vel=1, time_s=ta)
            aam = (1.0 - am) * a1 + am * a
            return x1, v1, va, m, (force - m[:, None] * aam)[free], aam, hydro

        def evaluate(a1):
            x1, v1, va, m, rf, aam, hydro = residual(a1)
            self.inertia = m
            return (x1, v1, va, m, rf) + relative_residuals(
                self.sim, self.own, free, rf, aam[free], m[free], hydro[free])

        if self.lu_dt != dt:
            self.lu = None
        if self._last is not None:
            # predictor: the last step's displacement, scaled to this step (smooth where the
            # acceleration of stiff, quasi-static modes alternates from step to step)
            dx_last, dt_last = self._last
            a1 = (x + dx_last * (dt / dt_last) - x_base) / cx
            a1[~free] = 0.0
        else:
            a1 = a.copy()  # first step: the acceleration carries over
        x1, v1, va, m, rf, rel, merit = evaluate(a1)
        self.iterations += 1
        fresh = self.lu is None
        if fresh:
            self._factorise(dt, m, va, ramp)
        prev = math.inf
        for it in range(1, self.cfg.max_step_iterations + 1):
            self.last_rel = rel
            if rel <= self.rtol:
                self.max_iters = max(self.max_iters, it)
                self.worst_rel = max(self.worst_rel, rel)
                if it > REUSE_ITERATIONS and not fresh:
                    # slow: fresh factors at the converged state, for the next step
                    self._factorise(dt, m, va, ramp)
                self._last = (x1 - x, dt)
                return x1, v1, a1
            if (rel > REFACTOR_RATE * prev and not fresh):
                self._factorise(dt, m, va, ramp)  # slow on these factors: fresh ones here
                fresh = True
            else:
                fresh = False
            prev = rel
            dx = self._krylov_step(residual, a1, rf, cx, x)
            if not np.all(np.isfinite(dx)):
                return None
            step = dx.reshape(-1, 3) / cx
            for fraction in LINE_SEARCH:
                trial = a1.copy()
                trial[free] += fraction * step
                out = evaluate(trial)
                if out[6] <= LINE_SEARCH_GROWTH * merit:
                    break
                if fraction != LINE_SEARCH[-1]:
                    self.backtracks += 1
            self.iterations += 1
            a1 = trial
            x1, v1, va, m, rf, rel, merit = out
            strain, _ = spring_geometry(self.sim.model, x1)
            if self.stale or (self.soft is not None and np.any(strain[self.soft] > 0.0)):
                # GMRES worked harder than a factorisation costs, or a spring slack in the
                # matrix turned taut
                self._factorise(dt, m, va, ramp)
                fresh = True
        # not converged on these factors: fresh ones at the last iterate for the retry
        self._factorise(dt, m, va, ramp)
        return None

    def _krylov_step(self, residual, a1, rf, cx, x) -> np.ndarray:
        """The Newton increment of x_{n+1}: GMRES on products of the step residual's own
        Jacobian (forward differences along each direction, as the steady solver's
        :func:`~taichi_cage.solvers.newton_step.difference_product`), preconditioned
        by S's factors corrected for the springs that changed branch
        (:meth:`_branch_corrected`) and started from that preconditioner's step. S holds the
        switching netting taut, so alone it converges only linearly and slowly where twines
        sit barely taut (the 001 1:20 cage took 124-413 iterations a step and cut steps by
        hundreds); the products carry the true branch of every spring."""
        free = self.free
        r0 = rf.ravel()
        h_scale = FD_STEP * (1.0 + float(np.abs(x).max(initial=0.0)))

        def product(p: np.ndarray) -> np.ndarray:
            size = float(np.abs(p).max(initial=0.0))
            if size == 0.0:
                return np.zeros_like(p)
            h = h_scale / size
            trial = a1.copy()
            trial[free] += (h * p).reshape(-1, 3) / cx
            self.products += 1
            return (r0 - residual(trial)[4].ravel()) / h

        precondition = self._branch_corrected()
        dx, _converged, count = gmres(product, precondition, r0, precondition(r0),
                                       KRYLOV_ITERATIONS)
        self.stale = count > REFRESH_PRODUCTS and not self.hold_taut
        return dx

    def _branch_corrected(self):
        """r ↦ S'⁻¹ r, S' the step matrix with each tension-only spring on its branch at the
        present iterate: S's factors corrected by the Woodbury identity
        (:func:`~.linear.low_rank_corrected`) for the springs taut there but slack in S
        (+(1 − α_f)(1 − s) EA/l e eᵀ, s the slack law's fraction) and those slack there but
        held taut in S (the same, subtracted), up to ``LOW_RANK_SPRINGS`` of them; S's own
        factors where none differ, more do, or the correction is singular. GMRES's products
        see each spring's branch at the iterate; preconditioned by S alone, its step left
        residuals of a median 0.17 and a 90th percentile 66 × ‖R‖ in the first second of the
        001 1:20 cage (and 1.3 and 270 in the next), corrected (for up to 120 springs) 0.03
        and 0.7 (0.02 and 19 in the next: factors reused over steps had drifted, hence
        ``REFRESH_PRODUCTS``); the products over the first 2 s fell from 6324 to 5230, and
        to 2248 with the refresh (docs/physics.md §13.8)."""
        if self.hold_taut:
            return self.lu.solve  # see HOLD_STEPS: held taut, S alone
        md = self.sim.model
        strain, e = spring_geometry(md, self.sim.positions())
        slack_now = (md.tension_only != 0) & (strain < 0.0)
        gained = self.lu_slack & ~slack_now
        which = np.flatnonzero(gained | (slack_now & ~self.lu_slack))
        if not len(which) or len(which) > LOW_RANK_SPRINGS:
            return self.lu.solve
        self.branch_corrections += 1
        k = ((1.0 - self.af) * (1.0 - self.sim.slack) * md.axial_stiffness_N[which]
             / md.rest_length_m[which]) * np.where(gained[which], 1.0, -1.0)
        solve = low_rank_corrected(self.lu, self.tangent.spring_columns(which, e), k)
        return self.lu.solve if solve is None else solve

    def _factorise(self, dt, m, va, ramp) -> None:
        """Factorise the step matrix at the present iterate (the simulation's state is x_α,
        v_α and the flow is evaluated there): S / ((1 − α_f) β Δt²) acting on δx_{n+1}."""
        am, af, gamma, beta = self.am, self.af, self.gamma, self.beta
        free = self.free
        x = self.sim.positions()
        held, self.lu_slack, self.soft = held_taut_stiffness(self.sim, x, va, dt,
                                                             self.hold_taut)
        k = -self.tangent.matrix(ramp, held)
        rel_speed = np.linalg.norm(flow_velocity(self.sim.flow, ramp) - va, axis=1)
        if self.sim.seabed is None:
            bed_c, bed_k = np.zeros((self.sim.n, 3)), np.zeros(self.sim.n)
        else:
            bed_c, bed_k = self.sim.seabed.step_terms(x, va, dt)
        c = (self.damp_unit * rel_speed)[:, None] + bed_c
        mass = m[free]
        mass = np.maximum(mass, 1e-9 * max(float(mass.max(initial=0.0)), 1e-12))
        diag = ((1.0 - am) * mass[:, None] / (beta * dt * dt)
                + (1.0 - af) * gamma * c[free] / (beta * dt))
        diag[:, 2] += (1.0 - af) * bed_k[free]
        a = (1.0 - af) * k + sp.diags(diag.ravel())
        try:
            self.lu = factorise(a)
        except RuntimeError:
            # a zero pivot in the symmetric mode (diagonal pivots only): an iterate where
            # the tangent is indefinite beyond the inertia term; partial pivoting, and if S
            # is singular even so, the step is retried cut (_advance)
            try:
                self.lu = spla.splu(a.tocsc())
            except RuntimeError:
                self.lu = None
                raise SingularStep from None
        self.lu_dt = dt
        self.factorisations += 1

    def _acceleration(self, x, v, t) -> np.ndarray:
        """a = F / M at (x, v, t) (zero on fixed nodes): the scheme's starting acceleration."""
        force, _, m = self.sim.forces_at(x, v, ramp=ramp_factor(t, self.ramp_s), use_vel=1,
                                         time_s=t)
        self.inertia = m
        a = force / np.maximum(m, 1e-300)[:, None]
        a[~self.free] = 0.0
        return a


def relative_residuals(sim, own, free, rf, aam, m, hydro) -> tuple[float, float]:
    """(largest, root-sum-square) of the free nodes' residuals over their load scales:
    ``own`` static load + fluid load + inertia force + the tensions of its springs (floored
    at 1e-9 of the largest). The first is the step's stop, the second the line search's
    merit."""
    tension = np.linalg.norm(sim.springs.tension.to_numpy(), axis=1)
    ends = sim.model.springs
    n = sim.n
    spring = (np.bincount(ends[:, 0], tension, n) + np.bincount(ends[:, 1], tension, n))
    scale = (own + spring[free]
             + np.linalg.norm(hydro, axis=1)
             + m * np.linalg.norm(aam, axis=1))
    scale = np.maximum(scale, 1e-9 * max(float(scale.max(initial=0.0)), 1e-12))
    rel = np.linalg.norm(rf, axis=1) / scale
    return float(rel.max(initial=0.0)), float(np.linalg.norm(rel))


def held_taut_stiffness(sim, x, v, dt, hold_taut: bool):
    """(added stiffness, the step matrix's slack springs, the springs kept slack in it).

    In the steps held taut (:meth:`ImplicitSolver._advance`), the axial stiffness added to
    the Jacobian of the slack tension-only springs that may turn taut within a step: their
    taut stiffness (EA/l0) e eᵀ; None otherwise (the matrix is the tangent at the iterate,
    slack springs slack). Netting and lines sit barely taut (strains of 1e-5), so a step's
    iterates switch many of them between slack and taut; a matrix that holds such a spring
    slack lets an iterate stretch it without resistance, one that holds it taut is at least
    as stiff as the true one in its direction, so the iteration contracts — but more slowly
    where many twines switch. A spring shortened by more than twice its end's relative
    motion in a step stays slack in the matrix (held taut, folded netting would converge
    slowly); :meth:`ImplicitSolver._step` factorises again if one of those turns taut
    (docs/physics.md §13.8)."""
    md = sim.model
    strain, e = spring_geometry(md, x)
    slack = (md.tension_only != 0) & (strain < 0.0)  # the slack springs at x
    if not md.tension_only.any() or not hold_taut:
        return None, slack, None
    i, j = md.springs[:, 0], md.springs[:, 1]
    rate = np.linalg.norm(v[j] - v[i], axis=1) * dt / md.rest_length_m
    near = slack & (strain > -(2.0 * rate + 1e-6))
    soft = slack & ~near
    c = np.where(near, (1.0 - sim.slack) * md.axial_stiffness_N / md.rest_length_m, 0.0)
    return c[:, None, None] * e[:, :, None] * e[:, None, :], soft, soft


def flow_velocity(flow, ramp) -> np.ndarray:
    """Water velocity at the nodes at the flow's last evaluation."""
    if flow.has_waves:
        return flow.flow_u.to_numpy()
    hold = float(flow.hold_current[None])
    u = flow.current[None].to_numpy() * max(ramp, hold)
    return flow.shield.to_numpy()[:, None] * u[None, :]
