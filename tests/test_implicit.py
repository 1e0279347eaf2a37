"""The implicit transient (generalized-α, :mod:`taichi_cage.solvers.implicit`): its energy on
an undamped pendulum, agreement with RK4, its parameters and its scene keys.

The pendulum is a 1 kg bob on a linear spring from a fixed pivot, in air (no water loads):
a slow swing (T = 2π sqrt(L/g) ≈ 2 s) and a stiff axial mode (here 0.1 s or 8 ms). Its
energy (kinetic + gravity + spring) is conserved by the physics, so what the scheme does to
it is numerical: none lost at ρ∞ = 1, the stiff mode removed at ρ∞ < 1 while the swing keeps
its amplitude (Chung & Hulbert 1993: second order, dissipation at high frequency only).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from sim_helpers import G, simulation

from taichi_cage.builders.model import ModelBuilder
from taichi_cage.components import Component
from taichi_cage.scene import SceneError, scene_from_dict
from taichi_cage.scene.run_schema import ImplicitOptions
from taichi_cage.solvers import RK4, ImplicitSolver, Monitor, implicit
from taichi_cage.solvers.base import Diverged
from taichi_cage.solvers.implicit import alpha_parameters

PIVOT_Z = 10.0  # well above the water: no buoyancy, drag or added mass
LENGTH = 1.0
MASS = 1.0


def pendulum(axial_period_s: float, angle_deg: float = 20.0, stretch: float = 0.0):
    """A bob on a linear spring (compression too) of length ``LENGTH`` whose axial mode has
    ``axial_period_s``, released at ``angle_deg`` from the vertical, stretched by
    ``stretch`` of its length beyond the static sag."""
    k = MASS * (2 * math.pi / axial_period_s) ** 2
    b = ModelBuilder(1025.0, 1.0)
    pivot = b.add_nodes([[0.0, 0.0, PIVOT_Z]], Component.ROPE, fixed=True)
    th = math.radians(angle_deg)
    r = LENGTH + MASS * G / k + stretch * LENGTH
    bob = b.add_nodes([[r * math.sin(th), 0.0, PIVOT_Z - r * math.cos(th)]], Component.ROPE)
    b.add_point_mass(bob, MASS, 0.0, added_mass_coefficient=0.0)
    b.add_springs(pivot, bob, component=Component.ROPE, axial_stiffness_N=k * LENGTH,
                  tension_only=False, rest_length_m=LENGTH)
    return b.finish(), k


def energy(x, v, k):
    """Kinetic + gravity + spring energy of the bob [J]."""
    d = x[1] - x[0]
    stretch = np.linalg.norm(d) - LENGTH
    return 0.5 * MASS * v[1] @ v[1] + MASS * G * x[1, 2] + 0.5 * k * stretch ** 2


def scene(kind, dt, t_end, **solver):
    return scene_from_dict({"solver": {"kind": kind, "dt_s": dt, "t_end_s": t_end,
                                       "ramp_s": 0.0, "check_interval": 1,
                                       "shielding_interval": 10_000_000, **solver},
                            "hydrodynamics": {"shielding": "none"}})


def tracked(sim, solver, sc, record):
    """Run from the model's initial state; (result, rows of ``record(time, x, v)`` at every
    sample)."""
    sim.set_state(sim.model.position_m)
    rows = []

    class _Track(Monitor):
        def sample(self, step, time_s, residual, ke):
            row = super().sample(step, time_s, residual, ke)
            rows.append(record(time_s, self.system.positions(), self.system.velocities()))
            return row

    res = solver(sc.solver).run(sim, _Track(sim, sc, quiet=True))
    return res, np.array(rows)


def run(sim, solver, sc):
    """The bob's (time, x, z, energy) at every sample."""
    return tracked(sim, solver, sc, lambda t, x, v: (t, x[1, 0], x[1, 2],
                                                     energy(x, v, k_of[id(sim)])))


k_of: dict = {}


