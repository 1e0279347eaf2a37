"""Steady state by Newton's method with pseudo-transient continuation (``solver.kind: steady``).

The static balance F(x) = 0 of the free nodes (current at full strength, structure at rest) is
solved by backward Euler on the structure's own dynamics with one Newton step per pseudo time
step Δτ (Baraff & Witkin 1998's cloth scheme; as pseudo-transient continuation, Kelley & Keyes
1998, SIAM J. Numer. Anal. 35):

    (K + C/Δτ + M/Δτ²) Δx = F(x) + M v / Δτ,   v ← Δx / Δτ,   x ← x + Δx

with K = −∂F/∂x the tangent of every force component (:class:`~taichi_cage.physics.tangent.
Tangent`), M the nodes' mass plus added mass and C the drag's sensitivity to velocity at the
current speed (:func:`~taichi_cage.physics.forces.drag.drag_velocity_sensitivity`). The
mass and damping terms keep every step regular where slack netting or touching nets make K
singular, and limit a step where the tension-only switch makes the full Newton step overshoot;
as Δτ grows the step tends to Newton's. Step control (:mod:`.pseudo_time`): Δτ grows by the
residual's fall (switched evolution relaxation) after a full step that lowered ‖F‖, up to
``pseudo_dt_max_s``, and the steps are plain Newton steps near the balance; a step is cut
along its direction (``LINE_SEARCH``) while it raises ‖F‖ more than ``REJECT_GROWTH`` times,
solved once more on the taut branch of the slack bars it pulls taut, and only then undone
with Δτ halved; where nets touch, one that raised ‖F‖ more than ``SHRINK_GROWTH`` times
shrinks Δτ in proportion; the pseudo velocity is zeroed when it stops doing positive work
(F·v < 0); a path whose largest residual has not halved in ``STALL_STEPS`` starts again from
where it is.

Stop (scale-aware): every free node's residual below ``residual_rtol`` × its own load scale
(weight + buoyancy + the drag on it) and the last step's largest node displacement below
``displacement_tol_m``; or, with ``solver.stop: absolute``, the largest residual below
``residual_tol_N``. Which test stopped the run, the largest relative residual and the largest
increment are reported.

Shielding (the flow left behind the net layers, from the geometry) is held fixed during a
solve and refreshed only from balances: the fixed point of shape and shielding is iterated
(Aitken's relaxed steps, :mod:`.fixed_point`) until a refresh from the balance changes no
factor by more than ``solver.shielding_tol`` (at most ``solver.shielding_refreshes`` times,
then a warning), without contact the pseudo time reached kept from one balance to the next;
the last balance is solved to the strict stop and kept under the factors it was solved
with. So the answer is a function of the inputs alone — not of the iteration path, of
round-off or of a count of refreshes. The largest change of a factor that a refresh from
the answer would make is reported (``solver_shielding_last_change``).
Derivations: docs/physics.md §13.7; the measurements behind the constants: docs/solvers.md.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from ..components import Component
from ..physics.forces.drag import drag_velocity_sensitivity
from ..physics.shielding import update_shielding
from ..physics.tangent import Tangent
from .base import SolveResult, SteadySolver, steady_flow
from .contact_control import ContactStepControl
from .fixed_point import AitkenRelaxation
from .linear import SymmetricPartSolver, factorise, gmres, low_rank_corrected
from .monitor import Monitor
from .newton_step import difference_product, strain_trust, taut_branch
from .pseudo_time import PLAIN_NEWTON_BELOW, PseudoTime
from .registry import NEWTON_SAMPLE_EVERY, solver_kind

#: a pseudo step that raises ‖F‖ more than this factor is cut back along its direction by
#: these fractions (a force evaluation costs a fraction of a factorisation), then, if it
#: still does, undone and Δτ halved. Where nets touch, the cuts stop at a quarter: a step
#: whose rise is not gone by then has driven contact pairs deep into the penalty layer, and
#: a shorter step along it leaves them there (the coarse egg-net cage then cycled for 4000
#: steps), where a shorter pseudo step takes another direction. There the rest of the step
#: control stays as it was measured best too (docs/solvers.md): Δτ × pseudo_dt_growth,
#: no plain Newton steps, every balance to the strict stop and a refresh of the shielding
#: restarting Δτ at a tenth of the pseudo step reached
REJECT_GROWTH = 3.0
LINE_SEARCH = (1.0, 0.5, 0.25, 0.125, 0.0625)
CONTACT_LINE_SEARCH = LINE_SEARCH[:3]
#: Newton–Krylov (contact scenes): the most GMRES iterations of a linear step (each one
#: force evaluation and one LU solve; to ``linear.KRYLOV_RTOL``)
KRYLOV_ITERATIONS = 10
#: springs a step pulls taut (:func:`taut_branch`): up to this many, the factors of the
#: step matrix are corrected for their taut stiffness by the Woodbury identity (one
#: multi-column LU solve); beyond, the corrected matrix is factorised again (the two cost
#: about the same at ~60 columns on the egg-net cage)
LOW_RANK_SPRINGS = 40
#: while the shielding factors still change by more than ``solver.shielding_tol``, a stage of
#: the fixed point is solved only until every node's residual is below this fraction of its
#: own load scale before the factors are refreshed: the first refresh from the shape as built
#: changes factors by up to 0.3 (a node's drag by up to half of itself), so a finer balance
#: under factors about to change is lost at the refresh; the last stage is solved to the
#: strict stop, and refreshed once more to check
REFRESH_BELOW = 1.0
#: steps between time-series samples (the registry's: it spaces the snapshots too)
SAMPLE_EVERY = NEWTON_SAMPLE_EVERY
LABEL = solver_kind("steady").label  # of the progress lines
#: a pseudo-time path whose largest residual has not halved in this many steps starts again
#: from where it is (v = 0, Δτ back to its first value), checked at the sampled steps: a
#: path can cycle near a balance at a small Δτ (docs/physics.md §13.7). Runs whose residual
#: halves at least every STALL_STEPS follow the same path as without the rule
STALL_STEPS = 500


class NewtonSolver(SteadySolver):
    name = "steady"  # options: scene.run_schema.SteadyOptions

    def run(self, sim, monitor: Monitor) -> SolveResult:
        cfg = self.cfg
        model = sim.model
        shielded = steady_flow(sim)
        self.sim, self.cfg, self.monitor = sim, cfg, monitor
        self.tangent = Tangent(sim)
        free = self.tangent.free
        mass = np.repeat((model.mass_kg + model.added_mass_kg)[free], 3)
        self.mass = np.maximum(mass, 1e-9 * max(float(mass.max(initial=0.0)), 1e-12))
        self.damp = np.repeat(drag_velocity_sensitivity(
            model, sim.options.water_density, sim.options.current_speed_m_s)[free], 3)
        #: the trust region of a step: the median spring length (one virtual mesh)
        self.max_node_step = (float(np.median(model.rest_length_m)) if model.n_springs
                              else math.inf)
        #: nets in contact: GMRES on the force's products, the taut branch of slack bars a
        #: step pulls taut and the contact step control (:mod:`.contact_control`)
        self.touching = sim.contact is not None
        self.step_solver = None if self.touching else SymmetricPartSolver()
        self.contact = (ContactStepControl(sim, self.tangent, self.max_node_step)
                        if sim.contact is not None else None)
        self.step, self.rejected = 0, 0
        self.factorisations, self.krylov_iterations, self.restarts = 0, 0, 0
        self.secant_retries, self.taut_retries = 0, 0
        self.stage_steps: list[int] = []  # of each balance of the shielding's fixed point
        #: the last step's matrix and factorisation (a retried step reuses them)
        self._base, self._lu = None, None
        self.pseudo = PseudoTime(cfg, residual_driven=not self.touching)
        self.rel, self.increment = math.inf, math.inf
        f, _ = self._forces()
        row = monitor.sample(0, 0.0, _max_residual(f), 0.0)
        converged, message, change, refreshes, warnings = self._balance(shielded)
        sim.state.v.fill(0)
        f, hydro = self._forces()
        monitor.check(self.step, float(self.step))
        row = monitor.sample(self.step, float(self.step), _max_residual(f), 0.0)
        monitor.progress(row, LABEL, force=True)
        if converged and shielded:
            message += (f"; shielding refreshed {refreshes} times from balanced shapes "
                        f"(last change {change:.2g})")
        worst = worst_node(sim, self.tangent.free, f, hydro)
        if not converged and worst is not None:
            p = worst["position_m"]
            message += (f"; largest relative residual {worst['relative_residual']:.2g} "
                        f"({worst['residual_N']:.3g} N) at node {worst['node']} "
                        f"({worst['component']}) at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m")
        return SolveResult(self.name, converged, self.step, 0.0, message,
                           residual_N=row["residual_N"], kinetic_energy_J=0.0,
                           warnings=warnings,
                           extra={"stop_criterion": ("absolute residual"
                                                     if cfg.stop == "absolute" else
                                                     "relative residual and increment")
                                  if converged else None,
                                  "max_relative_residual": self.rel,
                                  "max_increment_m": self.increment,
                                  "rejected_steps": self.rejected,
                                  "factorisations": self.factorisations,
                                  "krylov_iterations": self.krylov_iterations,
                                  "restarts": self.restarts,
                                  "contact_secant_retries": self.secant_retries,
                                  "taut_retries": self.taut_retries,
                                  "worst_node": worst,
                                  "pseudo_dt_s": self.pseudo.dtau,
                                  "shielding_refreshes": refreshes,
                                  "stage_steps": self.stage_steps,
                                  "shielding_last_change": change})

    def _balance(self, shielded: bool) -> tuple[bool, str, float | None, int, list[str]]:
        """(converged, message, last change, refreshes, warnings): the balance under the
        shielding of its own shape, iterated from balances by :class:`.fixed_point.
        AitkenRelaxation`, each solved to ``REFRESH_BELOW`` while the factors still change by
        more than ``solver.shielding_tol``, then to the strict stop, refreshed once more to
        check. The balance is kept under the factors it was solved with, and the last change
        is that of a refresh from it: how far shape and shielding are from self-consistent."""
        sim, cfg = self.sim, self.cfg
        change, refreshes, warnings, relax = None, 0, [], AitkenRelaxation()
        strict = not shielded or cfg.shielding_refreshes == 0 or self.touching
        while True:
            start = self.step
            converged, message = self._solve(strict)
            self.stage_steps.append(self.step - start)
            if not converged or not shielded:
                return converged, message, change, refreshes, warnings
            old = sim.flow.shield.to_numpy()
            new = update_shielding(sim)
            change = float(np.abs(new - old).max(initial=0.0))
            if change < cfg.shielding_tol:
                if strict:
                    sim.set_shielding(old)
                    return converged, message, change, refreshes, warnings
                strict = True  # self-consistent to the tolerance: now the strict balance
            elif refreshes >= cfg.shielding_refreshes:
                sim.set_shielding(old)
                warnings.append(
                    f"the shielding is not self-consistent after {refreshes} refreshes: a "
                    f"refresh from the balance would change a factor by {change:.2g} "
                    f"(solver.shielding_tol = {cfg.shielding_tol:g}); raise "
                    "solver.shielding_refreshes")
                if not strict:
                    start = self.step
                    converged, message = self._solve(True)
                    self.stage_steps.append(self.step - start)
                return converged, message, change, refreshes, warnings
            sim.set_shielding(relax.step(old, new))
            refreshes += 1
            if self.touching:  # a tenth of the pseudo step reached (docs/solvers.md)
                self.pseudo.dtau = max(0.1 * self.pseudo.dtau, cfg.pseudo_dt_initial_s)

    def _solve(self, strict: bool = True) -> tuple[bool, str]:
        """Pseudo-transient Newton steps to the stop under the present shielding, from the
        present state at rest and the pseudo time step reached so far; not ``strict``: at
        least one step, to every node's residual below ``REFRESH_BELOW`` of its load
        scale."""
        sim, cfg, tangent, monitor, pseudo = (self.sim, self.cfg, self.tangent, self.monitor,
                                              self.pseudo)
        x = sim.positions()
        f, hydro = self._forces()
        norm = float(np.linalg.norm(f))
        self._measure(f, hydro)
        pseudo.plain = pseudo.plain and self.rel < PLAIN_NEWTON_BELOW and not pseudo.plain_failed
        v = np.zeros_like(f)
        mark_step, mark_resid = self.step, _max_residual(f)
        secant, retried, taut_retry = None, False, False
        while self.step < cfg.max_newton_steps:
            diag, inertia = pseudo.terms(self.damp, self.mass, v)
            dx = self._linear_step(diag, x, f, f + inertia, secant, taut_retry)
            secant, taut_retry = None, False
            # a plain Newton step is kept only if it lowers ‖F‖; a pseudo step may raise it
            # up to REJECT_GROWTH times (the structure accelerating into the current)
            allowed = norm if pseudo.plain else REJECT_GROWTH * norm
            x_new, f_new, hydro_new, norm_new, alpha, full = self._trial(x, dx, allowed)
            if not (math.isfinite(norm_new) and norm_new <= allowed):
                sim.set_state(x)
                self.rejected += 1
                if (not self.touching and not retried and f_new is not None and taut_branch(
                        sim, tangent, x, tangent.node_array(dx)) is not None):
                    # the rise from slack bars the step pulled taut: the same step again
                    # (same matrix), those bars on their taut branch
                    retried = taut_retry = True
                    self.taut_retries += 1
                    continue
                hot = (self.contact.rise(f_new, norm, REJECT_GROWTH)
                       if self.contact is not None and cfg.contact_secant and not retried
                       and not pseudo.plain and f_new is not None else None)
                if hot is not None:
                    # the rise sits on contact pairs the step drove into the layer: the
                    # same step again (same matrix), those pairs on their law's secant
                    secant = self.contact.trial_secant(tangent.node_array(alpha * dx), hot)
                    if secant is not None:
                        retried = True
                        self.secant_retries += 1
                        continue
                retried = False
                if not pseudo.rejected():
                    return False, (f"pseudo step fell below solver.pseudo_dt_min_s = "
                                   f"{cfg.pseudo_dt_min_s:g} s at Newton "
                                   f"step {self.step}")
                continue
            dx = alpha * dx
            self.step += 1
            retried = False
            v = np.zeros_like(dx) if pseudo.plain else dx / pseudo.dtau
            if float(f_new @ v) < 0.0:
                v[:] = 0.0  # the pseudo motion stopped doing positive work
            if self.contact is not None and not pseudo.plain:
                # the residual more than doubled: a shorter pseudo step, in proportion
                pseudo.scale(self.contact.dtau_factor(norm, norm_new))
            self._measure(f_new, hydro_new, dx)
            pseudo.accepted(norm, norm_new, full, self.rel)
            x, f, hydro, norm = x_new, f_new, hydro_new, norm_new
            resid = _max_residual(f)
            if self.step % SAMPLE_EVERY == 0:
                monitor.check(self.step, float(self.step))
                row = monitor.sample(self.step, float(self.step), resid, 0.0)
                monitor.progress(row, LABEL)
                if resid < 0.5 * mark_resid:
                    mark_step, mark_resid = self.step, resid
                elif self.step - mark_step >= STALL_STEPS:
                    v[:] = 0.0
                    pseudo.restart()
                    self.restarts += 1
                    mark_step, mark_resid = self.step, resid
            if not strict:
                balanced = self.rel < REFRESH_BELOW
            elif cfg.stop == "absolute":
                balanced = resid < cfg.residual_tol_N
            else:
                balanced = (self.rel < cfg.residual_rtol
                            and self.increment < cfg.displacement_tol_m)
            if balanced:
                return True, (f"converged after {self.step} Newton steps: largest residual "
                              f"{resid:.3g} N ({self.rel:.2g} of its node's load), last "
                              f"increment {self.increment:.2g} m")
        return False, f"not converged after {cfg.max_newton_steps} Newton steps"

    def _trial(self, x: np.ndarray, dx: np.ndarray | None, allowed: float):
        """(x, F, fluid load, ‖F‖, fraction α of ``dx`` taken, whether α = 1) of the trial
        step from ``x``: no node moves more than one virtual mesh (beyond that the tangent of
        a net says little) and no spring's strain rises by more than
        ``newton_step.STRAIN_STEP``; then the step is cut along its direction
        (``LINE_SEARCH``) until ‖F‖ is at most ``allowed``. For a singular or non-finite
        step: F None, ‖F‖ = inf."""
        sim, tangent = self.sim, self.tangent
        if dx is None or not np.all(np.isfinite(dx)):
            return x, None, None, math.inf, 0.0, False
        if self.contact is not None:
            dx = self.contact.limit_step(x, dx)
        longest = float(np.linalg.norm(dx.reshape(-1, 3), axis=1).max(initial=0.0))
        trust = min(1.0, self.max_node_step / longest) if longest > 0 else 1.0
        trust *= strain_trust(sim.model, x, tangent.node_array(trust * dx))
        for c in LINE_SEARCH if self.contact is None else CONTACT_LINE_SEARCH:
            x_new = x + tangent.node_array(trust * c * dx)
            sim.set_state(x_new)
            f_new, hydro_new = self._forces()
            norm_new = float(np.linalg.norm(f_new))
            if math.isfinite(norm_new) and norm_new <= allowed:
                break
        return x_new, f_new, hydro_new, norm_new, trust * c, trust == 1.0 and c == 1.0

    def _measure(self, f: np.ndarray, hydro: np.ndarray, dx: np.ndarray | None = None
                 ) -> None:
        """The stop's measures: the largest residual relative to its node's load scale and,
        after a step ``dx``, its largest component [m]."""
        scale = load_scale(self.sim, self.tangent.free, hydro)
        self.rel = float((np.linalg.norm(f.reshape(-1, 3), axis=1) / scale).max(
            initial=0.0))
        if dx is not None:
            self.increment = float(np.abs(dx).max(initial=0.0))

    def _linear_step(self, diag: np.ndarray, x: np.ndarray, f: np.ndarray,
                     rhs: np.ndarray, secant: sp.spmatrix | None = None,
                     taut_retry: bool = False) -> np.ndarray | None:
        """Solve A Δx = rhs, A = −∂F/∂x + diag, by one sparse LU of the assembled A and, where
        nets touch, GMRES preconditioned by it (:func:`~.linear.gmres`): the assembled tangent
        holds the panels' normals and edge-blend weights fixed, the force does not. Where
        nets touch, or on the retry of a rejected step (``taut_retry``), a step that pulls
        slack tension-only springs taut is that of their taut branch (:func:`taut_branch`),
        the factors corrected for the taut stiffness (:meth:`_taut_solver`). A retried step
        (``secant``, ``taut_retry``) reuses the last step's matrix and factors. None if A is
        singular even with the pseudo-time terms. The factors are not kept over several
        steps: the tension-only switch and the changing Δτ change A too much for an old
        factorisation to precondition it cheaply (docs/solvers.md)."""
        if (secant is not None or taut_retry) and self._lu is not None:
            base, lu = self._base, self._lu  # a retried step: the same state and Δτ
        else:
            base = self.tangent.step_matrix(diag)
            try:
                lu = factorise(base) if self.touching else self.step_solver.factorise(base)
            except RuntimeError:
                return None
            self.factorisations += 1
        self._base, self._lu = base, lu
        dx = lu.solve(rhs)
        if not np.all(np.isfinite(dx)):
            return dx
        if not self.touching and not taut_retry:
            return dx  # the assembled tangent is the exact one
        taut = taut_branch(self.sim, self.tangent, x, self.tangent.node_array(dx))
        extra, precondition = None, lu.solve
        if taut is not None:
            columns, stiffness, offset = taut
            extra = (columns @ sp.diags(stiffness) @ columns.T).tocsr()
            rhs = rhs + offset
            precondition = self._taut_solver(base, lu, columns, stiffness, extra)
            if precondition is None:
                return None
            dx = precondition(rhs)
        if not self.touching:
            return dx
        if secant is not None:
            extra = secant if extra is None else extra + secant
        product = difference_product(self.sim, self.tangent, x, f, diag, extra)
        dx, _converged, iterations = gmres(product, precondition, rhs, dx,
                                           KRYLOV_ITERATIONS)
        self.krylov_iterations += iterations
        self.sim.set_state(x)
        return dx

    def _taut_solver(self, base: sp.spmatrix, lu, columns: sp.csr_matrix,
                     stiffness: np.ndarray, extra: sp.csr_matrix):
        """r ↦ (A + B diag(k) Bᵀ)⁻¹ r, the step matrix with the springs a step pulls taut on
        their taut branch (B's columns: +e on a spring's first node, −e on its second; k:
        EA/l). Without contact, the symmetric-part step of the corrected matrix, beside A's
        (a numeric factorisation on the pattern's analysis); where nets touch, from A's LU
        ``lu`` by the Woodbury identity for up to ``LOW_RANK_SPRINGS`` springs, else the
        corrected matrix's own LU. None if that is singular. Preconditioned by A's factors
        alone, GMRES would have to find each such spring's stiffness (EA/l against the
        slack law's 1e-5 EA/l) itself (docs/physics.md §13.7)."""
        if self.step_solver is None and len(stiffness) <= LOW_RANK_SPRINGS:
            return low_rank_corrected(lu, columns, stiffness)
        try:
            full = (factorise(base + extra) if self.step_solver is None
                    else self.step_solver.factorise(base + extra, slot=1))
        except RuntimeError:
            return None
        self.factorisations += 1
        return full.solve

    def _forces(self) -> tuple[np.ndarray, np.ndarray]:
        """(static force on the free DOFs, per-node fluid load) at the present positions."""
        self.sim.evaluate_forces(1.0, 0)
        force, hydro = self.sim.loads()
        return self.tangent.free_vector(force), hydro

def _max_residual(f: np.ndarray) -> float:
    return float(np.linalg.norm(f.reshape(-1, 3), axis=1).max(initial=0.0))


def load_scale(sim, free: np.ndarray, hydro: np.ndarray) -> np.ndarray:
    """Each free node's own load scale [N]: weight + buoyancy + the drag on it (floored at
    1e-9 of the largest so a node without loads cannot make the test unreachable)."""
    m, o = sim.model, sim.options
    own = o.gravity * (m.mass_kg + o.water_density * m.volume_m3)
    scale = (own + np.linalg.norm(hydro, axis=1))[free]
    return np.maximum(scale, 1e-9 * max(float(scale.max(initial=0.0)), 1e-12))


def worst_node(sim, free: np.ndarray, f: np.ndarray, hydro: np.ndarray) -> dict | None:
    """Where the balance is worst: the free node with the largest residual relative to its
    own load scale (the scale-aware stop's node), its part of the structure, position and
    residual; None without free nodes. Reported for every run, so a run that stops short
    says where it stalled."""
    if not len(f):
        return None
    resid = np.linalg.norm(f.reshape(-1, 3), axis=1)
    rel = resid / load_scale(sim, free, hydro)
    i = int(rel.argmax())
    node = int(np.flatnonzero(free)[i])
    return {"node": node,
            "component": Component(int(sim.model.node_component[node])).name.lower(),
            "position_m": [float(c) for c in sim.positions()[node]],
            "relative_residual": float(rel[i]), "residual_N": float(resid[i])}
