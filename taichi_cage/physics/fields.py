"""Model fields: the static per-node, per-spring and adjacency data of a structure, uploaded once.

Made from a built :class:`~taichi_cage.model.Model` (numpy) by
:func:`taichi_cage.physics.system.make_simulation`; the force components read them, nothing
writes them after the upload. Fields use the runtime's float type (``runtime.real``).

"""

from __future__ import annotations

import numpy as np
import taichi as ti

from ..model import Model
from . import runtime


@ti.data_oriented
class ModelFields:
    """Static data of every node and spring, in Taichi fields, plus compile-time switches that
    let kernels skip what no node or spring of this model uses."""

    def __init__(self, model: Model):
        self.model = model
        n, s = model.n_nodes, model.n_springs
        self.n, self.s = n, s
        real, i32 = runtime.real(), ti.i32
        ns = max(s, 1)
        # nodes
        self.mass = ti.field(real, n)
        self.volume = ti.field(real, n)
        self.added = ti.field(real, n)
        self.cda = ti.field(real, n)
        self.fixed = ti.field(i32, n)
        self.wet_radius = ti.field(real, n)  # floating tubes: circular-segment wetting
        self.f_ext = ti.Vector.field(3, real, n)  # constant loads (Model.external_force_N)
        # springs
        self.spring_i = ti.field(i32, ns)
        self.spring_j = ti.field(i32, ns)
        self.l0 = ti.field(real, ns)
        self.ea = ti.field(real, ns)
        self.ea2 = ti.field(real, ns)  # nonlinear line law's quadratic term
        self.ba = ti.field(real, ns)  # internal damping of line segments [N·s]
        self.tonly = ti.field(i32, ns)
        self.width = ti.field(real, ns)
        self.dtw = ti.field(real, ns)
        self.cn = ti.field(real, ns)
        self.ct = ti.field(real, ns)
        self.use_re = ti.field(i32, ns)
        # node → spring CSR adjacency; sign +1 where the node is its spring's first end
        offsets, adj_s, adj_o = model.adjacency()
        na = max(len(adj_s), 1)
        self.adj_off = ti.field(i32, n + 1)
        self.adj_s = ti.field(i32, na)
        self.adj_sign = ti.field(real, na)
        # compile-time switches
        self.has_quadratic = bool(np.any(model.quadratic_stiffness_N != 0))
        self.has_damping = bool(np.any(model.axial_damping_Ns != 0))
        self.has_re = bool(np.any(model.reynolds_cd))
        self.has_tubes = bool(np.any(model.wetting_radius_m > 0))
        self.has_external = bool(np.any(model.external_force_N != 0))
        # one line: spring k joins nodes k and k + 1 (a mooring line or chain alone), whose
        # explicit step gathers without the CSR (SpringForces.gather_line)
        k = np.arange(s)
        self.is_line = bool(n >= 2 and s == n - 1 and np.array_equal(model.springs[:, 0], k)
                            and np.array_equal(model.springs[:, 1], k + 1))

        wr = model.wetting_radius_m
        uploads = [(self.mass, model.mass_kg), (self.volume, model.volume_m3),
                   (self.added, model.added_mass_kg), (self.cda, model.sphere_cda_m2),
                   (self.fixed, model.fixed.astype(np.int32)),
                   (self.f_ext, model.external_force_N),
                   (self.wet_radius, wr if len(wr) == n else np.zeros(n))]
        if s:
            uploads += [(self.spring_i, model.springs[:, 0].astype(np.int32)),
                        (self.spring_j, model.springs[:, 1].astype(np.int32)),
                        (self.l0, model.rest_length_m), (self.ea, model.axial_stiffness_N),
                        (self.ea2, model.quadratic_stiffness_N),
                        (self.ba, model.axial_damping_Ns),
                        (self.tonly, model.tension_only.astype(np.int32)),
                        (self.width, model.drag_width_m), (self.dtw, model.twine_diameter_m),
                        (self.cn, model.normal_cd), (self.ct, model.tangential_cd),
                        (self.use_re, model.reynolds_cd.astype(np.int32))]
        for field, values in uploads:
            runtime.upload(field, values)
        runtime.upload(self.adj_off, offsets.astype(np.int32))
        if len(adj_s):
            runtime.upload(self.adj_s, adj_s.astype(np.int32))
            first = model.springs[adj_s, 1] == adj_o  # the other end is the spring's second
            runtime.upload(self.adj_sign, np.where(first, 1.0, -1.0))
