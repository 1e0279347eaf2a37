"""One data-oriented object that holds every field of a structure and its kernels.

Forces are *gathered*: a parallel loop over springs evaluates each spring once (tension and
bar drag into per-spring fields), then each node walks its own springs in the model's CSR
adjacency and sums their loads in a fixed order, writing only its own force, so sums are
bit-reproducible run to run (no atomic scatter). Each integrator step is one kernel launch
whose loops read the state from one buffer and write the new state into another (ping-pong).
Fields use the runtime's float type (f64; f32 for benchmarks, see ``runtime.real``).

Forces on node i (002 eqs. 1-7, 000 eqs. 7-12, 001 eqs. 9-16):
* springs: ``T = EA (|r|/l0 - 1)`` along the bar (plus ``EA₂ ε²`` for a nonlinear line
  law); netting and ropes are tension-only (a slack bar keeps ``slack_stiffness_fraction`` of
  EA, a documented regularisation);
* weight in air, and buoyancy ``ρ V g`` while the node is below the still-water surface
  (fluid loads fade out over ``SURFACE_BAND_M`` above it);
* spheres (knots, sinkers): ``½ ρ C_d A |V| V``;
* line elements, cross-flow principle: with the relative velocity ``V`` at the bar's midpoint
  split into normal ``V_n`` and tangential ``V_t`` parts, ``F = ½ ρ w L (C_n |V_n| V_n +
  C_t |V_t| V_t)``, half to each end. The component of the normal force across the inflow is
  the lift of 002 eq. 5-6; ``C_n`` from Choo & Casarella (001 eq. 15) or constant.
* the water velocity at a node is the current times its shielding factor (velocity left after
  the net layers upstream of it, computed from the geometry, see :mod:`.shielding`).
"""


import math

import numpy as np
import taichi as ti

from ..build.model import Model
from . import runtime
from .contact import ContactSet

#: ``stiffness: auto``: penalty stiffness as a fraction of the contacting node's Σ EA/l
CONTACT_AUTO_FRACTION = 0.25



@ti.func
def vec3(a, b, c):
    """A 3-vector in the runtime's float type (see ``runtime.real``)."""
    return ti.Vector([a, b, c])

# FIRE parameters (Bitzek et al. 2006; Guénolé et al. 2020 defaults). Steps are in units of the
# Gershgorin-stable step of the fictitious masses (stability limit √2).
FIRE_DT_START, FIRE_DT_MAX, FIRE_DT_MIN = 0.1, 1.0, 0.02
FIRE_N_MIN, FIRE_F_INC, FIRE_F_DEC = 5, 1.1, 0.5
FIRE_ALPHA_START, FIRE_F_ALPHA = 0.1, 0.99
#: normal drag coefficient used to linearise the drag for the relaxation's water damping
CN_LINEARISE = 1.2


#: relative half-width of the Reynolds-number bands over which Choo & Casarella's branches are
#: blended: the published fit jumps by 1.7 % at Re = 1 and 1.1 % at Re = 30, and a force that
#: jumps keeps relaxation from settling where a twine's Re sits at a breakpoint
RE_BLEND = 0.1


@ti.func
def _cc_low(re):
    s = -0.07721565 + ti.log(8.0 / re)
    return 8.0 * math.pi / (re * s) * (1.0 - 0.87 / (s * s))


@ti.func
def _cc_mid(re):
    return 1.45 + 8.55 * ti.pow(re, -0.90)


@ti.func
def _cc_high(re):
    return 1.1 + 4.0 / ti.sqrt(ti.min(re, 2.33e5))


@ti.func
def _blend(lo_val, hi_val, re, b):
    t = (re - b * (1.0 - RE_BLEND)) / (2.0 * RE_BLEND * b)
    return (1.0 - t) * lo_val + t * hi_val


@ti.func
def choo_casarella_cn(re):
    """Normal drag coefficient of a circular cylinder vs Reynolds number (001 eq. 15; Choo &
    Casarella 1971), the branches blended linearly within ±RE_BLEND of Re = 1 and Re = 30."""
    re = ti.max(re, 1e-3)
    cn = 0.0
    if re <= 1.0 - RE_BLEND:
        cn = _cc_low(re)
    elif re < 1.0 + RE_BLEND:
        cn = _blend(_cc_low(re), _cc_mid(re), re, 1.0)
    elif re <= 30.0 * (1.0 - RE_BLEND):
        cn = _cc_mid(re)
    elif re < 30.0 * (1.0 + RE_BLEND):
        cn = _blend(_cc_mid(re), _cc_high(re), re, 30.0)
    else:
        cn = _cc_high(re)
    return cn


