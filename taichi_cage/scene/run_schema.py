"""Scene keys of a run rather than of the structure: the solver, the outputs and the sanity
limits (re-exported by :mod:`taichi_cage.scene.schema`).

``solver`` is one model per ``solver.kind`` (a union discriminated on the kind), each with
only the keys its solver reads; a key of another kind is refused with one line naming the
kind it belongs to (:func:`solver_error`). A kind set by an override (``--set solver.kind``,
a sweep's ``set``/``vary``, ``taichi_cage.with_values``) replaces the scene's solver: its keys
that the new kind does not have are left out (:func:`retarget_solver`); keys the override
itself gives are checked against the new kind.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag, field_validator

from .strict import Strict

#: the implicit solver's default time step: this fraction of the wave period (regular waves;
#: the peak period of an irregular sea), or IMPLICIT_DT_S without waves. At Δt = T/100
#: (ωΔt = 0.063) the trapezoidal member of generalized-α (ρ∞ = 1) lengthens the period by
#: (ωΔt)²/12 = 0.03 % (Hughes, The Finite Element Method, 1987, §9.3: the average
#: acceleration rule's period error); the numerical damping of ρ∞ < 1 at that step is in
#: docs/solvers.md (the implicit transient)
IMPLICIT_DT_PERIOD_FRACTION = 0.01
IMPLICIT_DT_S = 0.01
#: ``solver.dt_s: auto`` for the explicit schemes: this fraction of the scheme's stability
#: limit, Δt = α Δt_crit with the reduction for the nonlinearities that the linear bound
#: does not see, 0.8 ≤ α ≤ 0.98 (Belytschko, Liu & Moran, Nonlinear Finite Elements for
#: Continua and Structures, 2000, §6.2)
AUTO_DT_FRACTION = 0.9


class SolverOptions(Strict):
    """Keys of every solver kind."""

    #: steady: the current's equilibrium (relaxation: FIRE dynamic relaxation); rk4 and
    #: symplectic_euler: explicit transients; implicit: generalized-α transient
    kind: str
    #: slack-spring regularisation: compressed netting/rope keeps this fraction of its axial
    #: stiffness (0 = pure tension-only); 1e-5 moves the 002 volume ratios by < 0.1 pp
    slack_stiffness_fraction: float = Field(1e-5, ge=0, le=1)
    #: every initial position multiplied by (1 + this × a seeded standard normal): a check
    #: that an answer does not hang on the last bits of its input (as on another CPU);
    #: 1e-9 in docs/validation.md's round-off study
    initial_perturbation: float = Field(0.0, ge=0, le=1e-3)
    perturbation_seed: int = Field(0, ge=0, le=2**32 - 1)
    threads: int | None = Field(None, ge=1, le=256)
    #: start from another run's shape instead of from rest: its folder (its
    #: snapshots/final.vtu) or a .vtu snapshot, of the same structure (a relative path is
    #: from the working directory); the file's hash is part of the inputs a reused result
    #: must match. From rest is the physical loading path; this is continuation along one
    initial_shape: str | None = Field(None, min_length=1, max_length=4096)


class SteadyOptions(SolverOptions):
    """``kind: steady``: the current's equilibrium by Newton's method with pseudo-transient
    continuation (docs/physics.md §13.7)."""

    kind: Literal["steady"] = "steady"
    #: stop when every free node's residual force is below residual_rtol × its own load
    #: scale (weight + buoyancy + drag) and the largest node displacement of the last step
    #: below displacement_tol_m; ``absolute``: the largest residual below residual_tol_N
    #: instead of the relative test
    stop: Literal["relative", "absolute"] = "relative"
    residual_rtol: float = Field(1e-6, gt=0, lt=1)
    displacement_tol_m: float = Field(1e-6, gt=0, lt=1)
    #: the largest out-of-balance force on a free node of a balance (``stop: absolute``)
    residual_tol_N: float = Field(1.0, gt=0, lt=1e6)
    max_newton_steps: int = Field(2000, ge=1, le=1_000_000)
    #: pseudo-transient continuation (backward Euler on the physical masses and the water's
    #: drag damping, one Newton step per pseudo step; Kelley & Keyes 1998): first step, the
    #: least and the most growth after a full step that lowered the residual (in between, the
    #: residual's fall ‖F_prev‖/‖F‖: switched evolution relaxation), largest step [s]
    pseudo_dt_initial_s: float = Field(0.05, gt=0, lt=1e6)
    pseudo_dt_growth: float = Field(1.6, gt=1, le=10)
    pseudo_dt_growth_max: float = Field(10.0, gt=1, le=1e3)
    pseudo_dt_max_s: float = Field(1000.0, gt=0, le=1e9)
    #: advanced: the solve gives up when rejected steps have halved the pseudo step below
    #: this [s]
    pseudo_dt_min_s: float = Field(1e-8, gt=0, lt=1)
    #: the shielding's fixed point: balances solved again with the factors of the previous
    #: balanced shape (the first uses the initial shape's) until a refresh changes no factor
    #: by more than shielding_tol, at most shielding_refreshes times (then a warning). A
    #: factor f scales the flow at its node and the drag goes with (f U)², so 1e-4 moves no
    #: node's drag by more than 2e-4 of itself: below the 1e-3 to which the drag laws' own
    #: coefficients are quoted (Choo & Casarella's C_n to three digits). The bound is not the
    #: test: the refreshes converge linearly (Aitken's steps, solvers/fixed_point.py), where a
    #: ray grazes a net nearly parallel to the flow in some twenty refreshes of a Newton step
    #: or two each (docs/solver_history.md)
    shielding_tol: float = Field(1e-4, gt=0, lt=1)
    shielding_refreshes: int = Field(50, ge=0, le=1000)
    #: nets in contact: a step rejected for a rise on a few contact nodes is solved again
    #: once with the pairs it drove into the penalty layer on their law's secant over the
    #: trial, before Δτ is halved (docs/physics.md §13.7)
    contact_secant: bool = False

    @field_validator("pseudo_dt_growth_max")
    @classmethod
    def _growth_range(cls, v, info):
        """Switched evolution relaxation clamps the growth between the two: the largest must
        not be below the least."""
        least = info.data.get("pseudo_dt_growth")
        if least is not None and v < least:
            raise ValueError(f"must be at least solver.pseudo_dt_growth = {least:g} (the "
                             "least growth of the pseudo step)")
        return v


class RelaxationOptions(SolverOptions):
    """``kind: relaxation``: the current's equilibrium by dynamic relaxation (FIRE)."""

    kind: Literal["relaxation"] = "relaxation"
    #: stop when the largest out-of-balance force on a free node is below residual_tol_N and
    #: the volume changed by less than volume_tol (relative) over the last check interval
    residual_tol_N: float = Field(1.0, gt=0, lt=1e6)
    volume_tol: float = Field(1e-5, gt=0, lt=1)
    max_iterations: int = Field(200000, ge=10, le=100_000_000)
    #: iterations between convergence checks (and time-series rows), at most max_iterations
    check_interval: int = Field(500, ge=1, le=1_000_000)
    #: iterations between recomputations of the shielding factors from the deformed geometry
    shielding_interval: int = Field(2000, ge=1, le=10_000_000)
    #: water damping of the relaxation's pseudo motion, as this multiple of the drag's
    #: sensitivity to velocity (see solvers.relaxation.FireIntegrator.reset; numerical, the
    #: balance does not depend on it). With 100 the coarse egg-net case at 0.3 m/s converges,
    #: with 0 its streaming egg net flutters; 1000 overdamps (creeps)
    relax_drag_velocity_scale: float = Field(100.0, ge=0, le=1e5)

    @field_validator("check_interval")
    @classmethod
    def _interval_within_iterations(cls, v, info):
        """The relaxation runs whole check intervals: one longer than max_iterations would
        run past the limit it reports."""
        top = info.data.get("max_iterations")
        if top is not None and v > top:
            raise ValueError(f"must be at most solver.max_iterations = {top} for the "
                             "relaxation (it checks convergence every check_interval "
                             "iterations)")
        return v


