"""Linear waves on a current (001 eqs. 1-6) and JONSWAP seas (docs/physics.md §7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichi_cage.physics.waves import (
    G,
    jonswap_sea,
    jonswap_spectrum,
    regular_wave,
    significant_height,
    solve_wavenumber,
)
from taichi_cage.solvers.explicit import RK4Integrator, SymplecticEulerIntegrator


def test_dispersion_relation_deep_shallow_and_doppler():
    w = np.array([0.3, 1.0, 2 * math.pi / 1.6, 8.0])
    for d in (0.5, 10.0, 200.0):
        for u in (0.0, 0.12, -0.08):
            k = solve_wavenumber(w, d, u)
            wr = np.sqrt(G * k * np.tanh(k * d))
            assert np.allclose(wr + k * u, w, rtol=1e-12)  # 001 eq. 1
    # deep water, still: k = ω²/g; shallow: k = ω / sqrt(g d)
    assert np.isclose(solve_wavenumber(8.0, 200.0)[0], 64 / G, rtol=1e-12)
    assert np.isclose(solve_wavenumber(0.05, 1.0)[0], 0.05 / math.sqrt(G), rtol=1e-3)
    # Doppler: a following current lengthens the wave seen at the same apparent period,
    # an opposing one shortens it
    k0, kf, ko = (solve_wavenumber(2.0, 2.0, u)[0] for u in (0.0, 0.3, -0.3))
    assert kf < k0 < ko


def test_blocked_wave_is_refused():
    with pytest.raises(ValueError, match="blocked"):
        solve_wavenumber(5.0, 50.0, -2.0)  # group speed ~1 m/s against 2 m/s


def test_regular_wave_kinematics_decay_continuity_and_surface_condition():
    d, u = 2.0, 0.12  # 1:20 tank of 001: waves on a 12 cm/s current
    sea = regular_wave(0.25, 1.6, d, current_m_s=u)
    k, wr = sea.k[0], sea.omega_r[0]
    x0 = np.array([0.0, 0.0, 0.0])
    # amplitude of the horizontal velocity decays as cosh k(z+d) / cosh kd
    t = np.linspace(0, 1.6, 801)
    for z in (-0.2, -1.0, -2.0):
        xs = np.array([0.0, 0.0, z])
        amp = np.abs(sea.velocity(np.broadcast_to(xs, (len(t), 3)), t)[:, 0]).max()
        assert np.isclose(amp, 0.125 * wr * math.cosh(k * (z + d)) / math.sinh(k * d),
                          rtol=1e-4)
    # continuity ∂u/∂x + ∂w/∂z = 0 and the linear kinematic surface condition
    # ∂η/∂t + U ∂η/∂x = w at z = 0 (finite differences)
    h = 1e-5
    p = np.array([0.37, 0.0, -0.4])
    ex, ez = np.array([h, 0, 0]), np.array([0, 0, h])
    div = ((sea.velocity(p + ex, 0.3) - sea.velocity(p - ex, 0.3))[0]
           + (sea.velocity(p + ez, 0.3) - sea.velocity(p - ez, 0.3))[2]) / (2 * h)
    assert abs(div) < 1e-7
    for tt in (0.1, 0.55, 1.2):
        deta_dt = (sea.elevation(x0, tt + h) - sea.elevation(x0, tt - h)) / (2 * h)
        deta_dx = (sea.elevation(x0 + ex, tt) - sea.elevation(x0 - ex, tt)) / (2 * h)
        assert np.isclose(deta_dt + u * deta_dx, sea.velocity(x0, tt)[2], atol=1e-8)
    # local acceleration = ∂u/∂t; material = ∂u/∂t + ((U + u)·∇)u
    dv = (sea.velocity(p, 0.3 + h) - sea.velocity(p, 0.3 - h)) / (2 * h)
    assert np.allclose(sea.acceleration(p, 0.3, convective=False), dv, atol=1e-7)
    jac = np.stack([(sea.velocity(p + e, 0.3) - sea.velocity(p - e, 0.3)) / (2 * h)
                    for e in np.eye(3) * h], axis=1)
    carrier = sea.velocity(p, 0.3) + np.array([u, 0.0, 0.0])
    assert np.allclose(sea.acceleration(p, 0.3), dv + jac @ carrier, atol=1e-7)
    # a wave along 90° moves along +y
    s90 = regular_wave(0.25, 1.6, d, direction_deg=90.0)
    v = s90.velocity(np.array([0.0, 0.0, -0.1]), 0.0)
    assert abs(v[0]) < 1e-15 and v[1] > 0


def test_jonswap_sea_has_the_requested_hs_and_peak():
    hs, tp = 6.0, 10.0
    sea = jonswap_sea(hs, tp, 60.0, n_components=200, seed=7)
    assert abs(significant_height(sea) - hs) < 0.02 * hs
    # the discrete spectrum peaks at the requested period
    w = sea.omega_rad_s
    s = jonswap_spectrum(w, hs, tp)
    assert abs(w[np.argmax(s)] - 2 * math.pi / tp) < (w[1] - w[0])
    # 003's discretisation: 200 components over 0.0482-0.9632 Hz
    sea003 = jonswap_sea(hs, tp, 60.0, f_min_hz=0.0482, f_max_hz=0.9632, seed=1)
    assert abs(significant_height(sea003) - hs) < 0.02 * hs
    # a long record of the realised surface has 4σ = Hs within a few per cent
    t = np.arange(0.0, 3 * 3600.0, 0.5)
    eta = sea.elevation(np.zeros((len(t), 2)), t)
    assert abs(4 * eta.std() - hs) < 0.04 * hs
    # same seed, same sea; another seed, another one
    again = jonswap_sea(hs, tp, 60.0, n_components=200, seed=7)
    other = jonswap_sea(hs, tp, 60.0, n_components=200, seed=8)
    assert np.array_equal(again.phase_rad, sea.phase_rad)
    assert not np.array_equal(other.phase_rad, sea.phase_rad)


# ------------------------------------------------------------------ waves in the kernels
RHO, NU = 1025.0, 1.19e-6


def _transient(make_scene, kind, dt, t_end):
    return make_scene(solver={"kind": kind, "dt_s": dt, "t_end_s": t_end, "ramp_s": 0.0,
                              "check_interval": 100_000, "shielding_interval": 10_000_000},
                      hydrodynamics={"shielding": "none"})


def _run(system, scene):
    from taichi_cage.solvers import Monitor, make_solver

    return make_solver(scene.solver).run(system, Monitor(system, scene, quiet=True))


def test_neutral_particle_follows_the_wave_orbit(make_scene):
    """A neutrally buoyant sphere (no drag) under a deep-water wave: with Morison inertia
    (C_m = 1 + C_a) and the water's material acceleration its acceleration is the water's,
    so started with the water's velocity it circles on the orbit of radius r = a e^{kz}
    and after one period is back where it started but for the Stokes drift ω k r² T;
    with the local acceleration ∂u/∂t alone it would sink off its orbit by a third of r a
    period. The kernel's flow equals the numpy kinematics."""
    from sim_helpers import simulation

    from taichi_cage.builders.primitives import point_body

    sea = regular_wave(0.1, 2.0, 50.0)
    k, a, z0, period = sea.k[0], 0.05, -1.0, 2.0
    vol = 1e-3
    model = point_body([0.0, 0.0, z0], mass_kg=RHO * vol, volume_m3=vol, cda_m2=0.0,
                       added_mass_coefficient=0.5)
    s = simulation(model, sea=sea)
    x0 = model.position_m.copy()
    s.set_state(x0, sea.velocity(x0, 0.0))
    rk4 = RK4Integrator(s)
    track = []
    for _ in range(20):
        rk4.advance(50, dt=2e-3, t0=len(track) * 0.1, ramp_s=0.0, serial=True)
        track.append(s.positions()[0].copy())
    track = np.array(track)
    r = a * math.exp(k * z0)
    drift = sea.omega_rad_s[0] * k * r**2 * period
    # started at the crest phase, the particle is at the top of its orbit: the orbit's centre
    # is r below the start, moving with the drift
    t = 0.1 * np.arange(1, 21)
    centre = np.stack([x0[0, 0] + drift * t / period, np.full_like(t, z0 - r)], axis=1)
    radius = np.linalg.norm(track[:, [0, 2]] - centre, axis=1)
    assert np.abs(radius - r).max() < 0.05 * r  # second-order terms: ka = 0.05
    assert abs(track[-1, 2] - z0) < 0.02 * r  # back at its height after one period
    assert abs(track[-1, 0] - x0[0, 0] - drift) < 0.1 * drift  # Stokes drift
    # kernel flow = numpy kinematics at the particle
    s.flow.flow_time[None] = 0.7
    s.evaluate_forces(1.0, 0)
    xp = s.positions()
    assert np.allclose(s.flow.flow_u.to_numpy()[0], sea.velocity(xp[0], 0.7), atol=1e-12)
    assert np.allclose(s.flow.flow_a.to_numpy()[0], sea.acceleration(xp[0], 0.7), atol=1e-12)
    assert np.isclose(s.flow.eta.to_numpy()[0], sea.elevation(xp[0], 0.7), atol=1e-12)


