"""Mooring lines built from the ``moorings:`` scene section: physics against closed forms
(the elastic catenary with touchdown, 001's line law, a symmetric spread), outputs, and
one-line errors for bad keys."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from steady_helpers import relax_scene

from taichi_cage.builders import build_structure
from taichi_cage.output.mooring_results import end_tensions
from taichi_cage.physics.catenary import line_with_touchdown
from taichi_cage.run import run_scene
from taichi_cage.scene import SceneError, scene_from_dict

RHO, G = 1025.0, 9.81

#: chain of the touchdown test in test_line_elements (20 kg/m steel, EA 50 MN, Ø 50 mm)
CHAIN = {"preset": "studless_chain", "diameter_m": 0.05, "mass_kg_m": 20.0,
         "axial_stiffness_N": 5e7}


def single_line(**solver) -> dict:
    """An 80 m chain from an anchor on a 20 m deep seabed to a fixed fairlead 70 m away at
    2 m depth, 80 segments; solved steady unless ``solver`` gives the solver section."""
    return {
        "name": "single_line",
        "cage": {"enabled": False},
        "water": {"depth_m": 20.0},
        "hydrodynamics": {"shielding": "none"},
        "solver": solver or {"kind": "steady", "residual_tol_N": 1e-3},
        "output": {"snapshots": 0},
        "moorings": {
            "line_types": {"chain": CHAIN},
            "lines": [{"name": "L0", "line_type": "chain", "length_m": 80.0, "segments": 80,
                       "anchor": {"position_m": [0.0, 0.0]},
                       "fairlead": {"position_m": [70.0, 0.0, -2.0]}}],
        },
    }


relaxed = relax_scene


def test_line_from_the_seabed_matches_the_elastic_catenary():
    """Fairlead tension, horizontal tension (= anchor tension, the anchor end lies on the
    seabed) and touchdown point within 1 % of ``line_with_touchdown``."""
    scene = scene_from_dict(single_line())
    model, s = relaxed(scene)
    x = s.positions()
    w = (20.0 - RHO * 20.0 / 7850.0) * G
    ref = line_with_touchdown(80.0, w, 5e7, 70.0, 18.0)
    assert 0.2 * 80 < ref.touchdown_x_m < 0.9 * 70  # a real touchdown case
    t = end_tensions(model, x, s.slack)
    assert t["fairlead_tension_L0_N"] == pytest.approx(ref.fairlead_tension_N, rel=0.01)
    assert t["anchor_tension_L0_N"] == pytest.approx(ref.horizontal_N, rel=0.01)
    # touchdown from the seabed's reaction (the grounded weight), as in test_line_elements
    nodes = model.node_sets["moorings.L0.all"]
    pen = np.maximum(-20.0 - x[nodes[1:-1], 2], 0.0)
    reaction = float((3e6 * pen * 0.05 * 1.0).sum())
    grounded = reaction / w + 0.5
    touchdown = grounded * (1 + ref.horizontal_N / 5e7)
    assert touchdown == pytest.approx(ref.touchdown_x_m, rel=0.01)


def test_model_nylon_line_law_at_a_known_strain():
    """001's model line (T = 343.83 ε² + 79.14 ε N, 3.152 m) held between two fixed points
    3.152 × 1.1 m apart, 4 segments, relaxed: T = 343.83 × 0.01 + 79.14 × 0.1 = 11.352 N
    (its own weight in water, 3.152 m × 1.3 g/m × 0.1 g, is four orders smaller)."""
    data = {
        "cage": {"enabled": False},
        "hydrodynamics": {"shielding": "none"},
        "solver": {"kind": "steady", "residual_tol_N": 1e-7},
        "moorings": {
            "line_types": {"nylon": {"preset": "model_nylon_line"}},
            "lines": [{"line_type": "nylon", "length_m": 3.152, "segments": 4,
                       "anchor": {"position_m": [0.0, 0.0, -1.0]},
                       "fairlead": {"position_m": [3.152 * 1.1, 0.0, -1.0]}}],
        },
    }
    model, s = relaxed(scene_from_dict(data))
    t = end_tensions(model, s.positions(), s.slack)
    assert t["fairlead_tension_line0_N"] == pytest.approx(343.83 * 0.01 + 79.14 * 0.1,
                                                          rel=1e-3)
    assert t["anchor_tension_line0_N"] == pytest.approx(11.352, rel=1e-3)


def spread(fixed_body: bool) -> dict:
    """Four 120 m chains at 0/90/180/270° from anchors on a 50 m seabed 100 m from a body
    whose fairlead point is 10 m deep."""
    return {
        "cage": {"enabled": False},
        "water": {"depth_m": 50.0},
        "hydrodynamics": {"shielding": "none"},
        "solver": {"kind": "steady", "residual_tol_N": 1e-3},
        "moorings": {
            "line_types": {"chain": CHAIN},
            "body": {"position_m": [0.0, 0.0, -10.0], "mass_kg": 1000.0, "volume_m3": 10.0,
                     "fixed": fixed_body},
            "lines": [{"line_type": "chain", "length_m": 120.0, "segments": 24,
                       "anchor": {"radius_m": 100.0, "angle_deg": 90.0 * k},
                       "fairlead": {"body": True}} for k in range(4)],
        },
    }


def test_symmetric_spread_puts_no_net_horizontal_force_on_the_body():
    model, s = relaxed(scene_from_dict(spread(fixed_body=True)))
    x = s.positions()
    t = end_tensions(model, x, s.slack)
    fair = np.array([t[f"fairlead_tension_line{k}_N"] for k in range(4)])
    assert fair.min() > 1000.0  # the lines are loaded
    assert np.ptp(fair) < 1e-6 * fair.mean()
    s.evaluate_forces(1.0, 0)
    body = int(model.node_sets["moorings.body"][0])
    f = s.force.to_numpy()[body]  # minus the load the lines put on the (fixed) body
    assert np.hypot(f[0], f[1]) < 1e-6 * fair.mean()


def test_free_body_in_a_symmetric_spread_stays_centred():
    model, s = relaxed(scene_from_dict(spread(fixed_body=False)))
    body = int(model.node_sets["moorings.body"][0])
    assert np.hypot(*s.positions()[body, :2]) < 1e-6


def test_fairlead_on_a_node_set_by_angle_bridle_buoy_and_clump(make_scene):
    """Numpy only: a fairlead picked from ``upper_rim.tube0`` by angle, a two-leg bridle on the
    same rim, and a buoy and a clump whose net forces are what the scene asked for."""
    scene = make_scene(
        "cage.meshes_around=24", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3",
        water={"depth_m": 60.0},
        moorings={
            "line_types": {"chain": CHAIN},
            "lines": [
                {"name": "A", "line_type": "chain", "length_m": 100.0, "segments": 20,
                 "anchor": {"radius_m": 90.0, "angle_deg": 95.0},
                 "fairlead": {"node_set": "upper_rim.tube0", "angle_deg": 95.0},
                 "points": [{"kind": "buoy", "distance_m": 50.0, "net_force_N": 1000.0,
                             "density_kg_m3": 500.0},
                            {"kind": "clump", "distance_m": 20.0, "net_force_N": 2000.0}]},
                {"name": "B", "line_type": "chain", "length_m": 100.0, "segments": 20,
                 "anchor": {"radius_m": 100.0, "angle_deg": 180.0},
                 "bridle": {"leg_length_m": 12.0, "leg_segments": 3,
                            "legs": [{"node_set": "upper_rim.tube0", "angle_deg": 165.0},
                                     {"node_set": "upper_rim.tube0", "angle_deg": 195.0}]}},
            ],
        })
    model = build_structure(scene)
    rim = model.node_sets["upper_rim.tube0"]
    top = int(model.node_sets["moorings.A.fairlead"][0])
    assert top in rim
    p = model.position_m[top]
    # the rim node nearest in angle to 95° (24 nodes: every 15°, so 90°)
    assert math.degrees(math.atan2(p[1], p[0])) == pytest.approx(90.0, abs=1e-9)
    anchor = model.position_m[int(model.node_sets["moorings.A.anchor"][0])]
    assert anchor[2] == -60.0 and model.fixed[int(model.node_sets["moorings.A.anchor"][0])]
    # the chain alone would weigh w per metre; buoy and clump add their net forces
    nodes = model.node_sets["moorings.A.all"]
    wet = (model.mass_kg - RHO * model.volume_m3) * G
    line_w = (20.0 - RHO * 20.0 / 7850.0) * G * 5.0  # per interior node (5 m segments)
    assert wet[nodes[10]] == pytest.approx(line_w - 1000.0, rel=1e-9)  # buoy at 50 m
    assert wet[nodes[4]] == pytest.approx(line_w + 2000.0, rel=1e-9)  # clump at 20 m
    # bridle: the line's top is a free node with two legs of 3 segments to two rim nodes
    apex = int(model.node_sets["moorings.B.fairlead"][0])
    assert not model.fixed[apex]
    legs = [s for s in range(model.n_springs) if apex in model.springs[s]]
    assert len(legs) == 3  # the main line's top segment and one segment of each leg
    info = {ln["name"]: ln for ln in model.info["moorings"]}
    assert {leg["top"] for leg in info["B"]["legs"]} <= set(rim.tolist())
    t = end_tensions(model, model.position_m)
    assert {"leg_tension_B_0_N", "leg_tension_B_1_N", "fairlead_tension_A_N"} <= set(t)


def test_run_writes_line_tensions_and_transient_statistics(tmp_path):
    """A short transient of the single line: every time-series row and the summary carry the
    fairlead and anchor tensions, and the statistics after the ramp-up include them."""
    data = single_line(kind="symplectic_euler", dt_s=5e-4, t_end_s=1.0, ramp_s=0.2,
                       check_interval=200)
    summary = run_scene(scene_from_dict(data), tmp_path, quiet=True)
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert {"fairlead_tension_L0_N", "anchor_tension_L0_N"} <= set(header)
    line = json.loads((tmp_path / "summary.json").read_text())["moorings"]["lines"]["L0"]
    assert line["fairlead_tension_max_N"] >= line["fairlead_tension_mean_N"] > 0
    stats = summary["statistics"]["fairlead_tension_L0_N"]
    assert stats["max"] >= stats["mean"] >= stats["min"] > 0


@pytest.mark.parametrize("patch, needle", [
    ({"segments": 0}, "moorings.lines.0.segments"),
    ({"line_type": "wire"}, "moorings.lines.0.line_type (line 'L0'): 'wire' is not a key of "
                            "moorings.line_types (have: chain)"),
    ({"bridle": {"leg_length_m": 5.0, "legs": [{"body": True}, {"body": True}]}},
     "moorings.lines.0 (line 'L0'): give exactly one of fairlead, bridle"),
    ({"anchor": {"position_m": [0.0, 0.0], "radius_m": 5.0}},
     "moorings.lines.0.anchor (line 'L0'): give exactly one of position_m, radius_m"),
    ({"anchor": {"position_m": [0.0, 0.0, -25.0]}},
     "moorings.lines.0.anchor.position_m (line 'L0'): z = -25 is below the seabed"),
    ({"fairlead": {"body": True}},
     "moorings.lines.0.fairlead.body (line 'L0'): there is no moorings.body"),
    ({"points": [{"kind": "buoy", "distance_m": 10.0, "net_force_N": 10.0}]},
     "moorings.lines.0.points.0.density_kg_m3 (line 'L0'): a buoy needs its density"),
    ({"points": [{"kind": "clump", "distance_m": 90.0, "net_force_N": 10.0}]},
     "moorings.lines.0.points.0.distance_m (line 'L0'): must be within the line, 0 to 80 m"),
    ({"length_m": -3.0}, "moorings.lines.0.length_m (line 'L0'): Input should be greater than 0"),
])
def test_bad_mooring_keys_fail_with_one_line_naming_the_key(patch, needle):
    data = single_line()
    data["moorings"]["lines"][0].update(patch)
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    msg = str(err.value)
    assert needle in msg and "\n" not in msg


def test_unknown_node_set_fails_at_build_naming_the_key():
    data = single_line()
    data["moorings"]["lines"][0]["fairlead"] = {"node_set": "collar.outer", "angle_deg": 0}
    with pytest.raises(SceneError, match=r"moorings\.lines\.0\.fairlead\.node_set \(line .L0.\): "
                                         r"no node set 'collar\.outer'"):
        build_structure(scene_from_dict(data))


def test_floating_body_heave_stiffness_is_the_waterplane_area():
    """A body with ``waterplane_area_m2`` A under a steady downward load F heaves by
    F / (ρ g A) (the float's circular-segment buoyancy is linear about half-wet to second
    order); the steady load is a constant external force on the body node."""
    a_wp, vol, load = 100.0, 1000.0, 1.0e5
    data = {
        "cage": {"enabled": False},
        "hydrodynamics": {"shielding": "none"},
        "solver": {"kind": "steady", "residual_tol_N": 1e-2},
        "moorings": {"body": {"position_m": [0.0, 0.0, -10.0], "mass_kg": RHO * vol,
                              "volume_m3": vol, "waterplane_area_m2": a_wp,
                              "steady_load_N": [0.0, 0.0, -load]}},
    }
    model, s = relaxed(scene_from_dict(data))
    x = s.positions()
    float_heave = x[int(model.node_sets["moorings.float"][0]), 2]
    assert float_heave == pytest.approx(-load / (RHO * G * a_wp), rel=1e-3)
    # the rigid link: 1 cm under the whole buoyancy (1e7 N), so 0.1 mm more under the load
    body_heave = x[int(model.node_sets["moorings.body"][0]), 2] + 10.0
    assert body_heave - float_heave == pytest.approx(-0.01 * load / (RHO * G * vol), rel=1e-2)


def test_a_floating_body_s_float_is_a_buoy():
    """Numpy only: the float above a body with ``waterplane_area_m2`` is a BUOY node, and
    its rigid link (the float's buoyancy on the body, no line) a BUOY spring, so the lines'
    largest tension (MOORING) leaves it out; the render gets the float's diameter. The body
    node itself stays a point body (SINKER)."""
    from taichi_cage.components import Component
    from taichi_cage.run import drawing_info

    vol, a_wp = 1000.0, 100.0
    data = {"cage": {"enabled": False},
            "moorings": {"body": {"position_m": [0.0, 0.0, -10.0], "mass_kg": RHO * vol,
                                  "volume_m3": vol, "waterplane_area_m2": a_wp}}}
    scene = scene_from_dict(data)
    model = build_structure(scene)
    float_node = int(model.node_sets["moorings.float"][0])
    body = int(model.node_sets["moorings.body"][0])
    assert model.node_component[float_node] == Component.BUOY
    assert model.node_component[body] == Component.SINKER
    link = np.flatnonzero(np.all(np.sort(model.springs, axis=1) == sorted([body, float_node]),
                                 axis=1))
    assert len(link) == 1 and model.spring_component[link[0]] == Component.BUOY
    assert drawing_info(scene, model.info)["buoy_diameter_m"] == pytest.approx(
        8.0 * vol / (math.pi * a_wp), rel=1e-12)  # the float's wetting circle, 2 × 4V/(π A_wp)


def test_chain_mooring_004_at_rest_matches_the_catenary():
    """The 004 scene (four 880 m chains, 40 segments) relaxed without load: every fairlead
    tension within 1 % of the elastic catenary over 829.6 m × 165 m, the body in place."""
    from pathlib import Path

    from taichi_cage.scene import load_scene

    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes/chain_mooring_004.yaml")
    model, s = relaxed(scene)
    ref = line_with_touchdown(880.0, 447.0 * G, 2.1e9, 829.6, 165.0)
    t = end_tensions(model, s.positions(), s.slack)
    for name in ("upwind", "downwind", "side90", "side270"):
        assert t[f"fairlead_tension_{name}_N"] == pytest.approx(ref.fairlead_tension_N,
                                                                rel=0.01)
        assert t[f"anchor_tension_{name}_N"] == pytest.approx(ref.horizontal_N, rel=0.01)
    body = s.positions()[int(model.node_sets["moorings.body"][0])]
    assert np.abs(body - [0.0, 0.0, -35.0]).max() < 0.05


def test_validate_resolved_fills_the_chain_presets_values(capsys, no_taichi):
    """``validate --resolved`` prints a chain preset's mass, stiffness and MBL as the builder
    uses them (19.9e3 d² kg/m, 85.4e9 d² N, the R3 grade's c d² (44 − 0.08 d) kN), not null;
    the transient's ``dt_s: auto`` as its step; read back, the scene builds the same model."""
    import yaml

    from taichi_cage.builders.mooring import CHAIN_EA_PER_D2_N_M2, chain_mbl_N
    from taichi_cage.checks.limits import resolved_dt
    from taichi_cage.cli import main
    from taichi_cage.scene import load_scene

    path = "scenes/example_40m_three_lines.yaml"
    sets = ["--set", "solver.kind=rk4"]
    assert main(["validate", path, "--resolved", *sets]) == 0
    data = yaml.safe_load(capsys.readouterr().out)
    chain = data["moorings"]["line_types"]["chain38"]
    d = 0.038
    assert chain["mass_kg_m"] == pytest.approx(19.9e3 * d * d, rel=1e-12)
    assert chain["axial_stiffness_N"] == pytest.approx(CHAIN_EA_PER_D2_N_M2 * d * d, rel=1e-12)
    assert chain["minimum_breaking_load_N"] == pytest.approx(chain_mbl_N(d, "R3"), rel=1e-12)
    original = load_scene(path, ["solver.kind=rk4"])
    a, b = build_structure(original), build_structure(scene_from_dict(data))
    assert data["solver"]["dt_s"] == pytest.approx(resolved_dt(a, original), rel=1e-12)
    for key in ("mass_kg", "axial_stiffness_N", "volume_m3", "drag_width_m", "position_m"):
        assert np.allclose(getattr(a, key), getattr(b, key), rtol=1e-12, atol=0), key
    assert [ln["mbl_N"] for ln in a.info["moorings"]] == [ln["mbl_N"] for ln in
                                                          b.info["moorings"]]
