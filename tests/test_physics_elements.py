"""Element-level physics checks of the Taichi kernels against closed-form results.

Each test builds a small structure with :mod:`taichi_cage.builders.primitives` (or rings by
hand), runs a kernel or a solver on it and compares with an analytic value at a stated
tolerance. Kernels compile per system (about 0.3 s a kernel), so each test builds as few
systems as it can and reuses them with ``set_state``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import NU, RHO, G, simulation

from taichi_cage.builders import build_structure
from taichi_cage.builders.model import ModelBuilder
from taichi_cage.builders.primitives import chain, net_panel, panel_basis, point_body
from taichi_cage.components import Component
from taichi_cage.physics.system import Simulation
from taichi_cage.scene import scene_from_dict
from taichi_cage.scene.schema import Twine
from taichi_cage.solvers import RK4, Monitor, RelaxationSolver, SymplecticEuler
from taichi_cage.solvers.explicit import SymplecticEulerIntegrator


def make_system(model, slack=0.0) -> Simulation:
    return simulation(model, slack)


def solve(solver, system, scene):
    result = solver(scene.solver).run(system, Monitor(system, scene, quiet=True))
    return result


def relax(system, make_scene, residual_tol_N, max_iterations, check_interval):
    """Steady solve without shielding; asserts it converged."""
    scene = make_scene(solver={"kind": "relaxation", "residual_tol_N": residual_tol_N,
                               "max_iterations": max_iterations,
                               "check_interval": check_interval},
                       hydrodynamics={"shielding": "none"})
    res = solve(RelaxationSolver, system, scene)
    assert res.converged, res.message
    return res


def transient_scene(make_scene, kind, dt, t_end):
    return make_scene(solver={"kind": kind, "dt_s": dt, "t_end_s": t_end, "ramp_s": 0.0,
                              "check_interval": 100_000, "shielding_interval": 10_000_000},
                      hydrodynamics={"shielding": "none"})


# ----------------------------------------------------------------------------- point bodies
@pytest.fixture(scope="module")
def body_in_air():
    """2 kg point body 8 m above the water, with a displaced volume (so buoyancy would show,
    10 N against a 19.6 N weight, if it acted above the surface) but no added mass."""
    model = point_body([0.0, 0.0, 8.0], mass_kg=2.0, volume_m3=1e-3, cda_m2=0.01,
                       added_mass_coefficient=0.0)
    return make_system(model)


def test_free_fall_rk4_exact(body_in_air, make_scene):
    """Above the surface only the weight acts: z = z0 - ½ g t², w = -g t. RK4 integrates a
    constant acceleration exactly, so only round-off remains."""
    s = body_in_air
    s.set_state(s.model.position_m)
    res = solve(RK4, s, transient_scene(make_scene, "rk4", 0.01, 1.2))
    t = res.sim_time_s
    assert res.steps == 120 and t == pytest.approx(1.2, rel=1e-12)
    drop = s.model.position_m[0, 2] - s.positions()[0, 2]
    assert abs(drop - 0.5 * G * t * t) / (0.5 * G * t * t) < 1e-9
    assert abs(s.velocities()[0, 2] + G * t) / (G * t) < 1e-9
    assert np.all(s.positions()[0, :2] == 0.0) and np.all(s.positions()[:, 2] > 0)


def test_free_fall_symplectic_euler_first_order(body_in_air, make_scene):
    """Symplectic Euler (v += a dt, then x += v dt) on a constant acceleration gives
    x_N = x0 - g dt² N (N + 1) / 2 = x0 - ½ g T² - ½ g T dt: the error is ½ g T dt, exactly
    first order in dt."""
    s = body_in_air
    errors = []
    dts = (0.02, 0.01, 0.005)
    for dt in dts:
        s.set_state(s.model.position_m)
        res = solve(SymplecticEuler, s, transient_scene(make_scene, "symplectic_euler", dt,
                                                          1.2))
        n, t = res.steps, res.sim_time_s
        drop = s.model.position_m[0, 2] - s.positions()[0, 2]
        assert drop == pytest.approx(G * dt * dt * n * (n + 1) / 2, rel=1e-12)
        errors.append(drop - 0.5 * G * t * t)
        assert errors[-1] == pytest.approx(0.5 * G * t * dt, rel=1e-9)
    ratios = [errors[i] / errors[i + 1] for i in range(len(dts) - 1)]
    assert ratios == pytest.approx([2.0, 2.0], rel=1e-9)


def test_no_added_mass_above_the_surface(make_scene):
    """Above the still-water surface a body gets its weight in air only (docs/physics.md §4.1,
    000 eq. 12); its added mass is "hydrodynamic added mass when submerged" (Model field
    docs), so a body with a displaced volume still falls at g in air."""
    model = point_body([0.0, 0.0, 8.0], mass_kg=1.0, volume_m3=1e-3,
                       added_mass_coefficient=0.5)
    s = make_system(model)
    dt = 0.01
    res = solve(SymplecticEuler, s, transient_scene(make_scene, "symplectic_euler", dt, 0.5))
    n = res.steps
    drop = model.position_m[0, 2] - s.positions()[0, 2]
    assert drop == pytest.approx(G * dt * dt * n * (n + 1) / 2, rel=1e-9)


def test_terminal_sinking_velocity(make_scene):
    """A steel sphere (Ø20 mm, C_d = 0.47) released from rest in still water:
    (m + m_a) dw/dt = (m - ρV) g - ½ ρ C_d A w², so w(t) = w_T tanh(t / τ) with
    w_T = sqrt(2 (m - ρV) g / (ρ C_d A)) and τ = (m + m_a) w_T / ((m - ρV) g),
    m_a = 0.5 ρ V (sphere). Checked early in the transient (inertia incl. added mass) and at
    the terminal speed (within 0.5 %)."""
    d, rho_s, cd = 0.02, 7850.0, 0.47
    vol = math.pi * d**3 / 6
    mass = rho_s * vol
    area = math.pi * d * d / 4
    model = point_body([0.0, 0.0, -1.0], mass, vol, cda_m2=cd * area)
    s = make_system(model)
    w_t = math.sqrt(2 * (mass - RHO * vol) * G / (RHO * cd * area))
    tau = (mass + 0.5 * RHO * vol) * w_t / ((mass - RHO * vol) * G)
    t1 = 0.25
    res = solve(RK4, s, transient_scene(make_scene, "rk4", 0.005, t1))
    w1 = -s.velocities()[0, 2]
    assert w1 == pytest.approx(w_t * math.tanh(res.sim_time_s / tau), rel=1e-6)
    solve(RK4, s, transient_scene(make_scene, "rk4", 0.01, 2.25))  # continues: t = 2.5 s
    w = -s.velocities()[0, 2]
    assert 2.5 / tau > 8  # tanh(8) = 1 - 2e-7: steady to far below the tolerance
    assert abs(w - w_t) / w_t < 5e-3
    assert abs(w - w_t) / w_t < 1e-6  # what it actually reaches
    assert np.all(s.positions()[:, 2] < 0)


# ---------------------------------------------------------------------- elastic catenary
def elastic_catenary(span, length, w, ea):
    """Symmetric elastic catenary (Irvine 1981, Cable Structures, eqs. 2.5-2.6) between two
    supports at one level: with the unstretched coordinate s from the lowest point,
    x(s) = H s / EA + (H/w) asinh(w s / H) and z(s) = w s² / (2 EA) + (H/w)(sqrt(1 + (w s/H)²)
    - 1). Solve x(L/2) = span/2 for H by bisection; return (H, mid-span sag, end tension)."""
    half = length / 2

    def x_end(h):
        return h * half / ea + (h / w) * math.asinh(w * half / h)

    lo, hi = 1e-9 * w * length, 1e3 * w * length + ea
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if x_end(mid) < span / 2 else (lo, mid)
    h = 0.5 * (lo + hi)
    sag = w * half * half / (2 * ea) + (h / w) * (math.sqrt(1 + (w * half / h) ** 2) - 1)
    return h, sag, math.hypot(h, w * half)


def discrete_chain(span, length, n, w, ea):
    """Exact equilibrium of the lumped model itself: n equal springs (unstretched L/n), each
    interior node carrying w L/n, segment k carrying the vertical force V_k = w (L/n)
    ((n - 1)/2 - (k - 1)). Bisection on H; returns (H, mid-span sag, support reaction), the
    reaction including the half segment lumped on the fixed end node."""
    l0 = length / n
    wn = w * l0
    vk = wn * ((n - 1) / 2 - np.arange(n))

    def geometry(h):
        t = np.hypot(h, vk)
        stretched = l0 * (1 + t / ea)
        return (stretched * h / t).sum(), (stretched * vk / t)[: n // 2].sum()

    lo, hi = 1e-9 * w * length, 1e3 * w * length + ea
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if geometry(mid)[0] < span else (lo, mid)
    h = 0.5 * (lo + hi)
    return h, geometry(h)[1], math.hypot(h, vk[0] + wn / 2)


def test_elastic_catenary(make_scene):
    """A 12 m line (2 kg/m, 0.25 l/m displaced: w = 17.1 N/m in water, EA = 13 kN, so about
    1 % strain) hanging between supports 10 m apart at 3 m depth, 60 segments, relaxed by the
    steady solver: mid-span sag and end tension within 1 % of the elastic catenary. The
    lumped model's own exact solution shows the discretisation error is far below that."""
    span, length, ea, mu, area = 10.0, 12.0, 1.3e4, 2.0, 2.5e-4
    w = (mu - RHO * area) * G
    n = 60
    h_c, sag_c, t_c = elastic_catenary(span, length, w, ea)
    # discretisation error of the lumped model (40-80 segments) vs the continuous catenary
    for n_d in (40, 60, 80):
        h_d, sag_d, t_d = discrete_chain(span, length, n_d, w, ea)
        assert abs(sag_d - sag_c) / sag_c < 1e-3
        assert abs(t_d - t_c) / t_c < 1e-3
    h_d, sag_d, t_d = discrete_chain(span, length, n, w, ea)
    # elasticity matters at this strain: the inextensible catenary is off by more than 1 %
    sag_inext = elastic_catenary(span, length, w, 1e30)[1]
    assert abs(sag_inext - sag_c) / sag_c > 0.02

    model = chain([-span / 2, 0.0, -3.0], [span / 2, 0.0, -3.0], n, length, ea, mu, area)
    s = make_system(model)
    relax(s, make_scene, 1e-8, 200_000, 200)
    x = s.positions()
    sag = -3.0 - x[model.node_sets["chain.middle"][0], 2]
    s.evaluate_forces(1.0, 0)
    reaction = np.linalg.norm(s.force.to_numpy()[model.node_sets["chain.ends"]], axis=1)
    assert abs(sag - sag_c) / sag_c < 1e-2
    assert np.all(np.abs(reaction - t_c) / t_c < 1e-2)
    # and the relaxed shape is the lumped model's exact equilibrium
    assert sag == pytest.approx(sag_d, rel=1e-6)
    assert reaction == pytest.approx([t_d, t_d], rel=1e-6)
    assert np.abs(x[:, 1]).max() == 0.0  # stays in its vertical plane
    assert np.all(x[:, 2] < 0)