class TransientOptions(SolverOptions):
    """Keys of the transient kinds (rk4, symplectic_euler, implicit)."""

    #: time step [s], a number > 0 and < 1, or ``auto`` (the default): for the explicit kinds
    #: 0.9 (AUTO_DT_FRACTION) of the chosen scheme's own stability limit, from the built model
    #: (checks.limits.resolved_dt); for the implicit kind its accuracy rule, 1/100 of the wave
    #: period, 0.01 s without waves (checks.limits.implicit_dt). A number above an explicit
    #: scheme's limit is refused
    dt_s: float | Literal["auto"] = "auto"
    t_end_s: float = Field(60.0, gt=0, lt=1e6)
    #: seconds over which the current ramps up (avoids an impulsive start)
    ramp_s: float = Field(5.0, ge=0, lt=1e5)
    #: start from the undeformed structure (``rest``: current and waves ramp up together) or
    #: from the steady state in the current (``steady``: solved first by the steady solver
    #: with its default keys; then only the waves ramp up over ramp_s)
    start_from: Literal["rest", "steady"] = "rest"
    #: steps between time-series rows (and divergence checks)
    check_interval: int = Field(500, ge=1, le=1_000_000)
    #: steps between recomputations of the shielding factors from the deformed geometry
    shielding_interval: int = Field(2000, ge=1, le=10_000_000)
    #: stop when speeds or displacements exceed these (divergence guard)
    max_speed_m_s: float = Field(50.0, gt=0)

    @field_validator("dt_s", mode="before")
    @classmethod
    def _seconds_or_auto(cls, v):
        """A number of seconds in (0, 1), or ``auto``: one line for anything else."""
        if v == "auto":
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError("Input should be a number of seconds or auto")
        if not v > 0:
            raise ValueError("Input should be greater than 0, or auto")
        if not v < 1.0:
            raise ValueError("Input should be less than 1, or auto")
        return float(v)