def test_no_water_load_above_the_instantaneous_surface():
    """A node 3 cm below the still level under a 10 cm trough is 7 cm above the water,
    beyond the 5 cm wetting band: weight only."""
    from sim_helpers import simulation

    from taichi_cage.builders.primitives import point_body

    sea = regular_wave(0.2, 2.0, 50.0, phase_rad=math.pi)  # trough at x = 0, t = 0
    model = point_body([0.0, 0.0, -0.03], mass_kg=1.0, volume_m3=1e-3, cda_m2=0.01)
    s = simulation(model, sea=sea)
    s.flow.flow_time[None] = 0.0
    s.evaluate_forces(1.0, 1)
    f = s.force.to_numpy()[0]
    assert np.allclose(f, [0.0, 0.0, -G], atol=1e-12)
    s.flow.flow_time[None] = 1.0  # half a period later: a crest, under water: buoyancy, drag and
    s.evaluate_forces(1.0, 1)  # the Morison inertia of the water's (material) acceleration
    x = model.position_m[0]
    u = sea.velocity(x, 1.0)
    drag = 0.5 * RHO * 0.01 * np.linalg.norm(u) * u
    inertia = (RHO * 1e-3 + model.added_mass_kg[0]) * sea.acceleration(x, 1.0)
    want = np.array([0.0, 0.0, RHO * 1e-3 * G - G]) + drag + inertia
    assert np.allclose(s.force.to_numpy()[0], want, rtol=1e-12, atol=1e-12)