# ------------------------------------------------------------------------ net panel drag
TWINE = Twine()  # 002 cage net: d = 4 mm, l = 35.35 mm
CN, CT, U = 1.2, 0.1, 0.5


@pytest.fixture(scope="module")
def panel():
    """3 m × 2 m fixed panel, 6 × 4 virtual meshes of 0.5 m, normal to +x, at 5 m depth."""
    model = net_panel(3.0, 2.0, 6, 4, TWINE, normal=(1.0, 0.0, 0.0), centre=(0.0, 0.0, -5.0),
                      fixed=True, normal_cd=CN, tangential_cd=CT, reynolds_cd=False)
    s = make_system(model)
    s.set_current([U, 0.0, 0.0])
    return s


def bar_area(model, x, springs):
    length = np.linalg.norm(x[model.springs[springs, 1]] - x[model.springs[springs, 0]], axis=1)
    return float((model.drag_width_m[springs] * length).sum())


def total_hydro(s) -> np.ndarray:
    s.evaluate_forces(1.0, 0)
    return s.hydro.to_numpy().sum(axis=0)


def rotation(yaw_deg, pitch_deg) -> np.ndarray:
    y, p = math.radians(yaw_deg), math.radians(pitch_deg)
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    ry = np.array([[math.cos(p), 0, -math.sin(p)], [0, 1, 0], [math.sin(p), 0, math.cos(p)]])
    return rz @ ry


