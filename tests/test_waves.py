"""Linear waves on a current (001 eqs. 1-6) and JONSWAP seas (PHYSICS.md §3)."""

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
    # acceleration is the time derivative of the velocity
    dv = (sea.velocity(p, 0.3 + h) - sea.velocity(p, 0.3 - h)) / (2 * h)
    assert np.allclose(sea.acceleration(p, 0.3), dv, atol=1e-7)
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
