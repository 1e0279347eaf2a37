"""Transient explicit integrators: classical RK4 (002's scheme) and symplectic Euler.

Each integrator owns its kernels and scratch states; its per-node stage is written once as a
Taichi function used both by the serial fused loop (a batch of steps in one launch: on one
thread the launches cost more than the arithmetic of a cage-size step) and by the parallel
path (one launch per step or stage). Both refuse a time step above the stability estimate of
the stiffest spring (Gershgorin bound, :meth:`Simulation.stable_dt`; RK4's stability interval
on the imaginary axis is 2.83/2 × larger than symplectic Euler's). Loads ramp up over
``solver.ramp_s`` (:func:`~taichi_cage.physics.forces.flow.ramp_factor`).
"""


import math

import taichi as ti

from ..physics import runtime
from ..physics.forces.flow import ramp_factor, ramp_factor_ti
from ..physics.shielding import update_shielding
from ..physics.state import State
from ..scene.run_schema import SteadyOptions
from .base import SolveResult
from .monitor import Monitor
from .newton import NewtonSolver
from .registry import solver_kind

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
    whatever the thread count)."""

    def __init__(self, n: int):
        self.n = n
        self.ke_node = ti.field(runtime.real(), n)

    @ti.kernel
    def sum_kinetic_energy(self) -> float:
        ke = 0.0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            ke += self.ke_node[i]
        return ke


@ti.data_oriented
class SymplecticEulerIntegrator(_KineticEnergy):
    def __init__(self, sim):
        super().__init__(sim.n)
        self.sim = sim
        self.scratch = State.like(sim.state)

    @ti.func
    def _node(self, i, xin, vin, xout, vout, dt, ramp):
        sim = self.sim
        f, fh = sim.node_force(i, xin, vin, ramp, 1)
        if sim.fields.fixed[i] != 0:
            xout[i] = xin[i]
            vout[i] = vec3(0.0, 0.0, 0.0)
        else:
            m = sim.inertia(i, xin)
            vn = vin[i] + dt * f / m
            vout[i] = vn
            xout[i] = xin[i] + dt * vn
            self.ke_node[i] = 0.5 * m * vn.norm_sqr()

    @ti.kernel
    def step(self, xin: ti.template(), vin: ti.template(), xout: ti.template(),
             vout: ti.template(), dt: float, ramp: float):
        """One step from (xin, vin) into (xout, vout): one launch."""
        self.sim.prepass(xin, vin, ramp, 1)
        for i in range(self.sim.n):
            self._node(i, xin, vin, xout, vout, dt, ramp)

    @ti.kernel
    def steps_serial(self, n_steps: ti.i32, dt: float, t0: float, ramp_s: float):
        """``n_steps`` steps in one serial launch; the state ends in the simulation's."""
        sim = self.sim
        x, v = ti.static(sim.state.x, sim.state.v)
        xa, va = ti.static(self.scratch.x, self.scratch.v)
        ti.loop_config(serialize=True)
        for step in range(n_steps):
            ramp = ramp_factor_ti(t0 + step * dt, ramp_s)
            sim.flow.flow_time[None] = t0 + step * dt
            sim.prepass(x, v, ramp, 1)
            for i in range(sim.n):
                self._node(i, x, v, xa, va, dt, ramp)
            for i in range(sim.n):
                x[i] = xa[i]
                v[i] = va[i]

    def advance(self, n_steps: int, *, dt: float, t0: float, ramp_s: float,
                serial: bool) -> None:
        if serial:
            self.steps_serial(n_steps, dt, t0, ramp_s)
            return
        # ping-pong through the scratch state and back; an odd last step copies home
        sim, a = self.sim, self.scratch
        st = sim.state

        def one(src, dst, t):
            sim.flow.flow_time[None] = t
            self.step(src.x, src.v, dst.x, dst.v, dt, ramp_factor(t, ramp_s))

        for k in range(0, n_steps - 1, 2):
            one(st, a, t0 + k * dt)
            one(a, st, t0 + (k + 1) * dt)
        if n_steps % 2:
            one(st, a, t0 + (n_steps - 1) * dt)
            st.copy_from(a)


