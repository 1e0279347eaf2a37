"""The recovering wake behind a net layer (docs/physics.md §6.4): a top-hat deficit spreading by
an eddy viscosity, mirrored at the free surface."""

from __future__ import annotations

import numpy as np
import pytest

from taichi_cage.physics.shielding import (
    LOLAND_WAKE_SLOPE,
    WAKE_EDDY_VISCOSITY,
    kim2009_factor,
    shielding_factors,
    wake_recovery,
)

R_EGG = float(kim2009_factor(0.6768))  # 002's egg net: 0.13


def test_deficit_is_the_layers_own_just_behind_it():
    """At zero distance the deficit is the top hat of the chained reading: all of it inside
    the layer's depths, none above or below."""
    depth = np.array([0.1, 1.0, 2.5, 2.7, 5.0])
    got = wake_recovery(1e-12, depth, 0.0, 2.6, R_EGG)
    assert np.allclose(got, [1, 1, 1, 0, 0], atol=1e-9)


@pytest.mark.parametrize("top", [0.0, 3.0])
def test_wake_conserves_its_momentum_deficit(top):
    """The linearised free-wake equation conserves ∫ deficit dz: the deficit spreads, its
    integral over the water column (with the surface's mirror image) stays the layer's."""
    r, bottom = R_EGG, top + 2.6
    zeta = np.linspace(0.0, 80.0, 160001)
    for x in (0.5, 5.0, 25.0, 100.0):
        rec = wake_recovery(x, zeta, top, bottom, r)
        assert np.trapezoid(rec, zeta) == pytest.approx(bottom - top, rel=2e-3), x


def test_far_wake_falls_as_schlichtings_plane_wake():
    """Far downstream the centre-line deficit of a net hanging from the surface falls as
    x^(-1/2), the self-similar plane wake of a body of height d = 2 × depth (its mirror
    image): u₁/U = (1 − r) d / √(4π κ C_D d x) (Schlichting's 0.98 √(C_D d / x) with the
    near wake's momentum, 0.46 C_D d instead of ½ C_D d)."""
    r, depth = R_EGG, 2.6
    cd, d = (1 - r) / LOLAND_WAKE_SLOPE, 2 * depth
    x = np.array([400.0, 1600.0, 6400.0])
    deficit = (1 - r) * wake_recovery(x, 0.0, 0.0, depth, r)
    slope = np.diff(np.log(deficit)) / np.diff(np.log(x))
    assert np.allclose(slope, -0.5, atol=0.01)
    expected = (1 - r) * d / np.sqrt(4 * np.pi * WAKE_EDDY_VISCOSITY * cd * d * x)
    assert np.allclose(deficit, expected, rtol=0.01)


def _screen(depth, width=8.0, n_wide=16, n_deep=8, sn=0.6768):
    """A vertical screen normal to +x at x = 0 from the surface to ``depth``: its panels,
    their solidity."""
    y = np.linspace(-width / 2, width / 2, n_wide + 1)
    z = np.linspace(0.0, -depth, n_deep + 1)
    yy, zz = np.meshgrid(y, z, indexing="ij")
    pts = np.stack([np.zeros(yy.size), yy.ravel(), zz.ravel()], axis=1)
    idx = np.arange(yy.size).reshape(yy.shape)
    a, b, c, e = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    tris = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([a, c, e], -1).reshape(-1, 3)])
    return pts, tris, np.full(len(tris), sn)


def _behind(pts, tris, sn, probes, wake):
    allp = np.concatenate([pts, probes])
    f = shielding_factors(allp, tris, sn, np.array([1.0, 0.0, 0.0]), wake=wake)
    return f[len(pts):]


def test_a_shallow_layer_recovers_sooner_than_a_deep_one():
    """Behind a screen, at mid-depth: the chained factor stays Kim's at every distance; the
    recovering one starts at it, rises monotonically with distance towards 1, and more slowly
    behind a 15 m screen than behind a 2.6 m one (the cage net and the egg band)."""
    distances = np.array([0.05, 1.0, 5.0, 12.5, 25.0, 50.0])
    out = {}
    for depth in (2.6, 15.0):
        pts, tris, sn = _screen(depth, n_deep=int(round(depth / 0.65)))
        probes = np.stack([distances, np.zeros_like(distances),
                           np.full_like(distances, -0.5 * depth)], axis=1)
        chained = _behind(pts, tris, sn, probes, "chained")
        assert np.allclose(chained, R_EGG, rtol=1e-9)
        rec = _behind(pts, tris, sn, probes, "recovering")
        assert rec[0] == pytest.approx(R_EGG, abs=1e-3)
        assert np.all(np.diff(rec) > 0) and rec[-1] < 1.0
        out[depth] = rec
    assert np.all(out[15.0][1:] < out[2.6][1:])
    # across the 25 m cage the shallow band's deficit has recovered by about half, the deep
    # screen's much less (from the formula: x = 25 m, mid-depth)
    assert out[2.6][4] > 0.5 and out[15.0][4] < 0.35