def test_panel_projected_twine_area(panel):
    """Mesh grouping keeps the real net's projected twine area: Σ drag_width × length =
    2 (d/l) W H, d/l W H in each bar direction (half bands on the boundary rows and
    columns); the knot overlap (d/l)² W H is what separates it from the solidity Sn."""
    m = panel.model
    area = 3.0 * 2.0
    r = TWINE.diameter_m / TWINE.mesh_bar_m
    x = m.position_m
    a_u, a_v = bar_area(m, x, m.info["springs_u"]), bar_area(m, x, m.info["springs_v"])
    assert a_u == pytest.approx(r * area, rel=1e-13)
    assert a_v == pytest.approx(r * area, rel=1e-13)
    assert a_u + a_v == pytest.approx(m.info["projected_twine_area_m2"], rel=1e-13)
    assert (a_u + a_v) - TWINE.solidity * area == pytest.approx(r * r * area, rel=1e-12)
    # mass of twine as in the real net: two bars of length l per l² of netting
    twine_mass = 2 * TWINE.density_kg_m3 * math.pi * TWINE.diameter_m**2 / 4 * area / \
        TWINE.mesh_bar_m
    assert m.total_mass_kg() == pytest.approx(twine_mass, rel=1e-13)


def test_panel_drag_normal_flow(panel):
    """Flow normal to the panel: every bar is cross-flow, F = ½ ρ C_n (Σ w L) U² along the
    flow, no lift, to round-off."""
    s = panel
    s.set_state(s.model.position_m)
    f = total_hydro(s)
    a_tw = s.model.info["projected_twine_area_m2"]
    expected = 0.5 * RHO * CN * a_tw * U * U
    assert f[0] == pytest.approx(expected, rel=1e-13)
    assert abs(f[1]) < 1e-13 * expected and abs(f[2]) < 1e-13 * expected


def test_panel_drag_yawed(panel):
    """Panel turned by θ = 30° about the vertical (normal n = (cos θ, sin θ, 0), in-plane
    horizontal u = (-sin θ, cos θ, 0)). Cross-flow principle on square-hung bars, A_b = (d/l)
    W H per direction: vertical bars see the whole flow normal to them, F = ½ ρ C_n A_b U² x̂;
    horizontal bars see V_n = U cos θ n, V_t = -U sin θ u. Normal and tangential parts:
    F·n = ½ ρ U² A_b C_n (cos θ + cos² θ), F·u = -½ ρ U² A_b (C_n sin θ + C_t sin² θ)."""
    s = panel
    m = s.model
    theta = math.radians(30.0)
    c0 = np.array([0.0, 0.0, -5.0])
    rot = rotation(30.0, 0.0)
    x = (m.position_m - c0) @ rot.T + c0
    s.set_state(x)
    f = total_hydro(s)
    n = np.array([math.cos(theta), math.sin(theta), 0.0])
    u = np.array([-math.sin(theta), math.cos(theta), 0.0])
    a_b = m.info["projected_twine_area_m2"] / 2
    q = 0.5 * RHO * U * U * a_b
    f_n = q * CN * (math.cos(theta) + math.cos(theta) ** 2)
    f_u = -q * (CN * math.sin(theta) + CT * math.sin(theta) ** 2)
    scale = q * CN
    assert abs(f @ n - f_n) < 1e-13 * scale
    assert abs(f @ u - f_u) < 1e-13 * scale
    assert abs(f[2]) < 1e-13 * scale
    # in flow axes: drag and lift
    assert f[0] == pytest.approx(f_n * math.cos(theta) - f_u * math.sin(theta), rel=1e-13)


