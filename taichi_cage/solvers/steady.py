"""Steady state by dynamic relaxation: FIRE (Bitzek et al. 2006, Phys. Rev. Lett. 97, 170201;
FIRE 2.0 restart of Guénolé et al. 2020) on fictitious nodal masses.

Each node gets the mass ``m_i = Σ EA/l0`` of its springs, so by Gershgorin's bound a unit
pseudo time step is stable everywhere however stiff the part (steel rim or fine netting).
FIRE mixes the velocity towards the force direction while the power F·v stays positive, grows
the step up to ``FIRE_DT_MAX``, and restarts from rest (half a step back) when the power turns
negative. It converged here where plain kinetic damping (Barnes) stalled: fine netting near the
bottom centre kept resetting the whole structure every few steps.

The fluid load uses the current less ``solver.relax_drag_velocity_scale`` × the pseudo
velocity: at the steady state the structure is at rest, and on the way the water damps the
flutter of light netting under its follower drag load, which FIRE alone does not. The
shielding is refreshed from the geometry every ``solver.shielding_interval`` iterations while
the structure still moves (some node moved 2 % of the median spring length since the last
refresh) and is far from balance (residual above 100 × tolerance). Converged when the largest
out-of-balance force on a free node is below ``solver.residual_tol_N`` *and* the cage volume
changed by less than ``solver.volume_tol`` (relative) over the last ``check_interval``
iterations, with shielding factors computed from a geometry at most one interval old. A node
on the edge of a net's shadow can flip in and out of it at each refresh; after
``FINAL_REFRESHES`` refreshes at balance the factors are frozen and the summary says so
(``solver_shielding_frozen``).
"""

from __future__ import annotations

import math

import numpy as np

from ..physics import runtime
from .base import Monitor, SolveResult, current_vector, update_shielding

#: refresh the shielding on schedule only once some node has moved this fraction of the median
#: spring length since the last refresh (a still geometry keeps its factors: no kicks) ...
SHIELD_MOVE_FRACTION = 0.02
#: ... and while the residual is above this multiple of the tolerance: near balance a node on
#: the edge of a shadow flips in and out of it at every refresh, a jump in its drag that
#: relaxation cannot settle; there only the refreshes at balance (below) happen
SHIELD_REFRESH_RESIDUAL = 100.0
#: refreshes allowed once balanced; then the factors are frozen (reported in the summary)
FINAL_REFRESHES = 3


class SteadySolver:
    name = "steady"

    def run(self, system, scene, monitor: Monitor) -> SolveResult:
        cfg = scene.solver
        system.set_current(current_vector(scene))
        system.waves_on[None] = 0  # the steady state is that of the current alone
        update_shielding(system, scene)
        system.relax_reset(cfg.relax_drag_velocity_scale)
        interval = cfg.check_interval
        v_prev = system.volume_m3()
        it = 0
        row = monitor.sample(0, 0.0, math.nan, 0.0)
        converged = False
        message = f"not converged after {cfg.max_iterations} iterations"
        since_shield = 0
        serial = runtime.current().get("threads") == 1
        shielded = scene.hydrodynamics.shielding != "none"
        fresh, frozen, final_refreshes = True, False, 0
        x_shield = system.positions()
        move_tol = SHIELD_MOVE_FRACTION * float(np.median(system.model.rest_length_m))
        while it < cfg.max_iterations:
            system.relax_steps(interval, serial)
            it += interval
            since_shield += interval
            monitor.check(it, float(it))
            resid = system.residual_N()  # of the interval's last iteration
            ke = float(system.ke[None])
            row = monitor.sample(it, float(it), resid, ke)
            vol = row["volume_m3"]
            dv = abs(vol - v_prev) / abs(v_prev) if math.isfinite(v_prev) and v_prev else 0.0
            v_prev = vol
            monitor.progress(row, "steady")
            balanced = resid < cfg.residual_tol_N and dv < cfg.volume_tol
            if balanced and (fresh or frozen or not shielded):
                converged = True
                message = (f"converged after {it} iterations: residual {resid:.3g} N < "
                           f"{cfg.residual_tol_N} N, volume change {dv:.2g} < {cfg.volume_tol}"
                           + (" (shielding frozen)" if frozen else ""))
                break
            fresh = False
            moved = 0.0
            if (shielded and not frozen and since_shield >= cfg.shielding_interval
                    and resid > SHIELD_REFRESH_RESIDUAL * cfg.residual_tol_N):
                moved = float(np.abs(system.positions() - x_shield).max())
            if shielded and not frozen and (balanced or moved > move_tol):
                # far from balance the geometry still moves: refresh on schedule. Balanced on
                # stale factors: refresh and relax once more, at most FINAL_REFRESHES times
                # (a node on a shadow's edge can flip in and out of it forever)
                update_shielding(system, scene)
                x_shield = system.positions()
                since_shield = 0
                fresh = True
                if balanced:
                    final_refreshes += 1
                    frozen = final_refreshes >= FINAL_REFRESHES
        monitor.progress(row, "steady", force=True)
        system.v.fill(0)
        return SolveResult(self.name, converged, it, 0.0, message, residual_N=row["residual_N"],
                           kinetic_energy_J=row["kinetic_energy_J"],
                           extra={"fire_restarts": int(system.fire_restarts[None]),
                                  "shielding_frozen": frozen})