@pytest.fixture(scope="module")
def stiff_pendulum():
    """Axial period 8 ms: 1/250 of the swing's; at Δt = 20 ms, ω Δt ≈ 16 for that mode."""
    model, k = pendulum(0.008, stretch=2e-3)
    sim = simulation(model)
    k_of[id(sim)] = k
    return sim, k


def test_alpha_parameters():
    """Chung & Hulbert 1993 eqs. 17, 25: ρ∞ = 1 is the trapezoidal rule (α_m = α_f = ½,
    γ = ½, β = ¼); ρ∞ = 0 gives α_m = −1, α_f = 0, γ = 3/2, β = 1; γ − ½ = α_f − α_m."""
    assert alpha_parameters(1.0) == pytest.approx((0.5, 0.5, 0.5, 0.25))
    assert alpha_parameters(0.0) == pytest.approx((-1.0, 0.0, 1.5, 1.0))
    am, af, gamma, beta = alpha_parameters(0.8)
    assert am == pytest.approx(0.6 / 1.8) and af == pytest.approx(0.8 / 1.8)
    assert gamma - 0.5 == pytest.approx(af - am)
    assert beta == pytest.approx(0.25 * (gamma + 0.5) ** 2)


def test_energy_conserved_without_dissipation():
    """ρ∞ = 1 at Δt = 20 ms on a pendulum whose axial mode (period 50 ms, ω Δt ≈ 2.5) is
    excited and unresolved: the undamped pendulum's energy stays within a bounded
    oscillation of 10 % of the axial mode's energy, with no drift (1 %) over 4 s (200 steps).
    (The trapezoidal rule conserves a linear system's energy exactly; the swing's geometric
    nonlinearity leaves the bounded oscillation. At ω Δt ≈ 16 it no longer bounds the
    energy of this nonlinear system: there ρ∞ < 1 is what keeps a run stable.)"""
    model, k = pendulum(0.05, stretch=5e-3)
    sim = simulation(model)
    k_of[id(sim)] = k
    res, rows = run(sim, ImplicitSolver, scene("implicit", 0.02, 4.0, spectral_radius=1.0,
                                                 step_rtol=1e-9))
    e = rows[:, 3]
    axial = 0.5 * k * (5e-3 * LENGTH) ** 2
    assert np.ptp(e) < 0.1 * axial, (np.ptp(e), axial)
    assert abs(e[-20:].mean() - e[:20].mean()) < 0.01 * axial


def test_dissipation_only_at_high_frequency(stiff_pendulum):
    """ρ∞ = 0.5 at Δt = 20 ms: the stiff mode's energy is gone within 1 s (its amplitude ×
    ρ∞ a step), while the swing (ω Δt ≈ 0.06) keeps its amplitude to 0.5 % over two periods
    and its period to 0.5 % of the RK4 reference."""
    sim, k = stiff_pendulum
    res, rows = run(sim, ImplicitSolver, scene("implicit", 0.02, 4.0, spectral_radius=0.5,
                                                 step_rtol=1e-9))
    t, x, e = rows[:, 0], rows[:, 1], rows[:, 3]
    axial = 0.5 * k * (2e-3 * LENGTH) ** 2
    swing = e[t > 1.0]
    assert e[0] - swing.mean() == pytest.approx(axial, rel=0.02)  # what was lost: the stiff mode
    assert np.ptp(swing) < 0.005 * (e[0] - MASS * G * (PIVOT_Z - LENGTH))
    amp = [np.abs(x[(t >= a) & (t < a + 2.0)]).max() for a in (0.0, 2.0)]
    assert amp[1] == pytest.approx(amp[0], rel=0.005)


def test_agrees_with_rk4():
    """The swing of a soft pendulum (axial period 0.1 s, unstretched): implicit at Δt = 10 ms,
    ρ∞ = 0.8 against RK4 at 0.5 ms: bob positions within 1 mm over 3 s."""
    model, k = pendulum(0.1)
    sim = simulation(model)
    k_of[id(sim)] = k
    _, ref = run(sim, RK4, scene("rk4", 5e-4, 3.0, check_interval=20))
    res, imp = run(sim, ImplicitSolver, scene("implicit", 0.01, 3.0, spectral_radius=0.8,
                                                step_rtol=1e-6))
    assert res.converged and res.extra["dt_s"] == 0.01
    assert imp[:, 0] == pytest.approx(ref[:, 0])
    err = np.hypot(imp[:, 1] - ref[:, 1], imp[:, 2] - ref[:, 2]).max()
    assert err < 1e-3, err


