"""Scene keys of a run rather than of the structure: the solver, the outputs and the sanity
limits (re-exported by :mod:`taichi_cage.scene.schema`)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from .strict import Strict

#: solver kinds whose clock is physical time (the others solve for the current's steady state)
TRANSIENT_KINDS = ("rk4", "symplectic_euler", "implicit")
#: the implicit solver's default time step: this fraction of the wave period (regular waves;
#: the peak period of an irregular sea), or IMPLICIT_DT_S without waves
IMPLICIT_DT_PERIOD_FRACTION = 0.01
IMPLICIT_DT_S = 0.01


class Solver(Strict):
    #: steady: the current's equilibrium (relaxation: FIRE dynamic relaxation); rk4 and
    #: symplectic_euler: explicit transients; implicit: generalized-α transient
    kind: Literal["steady", "relaxation", "rk4", "symplectic_euler", "implicit"] = "steady"
    #: transient time step (002 uses RK4 with 5e-5 s); steady solver ignores it. Implicit
    #: runs without the key take 1/100 of the wave period (Scene._implicit_dt)
    dt_s: float = Field(5e-5, gt=0, lt=1.0)
    #: implicit: generalized-α's spectral radius at infinite frequency ρ∞ (1: no numerical
    #: dissipation; 0, the default: the unresolved modes — twines' and lines' axial ones —
    #: annihilated in one step; docs/physics.md §13.8)
    spectral_radius: float = Field(0.0, ge=0, le=1)
    #: implicit: a step's Newton iterations stop when every free node's residual is below
    #: this fraction of its load scale (weight, buoyancy, fluid load, inertia, spring tensions)
    step_rtol: float = Field(1e-3, gt=0, lt=1)
    t_end_s: float = Field(60.0, gt=0, lt=1e6)
    #: seconds over which the current ramps up in transient runs (avoids an impulsive start)
    ramp_s: float = Field(5.0, ge=0, lt=1e5)
    #: transients: start from the undeformed structure (``rest``: current and waves ramp up
    #: together) or from the steady state in the current (``steady``: solved first with the
    #: steady solver's settings; then only the waves ramp up over ramp_s)
    start_from: Literal["rest", "steady"] = "rest"
    #: steady state (dynamic relaxation): stop when the largest out-of-balance force on a free
    #: node is below residual_tol_N and the volume changed by less than volume_tol (relative)
    #: over the last check interval
    residual_tol_N: float = Field(1.0, gt=0, lt=1e6)
    volume_tol: float = Field(1e-5, gt=0, lt=1)
    max_iterations: int = Field(200000, ge=10, le=100_000_000)
    #: iterations between convergence checks (relaxation: at most max_iterations) or steps
    #: between time-series rows (transients)
    check_interval: int = Field(500, ge=1, le=1_000_000)
    #: how often the shielding factors are recomputed from the deformed geometry (iterations or
    #: steps)
    shielding_interval: int = Field(2000, ge=1, le=10_000_000)
    #: steady solver: water damping of the relaxation's pseudo motion, as this multiple of the
    #: drag's sensitivity to velocity (see solvers.relaxation.FireIntegrator.reset; numerical,
    #: the balance does not depend on it). With 100 the coarse egg-net case at 0.3 m/s
    #: converges, with 0 its streaming egg net flutters; 1000 overdamps (creeps)
    relax_drag_velocity_scale: float = Field(100.0, ge=0, le=1e5)
    #: steady (Newton) solver, docs/physics.md §13.7: stop when every free node's residual
    #: force is below residual_rtol × its own load scale (weight + buoyancy + drag) and the
    #: largest node displacement of the last step below displacement_tol_m; ``absolute``: the
    #: largest residual below residual_tol_N instead of the relative test
    stop: Literal["relative", "absolute"] = "relative"
    residual_rtol: float = Field(1e-6, gt=0, lt=1)
    displacement_tol_m: float = Field(1e-6, gt=0, lt=1)
    max_newton_steps: int = Field(2000, ge=1, le=1_000_000)
    #: pseudo-transient continuation (backward Euler on the physical masses and the water's
    #: drag damping, one Newton step per pseudo step; Kelley & Keyes 1998): first step, growth
    #: after a step that lowered the residual, largest step [s]
    pseudo_dt_initial_s: float = Field(0.05, gt=0, lt=1e6)
    pseudo_dt_growth: float = Field(1.6, gt=1, le=10)
    pseudo_dt_max_s: float = Field(1000.0, gt=0, le=1e9)
    #: steady (Newton): balances solved again with the shielding factors of the previous
    #: balanced shape (the first uses the initial shape's)
    shielding_refreshes: int = Field(3, ge=0, le=100)
    #: steady (Newton), nets in contact: a step rejected for a rise on a few contact nodes
    #: is solved again once with the pairs it drove into the penalty layer on their law's
    #: secant over the trial, before Δτ is halved (docs/physics.md §13.7)
    contact_secant: bool = False
    #: slack-spring regularisation: compressed netting/rope keeps this fraction of its axial
    #: stiffness (0 = pure tension-only); 1e-5 moves the 002 volume ratios by < 0.1 pp
    slack_stiffness_fraction: float = Field(1e-5, ge=0, le=1)
    #: every initial position multiplied by (1 + this × a seeded standard normal): a check
    #: that an answer does not hang on the last bits of its input (as on another CPU);
    #: 1e-9 in docs/validation.md's round-off study
    initial_perturbation: float = Field(0.0, ge=0, le=1e-3)
    perturbation_seed: int = Field(0, ge=0, le=2**32 - 1)
    @field_validator("check_interval")
    @classmethod
    def _interval_within_iterations(cls, v, info):
        """The relaxation runs whole check intervals: one longer than max_iterations would
        run past the limit it reports."""
        top = info.data.get("max_iterations")
        if info.data.get("kind") == "relaxation" and top is not None and v > top:
            raise ValueError(f"must be at most solver.max_iterations = {top} for the "
                             "relaxation (it checks convergence every check_interval "
                             "iterations)")
        return v

    #: stop when speeds or displacements exceed these (divergence guard)
    max_speed_m_s: float = Field(50.0, gt=0)
    threads: int | None = Field(None, ge=1, le=256)


class Output(Strict):
    #: intermediate VTK snapshots (plus initial, final), spread over the whole run
    snapshots: int = Field(5, ge=0, le=100000)
    progress_interval_s: float = Field(5.0, gt=0)  # wall seconds between progress lines
    render: bool = False
    #: steady runs: also the statistics (max, mean) of the line tensions over the relaxation's
    #: iterations (a path of the numerical method, not of time: off by default)
    steady_statistics: bool = False


class Limits(Strict):
    """Sane bounds checked before anything is allocated (estimates from the scene's keys);
    raise one to run a larger case on purpose (``--set limits.max_nodes=...``)."""

    max_nodes: int = Field(2_000_000, ge=1)
    max_memory_GB: float = Field(16.0, gt=0)  # estimated host memory of the model and system
    max_steps: float = Field(1e9, gt=0)  # time steps (transient) or iterations (steady)
    max_output_GB: float = Field(5.0, gt=0)  # estimated size of the snapshots