def test_wheeler_stretching_puts_the_mean_level_velocity_at_the_crest():
    """Wheeler stretching (DNV-RP-C205 §3.2.3): at the instantaneous surface under a crest the
    horizontal velocity is linear theory's mean-level value a ω_r coth(kd), not the
    extrapolated a ω_r cosh k(η+d)/sinh kd; at the bed both agree; and the kernels' flow
    prepass gives the same velocities as the numpy sea at nodes above, at and below the mean
    level."""
    import dataclasses

    from sim_helpers import simulation

    from taichi_cage.builders.model import ModelBuilder
    from taichi_cage.components import Component

    plain = regular_wave(0.35, 1.6, 1.0, current_m_s=0.08)
    sea = dataclasses.replace(plain, stretching="wheeler")
    a, k, wr = 0.175, plain.k[0], plain.omega_r[0]
    crest = np.array([0.0, 0.0, a])  # x = 0, t = 0: a crest of height a
    assert sea.velocity(crest, 0.0)[0] == pytest.approx(a * wr / math.tanh(k), rel=1e-12)
    assert plain.velocity(crest, 0.0)[0] == pytest.approx(
        a * wr * math.cosh(k * (a + 1.0)) / math.sinh(k), rel=1e-12)
    assert plain.velocity(crest, 0.0)[0] > 1.3 * sea.velocity(crest, 0.0)[0]  # steep wave
    bed = np.array([0.3, 0.0, -1.0])
    assert np.allclose(sea.velocity(bed, 0.2), plain.velocity(bed, 0.2), rtol=1e-12)
    # the kernels agree with the numpy sea
    pts = np.array([[0.0, 0.0, 0.1], [0.4, 0.0, 0.0], [0.9, 0.0, -0.3], [1.7, 0.0, -0.8]])
    b = ModelBuilder(RHO, 1.0)
    nodes = b.add_nodes(pts, Component.SINKER)
    b.add_point_mass(nodes, 1.0, 1e-4)
    s = simulation(b.finish(), sea=sea)
    s.set_current([0.08, 0.0, 0.0])
    s.flow.flow_time[None] = 0.3
    s.evaluate_forces(1.0, 1)
    want = sea.velocity(pts, 0.3) + np.array([0.08, 0.0, 0.0])
    assert np.allclose(s.flow.flow_u.to_numpy(), want, rtol=1e-12, atol=1e-14)


