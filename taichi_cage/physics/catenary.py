"""Elastic catenary of a mooring line with part of it lying on a frictionless seabed.

The closed form of a single line (Irvine 1981; the quasi-static model of MAP and MoorDyn's
initialisation, Jonkman 2007 §4): unstretched length L, weight in water w per unstretched
metre, axial stiffness EA, anchor on the seabed, fairlead at horizontal distance X and height
Z above the anchor. With horizontal tension H and vertical fairlead tension V, while the line
touches down (V < w L) the suspended unstretched length is L_s = V / w and

    X = (L − L_s)(1 + H/EA) + (H/w) asinh(V/H) + H L_s / EA
    Z = (H/w) (sqrt(1 + (V/H)²) − 1) + V² / (2 EA w)

(the grounded part, frictionless, carries H and stretches by H/EA). When V ≥ w L the line
lifts off the anchor and the fully suspended elastic catenary applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CatenaryResult:
    horizontal_N: float
    fairlead_vertical_N: float
    suspended_length_m: float  # unstretched
    touchdown_x_m: float  # horizontal distance anchor → touchdown (0 when lifted off)

    @property
    def fairlead_tension_N(self) -> float:
        return math.hypot(self.horizontal_N, self.fairlead_vertical_N)


def _xz(h, v, length, w, ea):
    """Fairlead offsets (X, Z) for tensions (H, V), with touchdown or fully suspended."""
    ls = min(v / w, length)
    va = v - w * ls  # vertical tension at the anchor (0 while touching down)
    x = ((length - ls) * (1 + h / ea) + h / w * (math.asinh(v / h) - math.asinh(va / h))
         + h * ls / ea)
    z = (h / w * (math.sqrt(1 + (v / h) ** 2) - math.sqrt(1 + (va / h) ** 2))
         + (v * v - va * va) / (2 * ea * w))
    return x, z


def line_with_touchdown(length_m: float, weight_N_m: float, ea_N: float, span_m: float,
                        height_m: float) -> CatenaryResult:
    """Solve (H, V) for a fairlead at (span, height) from the anchor (Newton on both, with a
    numerical Jacobian and step halving)."""
    L, w, ea = float(length_m), float(weight_N_m), float(ea_N)
    X, Z = float(span_m), float(height_m)
    if X <= 0 or Z <= 0 or L <= 0 or w <= 0 or ea <= 0:
        raise ValueError("length, weight, EA, span and height must be positive")
    if math.hypot(X, Z) >= L * (1 + 10 * w * L / ea):
        raise ValueError("the line is too short to reach the fairlead")
    # start: the suspended part hangs from the fairlead as an inextensible catenary
    v = w * min(L, math.sqrt(max(Z * (2 * L - Z), 1e-12)))
    h = max(w * (X - (L - v / w)) / 2, 1e-3 * w * L)
    for _ in range(200):
        x, z = _xz(h, v, L, w, ea)
        rx, rz = x - X, z - Z
        if abs(rx) < 1e-12 * X and abs(rz) < 1e-12 * Z:
            break
        eh, ev = 1e-7 * h, 1e-7 * max(v, w)
        xh, zh = _xz(h + eh, v, L, w, ea)
        xv, zv = _xz(h, v + ev, L, w, ea)
        j11, j12, j21, j22 = (xh - x) / eh, (xv - x) / ev, (zh - z) / eh, (zv - z) / ev
        det = j11 * j22 - j12 * j21
        dh = (j22 * rx - j12 * rz) / det
        dv = (-j21 * rx + j11 * rz) / det
        step = 1.0
        while h - step * dh <= 0 or v - step * dv <= 0:
            step *= 0.5
        h, v = h - step * dh, v - step * dv
    else:
        raise RuntimeError("catenary: Newton did not converge")
    ls = min(v / w, L)
    td = (L - ls) * (1 + h / ea) if ls < L else 0.0
    return CatenaryResult(h, v, ls, td)


def catenary_profile(result: CatenaryResult, length_m: float, weight_N_m: float, ea_N: float,
                     s_m) -> tuple:
    """Horizontal distance and height above the anchor of the points at unstretched arc
    lengths ``s_m`` from the anchor, on the solved line ``result`` (grounded part on the
    seabed, then the elastic catenary; the same relations as :func:`line_with_touchdown`)."""
    import numpy as np

    L, w, ea = float(length_m), float(weight_N_m), float(ea_N)
    h, v = result.horizontal_N, result.fairlead_vertical_N
    ls = min(v / w, L)
    va = v - w * ls  # vertical tension at the anchor (0 while touching down)
    s = np.asarray(s_m, dtype=float)
    grounded = L - ls
    sp = np.maximum(s - grounded, 0.0)  # suspended arc length past the touchdown point
    vs = va + w * sp
    x = (np.minimum(s, grounded) * (1 + h / ea)
         + h / w * (np.arcsinh(vs / h) - math.asinh(va / h)) + h * sp / ea)
    z = (h / w * (np.sqrt(1 + (vs / h) ** 2) - math.sqrt(1 + (va / h) ** 2))
         + (vs * vs - va * va) / (2 * ea * w))
    return x, z
