"""Net elements against closed-form results: a net panel's projected twine area and its drag
in normal, yawed and compound-tilted flow (cross-flow principle), Choo & Casarella's
Re-dependent C_n, the tetrahedral volume kernel on analytic shapes and the default cage, and
Newton's third law for the spring forces of a deformed net and chain.

Kernels compile per system (about 0.3 s a kernel), so each test builds as few systems
as it can and reuses them with ``set_state``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import NU, RHO, G, simulation

from taichi_cage.builders import build_structure
from taichi_cage.builders.model import ModelBuilder
from taichi_cage.builders.primitives import chain, net_panel, panel_basis
from taichi_cage.components import Component
from taichi_cage.scene import scene_from_dict
from taichi_cage.scene.schema import Twine

# ------------------------------------------------------------------------ net panel drag
TWINE = Twine()  # 002 cage net: d = 4 mm, l = 35.35 mm
CN, CT, U = 1.2, 0.1, 0.5


@pytest.fixture(scope="module")
def panel():
    """3 m × 2 m fixed panel, 6 × 4 virtual meshes of 0.5 m, normal to +x, at 5 m depth."""
    model = net_panel(3.0, 2.0, 6, 4, TWINE, normal=(1.0, 0.0, 0.0), centre=(0.0, 0.0, -5.0),
                      fixed=True, normal_cd=CN, tangential_cd=CT, reynolds_cd=False)
    s = simulation(model)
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
    s = simulation(model)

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
    s = simulation(ring_model(rings_of(2.0, z)))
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
    cone = simulation(ring_model(rings_of(2.5 * (1 + zc / 5.0), zc), apex=[0.0, 0.0, -5.0]))
    assert cone.volume_m3() == pytest.approx(polygon_area(2.5) * 5.0 / 3, rel=1e-10)


def test_default_cage_initial_volume(make_scene):
    """The 25 m × 15 m cage of 002 Table 1 (72 columns): its initial net is a 72-gon prism,
    (72/2) R² sin(2π/72) H exactly, within 0.2 % of 002's π R² H = 7363.1 m³."""
    scene = scene_from_dict({})
    model = build_structure(scene)
    s = simulation(model)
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
    s = simulation(model, slack=1e-4)
    x = model.position_m + rng.normal(0.0, jitter, model.position_m.shape)
    v = rng.normal(0.0, 0.3, x.shape)
    total, scale = internal_force_sum(s, x, v, [0.4, -0.2, 0.05])
    strain = np.linalg.norm(x[model.springs[:, 1]] - x[model.springs[:, 0]], axis=1) \
        / model.rest_length_m - 1
    assert np.any(strain > 0.01) and np.any(strain < -0.01)  # both regimes exercised
    assert np.any(x[:, 2] > 0) and np.any(x[:, 2] < 0)
    assert scale > 1.0
    assert np.abs(total).max() < 1e-13 * scale