def test_panel_drag_compound_tilt(panel):
    """Panel yawed 30° and pitched 20°: both bar families are oblique. For a family of
    direction e with projected area A_b, cos α = x̂·e: F = ½ ρ A_b U² (C_n sin α (x̂ - cos α e)
    + C_t |cos α| cos α e)."""
    s = panel
    m = s.model
    c0 = np.array([0.0, 0.0, -5.0])
    rot = rotation(30.0, 20.0)
    s.set_state((m.position_m - c0) @ rot.T + c0)
    f = total_hydro(s)
    u0, v0, _ = panel_basis((1.0, 0.0, 0.0))
    a_b = m.info["projected_twine_area_m2"] / 2
    xh = np.array([1.0, 0.0, 0.0])
    expected = np.zeros(3)
    for e in (rot @ u0, rot @ v0):
        ca = float(xh @ e)
        sa = math.sqrt(1 - ca * ca)
        expected += 0.5 * RHO * a_b * U * U * (CN * sa * (xh - ca * e) + CT * abs(ca) * ca * e)
    assert np.abs(f - expected).max() < 1e-13 * 0.5 * RHO * a_b * U * U * CN


# ---------------------------------------------------------------- Choo & Casarella C_n
def choo_casarella(re):
    """001 eq. 15 / docs/physics.md §5.3 in numpy (Re clipped to [1e-3, 2.33e5] like the
    kernel)."""
    re = np.clip(np.asarray(re, float), 1e-3, None)
    s = -0.07721565 + np.log(8.0 / re)
    low = 8 * np.pi / (re * s) * (1 - 0.87 / s**2)
    mid = 1.45 + 8.55 * re**-0.90
    high = 1.1 + 4.0 / np.sqrt(np.minimum(re, 2.33e5))
    return np.where(re <= 1, low, np.where(re <= 30, mid, high))


def test_choo_casarella_cn():
    """One Ø4 mm bar across the flow, Re-dependent C_n: the kernel's F / (½ ρ d L U²) equals
    the published law (001 eq. 15) to 1e-12 away from its breakpoints, is continuous across
    Re = 1 and Re = 30 (where the published fit jumps by 1.7 % and 1.1 %; the kernel blends the
    branches within ±10 %, staying within those jumps of either branch), and is flat above
    2.33e5."""
    from taichi_cage.physics.forces.drag import RE_BLEND

    d, length = 0.004, 1.0
    model = chain([0.0, -0.5, -5.0], [0.0, 0.5, -5.0], 1, length, 1e3, 0.0, 0.0,
                  drag_width_m=d, twine_diameter_m=d, reynolds_cd=True, normal_cd=9.9,
                  tangential_cd=0.1)
    s = make_system(model)

    def kernel_cn(res):
        out = []
        for re in res:
            speed = re * NU / d
            s.set_current([speed, 0.0, 0.0])
            f = total_hydro(s)
            q = 0.5 * RHO * d * length * speed * speed
            assert abs(f[1]) < 1e-14 * q and abs(f[2]) < 1e-14 * q
            out.append(f[0] / q)
        return np.array(out)

    away = np.array([1e-4, 2e-3, 0.05, 0.5, 0.85, 1.2, 5.0, 25.0, 35.0, 1e3, 1e5, 2.33e5, 1e6])
    cn = kernel_cn(away)
    np.testing.assert_allclose(cn, choo_casarella(away), rtol=1e-12)
    assert cn[-1] == pytest.approx(cn[-2], rel=1e-12)
    eps = 1e-9
    for b, jump in ((1.0, 0.017), (30.0, 0.011)):
        # the published fit jumps here ...
        published = choo_casarella(np.array([b * (1 - eps), b * (1 + eps)]))
        assert abs(published[1] / published[0] - 1) == pytest.approx(jump, abs=0.002)
        # ... the kernel does not, and stays between the branches inside the band
        inside = kernel_cn(np.array([b * (1 - eps), b * (1 + eps)]))
        assert abs(inside[1] / inside[0] - 1) < 1e-6
        band = np.linspace(b * (1 - RE_BLEND), b * (1 + RE_BLEND), 9)
        k = kernel_cn(band)
        ref = choo_casarella(band)
        assert np.all(np.abs(k / ref - 1) < jump + 0.002)


# ------------------------------------------------------------------------------- volume
K_SLICES, M_RINGS = 12, 5


def ring_model(rings: np.ndarray, apex=None) -> ModelBuilder:
    """Fixed nodes on rings (M, K, 3) (top first, angles increasing), optionally closing at an
    apex node, with a trivial ring of springs on the top ring."""
    m, k = rings.shape[:2]
    b = ModelBuilder(RHO, 1.0)
    idx = b.add_nodes(rings.reshape(-1, 3), Component.CAGE_NET, fixed=True).reshape(m, k)
    b.add_springs(idx[0], np.roll(idx[0], -1), component=Component.CAGE_NET,
                  axial_stiffness_N=1.0, tension_only=False)
    if apex is not None:
        a = b.add_nodes([apex], Component.CAGE_NET, fixed=True)[0]
        idx = np.vstack([idx, np.full((1, k), a)])
    b.volume_rings = idx.astype(np.int64)
    return b.finish()


