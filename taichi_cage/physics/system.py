"""A simulation: model fields, state and force components composed into force kernels.

Created only by :func:`make_simulation` (a built ``Model`` and :class:`PhysicsOptions`).
The force on node i at a state (X, V) is the sum, in a fixed order, of the components in
:mod:`taichi_cage.physics.forces`: its own loads (weight, buoyancy, sphere drag, Morison),
its springs' tensions and bar loads (evaluated once per spring in a prepass, gathered per
node), contact, seabed, external loads. Integrators (:mod:`taichi_cage.solvers`) call
:meth:`Simulation.prepass` and :meth:`Simulation.node_force` inside their own kernels, so an
integrator step stays one launch whatever components a scene has.

Forces are gathered — each node sums its own contributions and writes only its own force —
so sums are bit-reproducible run to run (no atomic scatter). The fluid sees the structure's
velocity times ``use_vel`` (1 in transients, 0 for a load at rest).
"""



import numpy as np
import taichi as ti

from ..model import Model
from . import runtime, uploads
from .fields import ModelFields
from .forces.external import ExternalLoads
from .forces.flow import Flow
from .forces.node_loads import NodeLoads
from .forces.seabed import Seabed
from .forces.springs import SpringForces
from .options import PhysicsOptions
from .state import State
from .stiffness import contact_node_stiffness, node_stiffness, seabed_contact_area, stable_time_step
from .volume import VolumeKernel


@ti.func
def vec3(a, b, c):
    return ti.Vector([a, b, c])


def make_simulation(model: Model, options: PhysicsOptions | None = None) -> "Simulation":
    """The one way to create a simulation: fields uploaded from ``model``, components made
    from ``options`` (see :func:`taichi_cage.scene.options.physics_options` for a scene)."""
    return Simulation(model, options or PhysicsOptions())


