"""Transient explicit integrators: classical RK4 (002's scheme) and symplectic Euler.

Both refuse a time step above the stability estimate of the stiffest spring (Gershgorin bound,
see :meth:`CageSystem.stable_dt`; RK4's stability interval on the imaginary axis is 2.83/2 ×
larger than symplectic Euler's). The current ramps up over ``solver.ramp_s``.
"""

from __future__ import annotations

import math

from ..physics import runtime
from .base import Monitor, SolveResult, current_vector, update_shielding

#: ratio of RK4's to symplectic Euler's stability limit for an undamped oscillator (2√2 / 2)
RK4_STABILITY_RATIO = math.sqrt(2.0)


class UnstableTimeStep(ValueError):
    pass


class _Explicit:
    name = "explicit"
    stability_ratio = 1.0

    def max_dt(self, system) -> float:
        return self.stability_ratio * system.stable_dt()

    def run(self, system, scene, monitor: Monitor) -> SolveResult:
        cfg = scene.solver
        dt = cfg.dt_s
        limit = self.max_dt(system)
        if dt > limit:
            raise UnstableTimeStep(
                f"solver.dt_s = {dt:g} s is above the stability limit {limit:.3g} s of the "
                f"stiffest spring for {self.name}; use solver.dt_s <= {limit:.3g}")
        pre = None
        if cfg.start_from == "steady":
            pre = self._steady_start(system, scene, monitor)
        system.set_current(current_vector(scene))
        system.waves_on[None] = 1
        update_shielding(system, scene)
        n_steps = int(math.ceil(cfg.t_end_s / dt - 1e-9))
        sample_every = max(1, cfg.check_interval)
        t = 0.0
        step = 0
        row = monitor.sample(0, 0.0, math.nan, 0.0)
        serial = runtime.current().get("threads") == 1
        while step < n_steps:
            todo = min(sample_every - step % sample_every, n_steps - step,
                       cfg.shielding_interval - step % cfg.shielding_interval)
            for chunk in system._chunks(todo):
                if serial:
                    # one launch for the whole batch: on one thread the launches cost more
                    # than the arithmetic of a cage-size step
                    self.steps_serial(system, chunk, dt, t, cfg.ramp_s)
                    step += chunk
                    t = step * dt
                else:
                    self.steps_parallel(system, chunk, dt, t, monitor)
                    step += chunk
                    t = step * dt
            if step % cfg.shielding_interval == 0:
                update_shielding(system, scene)
            if step % sample_every and step < n_steps:
                continue
            monitor.check(step, t)
            ke = float(system.sum_kinetic_energy())
            row = monitor.sample(step, t, math.nan, ke)
            monitor.progress(row, self.name)
        monitor.progress(row, self.name, force=True)
        return SolveResult(self.name, True, step, t,
                           f"reached t = {t:.6g} s in {step} steps of {dt:g} s",
                           kinetic_energy_J=row["kinetic_energy_J"],
                           extra={"dt_s": dt, "stable_dt_s": limit,
                                  **({"steady_start": pre} if pre else {})})

    @staticmethod
    def _steady_start(system, scene, monitor: Monitor) -> dict:
        """Relax to the current's steady state (its own quiet monitor: the iterations are not
        time), then hold the current at full strength so only the waves ramp up."""
        from .steady import SteadySolver

        pre = SteadySolver().run(system, scene, Monitor(system, scene, quiet=True))
        if not monitor.quiet:
            print(f"steady start: {pre.message}", flush=True)
        system.v.fill(0)
        system.hold_current[None] = 1.0
        return {"converged": pre.converged, "iterations": pre.steps, "message": pre.message}


class SymplecticEuler(_Explicit):
    name = "symplectic_euler"
    stability_ratio = 1.0

    def steps_serial(self, system, n, dt, t0, ramp_s):
        system.se_steps_serial(n, dt, t0, ramp_s)

    def steps_parallel(self, system, n, dt, t0, monitor):
        """Ping-pong through (xa, va) and back: one launch a step; an odd last step copies
        its state home."""
        s = system
        def step(xin, vin, xout, vout, t):
            s.flow_time[None] = t
            s.se_step(xin, vin, xout, vout, dt, monitor.ramp(t))

        for k in range(0, n - 1, 2):
            step(s.x, s.v, s.xa, s.va, t0 + k * dt)
            step(s.xa, s.va, s.x, s.v, t0 + (k + 1) * dt)
        if n % 2:
            step(s.x, s.v, s.xa, s.va, t0 + (n - 1) * dt)
            s.x.copy_from(s.xa)
            s.v.copy_from(s.va)


class RK4(_Explicit):
    name = "rk4"
    stability_ratio = RK4_STABILITY_RATIO

    def steps_serial(self, system, n, dt, t0, ramp_s):
        system.rk4_steps_serial(n, dt, t0, ramp_s)

    def steps_parallel(self, system, n, dt, t0, monitor):
        for k in range(n):
            self.step(system, dt, t0 + k * dt, monitor)

    def step(self, system, dt, t, monitor):
        r0, rh, r1 = monitor.ramp(t), monitor.ramp(t + dt / 2), monitor.ramp(t + dt)
        s = system
        s.flow_time[None] = t
        s.rk4_stage(s.x, s.v, s.xa, s.va, dt, r0, 0.5, 1.0, 1, 0)
        s.flow_time[None] = t + dt / 2
        s.rk4_stage(s.xa, s.va, s.xb, s.vb, dt, rh, 0.5, 2.0, 0, 0)
        s.rk4_stage(s.xb, s.vb, s.xa, s.va, dt, rh, 1.0, 2.0, 0, 0)
        s.flow_time[None] = t + dt
        s.rk4_stage(s.xa, s.va, s.xb, s.vb, dt, r1, 0.0, 1.0, 0, 1)