@ti.data_oriented
class CageSystem:
    def __init__(self, model: Model, water_density: float, viscosity: float, gravity: float,
                 slack_stiffness_fraction: float = 0.0, contact: dict | None = None,
                 seabed: dict | None = None, waves=None):
        """``contact``: None, or dict(thickness_m, depth_m, stiffness ('auto' | N/m),
        rebuild_interval) for penalty contact between the tagged nets. ``seabed``: None (deep
        water), or dict(depth_m, stiffness_Pa_m, damping_Pa_s_m) for a flat seabed at
        z = −depth that pushes on the nodes below it (see ``_seabed_force``). ``waves``: None,
        or a :class:`taichi_cage.physics.waves.Sea` whose kinematics load the structure in
        transient runs (see ``_flow_prepass``)."""
        self.model = model
        n, s = model.n_nodes, model.n_springs
        self.n, self.s = n, s
        self.rho, self.nu, self.g = float(water_density), float(viscosity), float(gravity)
        self.slack = float(slack_stiffness_fraction)
        offsets, adj_s, adj_o = model.adjacency()
        na = max(len(adj_s), 1)

        real, i32 = runtime.real(), ti.i32
        # node state and ping-pong buffers
        self.x = ti.Vector.field(3, real, n)
        self.v = ti.Vector.field(3, real, n)
        self.xa = ti.Vector.field(3, real, n)
        self.va = ti.Vector.field(3, real, n)
        self.xb = ti.Vector.field(3, real, n)
        self.vb = ti.Vector.field(3, real, n)
        self.acc_x = ti.Vector.field(3, real, n)
        self.acc_v = ti.Vector.field(3, real, n)
        self.force = ti.Vector.field(3, real, n)
        self.hydro = ti.Vector.field(3, real, n)
        self.relax_damping = ti.field(real, n)  # per-node damping rate γ (see relax_reset)
        # node properties
        self.mass = ti.field(real, n)
        self.volume = ti.field(real, n)
        self.added = ti.field(real, n)
        self.cda = ti.field(real, n)
        self.fixed = ti.field(i32, n)
        self.shield = ti.field(real, n)
        self.dr_mass = ti.field(real, n)
        # springs and adjacency
        self.l0 = ti.field(real, max(s, 1))
        self.ea = ti.field(real, max(s, 1))
        self.ea2 = ti.field(real, max(s, 1))  # nonlinear line law's quadratic term
        self.has_quadratic = bool(np.any(model.quadratic_stiffness_N != 0))
        self.ba = ti.field(real, max(s, 1))  # internal damping of line segments [N·s]
        self.has_damping = bool(np.any(model.axial_damping_Ns != 0))
        self.tonly = ti.field(i32, max(s, 1))
        self.width = ti.field(real, max(s, 1))
        self.dtw = ti.field(real, max(s, 1))
        self.cn = ti.field(real, max(s, 1))
        self.ct = ti.field(real, max(s, 1))
        self.use_re = ti.field(i32, max(s, 1))
        self.adj_off = ti.field(i32, n + 1)
        self.adj_s = ti.field(i32, na)
        self.adj_o = ti.field(i32, na)
        self.adj_sign = ti.field(real, na)  # +1 where the node is its spring's first end
        # each spring is evaluated once a step (``_spring_pass``): its tension vector on its
        # first end and the half bar load each end carries; nodes then gather these
        self.spring_i = ti.field(i32, max(s, 1))
        self.spring_j = ti.field(i32, max(s, 1))
        self.spring_t = ti.Vector.field(3, real, max(s, 1))
        self.spring_h = ti.Vector.field(3, real, max(s, 1))
        # compile-time switches: kernels skip what no spring or node of this model uses
        self.has_re = bool(np.any(model.reynolds_cd))
        self.has_tubes = bool(np.any(model.wetting_radius_m > 0))
        self.has_external = bool(np.any(model.external_force_N != 0))
        self.f_ext = ti.Vector.field(3, real, n)  # constant loads (Model.external_force_N)
        # volume rings
        m_r, k_r = model.volume_rings.shape if model.volume_rings.size else (1, 1)
        self.n_rings, self.n_slices = m_r, k_r
        self.rings = ti.field(i32, (m_r, k_r))
        self.ring_centre = ti.Vector.field(3, real, m_r)
        self.ring_volume = ti.field(real, m_r)
        self.ke_node = ti.field(real, n)  # per-node kinetic energy, summed serially (bitwise
        # reproducible whatever the thread count)
        # reductions and globals
        self.current = ti.Vector.field(3, real, ())
        self.ke = ti.field(real, ())
        self.fire_dt = ti.field(real, ())
        self.fire_alpha = ti.field(real, ())
        self.fire_positive = ti.field(i32, ())
        self.fire_restart = ti.field(i32, ())
        self.fire_restarts = ti.field(i32, ())
        self.a_norm2 = ti.field(real, ())
        self.red_power = ti.field(real, n)
        self.red_v2 = ti.field(real, n)
        self.red_a2 = ti.field(real, n)
        self.resid = ti.field(real, ())
        self.vol = ti.field(real, ())

        # upload
        runtime.upload(self.x, model.position_m)
        self.v.fill(0)
        runtime.upload(self.mass, model.mass_kg)
        runtime.upload(self.volume, model.volume_m3)
        runtime.upload(self.added, model.added_mass_kg)
        runtime.upload(self.cda, model.sphere_cda_m2)
        runtime.upload(self.fixed, model.fixed.astype(np.int32))
        runtime.upload(self.f_ext, model.external_force_N)
        self.shield.fill(1.0)
        if s:
            runtime.upload(self.l0, model.rest_length_m)
            runtime.upload(self.ea, model.axial_stiffness_N)
            runtime.upload(self.ea2, model.quadratic_stiffness_N)
            runtime.upload(self.ba, model.axial_damping_Ns)
            runtime.upload(self.tonly, model.tension_only.astype(np.int32))
            runtime.upload(self.width, model.drag_width_m)
            runtime.upload(self.dtw, model.twine_diameter_m)
            runtime.upload(self.cn, model.normal_cd)
            runtime.upload(self.ct, model.tangential_cd)
            runtime.upload(self.use_re, model.reynolds_cd.astype(np.int32))
        runtime.upload(self.adj_off, offsets.astype(np.int32))
        if len(adj_s):
            runtime.upload(self.adj_s, adj_s.astype(np.int32))
            runtime.upload(self.adj_o, adj_o.astype(np.int32))
            first = model.springs[adj_s, 1] == adj_o  # the other end is the spring's second
            runtime.upload(self.adj_sign, np.where(first, 1.0, -1.0))
            runtime.upload(self.spring_i, model.springs[:, 0].astype(np.int32))
            runtime.upload(self.spring_j, model.springs[:, 1].astype(np.int32))
        if model.volume_rings.size:
            runtime.upload(self.rings, model.volume_rings.astype(np.int32))
        self.has_volume = bool(model.volume_rings.size)
        # dynamic-relaxation masses m_i = Σ k: by Gershgorin's bound every mode then has
        # ω² ≤ 2 Σk / m_i = 2, so pseudo time steps up to √2 are stable (limit 2/ω)
        k = model.axial_stiffness_N / model.rest_length_m
        stiff = np.zeros(n)
        np.add.at(stiff, model.springs[:, 0], k)
        np.add.at(stiff, model.springs[:, 1], k)
        runtime.upload(self.dr_mass, np.maximum(stiff, 1e-12))
        self.contact = None
        self.rebuild_interval = 1
        if contact is not None and np.any(model.contact_side != 0):
            k = contact["stiffness"]
            k_nodes = (CONTACT_AUTO_FRACTION * stiff if k == "auto"
                       else np.full(n, float(k)))
            self.contact = ContactSet(model, contact["thickness_m"], contact["depth_m"],
                                      k_nodes, two_way=contact.get("two_way", True))
            self.rebuild_interval = int(contact["rebuild_interval"])
            # a contact adds up to its stiffness on the node and on the panel's vertices
            tagged = model.contact_side != 0
            stiff = stiff + 2.0 * k_nodes * tagged
            runtime.upload(self.dr_mass, np.maximum(stiff, 1e-12))
        # seabed (MoorDyn's model, Hall 2015): a node below it is pushed up by
        # (k δ − c v_z) × its contact area, the diameter × length of line it stands for
        self.has_seabed = seabed is not None
        self.seabed_z = -float(seabed["depth_m"]) if seabed else 0.0
        self.seabed_k = float(seabed["stiffness_Pa_m"]) if seabed else 0.0
        self.seabed_c = float(seabed["damping_Pa_s_m"]) if seabed else 0.0
        self.seabed_mu = float(seabed.get("friction_coefficient", 0.0)) if seabed else 0.0
        self.seabed_v_reg = float(seabed.get("friction_velocity_m_s", 0.01)) if seabed else 1.0
        self.has_friction = self.seabed_mu > 0.0
        area = np.zeros(n)
        if s:
            share = 0.5 * model.drag_width_m * model.rest_length_m
            np.add.at(area, model.springs[:, 0], share)
            np.add.at(area, model.springs[:, 1], share)
        self.wet_radius = ti.field(real, n)  # floating tubes: circular-segment wetting
        wr = getattr(model, "wetting_radius_m", np.zeros(0))
        runtime.upload(self.wet_radius, wr if len(wr) == n else np.zeros(n))
        self.seabed_area = ti.field(real, n)
        runtime.upload(self.seabed_area, area)
        if self.has_seabed:
            stiff = stiff + self.seabed_k * area
            runtime.upload(self.dr_mass, np.maximum(stiff, 1e-12))
        self.node_stiffness = stiff
        self.has_contact = self.contact is not None
        # waves: components in fields, flow at the nodes refreshed before each evaluation
        self.has_waves = waves is not None
        self.flow_time = ti.field(real, ())  # time of the state being evaluated [s]
        self.waves_on = ti.field(i32, ())  # 0 in the steady solver (current only)
        self.hold_current = ti.field(real, ())  # 1: the current is on in full (see _current_ramp)
        nw = len(waves.amplitude_m) if waves is not None else 1
        self.n_waves = nw if waves is not None else 0
        self.wave_a = ti.field(real, nw)
        self.wave_w = ti.field(real, nw)
        self.wave_wr = ti.field(real, nw)
        self.wave_k = ti.field(real, nw)
        self.wave_phase = ti.field(real, nw)
        self.wave_den = ti.field(real, nw)  # 1 − exp(−2kd): the profiles' denominator
        self.wave_dir = ti.Vector.field(3, real, ())
        self.wave_depth = float(waves.depth_m) if waves is not None else 1.0
        self.wheeler = waves is not None and getattr(waves, "stretching", "none") == "wheeler"
        self.flow_u = ti.Vector.field(3, real, n)  # water velocity (current, shielded, + waves)
        self.flow_a = ti.Vector.field(3, real, n)  # local acceleration of the water
        self.eta = ti.field(real, n)  # surface elevation above the node
        if waves is not None:
            runtime.upload(self.wave_a, np.asarray(waves.amplitude_m, float))
            runtime.upload(self.wave_w, np.asarray(waves.omega_rad_s, float))
            runtime.upload(self.wave_wr, np.asarray(waves.omega_r, float))
            runtime.upload(self.wave_k, np.asarray(waves.k, float))
            runtime.upload(self.wave_phase, np.asarray(waves.phase_rad, float))
            runtime.upload(self.wave_den, 1.0 - np.exp(-2.0 * np.asarray(waves.k, float)
                                                  * float(waves.depth_m)))
            self.wave_dir[None] = [float(c) for c in waves.unit]
            self.waves_on[None] = 1

    # ------------------------------------------------------------ host side
    def set_current(self, u) -> None:
        self.current[None] = [float(c) for c in u]

    def set_shielding(self, factors: np.ndarray) -> None:
        runtime.upload(self.shield, np.asarray(factors, dtype=np.float64))

    def positions(self) -> np.ndarray:
        return self.x.to_numpy()

    def velocities(self) -> np.ndarray:
        return self.v.to_numpy()

    def set_state(self, x: np.ndarray, v: np.ndarray | None = None) -> None:
        runtime.upload(self.x, np.asarray(x, np.float64))
        if v is None:
            self.v.fill(0)
        else:
            runtime.upload(self.v, np.asarray(v, np.float64))

    def stable_dt(self) -> float:
        """Largest explicit step (symplectic Euler) by Gershgorin: ω² ≤ 2 K_i / m_i, so
        dt ≤ min_i sqrt(2 m_i / K_i) with K_i = Σ EA/l0 over the node's springs; for a chain
        of equal segments that is sqrt(m/k)."""
        m = self.model.mass_kg + self.model.added_mass_kg
        free = ~self.model.fixed & (self.node_stiffness > 0)
        if not np.any(free):
            return math.inf
        dt = float(np.min(np.sqrt(2 * m[free] / self.node_stiffness[free])))
        if self.has_damping:
            # a damper c = BA / l0 between two nodes: explicit steps need dt · Σc / m < 1
            c = self.model.axial_damping_Ns / self.model.rest_length_m
            csum = np.zeros(self.n)
            np.add.at(csum, self.model.springs[:, 0], c)
            np.add.at(csum, self.model.springs[:, 1], c)
            damped = free & (csum > 0)
            if np.any(damped):
                dt = min(dt, float(np.min(m[damped] / csum[damped])))
        if self.has_friction:
            # the regularised friction is a damper μN / v_reg with N up to the node's weight:
            # explicit steps need dt · μ g / v_reg < 2
            dt = min(dt, 2.0 * self.seabed_v_reg / (self.seabed_mu * self.g))
        return dt

    # ------------------------------------------------------------- physics
    @ti.func
    def node_force(self, i, X, V, ramp, use_vel):
        """Total force and its hydrodynamic part on node i for state (X, V); the fluid sees
        the structure's velocity times ``use_vel`` (1 in transients, 0 for a load at rest).
        The springs' share is gathered from ``_spring_pass``, which must have run on the same
        state (every kernel does so in ``_prepass``)."""
        xi = X[i]
        vi = V[i] * use_vel
        f = vec3(0.0, 0.0, -self.mass[i] * self.g)
        fh = vec3(0.0, 0.0, 0.0)
        u_i = self.current[None] * self._current_ramp(ramp) * self.shield[i]
        eta_i = 0.0
        if ti.static(self.has_waves):
            u_i = self.flow_u[i]
            eta_i = self.eta[i]
        wet = self._wet(i, xi.z - eta_i)
        if wet > 0.0:
            f.z += wet * self.rho * self.volume[i] * self.g
            if ti.static(self.has_waves):
                # Morison inertia: Froude-Krylov plus added mass (C_m = 1 + C_a)
                fh += wet * (self.rho * self.volume[i] + self.added[i]) * self.flow_a[i]
            if self.cda[i] > 0.0:
                vr = u_i - vi
                fh += (0.5 * wet * self.rho * self.cda[i] * vr.norm()) * vr
        for p in range(self.adj_off[i], self.adj_off[i + 1]):
            sp = self.adj_s[p]
            f += self.adj_sign[p] * self.spring_t[sp]  # equal and opposite on the two ends
            fh += self.spring_h[sp]  # half of the bar's load goes to each end
        if ti.static(self.has_contact):
            f += self.contact.node_force(i, X)
        if ti.static(self.has_seabed):
            bed = self._seabed_force(i, xi.z, vi.z)
            f.z += bed
            if ti.static(self.has_friction):
                # Coulomb friction μ N opposing the horizontal velocity, linear below v_reg
                vh = vec3(vi.x, vi.y, 0.0)
                normal = ti.max(bed, 0.0)
                f -= (self.seabed_mu * normal
                      / ti.sqrt(vh.norm_sqr() + self.seabed_v_reg ** 2)) * vh
        if ti.static(self.has_external):
            f += self.f_ext[i] * self._current_ramp(ramp)
        return f + fh, fh

    @ti.func
    def _spring_pass(self, X, V, ramp, use_vel):
        """Evaluate every spring once for state (X, V): its tension along the bar and its
        cross-flow drag, the fluid seeing the bars' midpoint velocity (see the module notes).
        Written from the first end; the gather negates the tension for the second end, which
        is exact in floating point, so the sums match a per-end evaluation bit for bit."""
        u_cur = self.current[None] * self._current_ramp(ramp)
        for s in range(self.s):
            i = self.spring_i[s]
            j = self.spring_j[s]
            xi = X[i]
            xj = X[j]
            d = xj - xi
            length = d.norm()
            e = d / ti.max(length, 1e-12)
            strain = length / self.l0[s] - 1.0
            tension = self.ea[s] * strain
            if ti.static(self.has_quadratic):
                tension += self.ea2[s] * strain * ti.max(strain, 0.0)
            if ti.static(self.has_damping):
                # structural damping on the strain rate (MoorDyn's BA); a slack rope has none
                rate = (V[j] - V[i]).dot(e) * use_vel / self.l0[s]
                if strain > 0.0 or self.tonly[s] == 0:
                    tension += self.ba[s] * rate
            if strain < 0.0 and self.tonly[s] != 0:
                tension *= self.slack
            self.spring_t[s] = tension * e
            eta_bar = 0.0
            if ti.static(self.has_waves):
                eta_bar = 0.5 * (self.eta[i] + self.eta[j])
            wet_bar = self._wet_bar(i, j, 0.5 * (xi.z + xj.z) - eta_bar)
            fb = vec3(0.0, 0.0, 0.0)
            if self.width[s] > 0.0 and wet_bar > 0.0:
                um = u_cur * (0.5 * (self.shield[i] + self.shield[j]))
                if ti.static(self.has_waves):
                    um = 0.5 * (self.flow_u[i] + self.flow_u[j])
                vr = um - 0.5 * (V[i] * use_vel + V[j] * use_vel)
                vt = vr.dot(e) * e
                vn = vr - vt
                vn_mag = vn.norm()
                cn = self.cn[s]
                if ti.static(self.has_re):
                    if self.use_re[s] != 0:
                        cn = choo_casarella_cn(vn_mag * self.dtw[s] / self.nu)
                fb = (0.25 * wet_bar * self.rho * self.width[s] * length) * (
                    cn * vn_mag * vn + self.ct[s] * vt.norm() * vt)
            self.spring_h[s] = fb

    @ti.func
    def _current_ramp(self, ramp):
        """The current's (and the constant loads') ramp: held at 1 once a transient starts from
        the current's steady state (``hold_current``), while the waves still ramp up."""
        return ti.max(ramp, self.hold_current[None])

    @ti.func
    def _wet(self, i, h):
        """Wetted fraction of node i at height h above the local surface (see
        ``wet_fraction``)."""
        w = 0.0
        if ti.static(self.has_tubes):
            w = wet_fraction(h, self.wet_radius[i])
        else:
            w = wetted(h)
        return w

    @ti.func
    def _wet_bar(self, i, j, h):
        """Wetted fraction of the bar i-j at its midpoint height h: a tube bar (both ends on a
        tube) by its circular segment, any other bar by the 5 cm band."""
        w = 0.0
        if ti.static(self.has_tubes):
            ri, rj = self.wet_radius[i], self.wet_radius[j]
            w = wet_fraction(h, 0.5 * (ri + rj) * ti.cast(ri > 0.0 and rj > 0.0, float))
        else:
            w = wetted(h)
        return w

    @ti.func
    def _seabed_force(self, i, z, vz):
        """Upward seabed reaction on node i at height z (penetration δ = z_bed − z > 0)."""
        r = 0.0
        pen = self.seabed_z - z
        if pen > 0.0:
            r = self.seabed_area[i] * (self.seabed_k * pen - self.seabed_c * vz)
        return r

    @ti.func
    def _prepass(self, X, V, ramp, use_vel):
        """What the node gather reads from elsewhere, for state (X, V): the contact blend
        normalisers, with waves the flow at every node (at ``flow_time``), then every
        spring's load."""
        if ti.static(self.has_contact):
            self.contact.prepass(X)
        if ti.static(self.has_waves):
            self._flow_prepass(X, ramp)
        self._spring_pass(X, V, ramp, use_vel)

    @ti.func
    def _flow_prepass(self, X, ramp):
        """Water velocity, acceleration and surface elevation at each node (001 eqs. 1-6,
        see :mod:`taichi_cage.physics.waves`): the shielded current plus the sum of the wave
        components, both ramped; the acceleration is the material derivative. The profile
        cosh k(z+d)/sinh kd is written with decaying exponentials so that short components in
        deep water do not overflow. Shielding reduces the current only (002 eq. 10 is a wake
        of the mean flow)."""
        t = self.flow_time[None]
        g = ti.cast(self.waves_on[None], float) * ramp  # wave amplitudes ramp up
        d = self.wave_depth
        e = self.wave_dir[None]
        u_cur = self.current[None] * self._current_ramp(ramp)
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

    @ti.kernel
    def compute_forces(self, ramp: float, use_vel: ti.i32):
        """Forces at the current state into ``force`` (total) and ``hydro`` (fluid part);
        on fixed nodes ``force`` is minus the load the structure puts on its support."""
        self._prepass(self.x, self.v, ramp, use_vel)
        for i in range(self.n):
            f, fh = self.node_force(i, self.x, self.v, ramp, use_vel)
            self.force[i] = f
            self.hydro[i] = fh

    def residual_N(self) -> float:
        """Largest force on a free node in ``force`` (the last relaxation evaluation): read on
        the host at check intervals (a shared atomic max in the kernel stops two threads from
        scaling)."""
        f = self.force.to_numpy()
        free = ~self.model.fixed
        return float(np.linalg.norm(f[free], axis=1).max()) if np.any(free) else 0.0

    def evaluate_forces(self, ramp: float, use_vel: int) -> None:
        """``compute_forces`` with fresh contact candidate lists."""
        if self.contact is not None:
            self.contact.build(self.x)
        self.compute_forces(ramp, use_vel)

    # ------------------------------------------ dynamic relaxation (steady)
    # FIRE (Bitzek et al. 2006; FIRE 2.0 restart, Guénolé et al. 2020) on the fictitious masses
    # ``dr_mass``. Its scalar state (step, mixing, count of positive-power steps) lives in 0-D
    # fields so a batch of iterations can run inside one serial launch.
    @ti.func
    def _relax_force_node(self, i):
        f, fh = self.node_force(i, self.x, self.v, 1.0, 0)
        if self.fixed[i] != 0:
            f = vec3(0.0, 0.0, 0.0)
        self.force[i] = f
        vi = self.v[i]
        m = self.dr_mass[i]
        self.red_power[i] = f.dot(vi)
        self.red_v2[i] = m * vi.norm_sqr()
        self.red_a2[i] = f.norm_sqr() / m

    @ti.func
    def _relax_reduce(self):
        """Serial sums (bit-reproducible for any thread count) of power, |v|² and |a|², then
        FIRE's step-size logic."""
        p, v2, a2 = 0.0, 0.0, 0.0
        for i in range(self.n):
            p += self.red_power[i]
            v2 += self.red_v2[i]
            a2 += self.red_a2[i]
        self.ke[None] = 0.5 * v2
        self.a_norm2[None] = a2
        if p > 0.0:
            self.fire_positive[None] += 1
            self.fire_restart[None] = 0
            if self.fire_positive[None] > FIRE_N_MIN:
                self.fire_dt[None] = ti.min(self.fire_dt[None] * FIRE_F_INC, FIRE_DT_MAX)
                self.fire_alpha[None] *= FIRE_F_ALPHA
        else:
            self.fire_positive[None] = 0
            self.fire_restart[None] = 1
            self.fire_restarts[None] += 1
            self.fire_dt[None] = ti.max(self.fire_dt[None] * FIRE_F_DEC, FIRE_DT_MIN)
            self.fire_alpha[None] = FIRE_ALPHA_START

    @ti.func
    def _relax_update_node(self, i, mix):
        """Mix the velocity towards the force, then semi-implicit Euler; on a restart (power
        F·v ≤ 0) step back half a step and start again from rest."""
        if self.fixed[i] == 0:
            dt = self.fire_dt[None]
            alpha = self.fire_alpha[None]
            m = self.dr_mass[i]
            vi = self.v[i]
            if self.fire_restart[None] != 0:
                self.x[i] -= 0.5 * dt * vi
                vi = vec3(0.0, 0.0, 0.0)
            else:
                vi = (1.0 - alpha) * vi + mix * self.force[i] / m
            vi += dt * self.force[i] / m
            vi /= 1.0 + dt * self.relax_damping[i]  # implicit: stable for any γ
            self.v[i] = vi
            self.x[i] += dt * vi

    @ti.func
    def _relax_mix(self):
        an = ti.sqrt(self.a_norm2[None])
        mix = 0.0
        if an > 0.0 and self.fire_restart[None] == 0:
            mix = self.fire_alpha[None] * ti.sqrt(2.0 * self.ke[None]) / an
        return mix

    @ti.kernel
    def relax_forces(self):
        self._prepass(self.x, self.v, 1.0, 0)
        for i in range(self.n):
            self._relax_force_node(i)

    @ti.kernel
    def relax_reduce(self):
        ti.loop_config(serialize=True)
        for _ in range(1):
            self._relax_reduce()

    @ti.kernel
    def relax_update(self):
        mix = self._relax_mix()
        for i in range(self.n):
            self._relax_update_node(i, mix)

    @ti.kernel
    def relax_steps_serial(self, n_steps: ti.i32):
        """``n_steps`` FIRE iterations in one serial launch (one thread, cage sizes)."""
        ti.loop_config(serialize=True)
        for _ in range(n_steps):
            self._prepass(self.x, self.v, 1.0, 0)
            for i in range(self.n):
                self._relax_force_node(i)
            self._relax_reduce()
            mix = self._relax_mix()
            for i in range(self.n):
                self._relax_update_node(i, mix)

    def relax_reset(self, drag_velocity_scale: float = 0.0) -> None:
        """Start a relaxation from rest, with water damping of the pseudo motion.

        ``drag_velocity_scale`` λ: each node's pseudo velocity is damped at the rate
        γ_i = λ c_i / m_i, c_i = ρ |U| (Σ ¼ C_n w L over its bars + C_d A of its spheres)
        the drag's sensitivity to the node's velocity at the current speed (drag linearised
        about the current, C_n 1.2), m_i the fictitious mass: water resists the fictitious
        motion as it resists real motion, most where drag dominates. That damps what FIRE
        (made for potential forces) cannot: drag is a follower load, and a light net streaming
        in the flow (an egg net's flanks) flutters under it. The damping is applied implicitly
        (v ← v / (1 + dt γ)), so it is stable for any λ and does not enter FIRE's power F·v;
        the balance found does not depend on λ, only how fast it is found."""
        self.v.fill(0)
        u = float(np.linalg.norm(self.current[None].to_numpy()))
        m = self.model
        c = 0.5 * CN_LINEARISE * m.drag_width_m * m.rest_length_m
        damp = np.zeros(self.n)
        if self.s:
            np.add.at(damp, m.springs[:, 0], 0.5 * c)
            np.add.at(damp, m.springs[:, 1], 0.5 * c)
        damp = (damp + m.sphere_cda_m2) * self.rho * u
        runtime.upload(self.relax_damping, float(drag_velocity_scale) * damp
                                      / self.dr_mass.to_numpy())
        self.fire_dt[None] = FIRE_DT_START
        self.fire_alpha[None] = FIRE_ALPHA_START
        self.fire_positive[None] = 0
        self.fire_restart[None] = 0
        self.fire_restarts[None] = 0

    def relax_steps(self, n_steps: int, serial: bool) -> None:
        for chunk in self._chunks(n_steps):
            if serial:
                self.relax_steps_serial(chunk)
            else:
                for _ in range(chunk):
                    self.relax_forces()
                    self.relax_reduce()
                    self.relax_update()

    def _chunks(self, n_steps: int):
        """Split a batch at contact rebuilds (the candidate lists are refreshed first)."""
        if self.contact is None:
            if n_steps > 0:
                yield n_steps
            return
        while n_steps > 0:
            chunk = min(n_steps, self.rebuild_interval)
            self.contact.build(self.x)
            yield chunk
            n_steps -= chunk

    def contact_stats(self) -> dict:
        if self.contact is None:
            return {}
        self.contact.build(self.x)
        self.contact.stats(self.x)
        return {"contacts": int(self.contact.n_active[None]),
                "max_penetration_m": float(self.contact.max_pen[None]),
                "contact_thickness_m": self.contact.thickness,
                "contact_overflow": bool(self.contact.overflow[None])}

    @ti.func
    def node_inertia(self, i, X):
        """Mass plus added mass while submerged (weight in air only above the surface)."""
        eta = 0.0
        if ti.static(self.has_waves):
            eta = self.eta[i]
        return self.mass[i] + self._wet(i, X[i].z - eta) * self.added[i]

    # ---------------------------------------------------- symplectic Euler
    @ti.func
    def _se_node(self, i, xin, vin, xout, vout, dt, ramp):
        f, fh = self.node_force(i, xin, vin, ramp, 1)
        if self.fixed[i] != 0:
            xout[i] = xin[i]
            vout[i] = vec3(0.0, 0.0, 0.0)
        else:
            m = self.node_inertia(i, xin)
            vn = vin[i] + dt * f / m
            vout[i] = vn
            xout[i] = xin[i] + dt * vn
            self.ke_node[i] = 0.5 * m * vn.norm_sqr()

    @ti.kernel
    def se_step(self, xin: ti.template(), vin: ti.template(), xout: ti.template(),
                vout: ti.template(), dt: float, ramp: float):
        self._prepass(xin, vin, ramp, 1)
        for i in range(self.n):
            self._se_node(i, xin, vin, xout, vout, dt, ramp)

    @ti.kernel
    def se_steps_serial(self, n_steps: ti.i32, dt: float, t0: float, ramp_s: float):
        """``n_steps`` symplectic-Euler steps in one launch, run serially (cage-size models on
        one thread: launch overhead, not arithmetic, dominates there). State ends in x, v."""
        ti.loop_config(serialize=True)
        for step in range(n_steps):
            ramp = ramp_factor(t0 + step * dt, ramp_s)
            self.flow_time[None] = t0 + step * dt
            self._prepass(self.x, self.v, ramp, 1)
            for i in range(self.n):
                self._se_node(i, self.x, self.v, self.xa, self.va, dt, ramp)
            for i in range(self.n):
                self.x[i] = self.xa[i]
                self.v[i] = self.va[i]

    # ----------------------------------------------------------------- RK4
    @ti.func
    def _rk4_node(self, i, xin, vin, xout, vout, dt, ramp, c_next, weight, first, last):
        f, fh = self.node_force(i, xin, vin, ramp, 1)
        m = self.node_inertia(i, xin)
        dx = vin[i]
        dv = f / m
        if self.fixed[i] != 0:
            dx = vec3(0.0, 0.0, 0.0)
            dv = vec3(0.0, 0.0, 0.0)
        ax = weight * dx
        av = weight * dv
        if first == 0:
            ax += self.acc_x[i]
            av += self.acc_v[i]
        if last != 0:
            vn = self.v[i] + dt / 6.0 * av
            self.x[i] = self.x[i] + dt / 6.0 * ax
            self.v[i] = vn
            self.ke_node[i] = 0.5 * m * vn.norm_sqr()
        else:
            self.acc_x[i] = ax
            self.acc_v[i] = av
            xout[i] = self.x[i] + c_next * dt * dx
            vout[i] = self.v[i] + c_next * dt * dv

    @ti.kernel
    def rk4_stage(self, xin: ti.template(), vin: ti.template(), xout: ti.template(),
                  vout: ti.template(), dt: float, ramp: float, c_next: float,
                  weight: float, first: ti.i32, last: ti.i32):
        """Evaluate one RK4 stage at (xin, vin); accumulate its slope; write the next stage's
        state (x + c_next dt k) or, on the last stage, the new state into x, v."""
        self._prepass(xin, vin, ramp, 1)
        for i in range(self.n):
            self._rk4_node(i, xin, vin, xout, vout, dt, ramp, c_next, weight, first, last)

    @ti.kernel
    def rk4_steps_serial(self, n_steps: ti.i32, dt: float, t0: float, ramp_s: float):
        """``n_steps`` RK4 steps in one launch, run serially (see ``se_steps_serial``)."""
        ti.loop_config(serialize=True)
        for step in range(n_steps):
            t = t0 + step * dt
            r0 = ramp_factor(t, ramp_s)
            rh = ramp_factor(t + 0.5 * dt, ramp_s)
            r1 = ramp_factor(t + dt, ramp_s)
            self.flow_time[None] = t
            self._prepass(self.x, self.v, r0, 1)
            for i in range(self.n):
                self._rk4_node(i, self.x, self.v, self.xa, self.va, dt, r0, 0.5, 1.0, 1, 0)
            self.flow_time[None] = t + 0.5 * dt
            self._prepass(self.xa, self.va, rh, 1)
            for i in range(self.n):
                self._rk4_node(i, self.xa, self.va, self.xb, self.vb, dt, rh, 0.5, 2.0, 0, 0)
            self._prepass(self.xb, self.vb, rh, 1)
            for i in range(self.n):
                self._rk4_node(i, self.xb, self.vb, self.xa, self.va, dt, rh, 1.0, 2.0, 0, 0)
            self.flow_time[None] = t + dt
            self._prepass(self.xa, self.va, r1, 1)
            for i in range(self.n):
                self._rk4_node(i, self.xa, self.va, self.xb, self.vb, dt, r1, 0.0, 1.0, 0, 1)

    # -------------------------------------------------------------- volume
    @ti.kernel
    def _volume_kernel(self, X: ti.template()) -> float:
        """Enclosed volume by rings × slices prisms from the cage axis, three tetrahedra each
        (002 §2.3, after Huang et al. 2006). Signed volumes make the sum exact for the
        polyhedron closed by the top ring's fan: inner faces of neighbouring prisms cancel."""
        for r in range(self.n_rings):
            c = vec3(0.0, 0.0, 0.0)
            for k in range(self.n_slices):
                c += X[self.rings[r, k]]
            self.ring_centre[r] = c / self.n_slices
        for r in range(self.n_rings - 1):
            layer = 0.0
            a0 = self.ring_centre[r]
            b0 = self.ring_centre[r + 1]
            for k in range(self.n_slices):
                k1 = (k + 1) % self.n_slices
                a1 = X[self.rings[r, k]]
                a2 = X[self.rings[r, k1]]
                b1 = X[self.rings[r + 1, k]]
                b2 = X[self.rings[r + 1, k1]]
                layer += tet6(a0, a1, a2, b0) + tet6(a1, a2, b0, b1) + tet6(a2, b0, b1, b2)
            self.ring_volume[r] = -layer / 6.0
        total = 0.0
        ti.loop_config(serialize=True)
        for r in range(self.n_rings - 1):
            total += self.ring_volume[r]
        return total

    @ti.kernel
    def sum_kinetic_energy(self) -> float:
        ke = 0.0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            ke += self.ke_node[i]
        return ke

    def volume_m3(self) -> float:
        if not self.has_volume:
            return float("nan")
        return float(self._volume_kernel(self.x))


