"""Throughput of the explicit mass-spring step: Taichi (the library's own kernels), numpy, numba
and MoorDyn side by side, against the machine's measured memory bandwidth.

    .venv/bin/python benchmarks/bench.py --out benchmarks/results/bench_cpu.json   # ~8 min
    .venv/bin/python benchmarks/bench.py --quick --out /tmp/x.json                 # ~30 s
    .venv/bin/python benchmarks/bench.py --reanalyse benchmarks/results/bench_cpu.json

What is measured (every figure: median and min over repeats after a warm-up; compile time apart):

1. Symplectic-Euler step on a square net panel with its edges held (~1e3 … 1e6 nodes) and on a
   hanging chain (1e3 … 1e5 nodes), 1 and 2 threads, f64 and f32 (``--precisions``), by
   :meth:`CageSystem.se_step` one launch a step (ping-pong buffers), by the solver's parallel
   path (``se_step`` + two ``copy_from``) and by the serial batch ``se_steps_serial``. The
   library's step is two loops in one launch: ``_spring_pass`` evaluates every spring once
   (tension vector on its first end into ``spring_t``, half bar drag into ``spring_h``), then
   each node gathers ``adj_sign · spring_t + spring_h`` over its CSR slots and updates itself.
   RK4 (``rk4_stage`` × 4, ``rk4_steps_serial``) on one chain.
2. Roofline: bytes a step must move (every field the kernel touches streamed once), the
   bandwidth of a numpy STREAM-like copy and triad on arrays far larger than the caches, and an
   arithmetic bound (flops of the spring pass, the gather and the node update × the measured
   scalar rate on the spring's op mix).
3. The same step in vectorised numpy (springs scattered with ``np.bincount``), checked against
   the Taichi step to round-off (f64; also timed in f32 for the f32 rows' ratio); MoorDyn-C
   (``tScheme`` Euler and RK4, double precision) on the same chain.
4. numba (f64): the same step with ``prange``, three layouts: two gathers that evaluate each
   spring from both ends (``slot``, ``sid``) and the library's algorithm (``once``: a loop over
   springs writing spring-force arrays, then a loop over nodes gathering them in CSR order);
   per-step calls and a fused loop.
5. Profile of a cage-size step (1e4 nodes): empty and trivial launches, the spring pass alone,
   forces alone, update alone, the whole step per launch and in the serial batch.

Taichi can be initialised once per process with one thread count and one default float type, so
each (kind, thread count, precision) runs in its own worker process (``bench.py --worker
taichi|numba|reference``), twice (the best round is kept, all rounds' medians beside it), each
after waiting for the machine to be quiet; the CPU time other processes used meanwhile is
recorded. A Taichi worker asked for f32 checks the library's field type (``CageSystem.x.dtype``)
and, where the library kept f64, records "f32 unavailable" instead of timing. The parent
measures the bandwidth, collects the workers' JSON and writes the result atomically. Drag is on
in every implementation with the same law (the library's cross-flow bar drag; Choo & Casarella
C_n on the panel, constant C_n on the chain); the chain hangs in still water (MoorDyn's current
needs a grid file). numba and MoorDyn are optional: without them their parts read "unavailable".
"""

import argparse
import importlib
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from taichi_cage.output.files import write_text  # noqa: E402

SCHEMA = "taichi_cage.bench/2"

# environment of every benchmark structure
RHO, NU, G = 1025.0, 1.19e-6, 9.81
PANEL_CURRENT = (0.5, 0.0, 0.0)  # m/s, normal to the panel
CHAIN = dict(length_m=100.0, span_m=80.0, depth_m=50.0, diameter_m=0.03, mass_kg_m=1.5,
             ea_N=1.0e5, normal_cd=1.2, tangential_cd=0.1, added_mass_coefficient=1.0)
#: chain time step as a fraction of the symplectic-Euler limit sqrt(m/k); rounded down to a power
#: of two so MoorDyn's sub-stepping of a Step() call adds up exactly. Explicit (forward) Euler,
#: MoorDyn's one-evaluation scheme, grows every undamped mode by 1 + (ω dt)²/2 a step: a small
#: step keeps a few thousand steps finite.
CHAIN_DT_FRACTION = 0.02
PANEL_DT_FRACTION = 0.5

FULL = dict(panel_sides=[32, 100, 317, 1000], chain_nodes=[1_000, 10_000, 100_000],
            profile_side=100, rk4_chain_nodes=10_000, repeats=5, target_s=0.15,
            stream_elems=1 << 24, rounds=2, jobs=1, quiet_wait_s=15.0, quiet_budget_s=120.0)
QUICK = dict(panel_sides=[8, 16], chain_nodes=[50, 200], profile_side=16, rk4_chain_nodes=200,
             repeats=2, target_s=0.01, stream_elems=1 << 21, rounds=1, jobs=2,
             quiet_wait_s=0.0, quiet_budget_s=0.0)

# ----------------------------------------------------------------------------- bytes and flops
# The step (CageSystem.se_step) is two loops in one launch: ``_spring_pass`` over springs, then
# ``_se_node`` over nodes (node_force's gather + the update). Bytes are counted as STREAM counts
# them: every field the step touches is streamed once per step (stores counted once, no
# write-allocate); what a loop reads through an index (neighbour x, v, shield in the spring
# pass, spring_t/spring_h at the gather's second slot of a spring) is assumed to hit in cache,
# and x, v, shield, read by both loops, are counted once: a lower bound on the traffic. Counts
# are in words of the float type (8 B in f64, 4 B in f32) and 4 B integers.
#: per node: xin, vin (3 + 3), mass, volume, cda, shield, added (5), xout, vout (3 + 3), ke_node
#: (1) floats; fixed, adj_off (2) integers. (adj_o is no longer read by the step.)
NODE_FLOATS, NODE_INTS = 3 + 3 + 5 + 3 + 3 + 1, 2
#: per spring: l0, ea, width, cn, ct (5); spring_t + spring_h written by the spring pass (6) and
#: read back by the gather (6); adj_sign for its two CSR slots (2) floats. spring_i, spring_j
#: (2), tonly (1), adj_s for its two CSR slots (2) integers.
SPRING_FLOATS, SPRING_INTS = 5 + 6 + 6 + 2, 2 + 1 + 2
#: extra per spring when C_n depends on Re (a compile-time switch, ``has_re``): dtw (1 float)
#: and use_re (1 integer)
SPRING_RE_FLOATS, SPRING_RE_INTS = 1, 1
#: stores that also cost a read for ownership (write-allocate): xout, vout, ke_node per node,
#: spring_t + spring_h per spring (floats)
NODE_WRITE_FLOATS, SPRING_WRITE_FLOATS = 3 + 3 + 1, 6
FLOAT_BYTES = {"f64": 8, "f32": 4}
INT_BYTES = 4


def _bytes(floats: int, ints: int, precision: str = "f64") -> int:
    return floats * FLOAT_BYTES[precision] + ints * INT_BYTES


#: the same counts in f64 bytes: 152 per node, 172 per spring (+12 with Re)
BYTES_NODE = _bytes(NODE_FLOATS, NODE_INTS)
BYTES_SPRING = _bytes(SPRING_FLOATS, SPRING_INTS)
BYTES_SPRING_RE = _bytes(SPRING_RE_FLOATS, SPRING_RE_INTS)
BYTES_NODE_WRITE_ALLOCATE = _bytes(NODE_WRITE_FLOATS, 0)
BYTES_SPRING_WRITE_ALLOCATE = _bytes(SPRING_WRITE_FLOATS, 0)

