"""A flat seabed at z = −depth (docs/physics.md §10): MoorDyn's penalty model (Hall 2015) — a
node below it is pushed up by (k δ − c s(δ) v_z) × its contact area, s = min(1, δ/δ_on) the
damping's onset (Hunt & Crossley 1975's penetration-scaled damping, so the force is continuous
at touchdown) — and optional Coulomb friction
μ N against the horizontal velocity, regularised linearly below ``friction_velocity_m_s``
(DNV-OS-E301's seabed friction)."""

import numpy as np
import taichi as ti

from .. import runtime


@ti.func
def vec3(a, b, c):
    return ti.Vector([a, b, c])


@ti.data_oriented
class Seabed:
    def __init__(self, n_nodes: int, options, contact_area: np.ndarray):
        self.z = -float(options.depth_m)
        self.k = float(options.stiffness_Pa_m)
        self.c = float(options.damping_Pa_s_m)
        self.onset = float(options.damping_onset_m)
        self.mu = float(options.friction_coefficient)
        self.v_reg = float(options.friction_velocity_m_s)
        self.has_friction = self.mu > 0.0
        self.area = ti.field(runtime.real(), n_nodes)
        runtime.upload(self.area, contact_area)

    @ti.func
    def reaction(self, i, z, vz):
        """Upward reaction on node i at height z (penetration δ = z_bed − z > 0); the damping
        grows from 0 at touchdown to c at δ_on."""
        r = 0.0
        pen = self.z - z
        if pen > 0.0:
            r = self.area[i] * (self.k * pen - self.c * ti.min(1.0, pen / self.onset) * vz)
        return r

    @ti.func
    def add(self, i, xi, vi, f):
        """``f`` plus the seabed's reaction and friction on node i."""
        bed = self.reaction(i, xi.z, vi.z)
        f.z += bed
        if ti.static(self.has_friction):
            vh = vec3(vi.x, vi.y, 0.0)
            normal = ti.max(bed, 0.0)
            f -= (self.mu * normal / ti.sqrt(vh.norm_sqr() + self.v_reg ** 2)) * vh
        return f

    @ti.func
    def tangent(self, i, xi):
        """∂f/∂x of the reaction at rest: −k × area in z below the seabed (friction does not
        act on a structure at rest)."""
        k = ti.Matrix.zero(float, 3, 3)
        if self.z - xi.z > 0.0:
            k[2, 2] = -self.area[i] * self.k
        return k