@ti.data_oriented
class Simulation:
    def __init__(self, model: Model, options: PhysicsOptions):
        with runtime.allocation():  # every field of the simulation in one Taichi tree
            self._build(model, options)

    def _build(self, model: Model, options: PhysicsOptions) -> None:
        self.model = model
        self.options = options
        self.n, self.s = model.n_nodes, model.n_springs
        self.slack = float(options.slack_stiffness_fraction)
        self.g = float(options.gravity)
        self.fields = ModelFields(model)
        self.state = State(self.n)
        self.state.set(model.position_m)
        self.flow = Flow(self.n, options.sea, options.current_profile)
        self.flow.set_current(options.current_m_s)
        self.node_loads = NodeLoads(self.fields, self.flow, options.water_density,
                                    options.gravity)
        self.springs = SpringForces(self.fields, self.flow, options.water_density,
                                    options.viscosity, self.slack)
        self.external = ExternalLoads(self.fields, self.flow)
        self.seabed = (Seabed(self.n, options.seabed, seabed_contact_area(model))
                       if options.seabed is not None else None)
        k_contact = contact_node_stiffness(model, options)
        self.contact = None
        self.rebuild_interval = 1
        if k_contact is not None:  # nets in contact: only then the contact kernels load
            from .forces.contact import ContactSet

            c = options.contact
            self.contact = ContactSet(model, c.thickness_m, c.depth_m, k_contact,
                                      two_way=c.two_way)
            self.rebuild_interval = int(c.rebuild_interval)
        self.has_contact = self.contact is not None
        self.has_seabed = self.seabed is not None
        self.has_friction = self.has_seabed and self.seabed.has_friction
        self.node_stiffness = node_stiffness(model, options)
        self.volume = VolumeKernel(model.volume_rings)
        real = runtime.real()
        self.force = ti.Vector.field(3, real, self.n)  # total, at the last evaluation
        self.hydro = ti.Vector.field(3, real, self.n)  # its fluid part

    # ------------------------------------------------------------ host side
    @property
    def x(self):
        return self.state.x

    @property
    def v(self):
        return self.state.v

    def positions(self) -> np.ndarray:
        return self.state.positions()

    def velocities(self) -> np.ndarray:
        return self.state.velocities()

    def set_state(self, x: np.ndarray, v: np.ndarray | None = None) -> None:
        self.state.set(x, v)

    def set_current(self, u) -> None:
        self.flow.set_current(u)

    def set_shielding(self, factors: np.ndarray) -> None:
        self.flow.set_shielding(factors)

    def volume_m3(self) -> float:
        return self.volume.of(self.state.x)

    def stable_dt(self) -> float:
        """Largest stable explicit step (:func:`~taichi_cage.physics.stiffness.
        stable_time_step`)."""
        return stable_time_step(self.model, self.options)

    # ------------------------------------------------------------- physics
    @ti.func
    def prepass(self, X, V, ramp, use_vel):
        """What the node gather reads from elsewhere, for state (X, V): the contact blend
        normalisers, with waves the flow at every node (at ``flow.flow_time``), then every
        spring's load."""
        self.node_prepass(X, ramp)
        self.springs.evaluate(X, V, ramp, use_vel)

    @ti.func
    def node_prepass(self, X, ramp):
        """The part of :meth:`prepass` before the springs: contact normalisers, waves' flow."""
        if ti.static(self.has_contact):
            self.contact.prepass(X)
        if ti.static(self.flow.has_waves):
            self.flow.prepass(X, ramp)

    @ti.func
    def node_force(self, i, X, V, ramp, use_vel):
        """(total force, its fluid part) on node i for state (X, V); :meth:`prepass` must have
        run on the same state."""
        xi = X[i]
        vi = V[i] * use_vel
        f, fh = self.node_loads.force(i, xi, vi, ramp)
        f, fh = self.springs.gather(i, f, fh)
        return self._other_loads(i, X, xi, vi, ramp, f, fh)

    @ti.func
    def line_node_force(self, i, X, V, ramp, use_vel, t_before, b_before, t_after, b_after):
        """:meth:`node_force` on a line model (``fields.is_line``), the loads (tension on the
        first end, bar load) of springs i − 1 and i given (:meth:`SpringForces.gather_line`);
        :meth:`node_prepass` must have run on the same state."""
        xi = X[i]
        vi = V[i] * use_vel
        f, fh = self.node_loads.force(i, xi, vi, ramp)
        f, fh = self.springs.gather_line(i, f, fh, t_before, b_before, t_after, b_after)
        return self._other_loads(i, X, xi, vi, ramp, f, fh)

    @ti.func
    def _other_loads(self, i, X, xi, vi, ramp, f, fh):
        """Node i's loads after its own and its springs': contact, seabed, external."""
        if ti.static(self.has_contact):
            f += self.contact.node_force(i, X)
        if ti.static(self.has_seabed):
            f = self.seabed.add(i, xi, vi, f)
        if ti.static(self.fields.has_external):
            f = self.external.add(i, ramp, f)
        return f + fh, fh

    @ti.func
    def inertia(self, i, X):
        return self.node_loads.inertia(i, X)

    @ti.func
    def force_pass(self, X, V, ramp, use_vel):
        """The prepass and the node gather at state (X, V), into ``force`` and ``hydro``."""
        self.prepass(X, V, ramp, use_vel)
        for i in range(self.n):
            f, fh = self.node_force(i, X, V, ramp, use_vel)
            self.force[i] = f
            self.hydro[i] = fh

    @ti.kernel
    def compute_forces(self, X: ti.template(), V: ti.template(), ramp: float,
                       use_vel: ti.i32):
        """Forces at state (X, V) into ``force`` (total) and ``hydro`` (fluid part); on fixed
        nodes ``force`` is minus the load the structure puts on its support."""
        self.force_pass(X, V, ramp, use_vel)

    @ti.kernel
    def compute_tangent(self, X: ti.template(), ramp: float, ka: ti.types.ndarray(),
                        kd: ti.types.ndarray(), kn: ti.types.ndarray()):
        """Every component's tangent blocks at rest at positions X (see
        :class:`~taichi_cage.physics.tangent.Tangent`, which assembles them): springs' axial
        and drag blocks, written into host arrays ``ka`` and ``kd`` (S, 3, 3), each node's
        own-load and seabed block into ``kn`` (N, 3, 3), contact pairs into the contact
        set's fields. (Written out in the kernel: reading the three fields afterwards cost
        as much as computing them.)"""
        if ti.static(self.has_contact):
            self.contact.prepass(X)
            self.contact.tangent(X)
        self.springs.tangent(X, ramp)
        for i in range(self.n):
            k = self.node_loads.tangent(i, X[i], ramp)
            if ti.static(self.has_seabed):
                k += self.seabed.tangent(i, X[i])
            for a, b in ti.static(ti.ndrange(3, 3)):
                kn[i, a, b] = k[a, b]
        for s in range(self.s):
            for a, b in ti.static(ti.ndrange(3, 3)):
                ka[s, a, b] = self.springs.k_axial[s][a, b]
                kd[s, a, b] = self.springs.k_drag[s][a, b]

    @ti.kernel
    def _forces_from_arrays(self, x: ti.types.ndarray(), v: ti.types.ndarray(),
                            t: float, set_time: ti.i32, ramp: float, use_vel: ti.i32,
                            force: ti.types.ndarray(), hydro: ti.types.ndarray(),
                            inertia: ti.types.ndarray()):
        """:meth:`compute_forces` at host arrays (x, v), written into host arrays: one launch
        in all (the arrays are passed by reference on the CPU), where uploading the state,
        computing and downloading the results were five to seven."""
        X, V = ti.static(self.state.x, self.state.v)
        for i in range(self.n):
            for d in ti.static(range(3)):
                X[i][d] = x[i, d]
                V[i][d] = v[i, d]
        if set_time:
            self.flow.flow_time[None] = t
        self.force_pass(X, V, ramp, use_vel)
        for i in range(self.n):
            for d in ti.static(range(3)):
                force[i, d] = self.force[i][d]
                hydro[i, d] = self.hydro[i][d]
            inertia[i] = self.inertia(i, X)

    def forces_at(self, x: np.ndarray, v: np.ndarray | None = None, *, ramp: float = 1.0,
                  use_vel: int = 0, time_s: float | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(force, fluid part, inertia) at the state (x, v) (v = 0 if None), on the present
        contact candidate lists, with the flow at ``time_s`` (None: at the flow's own time);
        leaves the simulation's state at (x, v) and ``force``/``hydro`` filled, as
        :meth:`set_state` and :meth:`compute_forces` would."""
        x = np.ascontiguousarray(x, np.float64)
        v = np.zeros_like(x) if v is None else np.ascontiguousarray(v, np.float64)
        force, hydro = np.empty_like(x), np.empty_like(x)
        inertia = np.empty(self.n)
        self._forces_from_arrays(x, v, 0.0 if time_s is None else float(time_s),
                                 int(time_s is not None), float(ramp), int(use_vel),
                                 force, hydro, inertia)
        return force, hydro, inertia

    def evaluate_forces(self, ramp: float, use_vel: int, state: State | None = None) -> None:
        """:meth:`compute_forces` on ``state`` (the simulation's own by default) with fresh
        contact candidate lists."""
        st = state or self.state
        if self.contact is not None:
            self.contact.build(st.x)
        self.compute_forces(st.x, st.v, ramp, use_vel)

    def loads(self) -> tuple[np.ndarray, np.ndarray]:
        """(total force, its fluid part) per node [N] at the last evaluation, as arrays."""
        kernels = self.__dict__.setdefault("_readers", {})
        if not kernels:
            kernels["loads"] = uploads.fields_reader((self.force, self.hydro))
        return kernels["loads"]()

    def residual_N(self) -> float:
        """Largest force on a free node in ``force`` (the last evaluation)."""
        f = self.loads()[0]
        free = ~self.model.fixed
        return float(np.linalg.norm(f[free], axis=1).max()) if np.any(free) else 0.0

    def rebuild_chunks(self, n_steps: int, state: State | None = None):
        """Split a batch of steps at contact rebuilds (the candidate lists are refreshed
        from ``state`` before each chunk)."""
        st = state or self.state
        if self.contact is None:
            if n_steps > 0:
                yield n_steps
            return
        while n_steps > 0:
            chunk = min(n_steps, self.rebuild_interval)
            self.contact.build(st.x)
            yield chunk
            n_steps -= chunk

    def contact_stats(self) -> dict:
        if self.contact is None:
            return {}
        self.contact.build(self.state.x)
        self.contact.stats(self.state.x)
        return {"contacts": int(self.contact.n_active[None]),
                "max_penetration_m": float(self.contact.max_pen[None]),
                "contact_thickness_m": self.contact.thickness,
                "contact_overflow": bool(self.contact.overflow[None])}
