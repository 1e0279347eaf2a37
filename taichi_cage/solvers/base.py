"""What every solver shares: one call signature and one result type.

``make_solver(scene.solver).run(sim, monitor) -> SolveResult`` for every scheme, so a test
can put the same scene through each and compare. Each solver drives an integrator that owns
its kernels and scratch and advances the simulation's state with
``integrator.advance(n_steps, dt=…, t0=…, ramp_s=…, serial=…)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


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
