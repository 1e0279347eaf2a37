"""Motion of single elements against closed-form results: point bodies in free fall (RK4
exact, symplectic Euler first order in dt), no added mass above the surface, a sphere's
terminal sinking speed, a floating tube's hydrostatic draft and heave period, and a line's
internal damping decaying an oscillation at its rate.

Kernels compile per system (about 0.3 s a kernel), so each test builds as few systems
as it can and reuses them with ``set_state``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import RHO, G, simulation
from steady_helpers import relax

from taichi_cage.builders.model import ModelBuilder
from taichi_cage.builders.primitives import point_body
from taichi_cage.components import Component
from taichi_cage.solvers import RK4, Monitor, SymplecticEuler
from taichi_cage.solvers.explicit import SymplecticEulerIntegrator


def solve(solver, system, scene):
    result = solver(scene.solver).run(system, Monitor(system, scene, quiet=True))
    return result


def transient_scene(make_scene, kind, dt, t_end):
    return make_scene(solver={"kind": kind, "dt_s": dt, "t_end_s": t_end, "ramp_s": 0.0,
                              "check_interval": 100_000, "shielding_interval": 10_000_000},
                      hydrodynamics={"shielding": "none"})


# ----------------------------------------------------------------------------- point bodies
@pytest.fixture(scope="module")
def body_in_air():
    """2 kg point body 8 m above the water, with a displaced volume (so buoyancy would show,
    10 N against a 19.6 N weight, if it acted above the surface) but no added mass."""
    model = point_body([0.0, 0.0, 8.0], mass_kg=2.0, volume_m3=1e-3, cda_m2=0.01,
                       added_mass_coefficient=0.0)
    return simulation(model)


def test_free_fall_rk4_exact(body_in_air, make_scene):
    """Above the surface only the weight acts: z = z0 - ½ g t², w = -g t. RK4 integrates a
    constant acceleration exactly, so only round-off remains."""
    s = body_in_air
    s.set_state(s.model.position_m)
    res = solve(RK4, s, transient_scene(make_scene, "rk4", 0.01, 1.2))
    t = res.sim_time_s
    assert res.steps == 120 and t == pytest.approx(1.2, rel=1e-12)
    drop = s.model.position_m[0, 2] - s.positions()[0, 2]
    assert abs(drop - 0.5 * G * t * t) / (0.5 * G * t * t) < 1e-9
    assert abs(s.velocities()[0, 2] + G * t) / (G * t) < 1e-9
    assert np.all(s.positions()[0, :2] == 0.0) and np.all(s.positions()[:, 2] > 0)


def test_free_fall_symplectic_euler_first_order(body_in_air, make_scene):
    """Symplectic Euler (v += a dt, then x += v dt) on a constant acceleration gives
    x_N = x0 - g dt² N (N + 1) / 2 = x0 - ½ g T² - ½ g T dt: the error is ½ g T dt, exactly
    first order in dt."""
    s = body_in_air
    errors = []
    dts = (0.02, 0.01, 0.005)
    for dt in dts:
        s.set_state(s.model.position_m)
        res = solve(SymplecticEuler, s, transient_scene(make_scene, "symplectic_euler", dt,
                                                          1.2))
        n, t = res.steps, res.sim_time_s
        drop = s.model.position_m[0, 2] - s.positions()[0, 2]
        assert drop == pytest.approx(G * dt * dt * n * (n + 1) / 2, rel=1e-12)
        errors.append(drop - 0.5 * G * t * t)
        assert errors[-1] == pytest.approx(0.5 * G * t * dt, rel=1e-9)
    ratios = [errors[i] / errors[i + 1] for i in range(len(dts) - 1)]
    assert ratios == pytest.approx([2.0, 2.0], rel=1e-9)


def test_no_added_mass_above_the_surface(make_scene):
    """Above the still-water surface a body gets its weight in air only (docs/physics.md §4.1,
    000 eq. 12); its added mass is "hydrodynamic added mass when submerged" (Model field
    docs), so a body with a displaced volume still falls at g in air."""
    model = point_body([0.0, 0.0, 8.0], mass_kg=1.0, volume_m3=1e-3,
                       added_mass_coefficient=0.5)
    s = simulation(model)
    dt = 0.01
    res = solve(SymplecticEuler, s, transient_scene(make_scene, "symplectic_euler", dt, 0.5))
    n = res.steps
    drop = model.position_m[0, 2] - s.positions()[0, 2]
    assert drop == pytest.approx(G * dt * dt * n * (n + 1) / 2, rel=1e-9)


def test_terminal_sinking_velocity(make_scene):
    """A steel sphere (Ø20 mm, C_d = 0.47) released from rest in still water:
    (m + m_a) dw/dt = (m - ρV) g - ½ ρ C_d A w², so w(t) = w_T tanh(t / τ) with
    w_T = sqrt(2 (m - ρV) g / (ρ C_d A)) and τ = (m + m_a) w_T / ((m - ρV) g),
    m_a = 0.5 ρ V (sphere). Checked early in the transient (inertia incl. added mass) and at
    the terminal speed (within 0.5 %)."""
    d, rho_s, cd = 0.02, 7850.0, 0.47
    vol = math.pi * d**3 / 6
    mass = rho_s * vol
    area = math.pi * d * d / 4
    model = point_body([0.0, 0.0, -1.0], mass, vol, cda_m2=cd * area)
    s = simulation(model)
    w_t = math.sqrt(2 * (mass - RHO * vol) * G / (RHO * cd * area))
    tau = (mass + 0.5 * RHO * vol) * w_t / ((mass - RHO * vol) * G)
    t1 = 0.25
    res = solve(RK4, s, transient_scene(make_scene, "rk4", 0.005, t1))
    w1 = -s.velocities()[0, 2]
    assert w1 == pytest.approx(w_t * math.tanh(res.sim_time_s / tau), rel=1e-6)
    solve(RK4, s, transient_scene(make_scene, "rk4", 0.01, 2.25))  # continues: t = 2.5 s
    w = -s.velocities()[0, 2]
    assert 2.5 / tau > 8  # tanh(8) = 1 - 2e-7: steady to far below the tolerance
    assert abs(w - w_t) / w_t < 5e-3
    assert abs(w - w_t) / w_t < 1e-6  # what it actually reaches
    assert np.all(s.positions()[:, 2] < 0)


# ------------------------------------------------------------------------- floating tube
def test_floating_tube_rests_at_its_hydrostatic_draft(make_scene):
    """A free HDPE ring (Ø 315 mm, 28.6 mm wall, 950 kg/m³: 24.7 kg/m against 79.9 kg/m of
    displaced water), 24 nodes on a 10 m circle, released with its centre line on the still
    surface: the steady solver brings it to the height where the submerged circular segment
    carries its weight (001 eqs. 19-26), draft within 1 % of the analytic one."""
    import math as m

    from taichi_cage.builders.model import ModelBuilder
    from taichi_cage.components import Component

    d, wall, rho_pipe, radius, n = 0.315, 0.0286, 950.0, 5.0, 24
    a_wall = m.pi / 4 * (d**2 - (d - 2 * wall) ** 2)
    mu, vol = rho_pipe * a_wall, m.pi * d**2 / 4
    b = ModelBuilder(RHO, 1.0)
    th = 2 * m.pi * np.arange(n) / n
    ring = b.add_nodes(np.stack([radius * np.cos(th), radius * np.sin(th), np.zeros(n)], -1),
                       Component.UPPER_RIM)
    b.add_springs(ring, np.roll(ring, -1), component=Component.UPPER_RIM,
                  axial_stiffness_N=0.9e9 * a_wall, tension_only=False, linear_mass_kg_m=mu,
                  linear_volume_m3_m=vol, drag_width_m=d, twine_diameter_m=d)
    b.set_wetting_radius(ring, d / 2)
    model = b.finish()
    s = simulation(model)
    relax(s, make_scene, 1e-6, 200_000, 200)
    z = s.positions()[:, 2]
    # analytic: submerged fraction f(h) = μ / (ρ A) with f(h) = (acos q − q sqrt(1 − q²)) / π
    target = mu / (RHO * vol)
    lo, hi = -d / 2, d / 2
    for _ in range(100):
        h = 0.5 * (lo + hi)
        q = 2 * h / d
        f = (m.acos(q) - q * m.sqrt(1 - q * q)) / m.pi
        lo, hi = (h, hi) if f > target else (lo, h)
    draft = d / 2 - h
    assert 0.2 * d < draft < 0.5 * d  # floats high, as a hollow HDPE pipe does
    assert np.allclose(d / 2 - z, draft, rtol=0.01)


def test_floating_tube_heave_decay_period(make_scene):
    """The same free HDPE ring, relaxed to its draft, pushed 5 mm down and released
    (symplectic Euler, still water): it heaves at the period of a floating cylinder,
    T = 2π sqrt((μ + f C_a ρ A) / (ρ g B)) with f = μ / (ρ A) its submerged fraction (the
    added mass scales with it), B = 2 sqrt(r² − h²) its waterline breadth and C_a = 1
    (the builder's line added-mass coefficient), within 0.2 % (5 mm on a 0.3 m waterline:
    the breadth changes by ~0.4 % over the swing, the period by at most half that). Without
    the added mass the period would be 30 % shorter; C_a = 0.5 instead of 1 makes it 13 %
    shorter; an added mass 1 % off moves it by 0.25 %. This is what the collar's long-wave
    test cannot see: there the inertia is ~0.04 % of the response."""
    d, wall, rho_pipe, radius, n, ca = 0.315, 0.0286, 950.0, 5.0, 24, 1.0
    a_wall = math.pi / 4 * (d**2 - (d - 2 * wall) ** 2)
    mu, area = rho_pipe * a_wall, math.pi * d**2 / 4
    b = ModelBuilder(RHO, ca)
    th = 2 * math.pi * np.arange(n) / n
    ring = b.add_nodes(np.stack([radius * np.cos(th), radius * np.sin(th), np.zeros(n)], -1),
                       Component.UPPER_RIM)
    b.add_springs(ring, np.roll(ring, -1), component=Component.UPPER_RIM,
                  axial_stiffness_N=0.9e9 * a_wall, tension_only=False, linear_mass_kg_m=mu,
                  linear_volume_m3_m=area, drag_width_m=d, twine_diameter_m=d)
    b.set_wetting_radius(ring, d / 2)
    model = b.finish()
    s = simulation(model)
    relax(s, make_scene, 1e-6, 200_000, 200)
    x_eq = s.positions()
    z_eq = x_eq[:, 2].mean()
    h = z_eq  # the centre line's height above the surface
    f = mu / (RHO * area)
    breadth = 2 * math.sqrt((d / 2) ** 2 - h**2)
    period = 2 * math.pi * math.sqrt((mu + f * ca * RHO * area) / (RHO * G * breadth))
    assert 2 * math.pi * math.sqrt(mu / (RHO * G * breadth)) < 0.75 * period
    s.set_state(x_eq - np.array([0.0, 0.0, 0.005]), np.zeros_like(x_eq))
    dt = min(2e-4, 0.5 * s.stable_dt())
    every = 10
    se = SymplecticEulerIntegrator(s)
    z = []
    for _ in range(int(8 * period / (every * dt))):
        se.advance(every, dt=dt, t0=0.0, ramp_s=0.0, serial=True)
        z.append(s.positions()[:, 2].mean() - z_eq)
    z = np.array(z)
    t = (np.arange(len(z)) + 1) * every * dt
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    assert len(crossings) >= 6
    measured = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert measured == pytest.approx(period, rel=2e-3), (measured, period)


# ---------------------------------------------------------------------- internal damping
def test_line_internal_damping_decays_an_oscillation_at_its_rate():
    """A 1 kg mass in air on a taut 1 m line (EA = 1e4 N, so ω = 100 rad/s) with internal
    damping BA = 10 N·s (c = BA / l = 10 N·s/m, ζ = c / 2√(km) = 0.05): released 0.5 mm off
    its static position (the line stays taut: it hangs 0.98 mm stretched), its swing decays
    as exp(−ζ ω t) (peak ratio over 5 periods within 0.2 %, i.e. ζ within 0.13 %), at the
    damped frequency ω √(1 − ζ²). Damping lengthens the period by only 0.125 %, so the period
    is timed from interpolated zero crossings over 9 periods (to ~1e-6 s, far below the step
    of 1e-5 s) and must be within 0.02 % of the damped one: the undamped period fails."""
    k, m, ba, zeta = 1e4, 1.0, 10.0, 0.05
    b = ModelBuilder(RHO, 1.0)
    top = b.add_nodes([[0.0, 0.0, 20.0]], Component.ROPE, fixed=True)  # above the water
    stretch = m * G / k
    bob = b.add_nodes([[0.0, 0.0, 19.0 - stretch - 0.0005]], Component.ROPE)
    b.add_point_mass(bob, m, 0.0)
    b.add_springs(top, bob, component=Component.ROPE, axial_stiffness_N=k, tension_only=True,
                  rest_length_m=1.0, axial_damping_Ns=ba)
    s = simulation(b.finish())
    dt = 1e-5
    assert dt < s.stable_dt()
    se = SymplecticEulerIntegrator(s)
    z = []
    for _ in range(6000):  # 0.6 s, ~9.5 periods
        se.advance(10, dt=dt, t0=0.0, ramp_s=0.0, serial=True)
        z.append(s.positions()[1, 2] - (19.0 - stretch))
    z = np.array(z)
    t = (np.arange(len(z)) + 1) * 10 * dt
    peaks = [i for i in range(1, len(z) - 1) if z[i] < z[i - 1] and z[i] <= z[i + 1]]
    wd = 100.0 * math.sqrt(1 - zeta ** 2)
    # upward zero crossings, linearly interpolated between samples
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    assert len(crossings) >= 10
    period = (crossings[9] - crossings[0]) / 9
    assert period == pytest.approx(2 * math.pi / wd, rel=2e-4)
    assert abs(period / (2 * math.pi / 100.0) - 1) > 1e-3  # the undamped period is resolved
    ratio = z[peaks[5]] / z[peaks[0]]
    assert ratio == pytest.approx(math.exp(-zeta * 100.0 * 5 * 2 * math.pi / wd), rel=2e-3)