#: flops of one spring evaluation (constant C_n, wet bar), counted from
#: CageSystem._spring_pass: d 3, |d| 6 (1 sqrt), e 4 (3 div), strain 2, tension 1, spring_t =
#: tension e 3, wetted 6, current at the midpoint 5, relative velocity 15 (both ends' v ×
#: use_vel), v_t 8, v_n 3, |v_n| 6 (sqrt), prefactor 4, C_n|v_n|v_n 4, C_t|v_t|v_t 10 (sqrt),
#: sum 3, scale 3. ``spring_eval`` (the arithmetic-rate kernel) counts the same 86: its
#: velocities carry no use_vel factor (−3) and it returns f + fh (+3).
FLOPS_SPRING = 86
#: extra for Choo & Casarella C_n (Re = |v_n| d / ν: mul, div; the Re > 30 branch: max, min,
#: sqrt, div, add)
FLOPS_SPRING_RE = 7
#: the gather, per CSR slot (2 per spring): adj_sign × spring_t 3, f += 3, fh += 3
FLOPS_GATHER_SLOT = 9
#: per node: weight and buoyancy 6, wetted 4, current × ramp × shield 6, v × use_vel 3, f + fh
#: 3, inertia 6, update 9 + 6, kinetic energy 7
FLOPS_NODE = 50


def step_bytes(n_nodes: int, n_springs: int, reynolds: bool, precision: str = "f64") -> dict:
    per_node = _bytes(NODE_FLOATS, NODE_INTS, precision)
    per_spring = _bytes(SPRING_FLOATS + (SPRING_RE_FLOATS if reynolds else 0),
                        SPRING_INTS + (SPRING_RE_INTS if reynolds else 0), precision)
    b = n_nodes * per_node + n_springs * per_spring
    wa = (n_nodes * _bytes(NODE_WRITE_FLOATS, 0, precision)
          + n_springs * _bytes(SPRING_WRITE_FLOATS, 0, precision))
    return {"bytes_per_step": b, "bytes_per_step_write_allocate": b + wa,
            "bytes_per_node": b / n_nodes, "bytes_node": per_node, "bytes_spring": per_spring}


def step_flops(n_nodes: int, n_springs: int, reynolds: bool) -> int:
    """Flops a step: each spring evaluated once, gathered at its two ends, plus the nodes."""
    per_spring = FLOPS_SPRING + (FLOPS_SPRING_RE if reynolds else 0) + 2 * FLOPS_GATHER_SLOT
    return n_nodes * FLOPS_NODE + n_springs * per_spring


def optional_import(name: str):
    """Import an optional peer (numba, moordyn); None when it is missing or listed in the
    BENCH_DISABLE environment variable (comma-separated; the tests use it)."""
    if name in os.environ.get("BENCH_DISABLE", "").split(","):
        return None
    try:
        return importlib.import_module(name)
    except Exception:  # noqa: BLE001 - any failure to import means "unavailable"
        return None


# ------------------------------------------------------------------------------------ models
def panel_model(side: int):
    """Square net panel of side × side nodes (the cage's default netting, mesh grouping), edges
    held, hung normal to x in deep water; C_n from Choo & Casarella as in the cage baseline."""
    from taichi_cage.build.primitives import net_panel
    from taichi_cage.scene.schema import Twine
    n = side - 1
    w = 0.5 * n
    return net_panel(w, w, n, n, Twine(), normal=(1.0, 0.0, 0.0),
                     centre=(0.0, 0.0, -(0.5 * w + 1.0)), fixed="edges", reynolds_cd=True)


def chain_model(n_nodes: int):
    """Hanging chain between two held ends (n_nodes - 1 equal segments), constant C_n."""
    from taichi_cage.build.primitives import chain
    c = CHAIN
    area = math.pi * c["diameter_m"] ** 2 / 4
    half = 0.5 * c["span_m"]
    return chain([-half, 0.0, -c["depth_m"]], [half, 0.0, -c["depth_m"]], n_nodes - 1,
                 c["length_m"], c["ea_N"], c["mass_kg_m"], area, drag_width_m=c["diameter_m"],
                 added_mass_coefficient=c["added_mass_coefficient"],
                 normal_cd=c["normal_cd"], tangential_cd=c["tangential_cd"], reynolds_cd=False)


def chain_dt(n_nodes: int) -> float:
    """Chain step: CHAIN_DT_FRACTION × sqrt(m/k), rounded down to a power of two."""
    c = CHAIN
    l0 = c["length_m"] / (n_nodes - 1)
    area = math.pi * c["diameter_m"] ** 2 / 4
    m = (c["mass_kg_m"] + c["added_mass_coefficient"] * RHO * area) * l0
    dt = CHAIN_DT_FRACTION * math.sqrt(m / (c["ea_N"] / l0))
    return 2.0 ** math.floor(math.log2(dt))


# ------------------------------------------------------------------------------------ timing
def _stats(times: list[float]) -> dict:
    return {"median_s": statistics.median(times), "min_s": min(times), "all_s": times}


def measure(run, repeats: int, target_s: float, warm: int = 2, max_steps: int = 1 << 16) -> dict:
    """Time ``run(k)`` (k steps, synchronised on return). The first call of ``warm`` steps
    includes compilation; its excess over the steady time is reported as compile time."""
    t0 = time.perf_counter()
    run(warm)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    run(warm)
    est = (time.perf_counter() - t0) / warm
    k = max(1, min(max_steps, int(target_s / max(est, 1e-9))))
    if k % warm:
        k += warm - k % warm
    if est > 0.5:
        repeats = min(repeats, 3)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(k)
        times.append((time.perf_counter() - t0) / k)
    st = _stats(times)
    st.update(steps_per_repeat=k, repeats=repeats,
              compile_s=max(0.0, first - warm * st["median_s"]), first_call_s=first)
    return st


def throughput(st: dict, n_nodes: int, n_springs: int, evals_per_spring: int = 1) -> dict:
    """Rates from a step-time record: node updates/s, springs/s (each spring's force applied
    once a step) and spring evaluations/s: the library's step, numpy, MoorDyn and numba's
    ``once`` layout evaluate each spring once (evaluations = springs applied), numba's
    ``slot``/``sid`` gathers from both ends (``evals_per_spring`` 2)."""
    out = {}
    for tag, key in (("median", "median_s"), ("best", "min_s")):
        t = st[key]
        out[f"node_updates_per_s_{tag}"] = n_nodes / t
        out[f"springs_per_s_{tag}"] = n_springs / t
        out[f"spring_evaluations_per_s_{tag}"] = evals_per_spring * n_springs / t
    out["spring_evaluations_per_spring"] = evals_per_spring
    return out


# ------------------------------------------------------------------------- numpy reference
class NumpyStep:
    """The library's step in vectorised numpy on the same arrays: forces per spring (tension
    along the bar, tension-only slack, cross-flow bar drag half to each end), scattered onto the
    nodes with ``np.bincount``; weight, buoyancy and sphere drag per node; symplectic Euler with
    added mass while submerged. Mirrors :meth:`CageSystem._spring_pass` and
    :meth:`CageSystem.node_force` term by term. ``dtype`` float32 runs the same arithmetic in
    f32 (for the f32 rows' ratio; ``np.bincount`` sums in f64 and is cast back)."""

    def __init__(self, model, current=(0.0, 0.0, 0.0), slack: float = 0.0,
                 dtype=np.float64):
        from taichi_cage.physics import system as tsys
        self.band = float(tsys.SURFACE_BAND_M)
        self.re_blend = float(getattr(tsys, "RE_BLEND", 0.0))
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

    from taichi_cage.physics import system as tsys
    band = float(tsys.SURFACE_BAND_M)
    b = float(getattr(tsys, "RE_BLEND", 0.0))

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
        CageSystem.node_force before its springs); returns the wetted fraction, f, f_hydro."""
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
        """CageSystem._se_node's symplectic-Euler update on the node's total force."""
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
        """CageSystem._spring_pass for spring s: tension vector on its first end into ft[s],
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
        """CageSystem._se_node on the spring pass's arrays: the gather in CSR order."""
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


# ----------------------------------------------------------------------- Taichi extra kernels
_KERNELS: dict = {}


