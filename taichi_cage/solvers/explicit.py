"""Transient explicit integrators: classical RK4 (002's scheme) and symplectic Euler.

Each integrator owns its kernels and scratch states; its per-node stage is written once as a
Taichi function used both by the serial fused loop (a batch of steps in one launch: on one
thread the launches cost more than the arithmetic of a cage-size step) and by the parallel
path (one launch per step or stage). Both refuse a time step above the stability estimate of
the stiffest spring (Gershgorin bound, :meth:`Simulation.stable_dt`; RK4's stability interval
on the imaginary axis is 2.83/2 × larger than symplectic Euler's). Loads ramp up over
``solver.ramp_s`` (:func:`~taichi_cage.physics.forces.flow.ramp_factor`). After each step
the state is folded into the running extremes (:mod:`taichi_cage.physics.extremes`), in the
same launch on the serial path. The run around the steps (steady start, shielding,
sampling) is the transient driver's (:mod:`.transient`).
"""


import taichi as ti

from ..physics import runtime
from ..physics.forces.flow import ramp_factor, ramp_factor_ti
from ..physics.state import State
from .registry import solver_kind
from .transient import TransientSolver

#: RK4's stages: (time of the stage as a fraction of dt, fraction of dt to the next stage's
#: state, weight of the stage's slope, first stage, last stage)
RK4_STAGES = ((0.0, 0.5, 1.0, 1, 0), (0.5, 0.5, 2.0, 0, 0), (0.5, 1.0, 2.0, 0, 0),
              (1.0, 0.0, 1.0, 0, 1))


class UnstableTimeStep(ValueError):
    pass


@ti.func
def vec3(a, b, c):
    return ti.Vector([a, b, c])


@ti.data_oriented
class _KineticEnergy:
    """Per-node kinetic energy written by the update, summed serially (bit-reproducible
    whatever the thread count); and the running extremes (``tracker``, None: none) folded in
    after every step that ends past ``track_from_s``."""

    def __init__(self, n: int, tracker=None, track_from_s: float = 0.0):
        self.n = n
        self.ke_node = ti.field(runtime.real(), n)
        self.tracker = tracker
        self.tracking = tracker is not None
        self.track_from_s = float(track_from_s)

    @ti.func
    def _track(self, x, v, t, ramp_s):
        """The state (x, v) at the end of a step, time t, into the running extremes."""
        if ti.static(self.tracking):
            if t > self.track_from_s:
                self.tracker.update(x, v, t, ramp_factor_ti(t, ramp_s))

    def track(self, state, t: float, ramp_s: float) -> None:
        """:meth:`_track` as its own launch (the parallel paths)."""
        if self.tracker is not None and t > self.track_from_s:
            self.tracker.track(state.x, state.v, t, ramp_factor(t, ramp_s))

    @ti.kernel
    def sum_kinetic_energy(self) -> float:
        ke = 0.0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            ke += self.ke_node[i]
        return ke


#: Taichi 1.7.4's CPU backend hands a parallel loop to its threads in chunks of 512
#: iterations; a loop of 512 or fewer runs on one thread (benchmarks/README.md, Two threads
#: against one)
CPU_CHUNK = 512
#: fewest nodes a block of the line step should hold: each block evaluates the spring before
#: its first node again (one spring in this many is evaluated twice)
LINE_BLOCK_MIN_NODES = 32


