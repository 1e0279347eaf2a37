"""The water's velocity and acceleration at the nodes (docs/physics.md §6-7).

The current (a 0-D field set by the solver; with a depth profile, the profile's velocity at the
node's or bar midpoint's instantaneous height, docs/physics.md §7.6) times each node's
shielding factor (the velocity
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
    def __init__(self, n_nodes: int, sea=None, profile=None):
        real, i32 = runtime.real(), ti.i32
        self.n = n_nodes
        self.current = ti.Vector.field(3, real, ())
        # the current's profile with depth (options.CurrentProfile): 0 uniform, 1 power law
        # (constants compiled in), 2 table (points in fields)
        kind = getattr(profile, "kind", "uniform")
        self.profile_kind = {"uniform": 0, "power_law": 1, "table": 2}[kind]
        self.p_depth = float(profile.depth_m) if kind == "power_law" else 1.0
        self.p_exp = float(profile.exponent) if kind == "power_law" else 1.0
        self.p_wind = [float(c) for c in profile.wind_m_s] if kind == "power_law" \
            else [0.0, 0.0, 0.0]
        self.p_wdepth = float(profile.wind_depth_m) if kind == "power_law" else 1.0
        self.n_table = len(profile.table_depth_m) if kind == "table" else 1
        self.t_depth = ti.field(real, self.n_table)
        self.t_speed = ti.field(real, self.n_table)
        self.t_angle = ti.field(real, self.n_table)
        if kind == "table":
            runtime.upload(self.t_depth, np.asarray(profile.table_depth_m, float))
            runtime.upload(self.t_speed, np.asarray(profile.table_speed_m_s, float))
            runtime.upload(self.t_angle, np.asarray(profile.table_angle_rad, float))
        self.shield = ti.field(real, n_nodes)
        runtime.fill(self.shield, 1.0)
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
    def current_at(self, z):
        """The current's velocity at height z, before ramp and shielding (see
        :class:`~taichi_cage.physics.options.CurrentProfile`, whose numpy ``velocity`` is the
        same law): uniform, DNV-RP-C205's power law plus its linear wind-driven part, or the
        table interpolated linearly in depth; above the still-water level the surface
        value."""
        u = self.current[None]
        zc = ti.min(z, 0.0)
        if ti.static(self.profile_kind == 1):
            f = ti.pow(ti.max((self.p_depth + zc) / self.p_depth, 0.0), self.p_exp)
            w = ti.max((self.p_wdepth + zc) / self.p_wdepth, 0.0)
            u = f * u + w * vec3(self.p_wind[0], self.p_wind[1], self.p_wind[2])
        elif ti.static(self.profile_kind == 2):
            h = -zc
            last = ti.static(self.n_table - 1)
            speed = self.t_speed[0]
            angle = self.t_angle[0]
            if h >= self.t_depth[last]:
                speed = self.t_speed[last]
                angle = self.t_angle[last]
            else:
                for k in range(last):
                    if self.t_depth[k] <= h < self.t_depth[k + 1]:
                        t = (h - self.t_depth[k]) / (self.t_depth[k + 1] - self.t_depth[k])
                        speed = self.t_speed[k] + t * (self.t_speed[k + 1] - self.t_speed[k])
                        angle = self.t_angle[k] + t * (self.t_angle[k + 1] - self.t_angle[k])
            u = vec3(speed * ti.cos(angle), speed * ti.sin(angle), 0.0)
        return u

    @ti.func
    def current_ramp(self, ramp):
        """The current's (and the constant loads') ramp: held at 1 once a transient starts
        from the current's steady state (``hold_current``), while the waves still ramp up."""
        return ti.max(ramp, self.hold_current[None])

    @ti.func
    def ramped_current(self, ramp):
        return self.current[None] * self.current_ramp(ramp)

    @ti.func
    def at_node(self, i, xi, ramp):
        """(water velocity, surface elevation) at node i, at position xi."""
        u_i = self.current[None] * self.current_ramp(ramp) * self.shield[i]
        if ti.static(self.profile_kind != 0):
            u_i = self.current_at(xi.z) * self.current_ramp(ramp) * self.shield[i]
        eta_i = 0.0
        if ti.static(self.has_waves):
            u_i = self.flow_u[i]
            eta_i = self.eta[i]
        return u_i, eta_i

    @ti.func
    def at_bar(self, i, j, zm, u_cur, ramp):
        """(water velocity, surface elevation) at the midpoint of bar i-j, at height zm;
        ``u_cur`` is the ramped current (uniform profile)."""
        um = u_cur * (0.5 * (self.shield[i] + self.shield[j]))
        if ti.static(self.profile_kind != 0):
            um = (self.current_at(zm) * self.current_ramp(ramp)
                  * (0.5 * (self.shield[i] + self.shield[j])))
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
        for i in range(self.n):
            xi = X[i]
            uc = u_cur
            if ti.static(self.profile_kind != 0):  # the profile at the node's height
                uc = self.current_at(xi.z) * self.current_ramp(ramp)
            u_along = uc.x * e.x + uc.y * e.y  # the current convects the wave field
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
            self.flow_u[i] = uc * self.shield[i] + vec3(us * e.x, us * e.y, uz)
            self.flow_a[i] = vec3(a_s * e.x, a_s * e.y, a_z)
            self.eta[i] = eta
