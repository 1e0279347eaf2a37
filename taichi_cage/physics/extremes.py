"""Running extremes of a transient, updated in the kernels after every time step: the largest
and smallest value of each channel, with the time of each (what a design load is read from;
the time series, sampled every ``solver.check_interval`` steps, misses the peaks between its
rows).

Channels, in this order (their names and the arrays that define them are made by
:func:`taichi_cage.solvers.extremes.extreme_channels`):

* spring groups: the largest axial force over a group of springs (one group per component),
  the kernels' tension law with its damping term (:func:`~.forces.springs.axial_tension`);
* line ends: the pull of a mooring line on its end node — the end segment's tension at rest
  towards its neighbour minus the half segment's weight in water, the vertical part clamped
  at zero on a seabed anchor (the host's :func:`taichi_cage.output.mooring_results.
  end_tensions`);
* the collar: heave, surge, sway (mean displacement of its centre-line nodes), pitch (the
  least-squares plane through them about the axis normal to ``direction``, in degrees), the
  smallest freeboard of a pipe's top above the instantaneous wave surface η and above still
  water (the host's :func:`taichi_cage.output.metrics.collar_motions`).

The per-step values are reductions written in the kernel (a maximum by ``atomic_max``, exact
in any order; the collar's sums in one serial loop), so the extremes do not depend on the
thread count.
"""


import math

import numpy as np
import taichi as ti

from . import runtime
from .forces.springs import axial_tension_ti

#: the collar channels, in their order after the spring groups and line ends
COLLAR_CHANNELS = ("collar_heave_m", "collar_surge_m", "collar_sway_m", "collar_pitch_deg",
                   "collar_freeboard_min_m", "collar_freeboard_still_water_min_m")
#: start of a running maximum (below any force) and minimum
_LOW, _HIGH = -1e300, 1e300