def test_a_step_matrix_without_diagonal_pivots_falls_back_then_cuts(monkeypatch):
    """Where the symmetric-mode LU meets a zero pivot (an iterate at which the tangent is
    indefinite beyond the inertia term), the step matrix is factorised with partial pivoting
    and the run goes on unchanged; where even that fails the step is cut, and at the last cut
    the run stops with a one-line reason instead of a traceback."""
    model, k = pendulum(0.1)
    sim = simulation(model)
    k_of[id(sim)] = k
    sc = scene("implicit", 0.01, 0.5, spectral_radius=0.8, step_rtol=1e-8)
    _, plain = run(sim, ImplicitSolver, sc)

    def zero_pivot(a):
        raise RuntimeError("Factor is exactly singular")

    monkeypatch.setattr(implicit, "factorise", zero_pivot)
    res, pivoted = run(sim, ImplicitSolver, sc)
    assert res.converged and res.extra["singular_matrices"] == 0
    assert np.abs(pivoted[:, 1:3] - plain[:, 1:3]).max() < 1e-6 * LENGTH
    monkeypatch.setattr(implicit.spla, "splu", zero_pivot)
    with pytest.raises(Diverged, match=r"t = 0 s .*cut to .*its step matrix was singular"):
        run(sim, ImplicitSolver, sc)


def test_implicit_scene_keys():
    """solver.spectral_radius in [0, 1]; no dt_s: 1/100 of the wave period; the explicit
    stability limit does not apply."""
    with pytest.raises(SceneError, match="solver.spectral_radius"):
        scene_from_dict({"solver": {"kind": "implicit", "spectral_radius": 1.5}})
    with pytest.raises(SceneError, match="solver.step_rtol"):
        scene_from_dict({"solver": {"kind": "implicit", "step_rtol": 0}})
    sc = scene_from_dict({"solver": {"kind": "implicit"}, "water": {"depth_m": 50.0},
                          "waves": {"kind": "regular", "height_m": 1.0, "period_s": 8.0}})
    assert sc.solver.dt_s == pytest.approx(0.08)
    assert scene_from_dict({"solver": {"kind": "implicit", "dt_s": 0.5}}).solver.dt_s == 0.5


# ------------------------------------------------------------------ an undamped chain
#: a vertical chain hanging from a fixed pivot in air: five 1 kg masses on linear springs
#: (compression too) whose stiffnesses spread its axial modes from ω Δt ≈ 0.19 to ≈ 5.3 at
#: Δt = 20 ms. Moving only along the vertical, the chain is a linear system with a
#: constant load (gravity): M ü + K u = 0 about its static sag, an exact test of the scheme's
#: spectral properties.
CHAIN_K = np.array([4.0e4, 2.0e4, 1.0e4, 2.0e3, 1.0e2])  # N/m, top spring first
CHAIN_LINK = 1.0
CHAIN_DT = 0.02


def chain(u0: np.ndarray):
    """The chain with each mass displaced by ``u0`` (m, upward) from its static sag, and its
    stiffness matrix for vertical motion (the mass matrix is MASS × I)."""
    n = len(CHAIN_K)
    b = ModelBuilder(1025.0, 1.0)
    below = MASS * G * np.arange(n, 0, -1)  # weight each spring carries
    z = PIVOT_Z - np.cumsum(CHAIN_LINK + below / CHAIN_K) + u0
    pivot = b.add_nodes([[0.0, 0.0, PIVOT_Z]], Component.ROPE, fixed=True)
    masses = b.add_nodes([[0.0, 0.0, zi] for zi in z], Component.ROPE)
    b.add_point_mass(masses, MASS, 0.0, added_mass_coefficient=0.0)
    b.add_springs(np.append(pivot, masses[:-1]), masses, component=Component.ROPE,
                  axial_stiffness_N=CHAIN_K * CHAIN_LINK, tension_only=False,
                  rest_length_m=CHAIN_LINK)
    stiff = np.diag(CHAIN_K + np.append(CHAIN_K[1:], 0.0))
    stiff -= np.diag(CHAIN_K[1:], 1) + np.diag(CHAIN_K[1:], -1)
    return b.finish(), stiff