def polygon_area(radius, k=K_SLICES):
    return 0.5 * k * radius * radius * math.sin(2 * math.pi / k)


def rings_of(radius, z, shift=None, k=K_SLICES):
    """Regular k-gons of the given radii at heights z, centres shifted by shift (M, 2)."""
    th = 2 * math.pi * np.arange(k) / k
    radius = np.broadcast_to(np.asarray(radius, float), np.shape(z))
    out = np.stack([radius[:, None] * np.cos(th), radius[:, None] * np.sin(th),
                    np.repeat(np.asarray(z, float)[:, None], k, axis=1)], axis=-1)
    if shift is not None:
        out[..., :2] += np.asarray(shift)[:, None, :]
    return out


def test_volume_kernel_analytic_shapes():
    """Tetrahedral volume (002 §2.3) of polyhedra with planar faces is exact: a 12-gon prism
    (K/2) R² sin(2π/K) H, a frustum H/3 (A1 + A2 + sqrt(A1 A2)), a prism sheared by
    z tan 25° (Cavalieri: A H) and moved off the axis, a cone A H / 3; each to 1e-10."""
    z = -np.linspace(0.0, 3.0, M_RINGS)
    s = make_system(ring_model(rings_of(2.0, z)))
    assert s.volume_m3() == pytest.approx(polygon_area(2.0) * 3.0, rel=1e-10)
    # frustum, top radius 3, bottom 1.5, 4 m deep; sides stay planar with intermediate rings
    zf = -np.linspace(0.0, 4.0, M_RINGS)
    rf = 3.0 + (1.5 - 3.0) * (-zf / 4.0)
    s.set_state(rings_of(rf, zf).reshape(-1, 3))
    a1, a2 = polygon_area(3.0), polygon_area(1.5)
    assert s.volume_m3() == pytest.approx(4.0 / 3 * (a1 + a2 + math.sqrt(a1 * a2)), rel=1e-10)
    # sheared cylinder, and off the axis: rings shifted sideways by z tan φ (plus a constant)
    shift = np.stack([-z * math.tan(math.radians(25.0)) + 7.0, np.full_like(z, -3.0)], axis=1)
    s.set_state(rings_of(2.0, z, shift).reshape(-1, 3))
    assert s.volume_m3() == pytest.approx(polygon_area(2.0) * 3.0, rel=1e-10)
    # cone: rings shrinking linearly to an apex node 5 m below the top
    zc = -np.linspace(0.0, 5.0, M_RINGS)[:-1]
    cone = make_system(ring_model(rings_of(2.5 * (1 + zc / 5.0), zc), apex=[0.0, 0.0, -5.0]))
    assert cone.volume_m3() == pytest.approx(polygon_area(2.5) * 5.0 / 3, rel=1e-10)


def test_default_cage_initial_volume(make_scene):
    """The 25 m × 15 m cage of 002 Table 1 (72 columns): its initial net is a 72-gon prism,
    (72/2) R² sin(2π/72) H exactly, within 0.2 % of 002's π R² H = 7363.1 m³."""
    scene = scene_from_dict({})
    model = build_structure(scene)
    s = make_system(model)
    v = s.volume_m3()
    na = scene.cage.meshes_around
    assert v == pytest.approx(polygon_area(12.5, na) * 15.0, rel=1e-10)
    assert abs(v - 7363.1) / 7363.1 < 2e-3


# ------------------------------------------------------------------- Newton's third law
def internal_force_sum(s, x, v, current):
    """Σ over nodes of (force - fluid load - weight/buoyancy): the springs' net force."""
    m = s.model
    s.set_state(x, v)
    s.set_current(current)
    s.evaluate_forces(1.0, 1)
    f = s.force.to_numpy() - s.hydro.to_numpy()
    from taichi_cage.physics.forces.wetting import SURFACE_BAND_M

    wet = np.clip(1.0 - x[:, 2] / SURFACE_BAND_M, 0.0, 1.0)  # buoyancy fades above the surface
    f[:, 2] -= -m.mass_kg * G + wet * RHO * m.volume_m3 * G
    return f.sum(axis=0), np.abs(f).sum()


@pytest.mark.parametrize("kind", ["net", "chain"])
def test_spring_forces_balance(kind):
    """Newton's third law: on a randomly deformed net (bars stretched and slack) or chain,
    moving through a current, with some nodes above the surface, the spring forces sum to
    zero to round-off."""
    rng = np.random.default_rng(7)
    if kind == "net":
        twine = Twine(knot_diameter_m=0.006)
        model = net_panel(3.0, 2.0, 6, 4, twine, normal=(0.6, 0.8, 0.0), centre=(0, 0, -0.5),
                          fixed=False, reynolds_cd=True)
        jitter = 0.15
    else:
        model = chain([0.0, 0.0, -2.0], [8.0, 1.0, 1.0], 30, 12.0, 5e4, 1.5, 2e-4,
                      drag_width_m=0.02)
        jitter = 0.2
    s = make_system(model, slack=1e-4)
    x = model.position_m + rng.normal(0.0, jitter, model.position_m.shape)
    v = rng.normal(0.0, 0.3, x.shape)
    total, scale = internal_force_sum(s, x, v, [0.4, -0.2, 0.05])
    strain = np.linalg.norm(x[model.springs[:, 1]] - x[model.springs[:, 0]], axis=1) \
        / model.rest_length_m - 1
    assert np.any(strain > 0.01) and np.any(strain < -0.01)  # both regimes exercised
    assert np.any(x[:, 2] > 0) and np.any(x[:, 2] < 0)
    assert scale > 1.0
    assert np.abs(total).max() < 1e-13 * scale


