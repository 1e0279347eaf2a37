"""The library's step written again, to time beside it: the same symplectic-Euler step in
vectorised numpy (``NumpyStep``, the round-off reference) and in numba (``build_numba``,
``NumbaStep``: three layouts). numba is optional (``optional_import``): without it its part
reads "unavailable". The third peer, MoorDyn, is in ``bench_moordyn.py``.

If the library's force law (``SpringForces.evaluate``, ``Simulation.node_force``) changes,
``NumpyStep`` and the numba kernels must follow (``tests/test_bench.py`` checks the numpy step
against the library's to round-off).
"""

import math

import numpy as np

from benchmarks.bench_common import (
    NU,
    RHO,
    G,
    _rel,
    optional_import,
    perturbed_state,
)


# ------------------------------------------------------------------------- numpy reference
class NumpyStep:
    """The library's step in vectorised numpy on the same arrays: forces per spring (tension
    along the bar, tension-only slack, cross-flow bar drag half to each end), scattered onto the
    nodes with ``np.bincount``; weight, buoyancy and sphere drag per node; symplectic Euler with
    added mass while submerged. Mirrors :meth:`SpringForces.evaluate` and
    :meth:`Simulation.node_force` term by term. ``dtype`` float32 runs the same arithmetic in
    f32 (for the f32 rows' ratio; ``np.bincount`` sums in f64 and is cast back)."""

    def __init__(self, model, current=(0.0, 0.0, 0.0), slack: float = 0.0,
                 dtype=np.float64):
        from taichi_cage.physics.forces.drag import RE_BLEND
        from taichi_cage.physics.forces.wetting import SURFACE_BAND_M
        self.band = float(SURFACE_BAND_M)
        self.re_blend = float(RE_BLEND)
        m = model
        self.dtype = np.dtype(dtype)

        def r(a):
            return np.asarray(a, self.dtype)

        self.n = m.n_nodes
        self.i = np.ascontiguousarray(m.springs[:, 0])
        self.j = np.ascontiguousarray(m.springs[:, 1])
        self.idx = np.concatenate([self.i, self.j])
        self.l0, self.ea = r(m.rest_length_m), r(m.axial_stiffness_N)
        self.tonly = m.tension_only.astype(bool)
        self.width, self.dtw = r(m.drag_width_m), r(m.twine_diameter_m)
        self.cn, self.ct = r(m.normal_cd), r(m.tangential_cd)
        self.use_re = m.reynolds_cd.astype(bool)
        self.any_re = bool(self.use_re.any())
        self.mass, self.vol, self.added = r(m.mass_kg), r(m.volume_m3), r(m.added_mass_kg)
        self.cda, self.fixed = r(m.sphere_cda_m2), m.fixed.astype(bool)
        self.shield = np.ones(self.n, self.dtype)
        self.u = r(current)
        self.slack = float(slack)

    def wetted(self, z):
        return np.minimum(1.0, np.maximum(0.0, 1.0 - z / self.band))

    def choo_casarella(self, re):
        b = self.re_blend
        re = np.maximum(re, 1e-3)
        with np.errstate(all="ignore"):
            s = -0.07721565 + np.log(8.0 / re)
            low = 8.0 * math.pi / (re * s) * (1.0 - 0.87 / (s * s))
            mid = 1.45 + 8.55 * np.power(re, -0.90)
            high = 1.1 + 4.0 / np.sqrt(np.minimum(re, 2.33e5))
        if b <= 0.0:
            return np.where(re <= 1.0, low, np.where(re <= 30.0, mid, high))

        def blend(lo, hi, bp):
            t = (re - bp * (1.0 - b)) / (2.0 * b * bp)
            return (1.0 - t) * lo + t * hi

        return np.select(
            [re <= 1.0 - b, re < 1.0 + b, re <= 30.0 * (1.0 - b), re < 30.0 * (1.0 + b)],
            [low, blend(low, mid, 1.0), mid, blend(mid, high, 30.0)], high)

    def forces(self, x, v, ramp: float = 1.0):
        n, i, j = self.n, self.i, self.j
        x, v = np.asarray(x, self.dtype), np.asarray(v, self.dtype)
        u = self.u * ramp
        z = x[:, 2]
        wet = self.wetted(z)
        f = np.zeros((n, 3), self.dtype)
        f[:, 2] = -self.mass * G + wet * RHO * self.vol * G
        vr = u[None, :] * self.shield[:, None] - v
        f += (0.5 * wet * RHO * self.cda * np.linalg.norm(vr, axis=1))[:, None] * vr
        d = x[j] - x[i]
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        e = d / np.maximum(length, 1e-12)[:, None]
        strain = length / self.l0 - 1.0
        tension = self.ea * strain
        tension = np.where((strain < 0.0) & self.tonly, tension * self.slack, tension)
        ft = tension[:, None] * e
        wet_bar = self.wetted(0.5 * (z[i] + z[j]))
        um = u[None, :] * (0.5 * (self.shield[i] + self.shield[j]))[:, None]
        vrel = um - 0.5 * (v[i] + v[j])
        vt = np.einsum("ij,ij->i", vrel, e)[:, None] * e
        vn = vrel - vt
        vn_mag = np.sqrt(np.einsum("ij,ij->i", vn, vn))
        vt_mag = np.sqrt(np.einsum("ij,ij->i", vt, vt))
        cn = self.cn
        if self.any_re:
            cn = np.where(self.use_re, self.choo_casarella(vn_mag * self.dtw / NU), cn)
        fb = (0.25 * wet_bar * RHO * self.width * length)[:, None] * (
            (cn * vn_mag)[:, None] * vn + (self.ct * vt_mag)[:, None] * vt)
        w = np.concatenate([ft + fb, fb - ft])
        for k in range(3):
            f[:, k] += np.bincount(self.idx, weights=w[:, k], minlength=n)
        return f

    def step(self, x, v, dt: float, ramp: float = 1.0):
        x, v = np.asarray(x, self.dtype), np.asarray(v, self.dtype)
        f = self.forces(x, v, ramp)
        m = self.mass + self.wetted(x[:, 2]) * self.added
        vn = v + dt * f / np.where(self.fixed, 1.0, m)[:, None]
        xn = x + dt * vn
        vn[self.fixed] = 0.0
        xn[self.fixed] = x[self.fixed]
        return xn, vn