@ti.data_oriented
class ExtremesTracker:
    """Running max/min (and their times) of the channels, for the simulation ``sim``.

    ``spring_group``: per spring, its group (−1: none), ``n_groups`` groups; ``ends``: rows
    (spring, end node, neighbour node, clamp on the seabed) with ``half_weight`` [N];
    ``centreline``: the collar's centre-line nodes (empty: no collar channels),
    ``tube_nodes``/``tube_radius`` [m]: each pipe node and its pipe's radius;
    ``direction``: the pitch's horizontal unit vector; ``pitch0_rad`` and ``rest_mean``: the
    pitch and the mean position of the undeformed centre line."""

    def __init__(self, sim, spring_group: np.ndarray, n_groups: int, ends: np.ndarray,
                 half_weight: np.ndarray, centreline: np.ndarray, tube_nodes: np.ndarray,
                 tube_radius: np.ndarray, direction, pitch0_rad: float,
                 rest_mean=(0.0, 0.0, 0.0)):
        real, i32 = runtime.real(), ti.i32
        self.sim = sim
        self.n_groups, self.n_ends = int(n_groups), len(ends)
        self.n_centre, self.n_tube = len(centreline), len(tube_nodes)
        self.has_collar = self.n_centre >= 3 and self.n_tube > 0
        self.n_channels = self.n_groups + self.n_ends + len(COLLAR_CHANNELS) * self.has_collar
        self.direction = [float(direction[0]), float(direction[1])]
        self.pitch0 = float(pitch0_rad)
        self.rest_mean = [float(c) for c in rest_mean]
        with runtime.allocation():
            self.group = ti.field(i32, max(sim.s, 1))
            self.end_data = ti.Vector.field(4, i32, max(self.n_ends, 1))
            self.end_weight = ti.field(real, max(self.n_ends, 1))
            self.centre = ti.field(i32, max(self.n_centre, 1))
            self.tube = ti.field(i32, max(self.n_tube, 1))
            self.radius = ti.field(real, max(self.n_tube, 1))
            self.now = ti.field(real, max(self.n_channels, 1))
            self.high = ti.field(real, max(self.n_channels, 1))
            self.low = ti.field(real, max(self.n_channels, 1))
            self.t_high = ti.field(real, max(self.n_channels, 1))
            self.t_low = ti.field(real, max(self.n_channels, 1))
            self.steps = ti.field(i32, ())
            if sim.s:
                runtime.upload(self.group, np.asarray(spring_group, np.int32))
            if self.n_ends:
                runtime.upload(self.end_data, np.asarray(ends, np.int32))
                runtime.upload(self.end_weight, np.asarray(half_weight, float))
            if self.has_collar:
                runtime.upload(self.centre, np.asarray(centreline, np.int32))
                runtime.upload(self.tube, np.asarray(tube_nodes, np.int32))
                runtime.upload(self.radius, np.asarray(tube_radius, float))
            runtime.fill(self.high, _LOW)
            runtime.fill(self.low, _HIGH)
            runtime.fill(self.t_high, math.nan)
            runtime.fill(self.t_low, math.nan)

    # ------------------------------------------------------------- kernels
    @ti.func
    def _spring_force(self, s, X, V, damped: ti.template()):
        """Axial force of spring s at (X, V) (tension positive) and its unit vector i → j."""
        f = self.sim.fields
        i, j = f.spring_i[s], f.spring_j[s]
        d = X[j] - X[i]
        length = d.norm()
        e = d / ti.max(length, 1e-12)
        rate = 0.0
        if ti.static(damped and f.has_damping):
            rate = (V[j] - V[i]).dot(e) / f.l0[s]
        t = axial_tension_ti(length / f.l0[s] - 1.0, rate, f.ea[s], f.ea2[s], f.ba[s],
                             f.tonly[s], self.sim.slack, True, ti.static(damped))
        return t, e

    @ti.func
    def _elevation(self, X, i, t, ramp):
        """The wave surface η above node i at time t, the amplitudes ramped as the loads'
        (:meth:`~.forces.flow.Flow.prepass`)."""
        flow = self.sim.flow
        eta = 0.0
        if ti.static(flow.has_waves):
            e = flow.wave_dir[None]
            s = X[i].x * e.x + X[i].y * e.y
            g = ti.cast(flow.waves_on[None], float) * ramp
            for c in range(flow.n_waves):
                eta += g * flow.wave_a[c] * ti.cos(flow.wave_k[c] * s - flow.wave_w[c] * t
                                                   + flow.wave_phase[c])
        return eta

    @ti.func
    def _collar(self, X, t, ramp):
        """The collar's channels at state X (one serial pass over its nodes)."""
        base = self.n_groups + self.n_ends
        n = ti.cast(self.n_centre, float)
        mean = ti.Vector([0.0, 0.0, 0.0])
        for k in range(self.n_centre):
            mean += X[self.centre[k]] / n
        sxx, sxy, syy, sxz, syz = 0.0, 0.0, 0.0, 0.0, 0.0
        for k in range(self.n_centre):
            p = X[self.centre[k]] - mean
            sxx += p.x * p.x
            sxy += p.x * p.y
            syy += p.y * p.y
            sxz += p.x * p.z
            syz += p.y * p.z
        det = sxx * syy - sxy * sxy  # the least-squares plane's slopes ∂z/∂x, ∂z/∂y
        a = (syy * sxz - sxy * syz) / det
        b = (sxx * syz - sxy * sxz) / det
        slope = a * self.direction[0] + b * self.direction[1]
        board, still = _HIGH, _HIGH
        for k in range(self.n_tube):
            i = self.tube[k]
            top = X[i].z + self.radius[k]
            still = ti.min(still, top)
            board = ti.min(board, top - self._elevation(X, i, t, ramp))
        d = mean - ti.Vector(self.rest_mean)
        self.now[base + 0] = d.z
        self.now[base + 1] = d.x
        self.now[base + 2] = d.y
        self.now[base + 3] = (ti.atan2(slope, 1.0) - self.pitch0) * (180.0 / math.pi)
        self.now[base + 4] = board
        self.now[base + 5] = still

    @ti.func
    def update(self, X, V, t, ramp):
        """The channels at state (X, V), time t, folded into the running extremes."""
        f = self.sim.fields
        for c in range(self.n_groups):
            self.now[c] = _LOW
        for s in range(f.s):
            g = self.group[s]
            if g >= 0:
                tension, _ = self._spring_force(s, X, V, True)
                ti.atomic_max(self.now[g], tension)
        for k in range(self.n_ends):
            row = self.end_data[k]
            tension, _ = self._spring_force(row[0], X, V, False)
            e = X[row[2]] - X[row[1]]
            pull = tension * e / ti.max(e.norm(), 1e-12)
            pull.z -= self.end_weight[k]
            if row[3] != 0:
                pull.z = ti.max(pull.z, 0.0)
            self.now[self.n_groups + k] = pull.norm()
        if ti.static(self.has_collar):
            for _ in range(1):
                self._collar(X, t, ramp)
        for c in range(self.n_channels):
            value = self.now[c]
            if value > self.high[c]:
                self.high[c] = value
                self.t_high[c] = t
            if value < self.low[c]:
                self.low[c] = value
                self.t_low[c] = t
        self.steps[None] += 1

    @ti.kernel
    def track(self, X: ti.template(), V: ti.template(), t: float, ramp: float):
        """:meth:`update` as one launch (the schemes' parallel paths, the implicit scheme)."""
        self.update(X, V, t, ramp)

    # ------------------------------------------------------------ host side
    def read(self) -> tuple[np.ndarray, ...]:
        """(max, time of max, min, time of min) per channel, and the steps tracked."""
        n = self.n_channels
        return (self.high.to_numpy()[:n], self.t_high.to_numpy()[:n], self.low.to_numpy()[:n],
                self.t_low.to_numpy()[:n], int(self.steps[None]))
