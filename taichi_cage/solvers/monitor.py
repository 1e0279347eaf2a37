"""The solvers' monitor: time series, progress lines, snapshot hooks and the divergence guard.

A monitor is told its clock (``transient``): a transient samples the waves at the sampled
instant and the fluid sees the structure's velocity; a steady solve counts iterations, its
loads are at rest and at full strength.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..components import Component
from ..physics.forces.flow import ramp_factor
from ..physics.forces.springs import spring_tensions
from .base import Diverged
from .registry import is_transient


class Monitor:
    """Collects the time series, prints progress lines, and calls snapshot hooks."""

    def __init__(self, sim, scene, snapshot_hook=None, quiet: bool = False,
                 transient: bool | None = None, stop_requested=None):
        self.system = sim
        #: called at every check; True stops the run as Ctrl-C does (KeyboardInterrupt, the
        #: state kept): a sweep's driver asks its runs to stop this way
        self.stop_requested = stop_requested
        self.scene = scene
        self.transient = (is_transient(scene.solver) if transient is None
                          else bool(transient))
        self.rows: list[dict] = []
        #: a transient's extremes over every step (solvers.extremes.read_extremes), set when
        #: it reaches its end
        self.extremes: dict | None = None
        self.snapshot_hook = snapshot_hook
        self.quiet = quiet
        self._last_print = time.perf_counter()
        self.progress_interval = scene.output.progress_interval_s
        self.x0 = sim.model.position_m.copy()
        self.last_good: tuple[np.ndarray, np.ndarray] = (self.x0.copy(),
                                                         np.zeros_like(self.x0))
        self.last_good_step = 0
        self.last_good_time = 0.0
        self.snapshot_every = math.inf  # in iterations (steady) or seconds (transient)
        self._next_snapshot = math.inf

    # ------------------------------------------------------------ sampling
    def sample(self, step: int, time_s: float, residual: float, ke: float) -> dict:
        s = self.system
        if self.transient:
            s.flow.flow_time[None] = time_s  # waves at the sampled instant
        if self.transient and step > 0:
            # on the contact candidates of the scheme's own rebuild schedule: a sample that
            # rebuilt them would move the run's path with solver.check_interval
            s.compute_forces(s.state.x, s.state.v, self.ramp(time_s), 1)
        else:
            s.evaluate_forces(self.ramp(time_s) if self.transient else 1.0, int(self.transient))
        hydro = s.loads()[1].sum(axis=0)
        x = s.positions()
        t = spring_tensions(s.model, x, s.velocities() if self.transient else None, s.slack)
        row = dict(step=step, time_s=time_s, volume_m3=s.volume_m3(),
                   drag_x_N=hydro[0], drag_y_N=hydro[1], drag_z_N=hydro[2],
                   residual_N=residual, kinetic_energy_J=ke,
                   max_tension_N=float(t.max()) if len(t) else 0.0)
        stats = s.contact_stats()
        if stats:
            row["contacts"] = stats["contacts"]
            row["max_penetration_m"] = stats["max_penetration_m"]
        self.rows.append(row)
        self._maybe_snapshot(step, time_s, x)
        return row

    def respace_snapshots(self, every: float, after: float) -> None:
        """Snapshots from now on every ``every``, the next at its first multiple past
        ``after`` (a hook that thins the ones already written calls this)."""
        self.snapshot_every = every
        self._next_snapshot = (after // every + 1) * every

    def _maybe_snapshot(self, step: int, time_s: float, x: np.ndarray) -> None:
        if self.snapshot_hook is None or not math.isfinite(self.snapshot_every):
            return
        clock = time_s if self.transient else step
        if not math.isfinite(self._next_snapshot):
            self._next_snapshot = self.snapshot_every
        if clock >= self._next_snapshot and clock > 0:
            self.snapshot_hook(step, time_s, x)
            while self._next_snapshot <= clock:
                self._next_snapshot += self.snapshot_every

    def ramp(self, time_s: float) -> float:
        return ramp_factor(time_s, self.scene.solver.ramp_s)

    def progress(self, row: dict, label: str, force: bool = False) -> None:
        now = time.perf_counter()
        if self.quiet or (not force and now - self._last_print < self.progress_interval):
            return
        self._last_print = now
        print(f"  {label} step {row['step']:>8d}  t={row['time_s']:9.3f}  "
              f"residual={row['residual_N']:10.4g} N  KE={row['kinetic_energy_J']:10.4g} J  "
              f"volume={row['volume_m3']:10.2f} m3", flush=True)

    # --------------------------------------------------------------- guard
    def check(self, step: int, time_s: float) -> None:
        """Raise :class:`Diverged` (restoring the last good state) if the state is bad, and
        KeyboardInterrupt (the state is good and kept) if :attr:`stop_requested` says so."""
        s = self.system
        x = s.positions()
        v = s.velocities()
        scale = 10.0 * max(1.0, float(np.ptp(self.x0, axis=0).max()))
        bad = ~np.isfinite(x).all(axis=1) | ~np.isfinite(v).all(axis=1)
        far = np.linalg.norm(x - self.x0, axis=1) > scale
        # pseudo-velocities of a steady solve are not speeds
        fast = (np.linalg.norm(v, axis=1) > self.scene.solver.max_speed_m_s if self.transient
                else np.zeros(len(v), bool))
        worst = bad | far | fast
        if np.any(worst):
            i = int(np.flatnonzero(worst)[0])
            comp = Component(int(s.model.node_component[i])).name.lower()
            what = ("non-finite position/velocity" if bad[i] else
                    f"moved {np.linalg.norm(x[i] - self.x0[i]):.3g} m" if far[i] else
                    f"speed {np.linalg.norm(v[i]):.3g} m/s > solver.max_speed_m_s")
            s.set_state(*self.last_good)
            raise Diverged(
                f"diverged at step {step} (t = {time_s:.6g} s): node {i} ({comp}) {what}; "
                f"last good state kept from step {self.last_good_step} "
                f"(t = {self.last_good_time:.6g} s)")
        self.last_good = (x, v)
        self.last_good_step = step
        self.last_good_time = time_s
        if self.stop_requested is not None and self.stop_requested():
            raise KeyboardInterrupt