class ExplicitOptions(TransientOptions):
    """Keys of the explicit transients: their time step below the stiffest spring's
    stability limit."""


class RK4Options(ExplicitOptions):
    """``kind: rk4``: classical Runge-Kutta (002's scheme)."""

    kind: Literal["rk4"] = "rk4"


class SymplecticEulerOptions(ExplicitOptions):
    """``kind: symplectic_euler``: semi-implicit Euler."""

    kind: Literal["symplectic_euler"] = "symplectic_euler"


class ImplicitOptions(TransientOptions):
    """``kind: implicit``: generalized-α transient with Newton iterations in each step
    (docs/physics.md §13.8)."""

    kind: Literal["implicit"] = "implicit"
    #: generalized-α's spectral radius at infinite frequency ρ∞ (1: no numerical dissipation;
    #: 0, the default: the unresolved modes — twines' and lines' axial ones — annihilated in
    #: one step; docs/physics.md §13.8)
    spectral_radius: float = Field(0.0, ge=0, le=1)
    #: a step's Newton iterations stop when every free node's residual is below this fraction
    #: of its load scale (weight, buoyancy, fluid load, inertia, spring tensions)
    step_rtol: float = Field(1e-3, gt=0, lt=1)
    #: advanced: Newton iterations of a step before it is cut in two half steps
    max_step_iterations: int = Field(12, ge=1, le=1000)
    #: advanced: a step that does not converge is halved, into at most this many parts, before
    #: the run stops
    max_step_cuts: int = Field(64, ge=1, le=2**20)


#: each kind's options
OPTIONS: dict[str, type[SolverOptions]] = {
    "steady": SteadyOptions, "relaxation": RelaxationOptions, "rk4": RK4Options,
    "symplectic_euler": SymplecticEulerOptions, "implicit": ImplicitOptions}
KINDS = tuple(OPTIONS)


def _kind_of(value):
    """The union's tag: the section's ``kind`` (left out: the steady solver's)."""
    kind = value.get("kind", "steady") if isinstance(value, dict) else \
        getattr(value, "kind", None)
    return kind if isinstance(kind, str) else None


#: ``solver``: the options of its ``kind``
Solver = Annotated[Annotated[SteadyOptions, Tag("steady")]
                   | Annotated[RelaxationOptions, Tag("relaxation")]
                   | Annotated[RK4Options, Tag("rk4")]
                   | Annotated[SymplecticEulerOptions, Tag("symplectic_euler")]
                   | Annotated[ImplicitOptions, Tag("implicit")],
                   Discriminator(_kind_of)]


def kinds_with(key: str) -> list[str]:
    """The solver kinds that have the option ``key``."""
    return [k for k, model in OPTIONS.items() if key in model.model_fields]


def _kind_list(kinds) -> str:
    names = [repr(k) for k in kinds]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def solver_error(err: dict) -> str | None:
    """One line for a validation error of ``solver`` that pydantic's words would misplace: an
    unknown kind, or a key of another kind (``solver.spectral_radius: a key of solver.kind
    implicit, not relaxation``); None for the others (see :func:`untagged`)."""
    loc = tuple(err.get("loc") or ())
    if loc[:1] != ("solver",):
        return None
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        got = (err.get("input") or {}).get("kind") if isinstance(err.get("input"), dict) \
            else err.get("input")
        return f"solver.kind: Input should be {_kind_list(KINDS)} (got {got!r})"
    if err["type"] == "extra_forbidden" and len(loc) == 3 and loc[1] in OPTIONS:
        owners = kinds_with(str(loc[2]))
        if owners:
            return (f"solver.{loc[2]}: a key of solver.kind {' or '.join(owners)}, not "
                    f"{loc[1]}")
    return None


def untagged(loc: tuple) -> tuple:
    """An error's location without the union's tag (``solver.rk4.dt_s`` → ``solver.dt_s``)."""
    loc = tuple(loc)
    if len(loc) >= 2 and loc[0] == "solver" and loc[1] in OPTIONS:
        return loc[:1] + loc[2:]
    return loc


def retarget_solver(before, data: dict, given: set[str]) -> None:
    """After overrides were applied to the scene mapping ``data``: where they changed
    ``solver.kind`` from the kind of ``before`` (the scene's solver section before them),
    leave out the section's keys that the new kind does not have, except those the
    overrides ``given`` (their dotted keys) set themselves — the scene's keys were written
    for its own kind."""
    solver = data.get("solver")
    if "solver.kind" not in given or not isinstance(solver, dict):
        return
    old = before.get("kind", "steady") if isinstance(before, dict) else "steady"
    new = solver.get("kind")
    if new == old or new not in OPTIONS:
        return
    keep = OPTIONS[new].model_fields
    for key in [k for k in solver if k not in keep and f"solver.{k}" not in given]:
        del solver[key]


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