def line_block_nodes(n_nodes: int, threads: int) -> int:
    """Nodes per block of the line step's parallel loop over blocks: with several threads
    enough blocks for whole chunks of :data:`CPU_CHUNK` on every thread (one to eight chunks a
    thread, fewer where blocks would be under :data:`LINE_BLOCK_MIN_NODES` nodes); with one,
    whose loop runs on one thread anyway, blocks of :data:`LINE_BLOCK_MIN_NODES`."""
    if threads <= 1:
        return LINE_BLOCK_MIN_NODES
    per_chunk = CPU_CHUNK * threads
    chunks = min(8, max(1, n_nodes // (per_chunk * LINE_BLOCK_MIN_NODES)))
    return max(1, -(-n_nodes // (per_chunk * chunks)))


@ti.data_oriented
class SymplecticEulerIntegrator(_KineticEnergy):
    """Symplectic Euler. The serial batch ping-pongs between the state and the scratch
    state (no copy a step). A line model (``ModelFields.is_line``: a mooring line or chain
    alone) steps in one loop over blocks of nodes, each block evaluating its springs, then
    gathering and updating its nodes (:meth:`_line_block`): one parallel loop a step where
    the general step has two, spring loads read back while in cache, no CSR. The same
    operations in the same order as the general step, in either mode: the same bits
    (tests/test_explicit_mode.py). ``line_path=False`` takes the general step on a line."""

    def __init__(self, sim, tracker=None, track_from_s: float = 0.0, line_path: bool = True):
        super().__init__(sim.n, tracker, track_from_s)
        self.sim = sim
        self.scratch = State.like(sim.state)
        self.line = bool(line_path) and sim.fields.is_line
        self.block = line_block_nodes(sim.n, runtime.parallel_threads())

    @ti.func
    def _node(self, i, xin, vin, xout, vout, dt, ramp):
        f, fh = self.sim.node_force(i, xin, vin, ramp, 1)
        self._update(i, xin, vin, xout, vout, dt, f)

    @ti.func
    def _update(self, i, xin, vin, xout, vout, dt, f):
        """Node i from (xin, vin) into (xout, vout) under the total force f."""
        sim = self.sim
        if sim.fields.fixed[i] != 0:
            xout[i] = xin[i]
            vout[i] = vec3(0.0, 0.0, 0.0)
        else:
            m = sim.inertia(i, xin)
            vn = vin[i] + dt * f / m
            vout[i] = vn
            xout[i] = xin[i] + dt * vn
            self.ke_node[i] = 0.5 * m * vn.norm_sqr()

    @ti.func
    def _line_block(self, a, b, xin, vin, xout, vout, dt, ramp, u_cur):
        """Nodes a … b − 1 of a line model: springs a … b − 1 into the spring fields (this
        block's own), spring a − 1 (the previous block's) again into registers, then each
        node's gather and update; ``u_cur``: the ramped current. :meth:`Simulation.
        node_prepass` must have run on (xin, vin)."""
        sim = self.sim
        sp = sim.springs
        n_springs = sim.s
        t_before = vec3(0.0, 0.0, 0.0)
        b_before = vec3(0.0, 0.0, 0.0)
        if a > 0:
            t_before, b_before = sp.spring_forces(a - 1, xin, vin, u_cur, ramp, 1)
        for s in range(a, ti.min(b, n_springs)):
            sp.spring_load(s, xin, vin, u_cur, ramp, 1)
        for i in range(a, b):
            t_after = vec3(0.0, 0.0, 0.0)
            b_after = vec3(0.0, 0.0, 0.0)
            if i < n_springs:
                t_after = sp.tension[i]
                b_after = sp.bar_load[i]
            f, fh = sim.line_node_force(i, xin, vin, ramp, 1, t_before, b_before, t_after,
                                        b_after)
            self._update(i, xin, vin, xout, vout, dt, f)
            t_before = t_after
            b_before = b_after

    @ti.kernel
    def step(self, xin: ti.template(), vin: ti.template(), xout: ti.template(),
             vout: ti.template(), dt: float, ramp: float):
        """One step from (xin, vin) into (xout, vout): one launch."""
        sim = self.sim
        if ti.static(self.line):
            sim.node_prepass(xin, ramp)
            u_cur = sim.flow.ramped_current(ramp)
            nb = ti.static(self.block)
            for k in range((sim.n + nb - 1) // nb):
                self._line_block(k * nb, ti.min(k * nb + nb, sim.n), xin, vin, xout, vout, dt,
                                 ramp, u_cur)
        else:
            sim.prepass(xin, vin, ramp, 1)
            for i in range(sim.n):
                self._node(i, xin, vin, xout, vout, dt, ramp)

    @ti.func
    def _whole_step(self, xin, vin, xout, vout, dt, ramp):
        """One step of the whole model from (xin, vin) into (xout, vout), as serial loops
        inside the serial batch."""
        sim = self.sim
        if ti.static(self.line):
            sim.node_prepass(xin, ramp)
            self._line_block(0, sim.n, xin, vin, xout, vout, dt, ramp,
                             sim.flow.ramped_current(ramp))
        else:
            sim.prepass(xin, vin, ramp, 1)
            for i in range(sim.n):
                self._node(i, xin, vin, xout, vout, dt, ramp)

    @ti.kernel
    def steps_serial(self, n_steps: ti.i32, dt: float, t0: float, ramp_s: float,
                     first: ti.i32):
        """``n_steps`` steps in one serial launch, step k at t0 + (first + k) dt; the state
        ends in the simulation's. Even steps go into the scratch state, odd ones back (no
        copy a step); an odd count copies home at the end."""
        sim = self.sim
        x, v = ti.static(sim.state.x, sim.state.v)
        xa, va = ti.static(self.scratch.x, self.scratch.v)
        ti.loop_config(serialize=True)
        for step in range(n_steps):
            t = t0 + (first + step) * dt
            ramp = ramp_factor_ti(t, ramp_s)
            t_end = t0 + (first + step + 1) * dt
            sim.flow.flow_time[None] = t
            if step % 2 == 0:
                self._whole_step(x, v, xa, va, dt, ramp)
                self._track(xa, va, t_end, ramp_s)
                if step == n_steps - 1:
                    for i in range(sim.n):
                        x[i] = xa[i]
                        v[i] = va[i]
            else:
                self._whole_step(xa, va, x, v, dt, ramp)
                self._track(x, v, t_end, ramp_s)

    def advance(self, n_steps: int, *, dt: float, t0: float, ramp_s: float,
                serial: bool, first: int = 0) -> None:
        """``n_steps`` steps, step k at time t0 + (first + k) dt: the run's driver gives the
        step's index (t0 = 0), so that a step's time is its index × dt whatever batches the
        steps go in (t0 = first·dt, then + k·dt rounds differently by batch)."""
        if serial:
            self.steps_serial(n_steps, dt, t0, ramp_s, first)
            return
        # ping-pong through the scratch state and back; an odd last step copies home
        sim, a = self.sim, self.scratch
        st = sim.state

        def one(src, dst, t):
            sim.flow.flow_time[None] = t
            self.step(src.x, src.v, dst.x, dst.v, dt, ramp_factor(t, ramp_s))
            self.track(dst, t + dt, ramp_s)

        for k in range(first, first + n_steps - 1, 2):
            one(st, a, t0 + k * dt)
            one(a, st, t0 + (k + 1) * dt)
        if n_steps % 2:
            one(st, a, t0 + (first + n_steps - 1) * dt)
            st.copy_from(a)


@ti.data_oriented
class RK4Integrator(_KineticEnergy):
    def __init__(self, sim, tracker=None, track_from_s: float = 0.0):
        super().__init__(sim.n, tracker, track_from_s)
        self.sim = sim
        self.a = State.like(sim.state)
        self.b = State.like(sim.state)
        real = runtime.real()
        self.acc_x = ti.Vector.field(3, real, sim.n)  # Σ weight × slope over the stages
        self.acc_v = ti.Vector.field(3, real, sim.n)
        # stage k reads state ins[k] and writes the next stage's state into outs[k]
        ins, outs = [sim.state, self.a, self.b, self.a], [self.a, self.b, self.a, self.b]
        self.x_in, self.v_in = [s.x for s in ins], [s.v for s in ins]
        self.x_out, self.v_out = [s.x for s in outs], [s.v for s in outs]

    @ti.func
    def _node(self, i, xin, vin, xout, vout, dt, ramp, c_next, weight, first, last):
        """Evaluate one stage at node i: accumulate its slope; write the next stage's state
        (x + c_next dt k) or, on the last stage, the new state into the simulation's."""
        sim = self.sim
        x, v = ti.static(sim.state.x, sim.state.v)
        f, fh = sim.node_force(i, xin, vin, ramp, 1)
        m = sim.inertia(i, xin)
        dx = vin[i]
        dv = f / m
        if sim.fields.fixed[i] != 0:
            dx = vec3(0.0, 0.0, 0.0)
            dv = vec3(0.0, 0.0, 0.0)
        ax = weight * dx
        av = weight * dv
        if first == 0:
            ax += self.acc_x[i]
            av += self.acc_v[i]
        if last != 0:
            vn = v[i] + dt / 6.0 * av
            x[i] = x[i] + dt / 6.0 * ax
            v[i] = vn
            self.ke_node[i] = 0.5 * m * vn.norm_sqr()
        else:
            self.acc_x[i] = ax
            self.acc_v[i] = av
            xout[i] = x[i] + c_next * dt * dx
            vout[i] = v[i] + c_next * dt * dv

    @ti.func
    def _stage(self, k: ti.template(), t, dt, ramp_s):
        sim = self.sim
        tf, c_next, weight, first, last = ti.static(*RK4_STAGES[k])
        xin, vin = ti.static(self.x_in[k], self.v_in[k])
        xout, vout = ti.static(self.x_out[k], self.v_out[k])
        ramp = ramp_factor_ti(t + tf * dt, ramp_s)
        sim.flow.flow_time[None] = t + tf * dt
        sim.prepass(xin, vin, ramp, 1)
        for i in range(sim.n):
            self._node(i, xin, vin, xout, vout, dt, ramp, c_next, weight, first, last)

    @ti.kernel
    def stage(self, k: ti.template(), t: float, dt: float, ramp_s: float):
        """Stage k of a step starting at time t: one launch."""
        self._stage(k, t, dt, ramp_s)

    @ti.kernel
    def steps_serial(self, n_steps: ti.i32, dt: float, t0: float, ramp_s: float,
                     first: ti.i32):
        """``n_steps`` RK4 steps in one serial launch, step k at t0 + (first + k) dt."""
        ti.loop_config(serialize=True)
        for step in range(n_steps):
            t = t0 + (first + step) * dt
            for k in ti.static(range(4)):
                self._stage(k, t, dt, ramp_s)
            self._track(self.sim.state.x, self.sim.state.v, t0 + (first + step + 1) * dt,
                        ramp_s)

    def advance(self, n_steps: int, *, dt: float, t0: float, ramp_s: float,
                serial: bool, first: int = 0) -> None:
        """As :meth:`SymplecticEulerIntegrator.advance`."""
        if serial:
            self.steps_serial(n_steps, dt, t0, ramp_s, first)
            return
        for j in range(first, first + n_steps):
            for k in range(4):
                self.stage(k, t0 + j * dt, dt, ramp_s)
            self.track(self.sim.state, t0 + (j + 1) * dt, ramp_s)


class _Transient(TransientSolver):
    """An explicit scheme's step for the transient driver (:mod:`.transient`): its
    integrator's kernels, in batches between the contact rebuilds."""

    name = "explicit"
    integrator = SymplecticEulerIntegrator

    def max_dt(self, sim) -> float:
        return solver_kind(self.name).max_dt(sim.stable_dt())

    def check(self, sim, dt: float) -> None:
        self.limit = self.max_dt(sim)
        if dt > self.limit:
            raise UnstableTimeStep(
                f"solver.dt_s = {dt:g} s is above the stability limit {self.limit:.3g} s of "
                f"the stiffest spring for {self.name}; use solver.dt_s <= {self.limit:.3g}")

    def prepare(self, sim) -> None:
        self.integ = self.integrator(sim, self.tracker, self.track_from_s)
        self.serial = runtime.parallel_threads() == 1 or self._serial_is_faster(sim)

    def _serial_is_faster(self, sim) -> bool:
        """Whether the serial batch beats one launch a step for this model on this machine
        now (:func:`~taichi_cage.physics.runtime.faster_mode`): a few steps of each from the
        present state, which is put back after. The trial steps run before time 0 at full
        load, so that they are never folded into the running extremes."""
        x, v = sim.positions(), sim.velocities()
        if sim.contact is not None:
            sim.contact.build(sim.state.x)

        def trial(serial):
            def run(k):
                self.integ.advance(k, dt=self.cfg.dt_s, t0=-1e6, ramp_s=0.0, serial=serial)
                ti.sync()
            return run

        mode = runtime.faster_mode({"serial": trial(True), "parallel": trial(False)})
        sim.set_state(x, v)
        return mode == "serial"

    def advance(self, sim, n_steps: int, step: int, dt: float) -> None:
        """The steps in batches between the contact rebuilds, which fall on every
        ``contact.rebuild_interval``-th step of the run (as the implicit scheme's): where the
        driver stops to sample does not move them, so a run's path does not depend on
        ``solver.check_interval``."""
        end = step + n_steps
        every = sim.rebuild_interval if sim.contact is not None else end
        while step < end:
            if sim.contact is not None and step % every == 0:
                sim.contact.build(sim.state.x)
            chunk = min(end, (step // every + 1) * every) - step
            self.integ.advance(chunk, dt=dt, t0=0.0, first=step, ramp_s=self.cfg.ramp_s,
                               serial=self.serial)
            step += chunk

    def kinetic_energy(self) -> float:
        return float(self.integ.sum_kinetic_energy())

    def report(self, steps: int, dt: float) -> tuple[str, dict]:
        return "", {"stable_dt_s": self.limit}


class SymplecticEuler(_Transient):
    name = "symplectic_euler"
    integrator = SymplecticEulerIntegrator


class RK4(_Transient):
    name = "rk4"
    integrator = RK4Integrator