def build_taichi_kernels():
    """Kernels for the profile and the arithmetic bound (compiled on first use), in the
    runtime's default float type (``float``; f64 or f32 as the worker's precision)."""
    if _KERNELS:
        return _KERNELS
    import taichi as ti

    from taichi_cage.physics.system import choo_casarella_cn, wetted

    @ti.kernel
    def k_empty():
        pass

    @ti.kernel
    def k_parallel(a: ti.template()):
        for i in a:
            a[i] += 1.0

    @ti.kernel
    def k_serial(a: ti.template()):
        ti.loop_config(serialize=True)
        for i in range(a.shape[0]):
            a[i] += 1.0

    @ti.kernel
    def k_integrate(x: ti.template(), v: ti.template(), xo: ti.template(), vo: ti.template(),
                    f: ti.template(), mass: ti.template(), added: ti.template(),
                    fixed: ti.template(), ke: ti.template(), dt: float):
        """The update half of se_step on precomputed forces (same loads and stores)."""
        for i in x:
            if fixed[i] != 0:
                xo[i] = x[i]
                vo[i] = ti.Vector([0.0, 0.0, 0.0])
            else:
                m = mass[i] + wetted(x[i].z) * added[i]
                vn = v[i] + dt * f[i] / m
                vo[i] = vn
                xo[i] = x[i] + dt * vn
                ke[i] = 0.5 * m * vn.norm_sqr()

    @ti.kernel
    def k_spring_pass(s: ti.template()):
        """The spring pass of a step alone (CageSystem._prepass: every spring evaluated once
        into spring_t / spring_h), at the state in x, v."""
        s._prepass(s.x, s.v, 1.0, 1)

    @ti.func
    def spring_eval(t, use_re: ti.template()):
        """One evaluation of _spring_pass's body on register data derived from the index (no
        loads): the scalar arithmetic a spring costs."""
        tf = ti.cast(t, float)
        xi = ti.Vector([1e-7 * tf, 0.2, -5.0])
        vi = ti.Vector([0.01, 2e-9 * tf, -0.01])
        xj = xi + ti.Vector([0.5 + 1e-9 * tf, 0.01, 0.02])
        vj = vi * (1.0 - 1e-9 * tf)
        u = ti.Vector([0.5, 0.0, 0.0])
        l0, ea, slack, width, cn0, ct, dtw, si, sj = (0.5, 1e3, 0.0, 0.01, 1.2, 0.1, 0.004,
                                                      1.0, 1.0)
        d = xj - xi
        length = d.norm()
        e = d / ti.max(length, 1e-12)
        strain = length / l0 - 1.0
        tension = ea * strain
        if strain < 0.0:
            tension *= slack
        f = tension * e
        fh = ti.Vector([0.0, 0.0, 0.0])
        wet_bar = wetted(0.5 * (xi.z + xj.z))
        if width > 0.0 and wet_bar > 0.0:
            um = u * (0.5 * (si + sj))
            vr = um - 0.5 * (vi + vj)
            vt = vr.dot(e) * e
            vn = vr - vt
            vn_mag = vn.norm()
            cn = cn0
            if ti.static(use_re):
                cn = choo_casarella_cn(vn_mag * dtw / NU)
            fh = (0.25 * wet_bar * RHO * width * length) * (
                cn * vn_mag * vn + ct * vt.norm() * vt)
        return f + fh

    @ti.kernel
    def k_spring_math(n_evals: ti.i32, use_re: ti.template(), out: ti.template()):
        """n_evals spring evaluations, one per iteration of the parallel loop as in the real
        kernel (a loop inside an iteration would let the compiler vectorise the sum); one
        store per evaluation into a 1024-element field keeps the result live."""
        for t in range(n_evals):
            r = spring_eval(t, use_re)
            out[t & 1023] = r.x + r.y + r.z

    @ti.kernel
    def k_launch4(a: ti.template(), b: ti.template(), c: ti.template(), d: ti.template()):
        for i in a:
            a[i] = b[i] + c[i] + d[i]

    _KERNELS.update(empty=k_empty, parallel=k_parallel, serial=k_serial, integrate=k_integrate,
                    spring_math=k_spring_math, launch4=k_launch4, spring_pass=k_spring_pass)
    return _KERNELS


# ------------------------------------------------------------------------------ worker helpers
def _make_system(model):
    from taichi_cage.physics.system import CageSystem
    return CageSystem(model, water_density=RHO, viscosity=NU, gravity=G,
                      slack_stiffness_fraction=0.0)


def _stable_dt(model) -> float:
    """CageSystem.stable_dt without a system (the same Gershgorin bound)."""
    k = model.axial_stiffness_N / model.rest_length_m
    stiff = np.zeros(model.n_nodes)
    np.add.at(stiff, model.springs[:, 0], k)
    np.add.at(stiff, model.springs[:, 1], k)
    m = model.mass_kg + model.added_mass_kg
    free = ~model.fixed & (stiff > 0)
    return float(np.min(np.sqrt(2 * m[free] / stiff[free])))


def _cases(cfg: dict):
    """(record, model, current, dt) for every benchmark structure, built one at a time."""
    for side in cfg["panel_sides"]:
        model = panel_model(side)
        dt = PANEL_DT_FRACTION * _stable_dt(model)
        yield ({"kind": "panel", "side": side, "n_nodes": model.n_nodes,
                "n_springs": model.n_springs, "dt_s": dt}, model, PANEL_CURRENT, dt)
    for nn in cfg["chain_nodes"]:
        model = chain_model(nn)
        dt = chain_dt(nn)
        yield ({"kind": "chain", "n_nodes": model.n_nodes, "n_springs": model.n_springs,
                "dt_s": dt}, model, (0.0, 0.0, 0.0), dt)


def _add_rates(rec: dict, n, s, evals=None):
    """Rates into every timing record under ``rec``; ``evals(key)``: spring evaluations per
    spring of the record named ``key`` (1 unless given)."""
    for key, val in rec.items():
        if isinstance(val, dict) and "median_s" in val:
            val.update(throughput(val, n, s, evals(key) if evals else 1))
        elif isinstance(val, dict):
            _add_rates(val, n, s, evals)


def _rel(a, b, scale=None):
    scale = float(np.max(np.abs(b))) if scale is None else float(scale)
    return float(np.max(np.abs(a - b)) / max(scale, 1e-300))


def perturbed_state(model, seed=0):
    """Positions jittered by 1 % of the mean spring length (held nodes stay put), random
    velocities of 0.3 m/s: every force branch is exercised, slack springs included."""
    rng = np.random.default_rng(seed)
    x0 = model.position_m + rng.normal(0.0, 0.01 * float(np.mean(model.rest_length_m)),
                                       model.position_m.shape)
    x0[model.fixed] = model.position_m[model.fixed]
    return x0, rng.normal(0.0, 0.3, x0.shape)


def consistency_taichi(model, current, dt) -> dict:
    """Forces and one step from the same perturbed state: Taichi (in the runtime's precision)
    vs the f64 numpy reference."""
    import taichi as ti
    x0, v0 = perturbed_state(model)
    s = _make_system(model)
    s.set_current(current)
    s.set_state(x0, v0)
    s.compute_forces(1.0, 1)
    ti.sync()
    f_ti = s.force.to_numpy()
    s.se_step(s.x, s.v, s.xa, s.va, dt, 1.0)
    ti.sync()
    x_ti, v_ti = s.xa.to_numpy(), s.va.to_numpy()
    ref = NumpyStep(model, current)
    f_np = ref.forces(x0, v0)
    x_np, v_np = ref.step(x0, v0, dt)
    return {"n_nodes": model.n_nodes, "dt_s": dt, "field_dtype": str(s.x.dtype),
            "force_rel": _rel(f_np, f_ti),
            "v_rel": _rel(v_np, v_ti), "x_step_rel": _rel(x_np, x_ti, np.max(np.abs(x_np - x0))),
            "x_rel": _rel(x_np, x_ti)}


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


def _consistency_models(cfg: dict):
    side = cfg["panel_sides"][min(1, len(cfg["panel_sides"]) - 1)]
    pm = panel_model(side)
    cm = chain_model(cfg["chain_nodes"][0])
    return {"panel": (pm, PANEL_CURRENT, PANEL_DT_FRACTION * _stable_dt(pm)),
            "chain": (cm, (0.0, 0.0, 0.0), chain_dt(cm.n_nodes))}