def test_symplectic_euler_energy_does_not_grow(make_scene):
    """An undamped spring network in air (a stretched, tilted chain of springs that also
    carry compression, fixed at both ends, released from rest off equilibrium): symplectic
    Euler keeps kinetic + elastic + gravitational energy within 5 % of the pluck's energy
    over 20,000 steps, with no drift between the first and the last thousand."""
    from sim_helpers import simulation

    from taichi_cage.builders.primitives import chain

    n, length, ea, mu = 20, 10.0, 2e3, 1.0
    model = chain([0.0, 0.0, 50.0], [9.0, 0.0, 52.0], n, length, ea, mu, 0.0,
                  tension_only=False)
    s = simulation(model)
    x0 = model.position_m.copy()
    x0[1:-1, 1] += 0.3 * np.sin(np.linspace(0, math.pi, n + 1)[1:-1])  # pluck sideways
    s.set_state(x0)
    dt = 0.1 * s.stable_dt()
    m = model.mass_kg
    sp = model.springs
    l0 = model.rest_length_m

    def energy():
        x, v = s.positions(), s.velocities()
        ln = np.linalg.norm(x[sp[:, 1]] - x[sp[:, 0]], axis=1)
        elastic = 0.5 * (ea / l0 * (ln - l0) ** 2).sum()
        return 0.5 * (m * (v**2).sum(axis=1)).sum() + elastic + (m * G * x[:, 2]).sum()

    e0 = energy()
    se = SymplecticEulerIntegrator(s)
    series = []
    for _ in range(200):
        se.advance(100, dt=dt, t0=0.0, ramp_s=0.0, serial=True)
        series.append(energy())
    series = np.array(series)
    swing = e0 - (m * G * x0[:, 2]).sum()  # the pluck's elastic energy: the scale
    assert swing > 10.0
    # symplectic Euler's energy error is bounded (O(dt)), it does not accumulate
    assert np.abs(series - e0).max() < 0.05 * swing
    assert abs(series[-10:].mean() - series[:10].mean()) < 0.02 * swing


def response_frequency(t, y, f_lo, f_hi):
    """Frequency of the oscillation in y(t), by least squares: a quadratic trend (the net
    still settling) plus a sinusoid and its second harmonic (quadratic drag) at f, scanned
    over [f_lo, f_hi] in steps of 1e-4 of the band's centre. On a clean record of n periods
    this is accurate to far better than the periodogram's bin of 1/n."""
    def misfit(f):
        w = 2 * np.pi * f
        a = np.column_stack([np.ones_like(t), t, t**2, np.cos(w * t), np.sin(w * t),
                             np.cos(2 * w * t), np.sin(2 * w * t)])
        c = np.linalg.lstsq(a, y, rcond=None)[0]
        return float(((a @ c - y) ** 2).sum())

    fs = np.arange(f_lo, f_hi, 1e-4 * (f_lo + f_hi) / 2)
    return float(fs[np.argmin([misfit(f) for f in fs])])


def test_cage_in_regular_waves_responds_at_the_wave_period(tmp_path):
    """Coarse model cage (rim held) on a 2 m deep tank, 0.1 m / 1 s waves on a 0.2 m/s
    current, RK4 for 10 s: after the ramp the drag oscillates at the apparent (fixed-frame)
    wave frequency, 1 Hz, within 0.5 % — eight periods fitted resolve a 2 % error, and
    the intrinsic frequency (no Doppler shift, 0.90 Hz here) is 10 % off — and the summary
    carries statistics after the ramp-up."""
    import csv
    import json

    from taichi_cage.cli import main
    from taichi_cage.physics.waves import regular_wave

    out = tmp_path / "waves"
    sets = ["cage.meshes_around=12", "cage.meshes_deep=4", "cage.bottom_meshes_radial=3",
            "solver.kind=rk4", "solver.dt_s=2e-4", "solver.t_end_s=10", "solver.ramp_s=1",
            "solver.check_interval=125", "solver.shielding_interval=1000",
            "water.depth_m=2.0", "waves.kind=regular",
            "waves.height_m=0.1", "waves.period_s=1.0", "output.snapshots=0"]
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    rc = main(["run", str(root / "scenes" / "model_cage.yaml"), "--out", str(out), "--quiet",
               *sum((["--set", s] for s in sets), [])])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    stats = summary["statistics"]
    assert stats["from_s"] == 1.0 and stats["samples"] == 360
    assert stats["volume_ratio"]["min"] < stats["volume_ratio"]["mean"] \
        < stats["volume_ratio"]["max"]
    with open(out / "timeseries.csv") as f:
        rows = [r for r in csv.DictReader(f) if float(r["time_s"]) > 2.0]
    t = np.array([float(r["time_s"]) for r in rows])
    drag = np.array([float(r["drag_x_N"]) for r in rows])
    # the net is still settling into the current (a slow drift): take the trend out
    wave_part = drag - np.polyval(np.polyfit(t, drag, 2), t)
    assert wave_part.std() > 0.02 * abs(drag.mean())  # a real oscillation
    intrinsic = regular_wave(0.1, 1.0, 2.0, 0.2).omega_r[0] / (2 * np.pi)
    assert intrinsic < 0.9  # what a missing Doppler shift would give
    f = response_frequency(t, drag, 0.8, 1.2)
    assert abs(f - 1.0) < 0.005, f