def chain_energy(x, v):
    """Kinetic + gravity + spring energy of the chain [J] (node 0 the pivot)."""
    stretch = np.abs(np.diff(x[:, 2])) - CHAIN_LINK
    return (0.5 * MASS * (v[1:] ** 2).sum() + MASS * G * x[1:, 2].sum()
            + 0.5 * (CHAIN_K * stretch ** 2).sum())


def run_chain(model, rho_inf, t_end):
    sc = scene("implicit", CHAIN_DT, t_end, spectral_radius=rho_inf, step_rtol=1e-10)
    res, rows = tracked(simulation(model), ImplicitSolver, sc,
                        lambda t, x, v: (t, chain_energy(x, v), *x[1:, 2]))
    assert res.converged and not res.extra.get("step_cuts"), res.message
    return rows


def amplification_radius(omega_dt: float, rho_inf: float) -> float:
    """Spectral radius of generalized-α's amplification matrix for ü + ω² u = 0, built from
    the scheme's defining equations (Chung & Hulbert 1993 eqs. 1-3) — independently of the
    solver's Newton form: (1−α_m) a₁ + α_m a₀ + ω² ((1−α_f) u₁ + α_f u₀) = 0,
    u₁ = u₀ + Δt v₀ + Δt² ((½−β) a₀ + β a₁), v₁ = v₀ + Δt ((1−γ) a₀ + γ a₁), with Δt = 1."""
    am = (2 * rho_inf - 1) / (rho_inf + 1)  # eq. 25, not the solver's function
    af = rho_inf / (rho_inf + 1)
    gamma = 0.5 - am + af
    beta = 0.25 * (1 - am + af) ** 2
    w2 = omega_dt ** 2
    # unknowns (u₁, v₁, a₁) from (u₀, v₀, a₀): L · new = R · old
    lhs = np.array([[w2 * (1 - af), 0.0, 1 - am], [1.0, 0.0, -beta], [0.0, 1.0, -gamma]])
    rhs = np.array([[-w2 * af, 0.0, -am], [1.0, 1.0, 0.5 - beta], [0.0, 1.0, 1 - gamma]])
    return float(np.abs(np.linalg.eigvals(np.linalg.solve(lhs, rhs))).max())


def chain_modes():
    """(ω, mode shapes as columns) of the chain's vertical vibration."""
    _, stiff = chain(np.zeros(len(CHAIN_K)))
    w2, shapes = np.linalg.eigh(stiff / MASS)
    return np.sqrt(w2), shapes


def test_chain_energy_conserved_at_rho_one():
    """ρ∞ = 1 (the trapezoidal rule) conserves a linear system's energy exactly, whatever
    ω Δt: the chain released with every mode excited (seeded random displacements of 2 mm,
    modes up to ω Δt ≈ 5.3) keeps its energy over 300 steps to 1e-6 of the vibration's."""
    u0 = 2e-3 * np.random.default_rng(5).standard_normal(len(CHAIN_K))
    model, stiff = chain(u0)
    rows = run_chain(model, 1.0, 300 * CHAIN_DT)
    vibration = 0.5 * u0 @ stiff @ u0
    assert np.ptp(rows[:, 1]) < 1e-6 * vibration, (np.ptp(rows[:, 1]), vibration)


