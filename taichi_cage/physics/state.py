"""State: node positions and velocities, the objects integrators read and write.

A simulation owns its current :class:`State`; an integrator that needs more (a scratch state
for ping-pong steps, RK4 stages) makes its own with :meth:`State.like`.
"""


import numpy as np
import taichi as ti

from . import runtime, uploads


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
        if runtime.allocating():  # packed with the other fields' first writes
            runtime.upload(self.x, np.asarray(x, np.float64))
            if v is None:
                runtime.fill(self.v, 0.0)
            else:
                runtime.upload(self.v, np.asarray(v, np.float64))
            return
        if v is None:  # a steady solver's every trial: positions at rest, one launch
            self._transfer("set_at_rest", lambda: uploads.field_writer(self.x, (self.v,)))(x)
        else:
            self._transfer("set_x", lambda: uploads.field_writer(self.x))(x)
            self._transfer("set_v", lambda: uploads.field_writer(self.v))(v)

    def _transfer(self, name: str, make):
        """The transfer kernel ``name``, made on first use (it is this state's own)."""
        kernels = self.__dict__.setdefault("_kernels", {})
        if name not in kernels:
            kernels[name] = make()
        return kernels[name]

    def copy_from(self, other: "State") -> None:
        self.x.copy_from(other.x)
        self.v.copy_from(other.v)

    def positions(self) -> np.ndarray:
        return self._transfer("x", lambda: uploads.field_reader(self.x))()

    def velocities(self) -> np.ndarray:
        return self._transfer("v", lambda: uploads.field_reader(self.v))()