# ----------------------------------------------------------------------------- Taichi worker
def _taichi_se(s, dt, repeats, target_s, serial=True, solver_path=True) -> dict:
    """Library symplectic Euler on CageSystem s: one launch a step (ping-pong buffers), the
    solver's parallel path (se_step + 2 copy_from) and the serial batch (k steps, one launch).
    Each launch runs the spring pass, then the node gather and update."""
    import taichi as ti
    state = {"q": 0}

    def pingpong(k):
        for _ in range(k):
            if state["q"] % 2 == 0:
                s.se_step(s.x, s.v, s.xa, s.va, dt, 1.0)
            else:
                s.se_step(s.xa, s.va, s.x, s.v, dt, 1.0)
            state["q"] += 1
        ti.sync()

    def solver(k):
        for _ in range(k):
            s.se_step(s.x, s.v, s.xa, s.va, dt, 1.0)
            s.x.copy_from(s.xa)
            s.v.copy_from(s.va)
        ti.sync()

    def batch(k):
        s.se_steps_serial(k, dt, 0.0, 0.0)
        ti.sync()

    out = {"per_step_launch": measure(pingpong, repeats, target_s)}
    if solver_path:
        out["solver_parallel_path"] = measure(solver, repeats, target_s, warm=1)
    if serial:
        out["serial_batch"] = measure(batch, repeats, target_s, warm=1)
    return out


def _taichi_rk4(s, dt, repeats, target_s) -> dict:
    import taichi as ti

    def per_step(k):
        for _ in range(k):
            s.rk4_stage(s.x, s.v, s.xa, s.va, dt, 1.0, 0.5, 1.0, 1, 0)
            s.rk4_stage(s.xa, s.va, s.xb, s.vb, dt, 1.0, 0.5, 2.0, 0, 0)
            s.rk4_stage(s.xb, s.vb, s.xa, s.va, dt, 1.0, 1.0, 2.0, 0, 0)
            s.rk4_stage(s.xa, s.va, s.xb, s.vb, dt, 1.0, 0.0, 1.0, 0, 1)
        ti.sync()

    def batch(k):
        s.rk4_steps_serial(k, dt, 0.0, 0.0)
        ti.sync()

    return {"per_step_launch": measure(per_step, repeats, target_s, warm=1),
            "serial_batch": measure(batch, repeats, target_s, warm=1)}


def library_precision(precision: str) -> dict:
    """Whether the library follows ``runtime.init(precision=...)``: the dtype of a small
    CageSystem's fields (made in the runtime already initialised)."""
    s = _make_system(chain_model(4))
    dtype = str(s.x.dtype)
    del s
    if dtype == precision:
        return {"status": "ok", "field_dtype": dtype}
    return {"status": "unavailable", "field_dtype": dtype,
            "reason": f"{precision} unavailable: fields are {dtype}"}


def worker_taichi(spec: dict) -> dict:
    threads = int(spec["threads"])
    precision = spec.get("precision", "f64")
    cfg = spec["cfg"]
    from taichi_cage.physics import runtime
    t0 = time.perf_counter()
    runtime.init("cpu", threads=threads, precision=precision)
    import taichi as ti
    init_s = time.perf_counter() - t0
    reps, target = cfg["repeats"], cfg["target_s"]
    res = {"threads": threads, "precision": precision, "taichi_version": ti.__version__,
           "taichi_init_s": init_s}
    lib = library_precision(precision)
    res["library_precision"] = lib
    if lib["status"] != "ok":
        # the library kept another float type: timing it would label an f64 kernel f32
        res.update(status="unavailable", reason=lib["reason"])
        return res
    res["status"] = "ok"
    res["cases"] = []
    for rec, model, current, dt in _cases(cfg):
        t0 = time.perf_counter()
        s = _make_system(model)
        rec["system_upload_s"] = time.perf_counter() - t0
        s.set_current(current)
        rec["se"] = _taichi_se(s, dt, reps, target)
        if rec["kind"] == "chain" and rec["n_nodes"] == cfg["rk4_chain_nodes"]:
            s.set_state(model.position_m)
            rec["rk4"] = _taichi_rk4(s, dt, reps, target)
        del s
        _add_rates(rec, rec["n_nodes"], rec["n_springs"])
        res["cases"].append(rec)
    res["profile"] = profile(cfg["profile_side"], reps, target)
    res["arithmetic"] = arithmetic_rates(threads, cfg)
    if threads == 1:
        res["consistency"] = {k: consistency_taichi(*v)
                              for k, v in _consistency_models(cfg).items()}
    return res


def profile(side: int, repeats: int, target_s: float) -> dict:
    """Where a cage-size step's time goes: launches, the spring pass alone, forces (spring
    pass + gather) alone, update alone, the whole step by one launch a step and in the serial
    batch."""
    import taichi as ti
    k = build_taichi_kernels()
    model = panel_model(side)
    s = _make_system(model)
    s.set_current(PANEL_CURRENT)
    dt = PANEL_DT_FRACTION * s.stable_dt()
    small = ti.field(float, 64)

    def loop(fn):
        def run(q):
            for _ in range(q):
                fn()
            ti.sync()
        return run

    out = {"n_nodes": model.n_nodes, "n_springs": model.n_springs, "side": side}
    out["empty_kernel"] = measure(loop(k["empty"]), repeats, target_s)
    out["parallel_loop_64"] = measure(loop(lambda: k["parallel"](small)), repeats, target_s)
    out["serial_loop_64"] = measure(loop(lambda: k["serial"](small)), repeats, target_s)
    fields = [ti.field(float, 64) for _ in range(4)]
    out["parallel_loop_64_4_template_args"] = measure(loop(lambda: k["launch4"](*fields)),
                                                      repeats, target_s)
    tiny = _make_system(chain_model(4))
    out["se_step_4_nodes"] = _taichi_se(tiny, chain_dt(4), repeats, target_s, serial=False,
                                        solver_path=False)["per_step_launch"]
    out["spring_pass_only"] = measure(loop(lambda: k["spring_pass"](s)), repeats, target_s)
    out["forces_only"] = measure(loop(lambda: s.compute_forces(1.0, 1)), repeats, target_s)
    out["update_only"] = measure(loop(lambda: k["integrate"](
        s.x, s.v, s.xa, s.va, s.force, s.mass, s.added, s.fixed, s.ke_node, dt)),
        repeats, target_s)
    se = _taichi_se(s, dt, repeats, target_s)
    out["se_step_per_launch"] = se["per_step_launch"]
    out["se_solver_parallel_path"] = se["solver_parallel_path"]
    out["se_serial_batch"] = se["serial_batch"]
    _add_rates(out, model.n_nodes, model.n_springs)
    return out


def arithmetic_rates(threads: int, cfg: dict) -> dict:
    """Measured scalar flop rate on the spring's own op mix (sqrt, div, mul, add; Choo &
    Casarella's log/pow/sqrt with Re), in the runtime's float type: evaluations of the spring
    pass's body on register data, one per parallel-loop iteration. FLOPS_SPRING / (time per
    evaluation) is the rate."""
    import taichi as ti
    k = build_taichi_kernels()
    out = ti.field(float, 1024)
    n_evals = 4_000_000 if cfg["repeats"] > 2 else 200_000
    res = {"evaluations_per_call": n_evals}

    def spring_run(q, use_re):
        for _ in range(q):
            k["spring_math"](n_evals, use_re, out)
        ti.sync()

    for use_re in (False, True):
        st = measure(lambda q, u=use_re: spring_run(q, u), cfg["repeats"], cfg["target_s"],
                     warm=1, max_steps=64)
        flops = FLOPS_SPRING + (FLOPS_SPRING_RE if use_re else 0)
        res[f"spring_eval_{'re' if use_re else 'const'}"] = {
            **st, "seconds_per_evaluation_best": st["min_s"] / n_evals,
            "evaluations_per_s_median": n_evals / st["median_s"],
            "evaluations_per_s_best": n_evals / st["min_s"], "flops_per_evaluation": flops,
            "flop_rate_median": flops * n_evals / st["median_s"],
            "flop_rate_best": flops * n_evals / st["min_s"]}
    return res


