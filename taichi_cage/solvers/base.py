"""What every solver shares: one call signature, the divergence guard, progress and sampling.

``solver.run(system, scene, monitor) -> SolveResult`` for every scheme, so a test can put the
same scene through each and compare.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..components import NET_COMPONENTS, Component
from ..physics.shielding import shielding_factors


class Diverged(RuntimeError):
    """A run blew up; the message says when and where. The system holds the last good state."""


@dataclass
class SolveResult:
    solver: str
    converged: bool
    steps: int
    sim_time_s: float
    message: str
    residual_N: float = math.nan
    kinetic_energy_J: float = math.nan
    diverged: bool = False
    extra: dict = field(default_factory=dict)


def spring_tensions(model, x: np.ndarray, slack_fraction: float = 0.0) -> np.ndarray:
    """Axial force of every spring at positions x (tension positive)."""
    d = x[model.springs[:, 1]] - x[model.springs[:, 0]]
    strain = np.linalg.norm(d, axis=1) / model.rest_length_m - 1.0
    t = model.axial_stiffness_N * strain + model.quadratic_stiffness_N * strain * np.maximum(
        strain, 0.0)
    slack = model.tension_only & (strain < 0)
    t[slack] *= slack_fraction
    return t


class Monitor:
    """Collects the time series, prints progress lines, and calls snapshot hooks."""

    def __init__(self, system, scene, snapshot_hook=None, quiet: bool = False):
        self.system = system
        self.scene = scene
        self.rows: list[dict] = []
        self.snapshot_hook = snapshot_hook
        self.quiet = quiet
        self._last_print = time.perf_counter()
        self.progress_interval = scene.output.progress_interval_s
        self.x0 = system.model.position_m.copy()
        self.last_good: tuple[np.ndarray, np.ndarray] = (self.x0.copy(),
                                                         np.zeros_like(self.x0))
        self.last_good_step = 0
        self.last_good_time = 0.0
        self.snapshot_every = math.inf  # in iterations (steady) or seconds (transient)
        self._next_snapshot = math.inf

    # ------------------------------------------------------------ sampling
    def sample(self, step: int, time_s: float, residual: float, ke: float) -> dict:
        s = self.system
        if self.scene.solver.kind != "steady":
            s.flow_time[None] = time_s  # waves at the sampled instant
        s.evaluate_forces(1.0 if self.scene.solver.kind == "steady" else self.ramp(time_s),
                          0 if self.scene.solver.kind == "steady" else 1)
        hydro = s.hydro.to_numpy().sum(axis=0)
        x = s.positions()
        t = spring_tensions(s.model, x, s.slack)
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

    def _maybe_snapshot(self, step: int, time_s: float, x: np.ndarray) -> None:
        if self.snapshot_hook is None or not math.isfinite(self.snapshot_every):
            return
        clock = step if self.scene.solver.kind == "steady" else time_s
        if not math.isfinite(self._next_snapshot):
            self._next_snapshot = self.snapshot_every
        if clock >= self._next_snapshot and clock > 0:
            self.snapshot_hook(step, time_s, x)
            while self._next_snapshot <= clock:
                self._next_snapshot += self.snapshot_every

    def ramp(self, time_s: float) -> float:
        r = self.scene.solver.ramp_s
        return 1.0 if r <= 0 else min(1.0, time_s / r)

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
        """Raise :class:`Diverged` (restoring the last good state) if the state is bad."""
        s = self.system
        x = s.positions()
        v = s.velocities()
        scale = 10.0 * max(1.0, float(np.ptp(self.x0, axis=0).max()))
        bad = ~np.isfinite(x).all(axis=1) | ~np.isfinite(v).all(axis=1)
        far = np.linalg.norm(x - self.x0, axis=1) > scale
        fast = np.linalg.norm(v, axis=1) > self.scene.solver.max_speed_m_s
        if self.scene.solver.kind == "steady":
            fast[:] = False  # pseudo-velocities of dynamic relaxation are not speeds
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


def shielding_gap(model) -> float:
    """Smallest upstream distance at which a crossed net panel counts as a separate layer:
    the median length of the netting's virtual bars (one virtual mesh)."""
    net = model.drag_width_m > 0
    net &= np.isin(model.spring_component, [int(c) for c in NET_COMPONENTS])
    return float(np.median(model.rest_length_m[net])) if np.any(net) else 0.0


def shielding_for(model, scene, x: np.ndarray) -> np.ndarray:
    """Per-node shielding factors for geometry ``x`` under the scene's shielding settings."""
    hyd = scene.hydrodynamics
    d = scene.current.direction_deg * math.pi / 180
    tris, solidity = model.triangles, model.triangle_solidity
    tri_comp = model.triangle_component
    if not hyd.egg_net_shields:
        keep = tri_comp != int(Component.EGG_NET)
        tris, solidity, tri_comp = tris[keep], solidity[keep], tri_comp[keep]
    # net ids: the egg net, and the cage net with everything mounted on it
    egg = int(Component.EGG_NET)
    node_net = np.where(model.node_component == egg, 2, 1)
    triangle_net = np.where(tri_comp == egg, 2, 1)
    return shielding_factors(x, tris, solidity, np.array([math.cos(d), math.sin(d), 0.0]),
                             hyd.shielding, hyd.shielding_factor, min_gap=shielding_gap(model),
                             node_net=node_net, triangle_net=triangle_net)


def update_shielding(system, scene) -> np.ndarray:
    """Recompute the per-node shielding factors from the present geometry."""
    f = shielding_for(system.model, scene, system.positions())
    system.set_shielding(f)
    return f


def current_vector(scene) -> np.ndarray:
    d = scene.current.direction_deg * math.pi / 180
    return scene.current.speed_m_s * np.array([math.cos(d), math.sin(d), 0.0])