@ti.data_oriented
class RK4Integrator(_KineticEnergy):
    def __init__(self, sim):
        super().__init__(sim.n)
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
    def steps_serial(self, n_steps: ti.i32, dt: float, t0: float, ramp_s: float):
        """``n_steps`` RK4 steps in one serial launch."""
        ti.loop_config(serialize=True)
        for step in range(n_steps):
            t = t0 + step * dt
            for k in ti.static(range(4)):
                self._stage(k, t, dt, ramp_s)

    def advance(self, n_steps: int, *, dt: float, t0: float, ramp_s: float,
                serial: bool) -> None:
        if serial:
            self.steps_serial(n_steps, dt, t0, ramp_s)
            return
        for j in range(n_steps):
            for k in range(4):
                self.stage(k, t0 + j * dt, dt, ramp_s)


class _Transient:
    name = "explicit"
    integrator = SymplecticEulerIntegrator

    def __init__(self, options):
        self.cfg = options  # the scene's solver section (scene.run_schema.ExplicitOptions)

    def max_dt(self, sim) -> float:
        return solver_kind(self.name).max_dt(sim.stable_dt())

    def run(self, sim, monitor: Monitor) -> SolveResult:
        cfg = self.cfg
        dt = cfg.dt_s
        limit = self.max_dt(sim)
        if dt > limit:
            raise UnstableTimeStep(
                f"solver.dt_s = {dt:g} s is above the stability limit {limit:.3g} s of the "
                f"stiffest spring for {self.name}; use solver.dt_s <= {limit:.3g}")
        pre = None
        if cfg.start_from == "steady":
            pre = steady_start(sim, monitor)
        integ = self.integrator(sim)
        sim.set_current(sim.options.current_m_s)
        sim.flow.waves_on[None] = 1
        update_shielding(sim)
        n_steps = int(math.ceil(cfg.t_end_s / dt - 1e-9))
        sample_every = max(1, cfg.check_interval)
        t = 0.0
        step = 0
        row = monitor.sample(0, 0.0, math.nan, 0.0)
        serial = runtime.current().get("threads") == 1
        while step < n_steps:
            todo = min(sample_every - step % sample_every, n_steps - step,
                       cfg.shielding_interval - step % cfg.shielding_interval)
            for chunk in sim.rebuild_chunks(todo):
                integ.advance(chunk, dt=dt, t0=t, ramp_s=cfg.ramp_s, serial=serial)
                step += chunk
                t = step * dt
            if step % cfg.shielding_interval == 0:
                update_shielding(sim)
            if step % sample_every and step < n_steps:
                continue
            monitor.check(step, t)
            ke = float(integ.sum_kinetic_energy())
            row = monitor.sample(step, t, math.nan, ke)
            monitor.progress(row, self.name)
        monitor.progress(row, self.name, force=True)
        return SolveResult(self.name, True, step, t,
                           f"reached t = {t:.6g} s in {step} steps of {dt:g} s",
                           kinetic_energy_J=row["kinetic_energy_J"],
                           extra={"dt_s": dt, "stable_dt_s": limit,
                                  **({"steady_start": pre} if pre else {})})


def steady_start(sim, monitor: Monitor) -> dict:
    """Solve the current's steady state (the steady solver with its default keys, its own
    quiet monitor with an iteration clock), then hold the current at full strength so only
    the waves ramp up."""
    pre = NewtonSolver(SteadyOptions()).run(sim, Monitor(sim, monitor.scene, quiet=True,
                                                         transient=False))
    if not monitor.quiet:
        print(f"steady start: {pre.message}", flush=True)
    sim.state.v.fill(0)
    sim.flow.hold_current[None] = 1.0
    return {"converged": pre.converged, "iterations": pre.steps, "message": pre.message}


class SymplecticEuler(_Transient):
    name = "symplectic_euler"
    integrator = SymplecticEulerIntegrator


class RK4(_Transient):
    name = "rk4"
    integrator = RK4Integrator
