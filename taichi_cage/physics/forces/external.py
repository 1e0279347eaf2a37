"""Constant external loads per node (``Model.external_force_N``: a moored body's steady load),
ramped with the current (docs/physics.md §9.6)."""

import taichi as ti


@ti.data_oriented
class ExternalLoads:
    def __init__(self, fields, flow):
        self.f = fields
        self.flow = flow

    @ti.func
    def add(self, i, ramp, f):
        return f + self.f.f_ext[i] * self.flow.current_ramp(ramp)
