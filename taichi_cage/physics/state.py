"""State: node positions and velocities, the objects integrators read and write.

A simulation owns its current :class:`State`; an integrator that needs more (a scratch state
for ping-pong steps, RK4 stages) makes its own with :meth:`State.like`.
"""


import numpy as np
import taichi as ti

from . import runtime


@ti.data_oriented
class State:
    def __init__(self, n_nodes: int):
        self.n = n_nodes
        self.x = ti.Vector.field(3, runtime.real(), n_nodes)
        self.v = ti.Vector.field(3, runtime.real(), n_nodes)

    @classmethod
    def like(cls, other: "State") -> "State":
        return cls(other.n)

    def set(self, x: np.ndarray, v: np.ndarray | None = None) -> None:
        runtime.upload(self.x, np.asarray(x, np.float64))
        if v is None:
            runtime.fill(self.v, 0.0)
        else:
            runtime.upload(self.v, np.asarray(v, np.float64))

    def copy_from(self, other: "State") -> None:
        self.x.copy_from(other.x)
        self.v.copy_from(other.v)

    def positions(self) -> np.ndarray:
        return self.x.to_numpy()

    def velocities(self) -> np.ndarray:
        return self.v.to_numpy()
