"""Steady state by dynamic relaxation: FIRE (Bitzek et al. 2006, Phys. Rev. Lett. 97, 170201;
FIRE 2.0 restart of Guénolé et al. 2020) on fictitious nodal masses.

Each node gets the mass ``m_i = Σ EA/l0`` of its springs, so by Gershgorin's bound a unit
pseudo time step is stable everywhere however stiff the part (steel rim or fine netting).
FIRE mixes the velocity towards the force direction while the power F·v stays positive, grows
the step up to ``FIRE_DT_MAX``, and restarts from rest (half a step back) when the power turns
negative. It converged here where plain kinetic damping (Barnes) stalled: fine netting near the
bottom centre kept resetting the whole structure every few steps.

The fluid load uses the current alone (the structure is at rest at the steady state), and the
shielding is refreshed from the geometry every ``solver.shielding_interval`` iterations.
Converged when the largest out-of-balance force on a free node is below
``solver.residual_tol_N`` *and* the cage volume changed by less than ``solver.volume_tol``
(relative) over the last ``check_interval`` iterations, with the shielding refreshed within
that interval.
"""

from __future__ import annotations

import math

from ..physics import runtime
from .base import Monitor, SolveResult, current_vector, update_shielding


class SteadySolver:
    name = "steady"

    def run(self, system, scene, monitor: Monitor) -> SolveResult:
        cfg = scene.solver
        system.set_current(current_vector(scene))
        update_shielding(system, scene)
        system.relax_reset()
        interval = cfg.check_interval
        v_prev = system.volume_m3()
        it = 0
        row = monitor.sample(0, 0.0, math.nan, 0.0)
        converged = False
        message = f"not converged after {cfg.max_iterations} iterations"
        since_shield = 0
        serial = runtime.current().get("threads") == 1
        while it < cfg.max_iterations:
            system.relax_steps(interval - 1, serial)
            system.resid[None] = 0.0  # residual of the last iteration of the interval
            system.relax_steps(1, serial)
            it += interval
            since_shield += interval
            monitor.check(it, float(it))
            resid = float(system.resid[None])
            ke = float(system.ke[None])
            row = monitor.sample(it, float(it), resid, ke)
            vol = row["volume_m3"]
            dv = abs(vol - v_prev) / abs(v_prev) if math.isfinite(v_prev) and v_prev else 0.0
            v_prev = vol
            monitor.progress(row, "steady")
            if resid < cfg.residual_tol_N and dv < cfg.volume_tol:
                # balanced: accept if the shielding was refreshed during this interval
                # (geometry it was computed from ≈ this one); else refresh and relax once more
                if scene.hydrodynamics.shielding == "none" or since_shield <= interval:
                    converged = True
                    message = (f"converged after {it} iterations: residual {resid:.3g} N < "
                               f"{cfg.residual_tol_N} N, volume change {dv:.2g} < "
                               f"{cfg.volume_tol}")
                    break
                update_shielding(system, scene)
                since_shield = 0
            elif since_shield >= cfg.shielding_interval:
                update_shielding(system, scene)
                since_shield = 0
        monitor.progress(row, "steady", force=True)
        system.v.fill(0)
        return SolveResult(self.name, converged, it, 0.0, message, residual_N=row["residual_N"],
                           kinetic_energy_J=row["kinetic_energy_J"],
                           extra={"fire_restarts": int(system.fire_restarts[None])})
