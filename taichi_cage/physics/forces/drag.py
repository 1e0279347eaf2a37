"""Drag laws (docs/physics.md §5): Choo & Casarella's normal drag coefficient of a cylinder
and the cross-flow (Morison drag) load on a bar."""

import math

import numpy as np
import taichi as ti

#: normal drag coefficient used to linearise the drag about the current (the solvers' water
#: damping of pseudo motion, :func:`drag_velocity_sensitivity`)
CN_LINEARISE = 1.2

#: relative half-width of the Reynolds-number bands over which Choo & Casarella's branches are
#: blended: the published fit jumps by 1.7 % at Re = 1 and 1.1 % at Re = 30, and a force that
#: jumps keeps an iterative solver from settling where a twine's Re sits at a breakpoint
RE_BLEND = 0.1


@ti.func
def _cc_low(re):
    s = -0.07721565 + ti.log(8.0 / re)
    return 8.0 * math.pi / (re * s) * (1.0 - 0.87 / (s * s))


@ti.func
def _cc_mid(re):
    return 1.45 + 8.55 * ti.pow(re, -0.90)


@ti.func
def _cc_high(re):
    return 1.1 + 4.0 / ti.sqrt(ti.min(re, 2.33e5))


@ti.func
def _blend(lo_val, hi_val, re, b):
    t = (re - b * (1.0 - RE_BLEND)) / (2.0 * RE_BLEND * b)
    return (1.0 - t) * lo_val + t * hi_val


@ti.func
def choo_casarella_cn(re):
    """Normal drag coefficient of a circular cylinder vs Reynolds number (001 eq. 15; Choo &
    Casarella 1971), the branches blended linearly within ±RE_BLEND of Re = 1 and Re = 30."""
    re = ti.max(re, 1e-3)
    cn = 0.0
    if re <= 1.0 - RE_BLEND:
        cn = _cc_low(re)
    elif re < 1.0 + RE_BLEND:
        cn = _blend(_cc_low(re), _cc_mid(re), re, 1.0)
    elif re <= 30.0 * (1.0 - RE_BLEND):
        cn = _cc_mid(re)
    elif re < 30.0 * (1.0 + RE_BLEND):
        cn = _blend(_cc_mid(re), _cc_high(re), re, 30.0)
    else:
        cn = _cc_high(re)
    return cn


@ti.func
def bar_drag(vr, e, cn, ct, twine_diameter, viscosity, use_reynolds, scale):
    """Cross-flow principle (002 eqs. 5-6, 001 eqs. 9-16): the relative velocity ``vr`` split
    into the part along the bar ``V_t = (V·e) e`` and the normal part ``V_n``;
    ``F = scale (C_n |V_n| V_n + C_t |V_t| V_t)`` with ``scale = ¼ ρ w L × wetted`` (half of
    ½ ρ w L to each end). ``C_n`` is Choo & Casarella's at the twine's Reynolds number
    ``|V_n| d / ν`` where ``use_reynolds`` is non-zero, else ``cn``. The normal part's component
    across the inflow is 002's lift."""
    vt = vr.dot(e) * e
    vn = vr - vt
    vn_mag = vn.norm()
    c = cn
    if use_reynolds != 0:
        c = choo_casarella_cn(vn_mag * twine_diameter / viscosity)
    return scale * (c * vn_mag * vn + ct * vt.norm() * vt)


def drag_velocity_sensitivity(model, water_density: float, speed: float) -> np.ndarray:
    """Each node's drag sensitivity to its own velocity at the current speed [N·s/m], the
    drag linearised about the current with C_n = CN_LINEARISE: ρ |U| (Σ ¼ C_n w L over its
    bars + C_d A of its spheres). The steady solvers damp their pseudo motion with it (water
    resists a fictitious motion as it resists a real one, most where drag dominates)."""
    c = 0.5 * CN_LINEARISE * model.drag_width_m * model.rest_length_m
    damp = np.zeros(model.n_nodes)
    if model.n_springs:
        np.add.at(damp, model.springs[:, 0], 0.5 * c)
        np.add.at(damp, model.springs[:, 1], 0.5 * c)
    return (damp + model.sphere_cda_m2) * water_density * speed