# ------------------------------------------------------------------------------ numba worker
def worker_numba(spec: dict) -> dict:
    threads = int(spec["threads"])
    cfg = spec["cfg"]
    t0 = time.perf_counter()
    nb = build_numba()
    if nb is None:
        return {"status": "unavailable", "threads": threads}
    numba = nb["numba"]
    numba.set_num_threads(threads)
    reps, target = cfg["repeats"], cfg["target_s"]
    res = {"status": "ok", "threads": threads, "precision": "f64", "version": nb["version"],
           "layouts": {k: f"{v} evaluation(s) per spring"
                       for k, v in NUMBA_EVALS_PER_SPRING.items()},
           "import_s": time.perf_counter() - t0, "cases": []}
    for rec, model, current, dt in _cases(cfg):
        x0 = model.position_m.copy()
        v0 = np.zeros_like(x0)
        for layout in NUMBA_LAYOUTS:
            st = NumbaStep(nb, model, current, layout)
            st.set_state(x0, v0)
            rec[f"{layout}_per_step_call"] = measure(
                lambda k, st=st, dt=dt: st.run_steps(k, dt), reps, target)
            if layout in ("slot", "once"):
                st.set_state(x0, v0)
                rec[f"{layout}_fused"] = measure(lambda k, st=st, dt=dt: st.run_fused(k, dt),
                                                 reps, target)
        _add_rates(rec, rec["n_nodes"], rec["n_springs"],
                   lambda key: NUMBA_EVALS_PER_SPRING[key.split("_")[0]])
        res["cases"].append(rec)
    res["threading_layer"] = numba.threading_layer()
    if threads == 1:
        res["consistency"] = {k: consistency_numba(nb, *v)
                              for k, v in _consistency_models(cfg).items()}
    return res


# -------------------------------------------------------------------- numpy + MoorDyn worker
def worker_reference(spec: dict) -> dict:
    """The single-threaded references: the numpy step on every structure (f64, and f32 when
    f32 is among the precisions: ``numpy_f32``), MoorDyn (double precision) on the chains."""
    cfg = spec["cfg"]
    reps, target = cfg["repeats"], cfg["target_s"]
    precisions = spec.get("precisions", ["f64"])
    cases = []
    for rec, model, current, dt in _cases(cfg):
        for prec in precisions:
            dtype = np.float32 if prec == "f32" else np.float64
            ref = NumpyStep(model, current, dtype=dtype)
            st = {"x": model.position_m.astype(dtype),
                  "v": np.zeros_like(model.position_m, dtype=dtype)}

            def run(k, ref=ref, st=st, dt=dt):
                for _ in range(k):
                    st["x"], st["v"] = ref.step(st["x"], st["v"], dt)

            key = "numpy" if prec == "f64" else f"numpy_{prec}"
            rec[key] = measure(run, reps, target, warm=1)
            rec[key]["state_dtype"] = str(st["x"].dtype)
        _add_rates(rec, rec["n_nodes"], rec["n_springs"])
        cases.append(rec)
    res = {"numpy": {"threads": 1, "version": np.__version__, "scatter": "np.bincount",
                     "precisions": precisions, "cases": cases}}
    res["moordyn"] = (moordyn_runs(cfg) if not spec.get("no_moordyn")
                      else {"status": "skipped"})
    return res


MOORDYN_INPUT = """--------------------- MoorDyn Input File ------------------------------------
taichi_cage benchmark: hanging chain, both ends fixed
---------------------- LINE TYPES ----------------------------------------------------------
TypeName   Diam    Mass/m     EA     BA/-zeta    EI   Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)    (N-s/-)     (N-m^2)  (-)    (-)    (-)     (-)
rope  {d:.9g}  {mu:.9g}  {ea:.9g}  0.0  0.0  {cd:.9g}  {ca:.9g}  {cdax:.9g}  {ca:.9g}
---------------------- POINTS --------------------------------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)   (word/ID) (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1     Fixed   {xa:.9g}  0  {z:.9g}  0  0  0  0
2     Fixed   {xb:.9g}  0  {z:.9g}  0  0  0  0
---------------------- LINES ---------------------------------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (ID)     (ID)      (m)       (-)      (-)
1     rope       1        2        {L:.9g}   {nseg}       -
---------------------- OPTIONS -------------------------------------------------------------
0             writeLog
{dt:.17g}     dtM
{scheme}      tScheme
{g:.9g}       g
{rho:.9g}     rho
{depth:.9g}   WtrDpth
1             disableOutput
1             disableOutTime
---------------------- OUTPUTS -------------------------------------------------------------
------------------------- need this line ---------------------------------------------------
"""