# ----------------------------------------------------------------------------------- numba
def build_numba():
    """The same step compiled with numba, three layouts, each parallel with ``prange``.

    * ``once``: the library's algorithm. A loop over springs evaluates each spring once and
      writes its tension vector on the first end and its half bar drag into two spring-force
      arrays; a loop over nodes then gathers ``sign · tension + drag`` over the node's CSR slots
      (spring ids, as in the Taichi kernel) and updates the node.
    * ``slot`` and ``sid``: one loop over nodes that evaluates every spring from both of its
      ends (the library's step before the spring pass). ``slot``: spring properties permuted
      into CSR-slot order (contiguous, no spring-id indirection); ``sid``: indexed by spring id.

    Returns None when numba is not installed."""
    numba = optional_import("numba")
    if numba is None:
        return None
    from numba import njit, prange

    from taichi_cage.physics.forces.drag import RE_BLEND
    from taichi_cage.physics.forces.wetting import SURFACE_BAND_M
    band = float(SURFACE_BAND_M)
    b = float(RE_BLEND)

    @njit(inline="always", fastmath=True)
    def cc_cn(re):
        re = max(re, 1e-3)
        s = -0.07721565 + math.log(8.0 / re)
        if re <= 1.0 - b:
            return 8.0 * math.pi / (re * s) * (1.0 - 0.87 / (s * s))
        if re < 1.0 + b:
            t = (re - (1.0 - b)) / (2.0 * b)
            lo = 8.0 * math.pi / (re * s) * (1.0 - 0.87 / (s * s))
            return (1.0 - t) * lo + t * (1.45 + 8.55 * re ** -0.90)
        if re <= 30.0 * (1.0 - b):
            return 1.45 + 8.55 * re ** -0.90
        if re < 30.0 * (1.0 + b):
            t = (re - 30.0 * (1.0 - b)) / (60.0 * b)
            return ((1.0 - t) * (1.45 + 8.55 * re ** -0.90)
                    + t * (1.1 + 4.0 / math.sqrt(min(re, 2.33e5))))
        return 1.1 + 4.0 / math.sqrt(min(re, 2.33e5))

    @njit(inline="always", fastmath=True)
    def point_load(i, xs, vs, mass, vol, cda, shield, ux, uy, uz):
        """A node's own load: weight, buoyancy (5 cm band) and sphere drag (the part of
        Simulation.node_force before its springs); returns the wetted fraction, f, f_hydro."""
        wet = min(1.0, max(0.0, 1.0 - xs[i, 2] / band))
        f0, f1, f2 = 0.0, 0.0, -mass[i] * G
        h0, h1, h2 = 0.0, 0.0, 0.0
        if wet > 0.0:
            f2 += wet * RHO * vol[i] * G
            if cda[i] > 0.0:
                r0 = ux * shield[i] - vs[i, 0]
                r1 = uy * shield[i] - vs[i, 1]
                r2 = uz * shield[i] - vs[i, 2]
                c = 0.5 * wet * RHO * cda[i] * math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
                h0 += c * r0
                h1 += c * r1
                h2 += c * r2
        return wet, f0, f1, f2, h0, h1, h2

    @njit(inline="always", fastmath=True)
    def update(i, xs, vs, xd, vd, ke, f0, f1, f2, wet, mass, added, fixed, dt):
        """SymplecticEulerIntegrator._node's symplectic-Euler update on the node's total force."""
        if fixed[i] != 0:
            xd[i, 0], xd[i, 1], xd[i, 2] = xs[i, 0], xs[i, 1], xs[i, 2]
            vd[i, 0], vd[i, 1], vd[i, 2] = 0.0, 0.0, 0.0
        else:
            m = mass[i] + wet * added[i]
            w0 = vs[i, 0] + dt * f0 / m
            w1 = vs[i, 1] + dt * f1 / m
            w2 = vs[i, 2] + dt * f2 / m
            vd[i, 0], vd[i, 1], vd[i, 2] = w0, w1, w2
            xd[i, 0], xd[i, 1] = xs[i, 0] + dt * w0, xs[i, 1] + dt * w1
            xd[i, 2] = xs[i, 2] + dt * w2
            ke[i] = 0.5 * m * (w0 * w0 + w1 * w1 + w2 * w2)

    @njit(inline="always", fastmath=True)
    def node(i, xs, vs, xd, vd, ke, off, nbr, sid, use_sid, l0, ea, tonly, width, dtw, cn_a,
             ct_a, use_re, mass, vol, added, cda, fixed, shield, dt, ux, uy, uz, slack):
        xi0, xi1, xi2 = xs[i, 0], xs[i, 1], xs[i, 2]
        vi0, vi1, vi2 = vs[i, 0], vs[i, 1], vs[i, 2]
        wet, f0, f1, f2, h0, h1, h2 = point_load(i, xs, vs, mass, vol, cda, shield, ux, uy, uz)
        for p in range(off[i], off[i + 1]):
            s = sid[p] if use_sid else p
            j = nbr[p]
            d0, d1, d2 = xs[j, 0] - xi0, xs[j, 1] - xi1, xs[j, 2] - xi2
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            inv = 1.0 / max(length, 1e-12)
            e0, e1, e2 = d0 * inv, d1 * inv, d2 * inv
            strain = length / l0[s] - 1.0
            tension = ea[s] * strain
            if strain < 0.0 and tonly[s] != 0:
                tension *= slack
            f0 += tension * e0
            f1 += tension * e1
            f2 += tension * e2
            wet_bar = min(1.0, max(0.0, 1.0 - 0.5 * (xi2 + xs[j, 2]) / band))
            if width[s] > 0.0 and wet_bar > 0.0:
                sh = 0.5 * (shield[i] + shield[j])
                r0 = ux * sh - 0.5 * (vi0 + vs[j, 0])
                r1 = uy * sh - 0.5 * (vi1 + vs[j, 1])
                r2 = uz * sh - 0.5 * (vi2 + vs[j, 2])
                vte = r0 * e0 + r1 * e1 + r2 * e2
                t0, t1, t2 = vte * e0, vte * e1, vte * e2
                n0, n1, n2 = r0 - t0, r1 - t1, r2 - t2
                vn_mag = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
                cn = cn_a[s]
                if use_re[s] != 0:
                    cn = cc_cn(vn_mag * dtw[s] / NU)
                a = cn * vn_mag
                bt = ct_a[s] * math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
                c = 0.25 * wet_bar * RHO * width[s] * length
                h0 += c * (a * n0 + bt * t0)
                h1 += c * (a * n1 + bt * t1)
                h2 += c * (a * n2 + bt * t2)
        update(i, xs, vs, xd, vd, ke, f0 + h0, f1 + h1, f2 + h2, wet, mass, added, fixed, dt)

    @njit(parallel=True, fastmath=True)
    def step(xs, vs, xd, vd, ke, off, nbr, sid, use_sid, l0, ea, tonly, width, dtw, cn_a, ct_a,
             use_re, mass, vol, added, cda, fixed, shield, dt, ux, uy, uz, slack):
        for i in prange(xs.shape[0]):
            node(i, xs, vs, xd, vd, ke, off, nbr, sid, use_sid, l0, ea, tonly, width, dtw,
                 cn_a, ct_a, use_re, mass, vol, added, cda, fixed, shield, dt, ux, uy, uz,
                 slack)

    @njit(parallel=True, fastmath=True)
    def steps(n_steps, x, v, xa, va, ke, off, nbr, sid, use_sid, l0, ea, tonly, width, dtw,
              cn_a, ct_a, use_re, mass, vol, added, cda, fixed, shield, dt, ux, uy, uz, slack):
        """n_steps steps in one call (ping-pong; an odd count leaves the state in xa, va)."""
        for k in range(n_steps):
            if k % 2 == 0:
                xs, vs, xd, vd = x, v, xa, va
            else:
                xs, vs, xd, vd = xa, va, x, v
            for i in prange(xs.shape[0]):
                node(i, xs, vs, xd, vd, ke, off, nbr, sid, use_sid, l0, ea, tonly, width, dtw,
                     cn_a, ct_a, use_re, mass, vol, added, cda, fixed, shield, dt, ux, uy, uz,
                     slack)

    @njit(inline="always", fastmath=True)
    def spring(s, xs, vs, si, sj, l0, ea, tonly, width, dtw, cn_a, ct_a, use_re, shield, ux, uy,
               uz, slack, ft, fh):
        """SpringForces.evaluate for spring s: tension vector on its first end into ft[s],
        the half bar drag each end carries into fh[s]."""
        i, j = si[s], sj[s]
        d0, d1, d2 = xs[j, 0] - xs[i, 0], xs[j, 1] - xs[i, 1], xs[j, 2] - xs[i, 2]
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / max(length, 1e-12)
        e0, e1, e2 = d0 * inv, d1 * inv, d2 * inv
        strain = length / l0[s] - 1.0
        tension = ea[s] * strain
        if strain < 0.0 and tonly[s] != 0:
            tension *= slack
        ft[s, 0], ft[s, 1], ft[s, 2] = tension * e0, tension * e1, tension * e2
        h0, h1, h2 = 0.0, 0.0, 0.0
        wet_bar = min(1.0, max(0.0, 1.0 - 0.5 * (xs[i, 2] + xs[j, 2]) / band))
        if width[s] > 0.0 and wet_bar > 0.0:
            sh = 0.5 * (shield[i] + shield[j])
            r0 = ux * sh - 0.5 * (vs[i, 0] + vs[j, 0])
            r1 = uy * sh - 0.5 * (vs[i, 1] + vs[j, 1])
            r2 = uz * sh - 0.5 * (vs[i, 2] + vs[j, 2])
            vte = r0 * e0 + r1 * e1 + r2 * e2
            t0, t1, t2 = vte * e0, vte * e1, vte * e2
            n0, n1, n2 = r0 - t0, r1 - t1, r2 - t2
            vn_mag = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            cn = cn_a[s]
            if use_re[s] != 0:
                cn = cc_cn(vn_mag * dtw[s] / NU)
            a = cn * vn_mag
            bt = ct_a[s] * math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
            c = 0.25 * wet_bar * RHO * width[s] * length
            h0, h1, h2 = c * (a * n0 + bt * t0), c * (a * n1 + bt * t1), c * (a * n2 + bt * t2)
        fh[s, 0], fh[s, 1], fh[s, 2] = h0, h1, h2

    @njit(inline="always", fastmath=True)
    def node_once(i, xs, vs, xd, vd, ke, off, sid, sign, ft, fh, mass, vol, added, cda, fixed,
                  shield, dt, ux, uy, uz):
        """SymplecticEulerIntegrator._node on the spring pass's arrays: the gather in CSR order."""
        wet, f0, f1, f2, h0, h1, h2 = point_load(i, xs, vs, mass, vol, cda, shield, ux, uy, uz)
        for p in range(off[i], off[i + 1]):
            s = sid[p]
            g = sign[p]
            f0 += g * ft[s, 0]
            f1 += g * ft[s, 1]
            f2 += g * ft[s, 2]
            h0 += fh[s, 0]
            h1 += fh[s, 1]
            h2 += fh[s, 2]
        update(i, xs, vs, xd, vd, ke, f0 + h0, f1 + h1, f2 + h2, wet, mass, added, fixed, dt)

    @njit(parallel=True, fastmath=True)
    def step_once(xs, vs, xd, vd, ke, ft, fh, off, sid, sign, si, sj, l0, ea, tonly, width, dtw,
                  cn_a, ct_a, use_re, mass, vol, added, cda, fixed, shield, dt, ux, uy, uz,
                  slack):
        for s in prange(si.shape[0]):
            spring(s, xs, vs, si, sj, l0, ea, tonly, width, dtw, cn_a, ct_a, use_re, shield,
                   ux, uy, uz, slack, ft, fh)
        for i in prange(xs.shape[0]):
            node_once(i, xs, vs, xd, vd, ke, off, sid, sign, ft, fh, mass, vol, added, cda,
                      fixed, shield, dt, ux, uy, uz)

    @njit(parallel=True, fastmath=True)
    def steps_once(n_steps, x, v, xa, va, ke, ft, fh, off, sid, sign, si, sj, l0, ea, tonly,
                   width, dtw, cn_a, ct_a, use_re, mass, vol, added, cda, fixed, shield, dt, ux,
                   uy, uz, slack):
        """n_steps steps in one call (ping-pong; an odd count leaves the state in xa, va)."""
        for k in range(n_steps):
            if k % 2 == 0:
                xs, vs, xd, vd = x, v, xa, va
            else:
                xs, vs, xd, vd = xa, va, x, v
            for s in prange(si.shape[0]):
                spring(s, xs, vs, si, sj, l0, ea, tonly, width, dtw, cn_a, ct_a, use_re,
                       shield, ux, uy, uz, slack, ft, fh)
            for i in prange(xs.shape[0]):
                node_once(i, xs, vs, xd, vd, ke, off, sid, sign, ft, fh, mass, vol, added, cda,
                          fixed, shield, dt, ux, uy, uz)

    return {"step": step, "steps": steps, "step_once": step_once, "steps_once": steps_once,
            "version": numba.__version__, "numba": numba}