def test_mooring_line_with_seabed_touchdown_matches_the_catenary(make_scene):
    """A chain (20 kg/m steel, w = 170.6 N/m in water, EA = 50 MN, Ø 50 mm) from an anchor on
    a seabed at 20 m depth to a fairlead 70 m away at 2 m depth, 80 m long, 160 segments,
    relaxed on MoorDyn's seabed (k = 3e6 Pa/m): fairlead tension, horizontal tension and the
    touchdown point within 1 % of the elastic catenary with a frictionless seabed. Touchdown
    is read from the seabed's total reaction (the grounded weight), not from a node."""
    from taichi_cage.physics.catenary import line_with_touchdown

    depth, span, fair_z, length, mu, ea, dia, n = 20.0, 70.0, -2.0, 80.0, 20.0, 5e7, 0.05, 160
    area = mu / 7850.0
    w = (mu - RHO * area) * G
    ref = line_with_touchdown(length, w, ea, span, depth + fair_z)
    assert 0.2 * length < ref.touchdown_x_m < 0.9 * span  # a real touchdown case
    model = chain([0.0, 0.0, -depth], [span, 0.0, fair_z], n, length, ea, mu, area,
                  drag_width_m=dia)
    seabed = {"depth_m": depth, "stiffness_Pa_m": 3e6, "damping_Pa_s_m": 3e5}
    s = simulation(model, seabed=seabed)
    x0 = model.position_m.copy()
    x0[:, 2] = np.maximum(x0[:, 2], -depth)  # start on the seabed, not below it
    s.set_state(x0)
    relax(s, make_scene, 1e-6, 400_000, 500)
    x = s.positions()
    # tension in the segment at the fairlead, and its horizontal part
    d = x[-1] - x[-2]
    t_top = ea * (np.linalg.norm(d) / (length / n) - 1)
    h = t_top * abs(d[0]) / np.linalg.norm(d)
    assert abs(t_top - ref.fairlead_tension_N) / ref.fairlead_tension_N < 0.01
    assert abs(h - ref.horizontal_N) / ref.horizontal_N < 0.01
    # grounded length: the seabed carries its weight (the anchor node its own half segment)
    pen = np.maximum(-depth - x[1:-1, 2], 0.0)
    seabed_area = dia * length / n  # interior nodes: half of two segments each
    reaction = float((3e6 * pen * seabed_area).sum())
    grounded = reaction / w + 0.5 * length / n
    touchdown = grounded * (1 + h / ea)
    assert abs(touchdown - ref.touchdown_x_m) / ref.touchdown_x_m < 0.01
    assert -depth - x[:, 2].min() < 2 * w / (3e6 * dia)  # sinks into it by ~ w / (k d) only


def test_seabed_damping_sets_in_over_its_onset_depth():
    """A line landing flat on the seabed at 0.3 m/s (docs/physics.md §10.1): the seabed's
    damping is c s(δ) v A with s = min(1, δ/δ_on), so the contact force starts from zero at
    touchdown (1 µm in: 1e-3 of MoorDyn's c v A, which switched on whole) and is MoorDyn's at
    and beyond δ_on; the spring part k δ A is untouched."""
    depth, n, length, dia, c, onset, speed = 20.0, 4, 8.0, 0.05, 3e5, 1e-3, 0.3
    model = chain([0.0, 0.0, -depth], [length, 0.0, -depth], n, length, 1e7, 20.0,
                  20.0 / 7850.0, drag_width_m=dia, normal_cd=0.0, tangential_cd=0.0)
    s = simulation(model, seabed={"depth_m": depth, "stiffness_Pa_m": 3e6,
                                  "damping_Pa_s_m": c, "damping_onset_m": onset})
    area = dia * length / n  # an interior node's contact area
    inner = slice(1, n)
    for pen, share in ((1e-6, 1e-3), (0.5 * onset, 0.5), (onset, 1.0), (3 * onset, 1.0)):
        x = model.position_m.copy()
        x[:, 2] = -depth - pen
        v = np.zeros_like(x)
        v[inner, 2] = -speed
        still, _, _ = s.forces_at(x, np.zeros_like(x), use_vel=1)
        moving, _, _ = s.forces_at(x, v, use_vel=1)
        damping = (moving - still)[inner, 2]
        # the difference of two forces of ~1e3 N: round-off ~1e-13 N, tolerance 1e-6
        np.testing.assert_allclose(damping, share * c * speed * area, rtol=1e-6)