#: height above the still-water surface over which a node (a bar's midpoint) dries out: a
#: grouped knot stands for netting spread around it, and a load that is continuous across the
#: surface lets a net that floats up to it (an egg net's lower edge) find its equilibrium
SURFACE_BAND_M = 0.05


@ti.func
def wetted(z):
    """Wetted fraction: 1 at or below the surface, falling linearly to 0 at SURFACE_BAND_M."""
    return ti.min(1.0, ti.max(0.0, 1.0 - z / SURFACE_BAND_M))


@ti.func
def wet_fraction(h, r):
    """Wetted fraction at height h above the surface: a floating tube of radius r > 0 by its
    submerged circular segment (001 eqs. 19-26), a small body (r = 0) by the 5 cm band."""
    w = 0.0
    if r > 0.0:
        w = segment_fraction(h, r)
    else:
        w = wetted(h)
    return w


@ti.func
def segment_fraction(h, r):
    """Submerged fraction of a circle of radius r whose centre is h above the surface:
    (r² acos(h/r) − h sqrt(r² − h²)) / (π r²), 1 when h ≤ −r, 0 when h ≥ r."""
    q = ti.min(1.0, ti.max(-1.0, h / r))
    return (ti.acos(q) - q * ti.sqrt(1.0 - q * q)) / math.pi


@ti.func
def ramp_factor(t, ramp_s):
    """Current ramp-up: 0 → 1 linearly over ``ramp_s`` seconds (1 when ramp_s = 0)."""
    r = 1.0
    if ramp_s > 0.0:
        r = ti.min(1.0, t / ramp_s)
    return r


@ti.func
def tet6(a, b, c, d):
    """Six times the signed volume of tetrahedron abcd: (b-a)·((c-a)×(d-a))."""
    return (b - a).dot((c - a).cross(d - a))