@pytest.mark.parametrize("rho_inf", [0.5, 0.8])
def test_chain_modes_lose_energy_as_rho_sets(rho_inf):
    """Each of the chain's extreme modes, released alone, loses energy as the scheme's
    amplification matrix at its ω Δt says (spectral radius r): the highest mode (ω Δt ≈ 5.3)
    at the rate r² a step (the slope of log E over 40 steps within 3 %; the matrix is not
    normal, so E oscillates about r^(2n) by a bounded factor), the lowest (ω Δt ≈ 0.19)
    loses 1 − r^(2n) over 200 steps within a factor 1.5 (averaged over its last period) —
    under 1 %, where a first-order scheme (backward Euler) would have taken 99.9 %."""
    omega, shapes = chain_modes()
    rest = chain(np.zeros(len(CHAIN_K)))[0].position_m
    for mode in (0, len(omega) - 1):
        u0 = 2e-3 * shapes[:, mode] / np.abs(shapes[:, mode]).max()
        model, stiff = chain(u0)
        radius = amplification_radius(omega[mode] * CHAIN_DT, rho_inf)
        rows = run_chain(model, rho_inf, (40 if mode else 200) * CHAIN_DT)
        # the vibration's energy: the total less the static sag's (exact: a linear system)
        e = rows[:, 1] - chain_energy(rest, np.zeros_like(rest))
        start = 0.5 * u0 @ stiff @ u0
        assert e[0] == pytest.approx(start, rel=1e-6)
        steps = np.rint(rows[:, 0] / CHAIN_DT)
        if mode:
            slope = np.polyfit(steps, np.log(e), 1)[0]
            assert slope == pytest.approx(2 * math.log(radius), rel=0.03)
        else:
            period = int(round(2 * math.pi / (omega[mode] * CHAIN_DT)))
            loss = 1.0 - e[-period:].mean() / start
            expected = 1.0 - radius ** (2 * steps[-1])
            assert 0.5 * expected < loss < 1.5 * expected, (loss, expected)
            assert loss < 0.01


# ------------------------------------------------------------------ the 001 1:20 cage
def test_netted_cage_in_waves_agrees_with_the_explicit_run(monkeypatch):
    """The 001 1:20 cage in its Fig. 8 wave (H 0.25 m, T 1.6 s), the first 0.5 s (current and
    waves ramped over 0.25 s): implicit at Δt = 5 ms (120 explicit limits) against symplectic
    Euler at 4e-5 s.

    Resolved by both steps, so asserted against each other: the largest upstream anchor
    tension and collar pitch within 3 %, and the collar's heave and pitch histories after the
    ramp within 1 % of their largest value (docs/solvers.md's "within 1 %"; α_m and α_f swapped
    put them 2 % apart, the inertia term dropped 7 %).

    Not resolved: the netting's largest tension. Its twines' axial modes (periods ~1e-3 s)
    ring in the explicit run, switched on and off by twines within 1e-7 of zero strain, so its
    largest twine tension at an instant follows the last bits of the arithmetic (0.078-0.145 N
    from starts perturbed by 1e-9, and another CPU's code gave another value in that range);
    the 5 ms step does not carry them (ρ∞ = 0 damps them out in a step) and its largest
    tension, 0.056 N, is a function of the inputs (the same to 0.4 % from a perturbed start).
    So the implicit one is bounded by the explicit's, whatever its round-off (with ρ∞ = 0.8
    the modes rang from step to step and the net reached 50-140 N), and checked for the same
    value from a start perturbed by 1e-9 (as another CPU's round-off would)."""
    import taichi_cage.run as run_module
    from taichi_cage.scene import load_scene

    root = Path(__file__).resolve().parents[1]
    sets = ["waves.height_m=0.25", "waves.period_s=1.6", "solver.t_end_s=0.5",
            "solver.ramp_s=0.25", "solver.check_interval=1", "output.snapshots=0",
            "output.render=false"]
    implicit_sets = ["solver.kind=implicit", "solver.dt_s=5e-3"]
    build = run_module.build_structure

    def run(extra, seed=None):
        def perturbed(scene):
            model = build(scene)
            if seed is not None:
                x = model.position_m
                x *= 1.0 + 1e-9 * np.random.default_rng(seed).standard_normal(x.shape)
            return model

        monkeypatch.setattr(run_module, "build_structure", perturbed)
        scene = load_scene(root / "scenes" / "gravity_cage_1to20_waves.yaml", sets + extra)
        return run_module.simulate(scene, None, quiet=True, threads=1)

    ex, im, im_perturbed = run([]), run(implicit_sets), run(implicit_sets, seed=1)
    for out in (ex, im, im_perturbed):
        assert out.failure is None, out.failure
    assert not im.summary["solver_step_cuts"], im.summary["message"]

    def peaks(s):
        st = s["statistics"]
        anchor = max(st[f"anchor_tension_up_{side}_N"]["max"] for side in ("left", "right"))
        return anchor, st["collar_pitch_deg"]["max"]

    (a_ex, p_ex), (a_im, p_im) = peaks(ex.summary), peaks(im.summary)
    assert a_im == pytest.approx(a_ex, rel=0.03)
    assert p_im == pytest.approx(p_ex, rel=0.03)

    def history(out, column):
        return (np.array([r["time_s"] for r in out.rows]),
                np.array([r[column] for r in out.rows]))

    for column in ("collar_heave_m", "collar_pitch_deg"):
        t_ex, y_ex = history(ex, column)
        t_im, y_im = history(im, column)
        after = t_im >= 0.25
        gap = np.abs(y_im[after] - np.interp(t_im[after], t_ex, y_ex)).max()
        assert gap < 0.01 * np.abs(y_ex[t_ex >= 0.25]).max(), (column, gap)

    def netting(out):
        return out.tensions[out.model.spring_component == int(Component.CAGE_NET)]

    net_ex, net_im = netting(ex), netting(im)
    # the explicit's largest is at least its quasi-static upper decile (0.048 N) whatever
    # its ringing, the implicit's 0.056 N: the bound holds for any round-off
    assert net_im.max() < 2.0 * net_ex.max(), (net_im.max(), net_ex.max())
    assert netting(im_perturbed).max() == pytest.approx(net_im.max(), rel=0.05)