def test_floating_tube_rests_at_its_hydrostatic_draft(make_scene):
    """A free HDPE ring (Ø 315 mm, 28.6 mm wall, 950 kg/m³: 24.7 kg/m against 79.9 kg/m of
    displaced water), 24 nodes on a 10 m circle, released with its centre line on the still
    surface: the steady solver brings it to the height where the submerged circular segment
    carries its weight (001 eqs. 19-26), draft within 1 % of the analytic one."""
    import math as m

    from taichi_cage.builders.model import ModelBuilder
    from taichi_cage.components import Component

    d, wall, rho_pipe, radius, n = 0.315, 0.0286, 950.0, 5.0, 24
    a_wall = m.pi / 4 * (d**2 - (d - 2 * wall) ** 2)
    mu, vol = rho_pipe * a_wall, m.pi * d**2 / 4
    b = ModelBuilder(RHO, 1.0)
    th = 2 * m.pi * np.arange(n) / n
    ring = b.add_nodes(np.stack([radius * np.cos(th), radius * np.sin(th), np.zeros(n)], -1),
                       Component.UPPER_RIM)
    b.add_springs(ring, np.roll(ring, -1), component=Component.UPPER_RIM,
                  axial_stiffness_N=0.9e9 * a_wall, tension_only=False, linear_mass_kg_m=mu,
                  linear_volume_m3_m=vol, drag_width_m=d, twine_diameter_m=d)
    b.set_wetting_radius(ring, d / 2)
    model = b.finish()
    s = make_system(model)
    relax(s, make_scene, 1e-6, 200_000, 200)
    z = s.positions()[:, 2]
    # analytic: submerged fraction f(h) = μ / (ρ A) with f(h) = (acos q − q sqrt(1 − q²)) / π
    target = mu / (RHO * vol)
    lo, hi = -d / 2, d / 2
    for _ in range(100):
        h = 0.5 * (lo + hi)
        q = 2 * h / d
        f = (m.acos(q) - q * m.sqrt(1 - q * q)) / m.pi
        lo, hi = (h, hi) if f > target else (lo, h)
    draft = d / 2 - h
    assert 0.2 * d < draft < 0.5 * d  # floats high, as a hollow HDPE pipe does
    assert np.allclose(d / 2 - z, draft, rtol=0.01)


def test_floating_tube_heave_decay_period(make_scene):
    """The same free HDPE ring, relaxed to its draft, pushed 5 mm down and released
    (symplectic Euler, still water): it heaves at the period of a floating cylinder,
    T = 2π sqrt((μ + f C_a ρ A) / (ρ g B)) with f = μ / (ρ A) its submerged fraction (the
    added mass scales with it), B = 2 sqrt(r² − h²) its waterline breadth and C_a = 1
    (the builder's line added-mass coefficient), within 0.2 % (5 mm on a 0.3 m waterline:
    the breadth changes by ~0.4 % over the swing, the period by at most half that). Without
    the added mass the period would be 30 % shorter; C_a = 0.5 instead of 1 makes it 13 %
    shorter; an added mass 1 % off moves it by 0.25 %. This is what the collar's long-wave
    test cannot see: there the inertia is ~0.04 % of the response."""
    d, wall, rho_pipe, radius, n, ca = 0.315, 0.0286, 950.0, 5.0, 24, 1.0
    a_wall = math.pi / 4 * (d**2 - (d - 2 * wall) ** 2)
    mu, area = rho_pipe * a_wall, math.pi * d**2 / 4
    b = ModelBuilder(RHO, ca)
    th = 2 * math.pi * np.arange(n) / n
    ring = b.add_nodes(np.stack([radius * np.cos(th), radius * np.sin(th), np.zeros(n)], -1),
                       Component.UPPER_RIM)
    b.add_springs(ring, np.roll(ring, -1), component=Component.UPPER_RIM,
                  axial_stiffness_N=0.9e9 * a_wall, tension_only=False, linear_mass_kg_m=mu,
                  linear_volume_m3_m=area, drag_width_m=d, twine_diameter_m=d)
    b.set_wetting_radius(ring, d / 2)
    model = b.finish()
    s = make_system(model)
    relax(s, make_scene, 1e-6, 200_000, 200)
    x_eq = s.positions()
    z_eq = x_eq[:, 2].mean()
    h = z_eq  # the centre line's height above the surface
    f = mu / (RHO * area)
    breadth = 2 * math.sqrt((d / 2) ** 2 - h**2)
    period = 2 * math.pi * math.sqrt((mu + f * ca * RHO * area) / (RHO * G * breadth))
    assert 2 * math.pi * math.sqrt(mu / (RHO * G * breadth)) < 0.75 * period
    s.set_state(x_eq - np.array([0.0, 0.0, 0.005]), np.zeros_like(x_eq))
    dt = min(2e-4, 0.5 * s.stable_dt())
    every = 10
    se = SymplecticEulerIntegrator(s)
    z = []
    for _ in range(int(8 * period / (every * dt))):
        se.advance(every, dt=dt, t0=0.0, ramp_s=0.0, serial=True)
        z.append(s.positions()[:, 2].mean() - z_eq)
    z = np.array(z)
    t = (np.arange(len(z)) + 1) * every * dt
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    assert len(crossings) >= 6
    measured = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert measured == pytest.approx(period, rel=2e-3), (measured, period)