#: numba layouts: ``once`` is the library's algorithm (each spring evaluated once, then a
#: gather); ``slot`` and ``sid`` evaluate each spring from both ends
NUMBA_LAYOUTS = ("once", "slot", "sid")
NUMBA_EVALS_PER_SPRING = {"once": 1, "slot": 2, "sid": 2}


class NumbaStep:
    """Arrays for the numba kernels, in ``once``, ``slot`` or ``sid`` layout."""

    def __init__(self, nb: dict, model, current, layout: str, slack: float = 0.0):
        self.nb = nb
        offsets, adj_s, adj_o = model.adjacency()
        m = model
        self.n = m.n_nodes
        props = [m.rest_length_m, m.axial_stiffness_N, m.tension_only.astype(np.int32),
                 m.drag_width_m, m.twine_diameter_m, m.normal_cd, m.tangential_cd,
                 m.reynolds_cd.astype(np.int32)]
        nodes = [m.mass_kg, m.volume_m3, m.added_mass_kg, m.sphere_cda_m2,
                 m.fixed.astype(np.int32), np.ones(self.n)]
        if layout == "once":
            ns = max(m.n_springs, 1)
            self.pre = [np.zeros((ns, 3)), np.zeros((ns, 3))]  # spring_t, spring_h
            sign = np.where(m.springs[adj_s, 1] == adj_o, 1.0, -1.0)
            self.args = [offsets.astype(np.int64), adj_s.astype(np.int64), sign,
                         np.ascontiguousarray(m.springs[:, 0], np.int64),
                         np.ascontiguousarray(m.springs[:, 1], np.int64), *props, *nodes]
            self.fn_step, self.fn_steps = nb["step_once"], nb["steps_once"]
        else:
            if layout == "slot":
                props = [np.ascontiguousarray(a[adj_s]) for a in props]
            self.pre = []
            self.args = [offsets.astype(np.int64), adj_o.astype(np.int64),
                         adj_s.astype(np.int64), layout == "sid", *props, *nodes]
            self.fn_step, self.fn_steps = nb["step"], nb["steps"]
        self.tail = [float(c) for c in current] + [float(slack)]
        self.ke = np.zeros(self.n)

    def set_state(self, x, v):
        self.x = np.array(x, float)
        self.v = np.array(v, float)
        self.xa = np.empty_like(self.x)
        self.va = np.empty_like(self.v)

    def one_step(self, dt):
        """One step x, v → xa, va (for the consistency check)."""
        self.fn_step(self.x, self.v, self.xa, self.va, self.ke, *self.pre, *self.args, dt,
                     *self.tail)
        return self.xa, self.va

    def run_steps(self, k, dt):
        """k steps by one call each (ping-pong)."""
        st = self.fn_step
        for q in range(k):
            if q % 2 == 0:
                st(self.x, self.v, self.xa, self.va, self.ke, *self.pre, *self.args, dt,
                   *self.tail)
            else:
                st(self.xa, self.va, self.x, self.v, self.ke, *self.pre, *self.args, dt,
                   *self.tail)

    def run_fused(self, k, dt):
        self.fn_steps(k, self.x, self.v, self.xa, self.va, self.ke, *self.pre, *self.args, dt,
                      *self.tail)

def consistency_numba(nb, model, current, dt) -> dict:
    x0, v0 = perturbed_state(model)
    x_np, v_np = NumpyStep(model, current).step(x0, v0, dt)
    out = {"n_nodes": model.n_nodes, "dt_s": dt}
    for layout in NUMBA_LAYOUTS:
        st = NumbaStep(nb, model, current, layout)
        st.set_state(x0, v0)
        xn, vn = st.one_step(dt)
        out[layout] = {"v_rel": _rel(vn, v_np),
                       "x_step_rel": _rel(xn, x_np, np.max(np.abs(x_np - x0)))}
    return out