# ------------------------------------------------------------------ landing on the seabed
#: a 5 m line of six nodes (20 kg/m, Ø 0.1 m) released horizontally 0.3 m above a seabed
#: 10 m down (MoorDyn's penalty, docs/physics.md §10: k 3e6 Pa/m, c 3e5 Pa·s/m)
BED = {"depth_m": 10.0, "stiffness_Pa_m": 3.0e6, "damping_Pa_s_m": 3.0e5}
LINE_MU, LINE_D, LINE_DROP = 20.0, 0.1, 0.3


def falling_line():
    b = ModelBuilder(1025.0, 1.0)
    nodes = b.add_nodes([[k, 0.0, -BED["depth_m"] + LINE_DROP] for k in range(6)],
                        Component.MOORING)
    b.add_springs(nodes[:-1], nodes[1:], component=Component.MOORING, axial_stiffness_N=1e7,
                  tension_only=True, linear_mass_kg_m=LINE_MU,
                  linear_volume_m3_m=math.pi * LINE_D ** 2 / 4, drag_width_m=LINE_D)
    return b.finish()


def test_a_line_dropped_on_the_seabed_lands_as_rk4_says_and_rests_on_its_penalty():
    """The implicit scheme through a landing: the seabed's penalty per node (k × area
    3e5 N/m on ~30 kg with added mass, a period of 0.06 s) is stiffer than the step. At
    Δt = 0.01 s the line reaches the bed within a step of when RK4 at 2e-4 s does; at 0.01
    and at 0.05 s it comes to rest with every node pressed in by its submerged weight over
    k × its contact area (the penalty's statics) within 1 %. It guards the scheme's forces
    through the landing (with the loads taken at the step's first velocity instead of v_α
    the nodes sink in 15 % too little), not the seabed's terms in the step matrix: on this small
    line the Krylov correction converges whatever they are (the 000 lines needed them,
    physics §13.8)."""
    w_sub = (LINE_MU - 1025.0 * math.pi * LINE_D ** 2 / 4) * G  # N per metre
    resting = w_sub / (BED["stiffness_Pa_m"] * LINE_D)  # the same at every node

    def landing(kind, dt, **solver):
        sim = simulation(falling_line(), seabed=BED)
        sc = scene(kind, dt, 2.0, **solver)
        res, rows = tracked(sim, RK4 if kind == "rk4" else ImplicitSolver, sc,
                            lambda t, x, v: (t, x[:, 2].min() + BED["depth_m"],
                                             *(x[:, 2] + BED["depth_m"]),
                                             np.abs(v).max()))
        assert res.converged, res.message
        touch = rows[np.argmax(rows[:, 1] <= 0.0), 0]
        return touch, rows[-1]

    touch_rk4, _ = landing("rk4", 2e-4, check_interval=50)
    for dt in (0.01, 0.05):
        touch, last = landing("implicit", dt)
        if dt == 0.01:
            assert abs(touch - touch_rk4) <= dt + 1e-9, (touch, touch_rk4)
        assert np.allclose(-last[2:-1], resting, rtol=0.01), (last[2:-1], resting)
        assert last[-1] < 1e-3  # at rest: m/s