@pytest.mark.parametrize("pull", [1.5, 0.5])
def test_chain_slides_on_the_seabed_against_coulomb_friction(pull):
    """A 10 m chain lying on the seabed, pulled along its axis by a constant load of ``pull``
    × μ × its weight in water (μ = 0.7, DNV-OS-E301 sliding chain). Above the friction limit it
    accelerates at (pull − 1) μ w / (m + m_a); below it, the regularised friction
    μ N v / sqrt(v² + v_reg²) lets it creep at v_reg · pull / sqrt(1 − pull²)."""
    import dataclasses

    depth, n, length, mu_lin, area, dia, mu = 10.0, 20, 10.0, 20.0, 20.0 / 7850.0, 0.05, 0.7
    v_reg, k_bed = 0.01, 3e6
    base = chain([0.0, 0.0, -depth], [length, 0.0, -depth], n, length, 5e7, mu_lin, area,
                 drag_width_m=dia, fix_ends=(False, False), tangential_cd=0.0)
    weight = (base.mass_kg - RHO * base.volume_m3) * G  # per node, in water
    force = np.zeros((base.n_nodes, 3))
    force[:, 0] = pull * mu * weight
    model = dataclasses.replace(base, external_force_N=force)
    seabed = {"depth_m": depth, "stiffness_Pa_m": k_bed, "damping_Pa_s_m": 3e5,
              "friction_coefficient": mu, "friction_velocity_m_s": v_reg}
    s = simulation(model, seabed=seabed)
    bed_area = np.full(base.n_nodes, dia * length / n)
    bed_area[[0, -1]] *= 0.5
    x0 = model.position_m.copy()
    x0[:, 2] -= weight / (k_bed * bed_area)  # resting penetration
    s.set_state(x0)
    dt = 2e-4
    assert dt < s.stable_dt()
    se = SymplecticEulerIntegrator(s)
    se.advance(5000, dt=dt, t0=0.0, ramp_s=0.0, serial=True)  # 1 s
    v1 = s.velocities()[:, 0].mean()
    se.advance(5000, dt=dt, t0=1.0, ramp_s=0.0, serial=True)
    v2 = s.velocities()[:, 0].mean()
    if pull > 1:
        m_eff = (base.mass_kg + base.added_mass_kg)[n // 2]
        a_ref = (pull - 1) * mu * weight[n // 2] / m_eff
        assert (v2 - v1) / 1.0 == pytest.approx(a_ref, rel=0.01)
    else:
        v_ref = v_reg * pull / math.sqrt(1 - pull ** 2)
        assert v2 == pytest.approx(v_ref, rel=0.01)
        assert v1 == pytest.approx(v2, rel=0.01)  # already steady


def test_line_internal_damping_decays_an_oscillation_at_its_rate():
    """A 1 kg mass in air on a taut 1 m line (EA = 1e4 N, so ω = 100 rad/s) with internal
    damping BA = 10 N·s (c = BA / l = 10 N·s/m, ζ = c / 2√(km) = 0.05): released 0.5 mm off
    its static position (the line stays taut: it hangs 0.98 mm stretched), its swing decays
    as exp(−ζ ω t) (peak ratio over 5 periods within 0.2 %, i.e. ζ within 0.13 %), at the
    damped frequency ω √(1 − ζ²). Damping lengthens the period by only 0.125 %, so the period
    is timed from interpolated zero crossings over 9 periods (to ~1e-6 s, far below the step
    of 1e-5 s) and must be within 0.02 % of the damped one: the undamped period fails."""
    k, m, ba, zeta = 1e4, 1.0, 10.0, 0.05
    b = ModelBuilder(RHO, 1.0)
    top = b.add_nodes([[0.0, 0.0, 20.0]], Component.ROPE, fixed=True)  # above the water
    stretch = m * G / k
    bob = b.add_nodes([[0.0, 0.0, 19.0 - stretch - 0.0005]], Component.ROPE)
    b.add_point_mass(bob, m, 0.0)
    b.add_springs(top, bob, component=Component.ROPE, axial_stiffness_N=k, tension_only=True,
                  rest_length_m=1.0, axial_damping_Ns=ba)
    s = simulation(b.finish())
    dt = 1e-5
    assert dt < s.stable_dt()
    se = SymplecticEulerIntegrator(s)
    z = []
    for _ in range(6000):  # 0.6 s, ~9.5 periods
        se.advance(10, dt=dt, t0=0.0, ramp_s=0.0, serial=True)
        z.append(s.positions()[1, 2] - (19.0 - stretch))
    z = np.array(z)
    t = (np.arange(len(z)) + 1) * 10 * dt
    peaks = [i for i in range(1, len(z) - 1) if z[i] < z[i - 1] and z[i] <= z[i + 1]]
    wd = 100.0 * math.sqrt(1 - zeta ** 2)
    # upward zero crossings, linearly interpolated between samples
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    assert len(crossings) >= 10
    period = (crossings[9] - crossings[0]) / 9
    assert period == pytest.approx(2 * math.pi / wd, rel=2e-4)
    assert abs(period / (2 * math.pi / 100.0) - 1) > 1e-3  # the undamped period is resolved
    ratio = z[peaks[5]] / z[peaks[0]]
    assert ratio == pytest.approx(math.exp(-zeta * 100.0 * 5 * 2 * math.pi / wd), rel=2e-3)
