"""How much of a node (or a bar's midpoint) is under water (docs/physics.md §4.2-4.3)."""

import math

import taichi as ti

#: height above the still-water surface over which a node (a bar's midpoint) dries out: a
#: grouped knot stands for netting spread around it, and a load that is continuous across the
#: surface lets a net that floats up to it (an egg net's lower edge) find its equilibrium
SURFACE_BAND_M = 0.05


@ti.func
def wetted(z):
    """Wetted fraction: 1 at or below the surface, falling linearly to 0 at SURFACE_BAND_M."""
    return ti.min(1.0, ti.max(0.0, 1.0 - z / SURFACE_BAND_M))


@ti.func
def segment_fraction(h, r):
    """Submerged fraction of a circle of radius r whose centre is h above the surface:
    (r² acos(h/r) − h sqrt(r² − h²)) / (π r²), 1 when h ≤ −r, 0 when h ≥ r (001 eqs. 19-26)."""
    q = ti.min(1.0, ti.max(-1.0, h / r))
    return (ti.acos(q) - q * ti.sqrt(1.0 - q * q)) / math.pi


@ti.func
def wet_fraction(h, r):
    """Wetted fraction at height h above the surface: a floating tube of radius r > 0 by its
    submerged circular segment, a small body (r = 0) by the 5 cm band."""
    w = 0.0
    if r > 0.0:
        w = segment_fraction(h, r)
    else:
        w = wetted(h)
    return w


@ti.func
def wetted_slope(z):
    """d(wetted)/dz: −1/SURFACE_BAND_M inside the band, 0 outside."""
    k = 0.0
    if z > 0.0 and z < SURFACE_BAND_M:
        k = -1.0 / SURFACE_BAND_M
    return k


@ti.func
def wet_fraction_slope(h, r):
    """d(wet_fraction)/dh: for a tube −2 sqrt(1 − q²) / (π r), q = h/r, inside |h| < r."""
    k = 0.0
    if r > 0.0:
        q = h / r
        if q > -1.0 and q < 1.0:
            k = -2.0 * ti.sqrt(1.0 - q * q) / (math.pi * r)
    else:
        k = wetted_slope(h)
    return k
