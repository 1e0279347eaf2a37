"""Springs: axial tension of bars, ropes and mooring segments, and the bars' drag
(docs/physics.md §2, §5.2).

Each spring is evaluated once per force evaluation (:meth:`SpringForces.evaluate`, a
parallel loop over springs): its tension vector on its first end into ``tension`` and the half
bar load each end carries into ``bar_load``. Each node then gathers these over its own springs
in the model's CSR order (:meth:`SpringForces.gather`), negating the tension for a second end
— exact in floating point — so the sums are bit-reproducible (no atomic scatter).

The tension law (:func:`axial_tension`) is written once in plain arithmetic so that the
kernels and the host-side reporters (:func:`spring_tensions`) use the same definition.
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from .. import runtime
from .drag import bar_drag, choo_casarella_cn
from .wetting import wet_fraction, wetted


def axial_tension(strain, strain_rate, ea, ea2, ba, tension_only, slack, quadratic, damped):
    """Axial force (tension positive) of a spring at ``strain`` = l/l0 − 1 (docs/physics.md
    §2.2, §2.4): ``EA ε`` (plus ``EA₂ ε max(ε, 0)`` for a nonlinear line law, 001 eq. 27), plus
    structural damping ``BA ε̇`` (MoorDyn's internal damping) unless the spring is a slack
    tension-only one; a slack tension-only spring keeps ``slack`` × its force (a documented
    regularisation). Written in plain arithmetic (no branches on values), so the same code
    runs on Taichi scalars in kernels and on numpy arrays; ``quadratic`` and ``damped`` are
    switches constant for a model."""
    t = ea * strain
    if quadratic:
        t = t + ea2 * strain * (0.5 * (strain + abs(strain)))
    if damped:
        t = t + ba * strain_rate * (1 - (strain <= 0.0) * tension_only)
    slack_now = (strain < 0.0) * tension_only
    return t * (slack_now * slack + (1 - slack_now) * 1.0)


def axial_stiffness(strain, ea, ea2, tension_only, slack, quadratic):
    """dT/dε of :func:`axial_tension` at rest (EA, plus 2 EA₂ max(ε, 0), times ``slack`` for
    a slack tension-only spring): the material part of a spring's tangent, EA/l0 × this."""
    k = ea
    if quadratic:
        k = k + ea2 * (strain + abs(strain))
    slack_now = (strain < 0.0) * tension_only
    return k * (slack_now * slack + (1 - slack_now) * 1.0)


axial_tension_ti = ti.func(axial_tension)
axial_stiffness_ti = ti.func(axial_stiffness)


def spring_geometry(model, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(strain l/l0 − 1, unit vector from first to second end) of every spring at positions
    ``x`` (host side: reporters, solvers' step control)."""
    d = x[model.springs[:, 1]] - x[model.springs[:, 0]]
    length = np.linalg.norm(d, axis=1)
    return length / model.rest_length_m - 1.0, d / np.maximum(length, 1e-12)[:, None]


def spring_strain(model, x: np.ndarray) -> np.ndarray:
    """The strain of :func:`spring_geometry` alone (the same numbers, without the unit
    vectors a step's control does not need)."""
    d = x[model.springs[:, 1]] - x[model.springs[:, 0]]
    return np.linalg.norm(d, axis=1) / model.rest_length_m - 1.0


def spring_tensions(model, x: np.ndarray, v: np.ndarray | None = None,
                    slack: float = 0.0) -> np.ndarray:
    """Axial force of every spring at positions ``x`` (and velocities ``v`` for the damping
    term; at rest without them), tension positive: the force the kernels apply."""
    strain, e = spring_geometry(model, x)
    rate = np.zeros_like(strain)
    if v is not None and np.any(model.axial_damping_Ns):
        i, j = model.springs[:, 0], model.springs[:, 1]
        rate = np.einsum("ij,ij->i", v[j] - v[i], e) / model.rest_length_m
    return axial_tension(strain, rate, model.axial_stiffness_N, model.quadratic_stiffness_N,
                         model.axial_damping_Ns, model.tension_only, slack, True, True)


@ti.func
def vec3(a, b, c):
    return ti.Vector([a, b, c])


@ti.data_oriented
class SpringForces:
    def __init__(self, fields, flow, water_density: float, viscosity: float, slack: float):
        self.f = fields
        self.flow = flow
        self.rho, self.nu, self.slack = float(water_density), float(viscosity), float(slack)
        real = runtime.real()
        ns = max(fields.s, 1)
        self.tension = ti.Vector.field(3, real, ns)  # on the first end
        self.bar_load = ti.Vector.field(3, real, ns)  # half the bar's fluid load, each end
        # tangent blocks (Newton): ∂(tension on the first end)/∂d and ∂(bar load on each
        # end)/∂d, d = x_j − x_i (see :meth:`tangent`)
        self.k_axial = ti.Matrix.field(3, 3, real, ns)
        self.k_drag = ti.Matrix.field(3, 3, real, ns)

    @ti.func
    def wet_bar(self, i, j, h):
        """Wetted fraction of the bar i-j at its midpoint height h: a tube bar (both ends on a
        tube) by its circular segment, any other bar by the 5 cm band."""
        w = 0.0
        if ti.static(self.f.has_tubes):
            ri, rj = self.f.wet_radius[i], self.f.wet_radius[j]
            w = wet_fraction(h, 0.5 * (ri + rj) * ti.cast(ri > 0.0 and rj > 0.0, float))
        else:
            w = wetted(h)
        return w

    @ti.func
    def bar(self, s, X):
        """Spring s at positions X: its ends, their positions, length, unit vector i → j and
        strain l/l0 − 1 (shared by the force and its tangent)."""
        f = self.f
        i = f.spring_i[s]
        j = f.spring_j[s]
        xi = X[i]
        xj = X[j]
        d = xj - xi
        length = d.norm()
        e = d / ti.max(length, 1e-12)
        return i, j, xi, xj, length, e, length / f.l0[s] - 1.0

    @ti.func
    def evaluate(self, X, V, ramp, use_vel):
        """Every spring once for state (X, V): tension along the bar and cross-flow drag, the
        fluid seeing the bar's midpoint velocity times ``use_vel``."""
        u_cur = self.flow.ramped_current(ramp)
        for s in range(self.f.s):
            self.spring_load(s, X, V, u_cur, ramp, use_vel)

    @ti.func
    def spring_load(self, s, X, V, u_cur, ramp, use_vel):
        """Spring s of :meth:`evaluate` into ``tension[s]`` and ``bar_load[s]``; ``u_cur``:
        the ramped current."""
        t, b = self.spring_forces(s, X, V, u_cur, ramp, use_vel)
        self.tension[s] = t
        self.bar_load[s] = b

    @ti.func
    def spring_forces(self, s, X, V, u_cur, ramp, use_vel):
        """(tension vector on the first end, half the bar load on each end) of spring s."""
        f = self.f
        i, j, xi, xj, length, e, strain = self.bar(s, X)
        rate = 0.0
        if ti.static(f.has_damping):
            rate = (V[j] - V[i]).dot(e) * use_vel / f.l0[s]
        tension = axial_tension_ti(strain, rate, f.ea[s], f.ea2[s], f.ba[s], f.tonly[s],
                                   self.slack, ti.static(f.has_quadratic),
                                   ti.static(f.has_damping))
        um, eta_bar = self.flow.at_bar(i, j, 0.5 * (xi.z + xj.z), u_cur, ramp)
        wet = self.wet_bar(i, j, 0.5 * (xi.z + xj.z) - eta_bar)
        fb = vec3(0.0, 0.0, 0.0)
        if f.width[s] > 0.0 and wet > 0.0:
            vr = um - 0.5 * (V[i] * use_vel + V[j] * use_vel)
            use_re = 0
            if ti.static(f.has_re):
                use_re = f.use_re[s]
            fb = bar_drag(vr, e, f.cn[s], f.ct[s], f.dtw[s], self.nu, use_re,
                          0.25 * wet * self.rho * f.width[s] * length)
        return tension * e, fb

    @ti.func
    def gather(self, i, f_total, f_hydro):
        """Add node i's springs to its force accumulators (in CSR order): each spring's
        tension, equal and opposite on its two ends, and half its bar load."""
        fl = self.f
        for p in range(fl.adj_off[i], fl.adj_off[i + 1]):
            sp = fl.adj_s[p]
            f_total += fl.adj_sign[p] * self.tension[sp]
            f_hydro += self.bar_load[sp]
        return f_total, f_hydro

    @ti.func
    def gather_line(self, i, f_total, f_hydro, t_before, b_before, t_after, b_after):
        """:meth:`gather` on a line model (``ModelFields.is_line``: spring k joins nodes k and
        k + 1), with the loads of its two springs given: node i's CSR slots are spring i − 1,
        whose second end it is (the tension negated), then spring i. The same sums in the
        same order as :meth:`gather`, without its index loads."""
        if i > 0:
            f_total -= t_before
            f_hydro += b_before
        if i < self.f.s:
            f_total += t_after
            f_hydro += b_after
        return f_total, f_hydro

    @ti.func
    def tangent(self, X, ramp):
        """Each spring's 3×3 tangent blocks at rest (docs/physics.md §13.7), with respect to
        the bar vector d = x_j − x_i:

        * axial: ∂(T e)/∂d = (dT/dl) e eᵀ + (T / l)(I − e eᵀ), material and geometric
          stiffness (the slack regularisation and the quadratic law included);
        * drag: the bar load F = s l G(e), G = C_n |V_n| V_n + C_t |V_t| V_t, s = ¼ ρ w × wet,
          depends on the bar's length and orientation: ∂F/∂d = s (G eᵀ + ∂G/∂e (I − e eᵀ)),
          with ∂V_t/∂e = (V·e) I + e Vᵀ = −∂V_n/∂e and ∂(|v| v)/∂v = |v| I + v vᵀ/|v|.
          C_n(Re) adds (dC_n/d|V_n|) V_n V_nᵀ to ∂G/∂V_n. Held fixed within an iteration (a
          quasi-Newton part): the shielding factors, the wetted fraction of the bar and, with
          a current profile, the current's change with the bar's height."""
        f = self.f
        u_cur = self.flow.ramped_current(ramp)
        eye = ti.Matrix.identity(float, 3)
        for s in range(f.s):
            i, j, xi, xj, length, e, strain = self.bar(s, X)
            tension = axial_tension_ti(strain, 0.0, f.ea[s], f.ea2[s], f.ba[s], f.tonly[s],
                                       self.slack, ti.static(f.has_quadratic), False)
            dtdl = axial_stiffness_ti(strain, f.ea[s], f.ea2[s], f.tonly[s], self.slack,
                                      ti.static(f.has_quadratic)) / f.l0[s]
            eet = e.outer_product(e)
            proj = eye - eet
            self.k_axial[s] = dtdl * eet + (tension / ti.max(length, 1e-12)) * proj
            um, eta_bar = self.flow.at_bar(i, j, 0.5 * (xi.z + xj.z), u_cur, ramp)
            wet = self.wet_bar(i, j, 0.5 * (xi.z + xj.z) - eta_bar)
            kd = ti.Matrix.zero(float, 3, 3)
            if f.width[s] > 0.0 and wet > 0.0:
                vr = um
                a = vr.dot(e)
                vt = a * e
                vn = vr - vt
                vn_mag = vn.norm()
                vt_mag = vt.norm()
                cn = f.cn[s]
                dcn = 0.0  # dC_n/d|V_n|: Choo & Casarella's slope, by a central difference
                if ti.static(f.has_re):
                    if f.use_re[s] != 0:
                        re = vn_mag * f.dtw[s] / self.nu
                        cn = choo_casarella_cn(re)
                        h = 1e-6 * re + 1e-9
                        dcn = ((choo_casarella_cn(re + h) - choo_casarella_cn(re - h))
                               / (2.0 * h) * f.dtw[s] / self.nu)
                ct = f.ct[s]
                g = cn * vn_mag * vn + ct * vt_mag * vt
                jn = vn_mag * eye
                if vn_mag > 0.0:
                    jn += vn.outer_product(vn) / vn_mag
                jt = vt_mag * eye
                if vt_mag > 0.0:
                    jt += vt.outer_product(vt) / vt_mag
                dvt = a * eye + e.outer_product(vr)
                dg = (ct * jt - cn * jn - dcn * vn.outer_product(vn)) @ dvt
                scale = 0.25 * wet * self.rho * f.width[s]
                kd = scale * (g.outer_product(e) + dg @ proj)
            self.k_drag[s] = kd