def test_the_step_matrix_is_corrected_for_springs_that_changed_branch():
    """S's factors, corrected for the tension-only springs whose branch at the present iterate
    differs from S's (taut now but slack in S: + (1 − α_f)(1 − s) EA/l e eᵀ; slack now but
    taut in S: the same subtracted), solve that corrected matrix, to 1e-9 of ‖r‖ (round-off
    of the factorisations ~1e-12); with no spring changed they are S's own. On the jiggled
    net panel, S factorised at one state and the iterate moved by a random step that pulls
    some slack bars taut and lets some taut ones go slack; ρ∞ = 0.5 so that (1 − α_f) ≠ 1."""
    import scipy.sparse as sps
    from sim_helpers import net_in_current

    from taichi_cage.physics.forces.springs import spring_geometry
    from taichi_cage.physics.tangent import Tangent
    from taichi_cage.solvers.linear import factorise

    sim, x = net_in_current()
    m = sim.model
    solver = ImplicitSolver(ImplicitOptions())
    solver.sim, solver.tangent, solver.hold_taut = sim, Tangent(sim), False
    solver.am, solver.af, solver.gamma, solver.beta = alpha_parameters(0.5)
    solver.branch_corrections = 0
    sim.set_state(x)
    _, solver.lu_slack, solver.soft = implicit.held_taut_stiffness(  # S's branches at x
        sim, x, np.zeros_like(x), 0.01, False)
    base = solver.tangent.step_matrix(np.full(solver.tangent.n_dof, 1e3))
    solver.lu = factorise(base)
    r = np.random.default_rng(6).normal(size=solver.tangent.n_dof)
    assert np.array_equal(solver._branch_corrected()(r), solver.lu.solve(r))  # none changed
    moved = x + np.where(m.fixed[:, None], 0.0,
                         np.random.default_rng(5).normal(0.0, 0.02, x.shape))
    sim.set_state(moved)
    solve = solver._branch_corrected()
    before, _ = spring_geometry(m, x)
    strain, e = spring_geometry(m, moved)
    gained = (m.tension_only != 0) & (before < 0.0) & (strain >= 0.0)
    lost = (m.tension_only != 0) & (before >= 0.0) & (strain < 0.0)
    assert gained.any() and lost.any() and gained.sum() + lost.sum() <= implicit.LOW_RANK_SPRINGS
    k = ((1.0 - solver.af) * (1.0 - sim.slack) * m.axial_stiffness_N / m.rest_length_m
         * np.where(gained, 1.0, np.where(lost, -1.0, 0.0)))
    blocks = k[:, None, None] * e[:, :, None] * e[:, None, :]
    extra = solver.tangent._assemble(blocks, None, None, np.zeros(solver.tangent.n_dof))
    assert sps.linalg.norm(extra) > 0.1 * sps.linalg.norm(base)  # a change that matters
    y = solve(r)
    assert np.linalg.norm((base + extra) @ y - r) < 1e-9 * np.linalg.norm(r)
