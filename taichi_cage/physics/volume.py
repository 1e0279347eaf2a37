"""Enclosed volume of the cage by tetrahedra, in a kernel (002 §2.3, after Huang et al. 2006;
docs/physics.md §12)."""


import numpy as np
import taichi as ti

from . import runtime


@ti.func
def vec3(a, b, c):
    return ti.Vector([a, b, c])


@ti.func
def tet6(a, b, c, d):
    """Six times the signed volume of tetrahedron abcd: (b-a)·((c-a)×(d-a))."""
    return (b - a).dot((c - a).cross(d - a))


@ti.data_oriented
class VolumeKernel:
    """Rings × slices prisms from the cage axis, three tetrahedra each. Signed volumes make
    the sum exact for the polyhedron closed by the top ring's fan: inner faces of neighbouring
    prisms cancel. ``rings`` (rings × slices node ids) empty: no volume (NaN)."""

    def __init__(self, rings: np.ndarray):
        self.has_volume = bool(rings.size)
        m_r, k_r = rings.shape if rings.size else (1, 1)
        self.n_rings, self.n_slices = m_r, k_r
        real = runtime.real()
        self.rings = ti.field(ti.i32, (m_r, k_r))
        self.ring_centre = ti.Vector.field(3, real, m_r)
        self.ring_volume = ti.field(real, m_r)
        if rings.size:
            runtime.upload(self.rings, rings.astype(np.int32))

    @ti.kernel
    def _volume(self, X: ti.template()) -> float:
        for r in range(self.n_rings):
            c = vec3(0.0, 0.0, 0.0)
            for k in range(self.n_slices):
                c += X[self.rings[r, k]]
            self.ring_centre[r] = c / self.n_slices
        for r in range(self.n_rings - 1):
            layer = 0.0
            a0 = self.ring_centre[r]
            b0 = self.ring_centre[r + 1]
            for k in range(self.n_slices):
                k1 = (k + 1) % self.n_slices
                a1 = X[self.rings[r, k]]
                a2 = X[self.rings[r, k1]]
                b1 = X[self.rings[r + 1, k]]
                b2 = X[self.rings[r + 1, k1]]
                layer += tet6(a0, a1, a2, b0) + tet6(a1, a2, b0, b1) + tet6(a2, b0, b1, b2)
            self.ring_volume[r] = -layer / 6.0
        total = 0.0
        ti.loop_config(serialize=True)
        for r in range(self.n_rings - 1):
            total += self.ring_volume[r]
        return total

    def of(self, x_field) -> float:
        return float(self._volume(x_field)) if self.has_volume else float("nan")
