"""The water's velocity and acceleration at the nodes (docs/physics.md §6-7).

The current (a 0-D field set by the solver) times each node's shielding factor (the velocity
left behind the net layers upstream of it, from :mod:`taichi_cage.physics.shielding`), plus,
in transients, linear wave components (001 eqs. 1-6, see :mod:`taichi_cage.physics.waves`)
evaluated at ``flow_time`` in a prepass before each force evaluation. Both ramp up with the
load ramp; ``hold_current`` keeps the current at full strength (a transient started from the
current's steady state, where only the waves ramp up).
"""

import numpy as np
import taichi as ti

from .. import runtime


def ramp_factor(t, ramp_s):
    """Load ramp-up: 0 → 1 linearly over ``ramp_s`` seconds (1 when ramp_s ≤ 0). Plain
    arithmetic, so the same definition runs in kernels (:data:`ramp_factor_ti`) and on the
    host."""
    r = 1.0
    if ramp_s > 0.0:
        r = min(1.0, t / ramp_s)
    return r


ramp_factor_ti = ti.func(ramp_factor)


@ti.func
def vec3(a, b, c):
    return ti.Vector([a, b, c])


@ti.data_oriented
class Flow:
    def __init__(self, n_nodes: int, sea=None):
        real, i32 = runtime.real(), ti.i32
        self.n = n_nodes
        self.current = ti.Vector.field(3, real, ())
        self.shield = ti.field(real, n_nodes)
        runtime.later(lambda: self.shield.fill(1.0))
        self.hold_current = ti.field(real, ())  # 1: the current is on in full
        self.flow_time = ti.field(real, ())  # time of the state being evaluated [s]
        self.waves_on = ti.field(i32, ())  # 0 in steady solves (current only)
        self.has_waves = sea is not None
        nw = len(sea.amplitude_m) if sea is not None else 1
        self.n_waves = nw if sea is not None else 0
        self.wave_a = ti.field(real, nw)
        self.wave_w = ti.field(real, nw)
        self.wave_wr = ti.field(real, nw)
        self.wave_k = ti.field(real, nw)
        self.wave_phase = ti.field(real, nw)
        self.wave_den = ti.field(real, nw)  # 1 − exp(−2kd): the profiles' denominator
        self.wave_dir = ti.Vector.field(3, real, ())
        self.wave_depth = float(sea.depth_m) if sea is not None else 1.0
        self.wheeler = sea is not None and getattr(sea, "stretching", "none") == "wheeler"
        self.flow_u = ti.Vector.field(3, real, n_nodes)  # current (shielded) + waves
        self.flow_a = ti.Vector.field(3, real, n_nodes)  # the water's material acceleration
        self.eta = ti.field(real, n_nodes)  # surface elevation above the node
        if sea is not None:
            k = np.asarray(sea.k, float)
            runtime.upload(self.wave_a, np.asarray(sea.amplitude_m, float))
            runtime.upload(self.wave_w, np.asarray(sea.omega_rad_s, float))
            runtime.upload(self.wave_wr, np.asarray(sea.omega_r, float))
            runtime.upload(self.wave_k, k)
            runtime.upload(self.wave_phase, np.asarray(sea.phase_rad, float))
            runtime.upload(self.wave_den, 1.0 - np.exp(-2.0 * k * float(sea.depth_m)))
            unit = [float(c) for c in sea.unit]
            runtime.later(lambda: self.wave_dir.__setitem__(None, unit))
            runtime.later(lambda: self.waves_on.__setitem__(None, 1))

    # ------------------------------------------------------------ host side
    def set_current(self, u) -> None:
        value = [float(c) for c in u]
        runtime.later(lambda: self.current.__setitem__(None, value))

    def set_shielding(self, factors: np.ndarray) -> None:
        runtime.upload(self.shield, np.asarray(factors, dtype=np.float64))

    # ------------------------------------------------------------- kernels
    @ti.func
    def current_ramp(self, ramp):
        """The current's (and the constant loads') ramp: held at 1 once a transient starts
        from the current's steady state (``hold_current``), while the waves still ramp up."""
        return ti.max(ramp, self.hold_current[None])

    @ti.func
    def ramped_current(self, ramp):
        return self.current[None] * self.current_ramp(ramp)

    @ti.func
    def at_node(self, i, ramp):
        """(water velocity, surface elevation) at node i."""
        u_i = self.current[None] * self.current_ramp(ramp) * self.shield[i]
        eta_i = 0.0
        if ti.static(self.has_waves):
            u_i = self.flow_u[i]
            eta_i = self.eta[i]
        return u_i, eta_i

    @ti.func
    def at_bar(self, i, j, u_cur):
        """(water velocity, surface elevation) at the midpoint of bar i-j; ``u_cur`` is the
        ramped current."""
        um = u_cur * (0.5 * (self.shield[i] + self.shield[j]))
        eta_bar = 0.0
        if ti.static(self.has_waves):
            um = 0.5 * (self.flow_u[i] + self.flow_u[j])
            eta_bar = 0.5 * (self.eta[i] + self.eta[j])
        return um, eta_bar

    @ti.func
    def prepass(self, X, ramp):
        """Water velocity, acceleration and surface elevation at each node at ``flow_time``:
        the shielded current plus the sum of the wave components, both ramped; the
        acceleration is the material derivative. The profile cosh k(z+d)/sinh kd is written
        with decaying exponentials so that short components in deep water do not overflow.
        Shielding reduces the current only (002 eq. 10 is a wake of the mean flow)."""
        t = self.flow_time[None]
        g = ti.cast(self.waves_on[None], float) * ramp  # wave amplitudes ramp up
        d = self.wave_depth
        e = self.wave_dir[None]
        u_cur = self.current[None] * self.current_ramp(ramp)
        u_along = u_cur.x * e.x + u_cur.y * e.y  # the current convects the wave field
        for i in range(self.n):
            xi = X[i]
            s = xi.x * e.x + xi.y * e.y
            eta, us, uz, a_s, a_z = 0.0, 0.0, 0.0, 0.0, 0.0
            dus_ds, dus_dz, duz_dz = 0.0, 0.0, 0.0
            z = xi.z  # the height the profiles are taken at
            if ti.static(self.wheeler):
                # Wheeler stretching: z' = d (z − η) / (d + η) (see waves.Sea.profile_height)
                eta_w = 0.0
                for c in range(self.n_waves):
                    th = self.wave_k[c] * s - self.wave_w[c] * t + self.wave_phase[c]
                    eta_w += g * self.wave_a[c] * ti.cos(th)
                z = d * (xi.z - eta_w) / (d + eta_w)
            for c in range(self.n_waves):
                k = self.wave_k[c]
                th = k * s - self.wave_w[c] * t + self.wave_phase[c]
                cs, sn = ti.cos(th), ti.sin(th)
                a = g * self.wave_a[c]
                eta += a * cs
                den = self.wave_den[c]
                up = ti.exp(k * z)
                dn = ti.exp(-k * (z + 2.0 * d))
                ch = (up + dn) / den  # cosh k(z+d) / sinh kd
                sh = (up - dn) / den  # sinh k(z+d) / sinh kd
                amp = a * self.wave_wr[c]
                us += amp * ch * cs
                uz += amp * sh * sn
                a_s += amp * self.wave_w[c] * ch * sn
                a_z -= amp * self.wave_w[c] * sh * cs
                dus_ds -= amp * k * ch * sn
                dus_dz += amp * k * sh * cs  # = ∂u_z/∂s (irrotational)
                duz_dz += amp * k * ch * sn
            # material derivative: + ((U + u)·∇) u (see waves.Sea.acceleration)
            ut = u_along + us
            a_s += ut * dus_ds + uz * dus_dz
            a_z += ut * dus_dz + uz * duz_dz
            self.flow_u[i] = u_cur * self.shield[i] + vec3(us * e.x, us * e.y, uz)
            self.flow_a[i] = vec3(a_s * e.x, a_s * e.y, a_z)
            self.eta[i] = eta
