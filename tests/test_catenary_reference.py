"""``physics/catenary.py`` (closed form, Newton) against references derived here on their own.

The mooring tests and the 004 study compare the simulated lines with
``line_with_touchdown``; this file checks that function against

1. a separate solution of the same physics by another route: the elastic line's shape
   integrated numerically along its unstretched length (Gauss–Legendre quadrature of
   dx/ds = (H/T)(1 + T/EA), dz/ds = (V/T)(1 + T/EA), V = w s on the suspended part from
   the touchdown point, the grounded part straight and stretched by H/EA on a frictionless
   seabed), with the suspended length and H found by nested bisection — no closed form;
2. the textbook inextensible catenary with touchdown (Faltinsen 1990, *Sea Loads on Ships
   and Offshore Structures*, §8.2: suspended length l_s = h sqrt(1 + 2a/h), span
   X = L − l_s + a asinh(l_s / a), a = H / w), as EA → ∞;
3. the fully suspended inextensible catenary between two points (sqrt(L² − h²) =
   2a sinh(X / 2a)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichi_cage.physics.catenary import line_with_touchdown

G = 9.81
NODES, WEIGHTS = np.polynomial.legendre.leggauss(200)


def _suspended(h, ls, w, ea):
    """Fairlead offsets (dx, dz) of a suspended part of unstretched length ls with zero
    vertical tension at its lower end, by quadrature along s."""
    s = 0.5 * ls * (NODES + 1.0)
    v = w * s
    t = np.hypot(h, v)
    stretch = 1.0 + t / ea
    dx = 0.5 * ls * np.sum(WEIGHTS * h / t * stretch)
    dz = 0.5 * ls * np.sum(WEIGHTS * v / t * stretch)
    return dx, dz


def _bisect(f, lo, hi, n=200):
    """Root of an increasing f on [lo, hi]."""
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def reference_touchdown(length, w, ea, span, height):
    """(H, fairlead tension, touchdown distance) of a line with part of it on the seabed."""

    def suspended_length(h):
        # the height the suspended part reaches grows with its length
        return _bisect(lambda ls: _suspended(h, ls, w, ea)[1] - height, 1e-9, length)

    def span_error(h):
        ls = suspended_length(h)
        grounded = (length - ls) * (1.0 + h / ea)
        return grounded + _suspended(h, ls, w, ea)[0] - span

    h = _bisect(span_error, 1e-6 * w * length, 10.0 * w * length + 1e-3 * ea)
    ls = suspended_length(h)
    assert ls < length, "no touchdown: not this reference's case"
    return h, math.hypot(h, w * ls), (length - ls) * (1.0 + h / ea)


CASES = [  # (length, w, EA, span, height): a touchdown each
    (880.0, 447.0 * G, 2.1e9, 829.6, 165.0),  # 004's chain at rest (scenes/chain_mooring_004)
    (968.0, 447.0 * G * 880 / 968, 2.1e9 * 880 / 968, 829.6 + 52.25, 165.0),  # 004 +10 %
    (80.0, 170.6, 5e7, 70.0, 18.0),  # the touchdown test of test_line_elements
    (248.0, 6.0, 1.83e8, 200.0, 79.0),  # a light, nearly inextensible rope (000-like)
    (300.0, 1500.0, 5e6, 260.0, 60.0),  # soft: ~5 % strain
]


@pytest.mark.parametrize("case", CASES, ids=[f"L{c[0]:.0f}_X{c[3]:.0f}" for c in CASES])
def test_touchdown_catenary_matches_an_independent_integration(case):
    length, w, ea, span, height = case
    h, t, td = reference_touchdown(*case)
    got = line_with_touchdown(length, w, ea, span, height)
    assert got.horizontal_N == pytest.approx(h, rel=1e-6)
    assert got.fairlead_tension_N == pytest.approx(t, rel=1e-6)
    assert got.touchdown_x_m == pytest.approx(td, rel=1e-6)


def test_reference_is_sensitive_to_elasticity():
    """The quadrature reference distinguishes the elastic line from the inextensible one in
    the soft case (so a closed form that dropped the stretch would fail above)."""
    length, w, ea, span, height = CASES[-1]
    h_el = reference_touchdown(length, w, ea, span, height)[0]
    h_in = reference_touchdown(length, w, 1e18, span, height)[0]
    assert abs(h_el / h_in - 1.0) > 0.05


@pytest.mark.parametrize("a_over_h", [0.5, 2.0, 8.0])
def test_inextensible_touchdown_is_faltinsens_closed_form(a_over_h):
    """EA → ∞: pick a = H/w and the height h, build the span from Faltinsen's relations, and
    recover H, the fairlead tension w (a + h) and the touchdown point."""
    w, height = 800.0, 100.0
    a = a_over_h * height
    ls = height * math.sqrt(1.0 + 2.0 * a / height)
    length = ls + 150.0  # 150 m on the seabed
    span = length - ls + a * math.asinh(ls / a)
    got = line_with_touchdown(length, w, 1e15, span, height)
    assert got.horizontal_N == pytest.approx(w * a, rel=1e-6)
    assert got.fairlead_tension_N == pytest.approx(w * (a + height), rel=1e-6)
    assert got.touchdown_x_m == pytest.approx(length - ls, rel=1e-6)


def test_fully_suspended_inextensible_catenary():
    """Lifted off the seabed (the anchor pulls up): sqrt(L² − h²) = 2a sinh(X / 2a) with
    a = H / w, solved here by bisection on a."""
    w, length, span, height = 300.0, 105.0, 100.0, 30.0
    chord = math.sqrt(length**2 - height**2)
    a = _bisect(lambda a: chord - 2 * a * math.sinh(span / (2 * a)), 1.0, 1e5)
    got = line_with_touchdown(length, w, 1e15, span, height)
    assert got.touchdown_x_m == 0.0
    assert got.horizontal_N == pytest.approx(w * a, rel=1e-6)
    # the vertical tension changes by the line's weight between its ends: with the anchor's
    # V_a = H sinh(x_a / a) and the fairlead's V_f = V_a + w L, x_f − x_a = X
    x_a = a * math.asinh((got.fairlead_vertical_N - w * length) / got.horizontal_N)
    assert a * math.sinh((x_a + span) / a) * w == pytest.approx(got.fairlead_vertical_N,
                                                                rel=1e-6)