def moordyn_runs(cfg: dict) -> dict:
    """MoorDyn-C on the benchmark chains: explicit Euler (one derivative a step, like symplectic
    Euler) at every chain size and RK4 at one; the same chain, time step and loads."""
    moordyn = optional_import("moordyn")
    if moordyn is None:
        return {"status": "unavailable"}
    c = CHAIN
    res = {"status": "ok", "threads": 1, "precision": "f64", "chain": [],
           "version": _dist_version("moordyn"),
           "notes": "MoorDyn-C is single-threaded; Init_NoIC (no initial-condition solve); no "
                    "internal damping, bending, seabed contact (water depth 10x the chain's), "
                    "waves or current; CdAx = C_t / pi (MoorDyn's tangential drag is on the "
                    "surface area pi d l, ours on d l); isotropic added mass (Ca = CaAx)."}
    sizes = list(cfg["chain_nodes"])
    with tempfile.TemporaryDirectory() as tmp:
        for scheme in ("Euler", "RK4"):
            for nn in sizes if scheme == "Euler" else [cfg["rk4_chain_nodes"]]:
                dt = chain_dt(nn)
                path = Path(tmp) / f"chain_{scheme}_{nn}.txt"
                path.write_text(MOORDYN_INPUT.format(
                    d=c["diameter_m"], mu=c["mass_kg_m"], ea=c["ea_N"], cd=c["normal_cd"],
                    ca=c["added_mass_coefficient"], cdax=c["tangential_cd"] / math.pi,
                    xa=-0.5 * c["span_m"], xb=0.5 * c["span_m"], z=-c["depth_m"],
                    L=c["length_m"], nseg=nn - 1, dt=dt, scheme=scheme, g=G, rho=RHO,
                    depth=10 * c["length_m"]))
                old = _mute_stdout()
                try:
                    t0 = time.perf_counter()
                    sysm = moordyn.Create(str(path))
                    moordyn.Init_NoIC(sysm, [], [])
                    setup_s = time.perf_counter() - t0
                    clock = {"t": 0.0}

                    def run(k, sysm=sysm, clock=clock, dt=dt):
                        moordyn.Step(sysm, [], [], clock["t"], k * dt)
                        clock["t"] += k * dt

                    st = measure(run, cfg["repeats"], cfg["target_s"], warm=2)
                    line = moordyn.GetLine(sysm, 1)
                    z_mid = float(moordyn.GetLineNodePos(line, (nn - 1) // 2)[2])
                    moordyn.Close(sysm)
                finally:
                    _restore_stdout(old)
                st.update(throughput(st, nn, nn - 1))
                res["chain"].append({"scheme": scheme, "n_nodes": nn, "n_segments": nn - 1,
                                     "dt_s": dt, "setup_s": setup_s, "mid_node_z_m": z_mid,
                                     "sim_time_s": clock["t"], **st})
    return res


def _mute_stdout():
    """MoorDyn-C prints its set-up on the C-level stdout: send it to /dev/null meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)
    return saved


def _restore_stdout(saved):
    sys.stdout.flush()
    os.dup2(saved, 1)
    os.close(saved)


def _dist_version(name: str) -> str:
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:  # noqa: BLE001
        return "unknown"


# ------------------------------------------------------------------------------- bandwidth
def stream(n_elems: int, repeats: int) -> dict:
    """STREAM-like copy and triad in numpy on arrays far larger than the caches, 1 and 2 threads
    (numpy releases the GIL in its loops; each thread takes a contiguous half). Bytes counted as
    STREAM does (no write-allocate): copy 16 B/element; the triad a = b + s c runs as two numpy
    passes (a = s c; a += b) that move 40 B/element."""
    from concurrent.futures import ThreadPoolExecutor
    a = np.ones(n_elems)
    b = np.full(n_elems, 2.0)
    c = np.full(n_elems, 0.5)
    out = {"array_bytes": a.nbytes, "elements": n_elems}
    for threads in (1, 2):
        pool = ThreadPoolExecutor(threads) if threads > 1 else None
        parts = [slice(q * n_elems // threads, (q + 1) * n_elems // threads)
                 for q in range(threads)]

        def par(fn, parts=parts, pool=pool):
            if pool is None:
                fn(parts[0])
            else:
                list(pool.map(fn, parts))

        def copy(sl):
            np.copyto(b[sl], a[sl])

        def triad(sl):
            np.multiply(c[sl], 3.0, out=a[sl])
            np.add(a[sl], b[sl], out=a[sl])

        rec = {}
        for name, fn, nbytes in (("copy", copy, 16), ("triad", triad, 40)):
            par(fn)
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                par(fn)
                times.append(time.perf_counter() - t0)
            st = _stats(times)
            st["bytes_per_element"] = nbytes
            st["bandwidth_B_s_median"] = nbytes * n_elems / st["median_s"]
            st["bandwidth_B_s_best"] = nbytes * n_elems / st["min_s"]
            rec[name] = st
        rec["bandwidth_B_s"] = max(rec["copy"]["bandwidth_B_s_best"],
                                   rec["triad"]["bandwidth_B_s_best"])
        out[f"threads_{threads}"] = rec
        if pool is not None:
            pool.shutdown()
    return out


# ---------------------------------------------------------------------------------- analysis
def _by_case(cases) -> dict:
    return {(c["kind"], c["n_nodes"]): c for c in cases}


def analyse(result: dict) -> dict:
    """One row per structure, thread count and precision: Taichi's best time (one launch a step
    or the serial batch), the memory and arithmetic bounds in that precision, and the ratios to
    numpy (same precision where timed), numba and MoorDyn (both f64)."""
    bw = result["stream"]
    numpy_cases = _by_case(result.get("numpy", {}).get("cases", []))
    md = result.get("moordyn", {})
    md_euler = {m["n_nodes"]: m for m in md.get("chain", []) if m["scheme"] == "Euler"}
    rows, unavailable = [], []
    for key, w in result["taichi"].items():
        if "error" in w:
            continue
        th = w["threads"]
        prec = w.get("precision", "f64")
        if w.get("status", "ok") != "ok":
            unavailable.append({"worker": key, "threads": th, "precision": prec,
                                "reason": w.get("reason", w.get("status"))})
            continue
        nbw = result.get("numba", {}).get(f"threads_{th}", {})
        nb_cases = _by_case(nbw.get("cases", [])) if nbw.get("status") == "ok" else {}
        bandwidth = bw[f"threads_{th}"]["bandwidth_B_s"]
        ar = w["arithmetic"]
        for rec in w["cases"]:
            reynolds = rec["kind"] == "panel"
            nn, ns = rec["n_nodes"], rec["n_springs"]
            by = step_bytes(nn, ns, reynolds, prec)
            flops = step_flops(nn, ns, reynolds)
            per = rec["se"]["per_step_launch"]
            ser = rec["se"]["serial_batch"]
            best_t = min(per["min_s"], ser["min_s"])
            best_median = min(per["median_s"], ser["median_s"])
            rate = ar["spring_eval_re" if reynolds else "spring_eval_const"]["flop_rate_best"]
            row = {"kind": rec["kind"], "n_nodes": nn, "n_springs": ns, "threads": th,
                   "precision": prec,
                   "taichi_per_step_s_median": per["median_s"], "taichi_per_step_s_min":
                   per["min_s"], "taichi_serial_s_median": ser["median_s"],
                   "taichi_serial_s_min": ser["min_s"], "taichi_best_s_min": best_t,
                   "taichi_best_s_median": best_median,
                   "taichi_best_mode": "per_step_launch" if per["min_s"] <= ser["min_s"]
                   else "serial_batch",
                   "ns_per_node_best": 1e9 * best_t / nn,
                   "node_updates_per_s_best": nn / best_t,
                   "node_updates_per_s_median": nn / best_median,
                   # the step evaluates each spring once: evaluations = springs applied
                   "spring_evaluations_per_s_best": ns / best_t,
                   "springs_per_s_best": ns / best_t,
                   **by, "flops_per_step": flops, "bandwidth_B_s": bandwidth,
                   "memory_bound_s": by["bytes_per_step"] / bandwidth,
                   "memory_bound_write_allocate_s":
                       by["bytes_per_step_write_allocate"] / bandwidth,
                   "arithmetic_bound_s": flops / rate}
            row["achieved_B_s"] = by["bytes_per_step"] / best_t
            row["fraction_of_bandwidth"] = row["achieved_B_s"] / bandwidth
            # the binding roofline: the lower of the two limits, i.e. the longer time bound
            row["roofline_s"] = max(row["memory_bound_s"], row["arithmetic_bound_s"])
            row["fraction_of_roofline"] = row["roofline_s"] / best_t
            row["binding_bound"] = ("memory" if row["memory_bound_s"] >= row["arithmetic_bound_s"]
                                    else "arithmetic")
            if (rec["kind"], nn) in nb_cases:
                nbr = nb_cases[(rec["kind"], nn)]
                variants = {k: v for k, v in nbr.items() if isinstance(v, dict) and "min_s" in v}
                best = min(variants, key=lambda k: variants[k]["min_s"])
                row["numba_best_variant"] = best
                row["numba_s_min"] = variants[best]["min_s"]
                calls = [v["min_s"] for k, v in variants.items() if k.endswith("_per_step_call")]
                row["numba_per_step_call_s_min"] = min(calls)
                if "once_per_step_call" in variants:
                    row["numba_once_s_min"] = min(
                        v["min_s"] for k, v in variants.items() if k.startswith("once_"))
                row["taichi_vs_numba"] = row["numba_s_min"] / best_t
            if (rec["kind"], nn) in numpy_cases:
                npc = numpy_cases[(rec["kind"], nn)]
                row["numpy_f64_s_min"] = npc["numpy"]["min_s"]
                same = npc.get("numpy" if prec == "f64" else f"numpy_{prec}")
                row["numpy_precision"] = prec if same else "f64"
                row["numpy_s_min"] = (same or npc["numpy"])["min_s"]
                row["taichi_vs_numpy"] = row["numpy_s_min"] / best_t
                if prec != "f64":
                    row["taichi_vs_numpy_f64"] = row["numpy_f64_s_min"] / best_t
            if rec["kind"] == "chain" and nn in md_euler:
                row["moordyn_s_min"] = md_euler[nn]["min_s"]
                row["taichi_vs_moordyn"] = row["moordyn_s_min"] / best_t
            rows.append(row)
    rk4 = []
    md_rk4 = {m["n_nodes"]: m for m in md.get("chain", []) if m["scheme"] == "RK4"}
    for w in result["taichi"].values():
        for rec in w.get("cases", []):
            if "rk4" not in rec:
                continue
            best = min(rec["rk4"]["per_step_launch"]["min_s"], rec["rk4"]["serial_batch"]["min_s"])
            item = {"n_nodes": rec["n_nodes"], "threads": w["threads"],
                    "precision": w.get("precision", "f64"),
                    "taichi_per_step_s_min": rec["rk4"]["per_step_launch"]["min_s"],
                    "taichi_serial_s_min": rec["rk4"]["serial_batch"]["min_s"],
                    "node_updates_per_s_best": rec["n_nodes"] / best}
            if rec["n_nodes"] in md_rk4:
                item["moordyn_s_min"] = md_rk4[rec["n_nodes"]]["min_s"]
                item["taichi_vs_moordyn"] = item["moordyn_s_min"] / best
            rk4.append(item)
    return {"rows": rows, "rk4_chain": rk4, "unavailable": unavailable,
            "ratio_convention": "x = other's best step time / Taichi's best "
            "(min over repeats; Taichi: the faster of one launch a step and the serial batch "
            "at that thread count and precision); > 1 means Taichi is faster. numpy in the "
            "row's precision where it was timed (numpy_precision), numba and MoorDyn f64 in "
            "every row (MoorDyn is double precision)",
            "spring_evaluations": "the library's step evaluates each spring once (spring pass, "
            "then a gather of the stored forces): spring evaluations/s = springs applied/s"}


# ---------------------------------------------------------------------------------- driver
def machine_info() -> dict:
    info = {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor(), "python": platform.python_version(),
            "cpu_count": os.cpu_count(), "numpy": np.__version__}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu_model"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        info["load_average_1_5_15"] = list(os.getloadavg())
    except OSError:
        pass
    return info


def _cpu_counters():
    """(busy, total) CPU seconds of the whole machine so far, from /proc/stat."""
    try:
        with open("/proc/stat") as fh:
            vals = [int(v) for v in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    hz = os.sysconf("SC_CLK_TCK")
    idle = vals[3] + vals[4]
    return (sum(vals) - idle) / hz, sum(vals) / hz


def _own_cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


class Contention:
    """CPU time other processes used while a block ran (``foreign_cores``: their average number
    of busy cores), from /proc/stat minus this process and its children."""

    def __enter__(self):
        self.c0, self.own0, self.t0 = _cpu_counters(), _own_cpu(), time.perf_counter()
        return self

    def __exit__(self, *exc):
        wall = time.perf_counter() - self.t0
        c1 = _cpu_counters()
        if self.c0 is None or c1 is None or wall <= 0:
            self.record = {"wall_s": wall}
            return False
        foreign = max(0.0, (c1[0] - self.c0[0]) - (_own_cpu() - self.own0))
        self.record = {"wall_s": wall, "foreign_cpu_s": foreign, "foreign_cores": foreign / wall}
        return False


def wait_quiet(max_wait_s: float, threshold_cores: float = 0.1) -> dict:
    """Wait (at most max_wait_s) until other processes use under threshold_cores for 0.5 s."""
    t0 = time.perf_counter()
    load = None
    while True:
        with Contention() as c:
            time.sleep(0.5)
        load = c.record.get("foreign_cores")
        waited = time.perf_counter() - t0
        if load is None or load < threshold_cores or waited >= max_wait_s:
            return {"waited_s": waited, "foreign_cores": load}


def run_worker(kind: str, spec: dict, timeout_s: float) -> dict:
    """Run ``bench.py --worker KIND`` in a fresh process; its JSON, or a record of the error."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result.json"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", kind,
               "--spec", json.dumps(spec), "--result", str(out)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                                  cwd=str(ROOT))
        except subprocess.TimeoutExpired:
            return {"error": f"worker {kind} timed out after {timeout_s:.0f} s",
                    "threads": spec.get("threads")}
        wall = time.perf_counter() - t0
        if proc.returncode != 0 or not out.exists():
            tail = (proc.stderr or proc.stdout)[-3000:]
            return {"error": f"worker {kind} failed (rc {proc.returncode}): {tail}",
                    "threads": spec.get("threads")}
        res = json.loads(out.read_text())
        res["worker_wall_s"] = wall
        return res


