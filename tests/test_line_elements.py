"""Lines against closed-form results: a hanging line's elastic catenary, a mooring line's
touchdown on the seabed, the seabed damping's onset over its depth, and a chain sliding on
the seabed against Coulomb friction.

Kernels compile per system (about 0.3 s a kernel), so each test builds as few systems
as it can and reuses them with ``set_state``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import RHO, G, simulation
from steady_helpers import relax

from taichi_cage.builders.primitives import chain
from taichi_cage.solvers.explicit import SymplecticEulerIntegrator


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
    s = simulation(model)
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


# ------------------------------------------------------------------------- on the seabed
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