def merge_rounds(runs: list) -> dict:
    """Best of several rounds of one worker: every timing record (a dict with ``median_s``) is
    the round with the lowest median, with all rounds' medians and minima kept beside it."""
    ok = [r for r in runs if isinstance(r, dict) and "error" not in r and
          r.get("status", "ok") == "ok"]
    if not ok:
        return runs[0]
    merged = _merge(ok) if len(ok) > 1 else dict(ok[0])
    merged["rounds"] = len(ok)
    merged["rounds_failed"] = [r.get("error") for r in runs if r not in ok]
    return merged


def _merge(objs):
    first = objs[0]
    if isinstance(first, dict) and "median_s" in first:
        best = dict(min(objs, key=lambda o: o["median_s"]))
        best["round_medians_s"] = [o["median_s"] for o in objs]
        best["round_mins_s"] = [o["min_s"] for o in objs]
        return best
    if isinstance(first, dict):
        return {k: (_merge([o[k] for o in objs])
                    if all(isinstance(o, dict) and k in o for o in objs) else v)
                for k, v in first.items()}
    if isinstance(first, list) and all(isinstance(o, list) and len(o) == len(first)
                                       for o in objs):
        return [_merge([o[i] for o in objs]) for i in range(len(first))]
    return first


def write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON to a temporary file next to ``path``, then rename it into place."""
    write_text(path, json.dumps(data, indent=1, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def _rel_path(p: str) -> str:
    """``p`` relative to the repository when it lies inside it (symlinks not followed)."""
    rel = os.path.relpath(os.path.abspath(p), ROOT)
    return p if rel.startswith("..") else rel


def _fmt_t(t: float) -> str:
    if t < 1e-3:
        return f"{t * 1e6:.1f} µs"
    if t < 1.0:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


def summary_table(result: dict) -> str:
    """Markdown table of the headline figures (the README carries it), one block per
    precision."""
    an = result["analysis"]
    rows = an["rows"]
    precs = list(dict.fromkeys(r.get("precision", "f64") for r in rows))
    lines = []
    for prec in precs:
        if lines:
            lines.append("")
        lines += [f"{prec}:", "",
                  "| structure | nodes | thr | Taichi best step, median / min (mode) "
                  "| node upd/s | spring evals/s | of STREAM BW | of roofline (bound) "
                  "| vs numpy | vs numba | vs MoorDyn |",
                  "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
        for r in rows:
            if r.get("precision", "f64") != prec:
                continue

            def ratio(key, r=r):
                return f"{r[key]:.2f}×" if key in r else "–"
            mode = ("1 launch/step" if r["taichi_best_mode"] == "per_step_launch"
                    else "serial batch")
            np_ratio = ratio("taichi_vs_numpy")
            if "taichi_vs_numpy" in r and r.get("numpy_precision", "f64") != prec:
                np_ratio += " (numpy f64)"
            roof = (f"{100 * r['fraction_of_roofline']:.0f} % ({r['binding_bound'][:5]})"
                    if "fraction_of_roofline" in r else "–")
            lines.append(
                f"| {r['kind']} | {r['n_nodes']:,} | {r['threads']} | "
                f"{_fmt_t(r['taichi_best_s_median'])} / {_fmt_t(r['taichi_best_s_min'])} "
                f"({mode}) | {r['node_updates_per_s_best']:.3g} | "
                f"{r['spring_evaluations_per_s_best']:.3g} | "
                f"{100 * r['fraction_of_bandwidth']:.0f} % | {roof} | {np_ratio} | "
                f"{ratio('taichi_vs_numba')} | {ratio('taichi_vs_moordyn')} |")
    if rows:
        lines += ["", "Spring evals/s: each spring is evaluated once a step (spring pass, then "
                  "a gather of the stored forces), so this is springs applied per second. "
                  "numba and MoorDyn ratios are against their f64 runs in every block."]
    for u in an.get("unavailable", []):
        lines.append(f"{u['precision']}, {u['threads']} thread(s): {u['reason']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/bench_cpu.json")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (seconds; for the tests)")
    ap.add_argument("--threads", type=int, nargs="*", default=None,
                    help="thread counts (default: 1 and 2, or 1 on a one-core machine)")
    ap.add_argument("--precisions", nargs="*", choices=["f64", "f32"], default=None,
                    help="Taichi float types (default: f64 f32); numba and MoorDyn stay f64")
    ap.add_argument("--repeats", type=int, default=None, help="timed repeats per figure")
    ap.add_argument("--rounds", type=int, default=None,
                    help="run the Taichi and numba workers this many times, keep the best")
    ap.add_argument("--no-moordyn", action="store_true", help="leave MoorDyn out")
    ap.add_argument("--no-numba", action="store_true", help="leave numba out")
    ap.add_argument("--reanalyse", type=Path, metavar="JSON",
                    help="recompute the analysis of an existing result file (in place)")
    ap.add_argument("--worker", choices=["taichi", "numba", "reference"], help=argparse.SUPPRESS)
    ap.add_argument("--spec", help=argparse.SUPPRESS)
    ap.add_argument("--result", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.worker:
        spec = json.loads(args.spec)
        fn = {"taichi": worker_taichi, "numba": worker_numba,
              "reference": worker_reference}[args.worker]
        write_json_atomic(Path(args.result), fn(spec))
        return 0

    if args.reanalyse:
        result = json.loads(args.reanalyse.read_text())
        if result.get("schema") != SCHEMA:
            print(f"bench: warning: {args.reanalyse} is {result.get('schema')}, not {SCHEMA}: "
                  "its timings are of an older step than this bytes/flops model describes",
                  file=sys.stderr)
        result["analysis"] = analyse(result)
        write_json_atomic(args.reanalyse, result)
        print(summary_table(result))
        return 0

    cfg = dict(QUICK if args.quick else FULL)
    if args.repeats:
        cfg["repeats"] = args.repeats
    if args.rounds:
        cfg["rounds"] = args.rounds
    threads = args.threads or sorted({1, min(2, os.cpu_count() or 1)})
    precisions = list(dict.fromkeys(args.precisions or ["f64", "f32"]))
    t_start = time.perf_counter()
    timeout = 300 if args.quick else 900
    result = {"schema": SCHEMA, "quick": bool(args.quick), "created_unix": time.time(),
              "command": " ".join([_rel_path(sys.executable), *sys.argv]),
              "machine": machine_info(), "config": cfg, "threads": threads,
              "precisions": precisions,
              "precision_note": "each Taichi worker runs runtime.init(precision=...) and checks "
                                "CageSystem.x.dtype: where the library kept another float "
                                "type the worker records 'unavailable' instead of timing. "
                                "numba and MoorDyn are f64 (MoorDyn is double); numpy is "
                                "timed in f64 and, for the f32 rows, in f32.",
              "drag": "on in every implementation (same law); panel: current 0.5 m/s normal "
                      "to it, C_n from Choo & Casarella; chain: still water, constant C_n",
              "chain_parameters": CHAIN, "panel_current_m_s": PANEL_CURRENT,
              "environment": {"rho_kg_m3": RHO, "nu_m2_s": NU, "g_m_s2": G},
              "bytes_model": {"node": BYTES_NODE, "spring": BYTES_SPRING,
                              "spring_reynolds_extra": BYTES_SPRING_RE,
                              "node_write_allocate": BYTES_NODE_WRITE_ALLOCATE,
                              "spring_write_allocate": BYTES_SPRING_WRITE_ALLOCATE,
                              "unit": "f64 bytes; f32 halves the float words",
                              "words": {"node_floats": NODE_FLOATS, "node_ints": NODE_INTS,
                                        "spring_floats": SPRING_FLOATS,
                                        "spring_ints": SPRING_INTS,
                                        "spring_reynolds_floats": SPRING_RE_FLOATS,
                                        "spring_reynolds_ints": SPRING_RE_INTS}},
              "flops_model": {"spring": FLOPS_SPRING, "spring_reynolds_extra": FLOPS_SPRING_RE,
                              "gather_slot": FLOPS_GATHER_SLOT, "slots_per_spring": 2,
                              "node": FLOPS_NODE},
              "step": "CageSystem.se_step: _spring_pass (each spring evaluated once into "
                      "spring_t, spring_h), then per node a gather of adj_sign * spring_t + "
                      "spring_h over its CSR slots and the update, one launch"}
    print(f"bench: STREAM ({cfg['stream_elems']:,} doubles per array)", flush=True)
    result["stream_wait"] = wait_quiet(cfg["quiet_wait_s"])
    with Contention() as c:
        result["stream"] = stream(cfg["stream_elems"], max(3, cfg["repeats"]))
    result["stream"]["contention"] = c.record
    jobs = [("taichi", {"threads": th, "precision": prec, "cfg": cfg})
            for prec in precisions for th in threads]
    if not args.no_numba:
        jobs += [("numba", {"threads": th, "cfg": cfg}) for th in threads]
    ref_precisions = ["f64"] + [p for p in precisions if p != "f64"]
    ref_job = ("reference", {"cfg": cfg, "no_moordyn": args.no_moordyn,
                             "precisions": ref_precisions})
    runs: dict = {}
    waited = {"s": 0.0}

    def one(job, r):
        kind, spec = job
        pre = {"waited_s": 0.0}
        if cfg["jobs"] == 1 and waited["s"] < cfg["quiet_budget_s"]:
            pre = wait_quiet(min(cfg["quiet_wait_s"], cfg["quiet_budget_s"] - waited["s"]))
            waited["s"] += pre["waited_s"]
        label = (f"{kind}" + (f", {spec['threads']} thread(s)" if "threads" in spec else "")
                 + (f", {spec['precision']}" if "precision" in spec else ""))
        print(f"bench: round {r + 1}: {label}", flush=True)
        with Contention() as c:
            res = run_worker(kind, spec, timeout)
        res["contention"] = {**c.record, "before": pre}
        return res

    schedule = [(job, r) for r in range(cfg["rounds"]) for job in jobs] + [(ref_job, 0)]
    if cfg["jobs"] > 1:
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(cfg["jobs"]) as pool:
            outs = list(pool.map(lambda a: one(*a), schedule))
    else:
        outs = [one(*a) for a in schedule]
    for (job, _), res in zip(schedule, outs, strict=True):
        key = (job[0], job[1].get("threads"), job[1].get("precision"))
        runs.setdefault(key, []).append(res)
    result["taichi"], result["numba"] = {}, {}
    for prec in precisions:
        for th in threads:
            rs = runs[("taichi", th, prec)]
            merged = merge_rounds(rs)
            merged["contention_rounds"] = [r.get("contention") for r in rs]
            result["taichi"][f"{prec}_threads_{th}"] = merged
    for th in threads:
        if args.no_numba:
            result["numba"][f"threads_{th}"] = {"status": "skipped", "threads": th}
            continue
        rs = runs[("numba", th, None)]
        merged = merge_rounds(rs)
        merged["contention_rounds"] = [r.get("contention") for r in rs]
        result["numba"][f"threads_{th}"] = merged
    ref = runs[("reference", None, None)][0]
    if "error" in ref:
        result["numpy"] = result["moordyn"] = ref
    else:
        result["numpy"], result["moordyn"] = ref["numpy"], ref["moordyn"]
        result["numpy"]["contention"] = ref["contention"]
    result["consistency"] = {
        "taichi_vs_numpy": result["taichi"].get("f64_threads_1", {}).get("consistency"),
        "numba_vs_numpy": (result["numba"].get("threads_1", {}).get("consistency")
                           or "unavailable")}
    if "f32_threads_1" in result["taichi"]:
        w32 = result["taichi"]["f32_threads_1"]
        result["consistency"]["taichi_f32_vs_numpy_f64"] = (
            w32.get("consistency") or w32.get("reason") or w32.get("error"))
    result["precision_status"] = {
        k: (w.get("reason") or w.get("error") or w.get("status", "ok"))
        for k, w in result["taichi"].items()}
    result["analysis"] = analyse(result)
    result["wall_time_s"] = time.perf_counter() - t_start
    write_json_atomic(args.out, result)
    print(summary_table(result))
    errors = [w["error"] for part in ("taichi", "numba") for w in result[part].values()
              if "error" in w]
    errors += [e for part in ("taichi", "numba") for w in result[part].values()
               for e in w.get("rounds_failed", []) if e]
    if "error" in ref:
        errors.append(ref["error"])
    for e in errors:
        print("bench: ERROR", e, file=sys.stderr)
    print(f"bench: wrote {args.out} in {result['wall_time_s']:.0f} s", flush=True)
    return 1 if errors else 0


if __name__ == "__main__":
    raise SystemExit(main())
