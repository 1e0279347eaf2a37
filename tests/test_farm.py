"""A farm (``farm:``): cages on a grid mooring in one model — the same loads as a single cage
on equivalent lines, mirror symmetry, the anchors' balance of the loads, the wakes between
cages, and the layouts refused before anything is built."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from steady_helpers import relax_scene

from taichi_cage.output.farm_results import cage_results, enclosed_volume
from taichi_cage.output.mooring_results import end_tensions
from taichi_cage.physics.forces.springs import spring_tensions
from taichi_cage.physics.shielding import kim2009_factor
from taichi_cage.scene.errors import SceneError
from taichi_cage.scene.farm_schema import anchor_xyz
from taichi_cage.scene.loader import read_scene_yaml, scene_from_dict
from taichi_cage.scene.options import physics_options

SCENES = Path(__file__).resolve().parents[1] / "scenes"
#: a diagonal anchor line from each corner of a 1 x 1 grid: [node, direction]
DIAGONALS = [([0, 0], 225.0), ([0, 1], 315.0), ([1, 1], 45.0), ([1, 0], 135.0)]


def farm_1x1() -> dict:
    return read_scene_yaml(SCENES / "farm_1x1.yaml")


def edge_lines(rows: int, columns: int) -> list[dict]:
    """One chain outward from every edge node, two from each corner (as the shipped farms)."""
    out = []
    for i in range(rows + 1):
        for j in range(columns + 1):
            dirs = ([270.0] if i == 0 else []) + ([90.0] if i == rows else []) \
                + ([180.0] if j == 0 else []) + ([0.0] if j == columns else [])
            out += [{"name": f"n{i}{j}_{int(a)}", "node": [i, j], "line_type": "chain22",
                     "scope": 3.0, "segments": 10,
                     "anchor": {"angle_deg": a, "distance_m": 80.0}} for a in dirs]
    return out


def test_one_cell_farm_matches_the_single_cage_on_equivalent_lines():
    """A 1 x 1 farm without frame ropes or buoys is the single cage on four chains, each
    ending in a two-leg bridle to the collar: the same lines built by the moorings builder
    must carry the same tensions (to 0.5 %, the issue's bound; both solves stop at a
    residual of 1e-6 of each node's load)."""
    data = farm_1x1()
    farm = data["farm"]
    farm["buoys"] = None
    farm["grid"]["frame_line_type"] = None
    farm["anchor_lines"] = [{"name": f"c{k}", "node": n, "line_type": "chain22",
                             "length_m": 90.0, "segments": 10,
                             "anchor": {"angle_deg": a, "distance_m": 80.0}}
                            for k, (n, a) in enumerate(DIAGONALS)]
    farm_scene = scene_from_dict(copy.deepcopy(data))
    br = farm_scene.farm.bridles
    angles = br.angles_deg
    # the farm's legs go to the corner nearest in direction: two of 30, 60 ... 330 each
    legs = {a: [b for b in angles if abs((b - a + 180.0) % 360.0 - 180.0) < 45.0]
            for _, a in DIAGONALS}
    single = copy.deepcopy(data)
    del single["farm"]
    bed = -data["water"]["depth_m"]
    single["moorings"]["lines"] = [{
        "name": f"c{k}", "line_type": "chain22", "length_m": 90.0, "segments": 10,
        "anchor": {"position_m": list(anchor_xyz(farm_scene.farm.grid,
                                                 farm_scene.farm.anchor_lines[k], bed))},
        "bridle": {"leg_length_m": br.length_m, "leg_segments": br.segments,
                   "line_type": br.line_type,
                   "legs": [{"node_set": "collar.outer", "angle_deg": b} for b in legs[a]]},
    } for k, (_, a) in enumerate(DIAGONALS)]
    model_f, sim_f = relax_scene(farm_scene)
    model_s, sim_s = relax_scene(scene_from_dict(single))
    tf = end_tensions(model_f, sim_f.positions(), sim_f.slack)
    ts = end_tensions(model_s, sim_s.positions(), sim_s.slack)
    for k in range(4):
        for end in ("fairlead", "anchor"):
            key = f"{end}_tension_c{k}_N"
            assert tf[key] == pytest.approx(ts[key], rel=5e-3), key
    # the cage's own volume: the numpy prisms are the volume kernel's, and the same cage
    xs = sim_s.positions()
    assert enclosed_volume(xs, model_s.volume_rings) == pytest.approx(sim_s.volume_m3(),
                                                                      rel=1e-12)
    cage = model_f.info["farm"]["cages"][0]
    v = enclosed_volume(sim_f.positions(), np.asarray(cage["rings"]))
    assert v == pytest.approx(sim_s.volume_m3(), rel=5e-3)


def test_symmetric_farm_in_a_current_along_its_axis_loads_mirror_lines_equally():
    """A 2 x 2 farm, the current along x (a symmetry axis of the layout and of every cage's
    mesh): each line and its mirror image about y = 0 carry the same tension, to the stop
    tolerance (residual_rtol: 1e-6 of the loads)."""
    data = farm_1x1()
    data["farm"]["grid"].update(rows=2, columns=2)
    data["farm"]["anchor_lines"] = edge_lines(2, 2)
    model, sim = relax_scene(scene_from_dict(data))
    t = end_tensions(model, sim.positions(), sim.slack)
    mirror = {0: 0, 90: 270, 270: 90, 180: 180}
    scale = max(t.values())
    for ln in data["farm"]["anchor_lines"]:
        i, j = ln["node"]
        a = int(ln["anchor"]["angle_deg"])
        twin = f"n{2 - i}{j}_{mirror[a]}"
        for end in ("fairlead", "anchor"):
            assert abs(t[f"{end}_tension_{ln['name']}_N"] - t[f"{end}_tension_{twin}_N"]) \
                <= 1e-6 * scale, (ln["name"], twin)


def _node_spring_forces(model, x, slack) -> np.ndarray:
    """Each node's sum of its springs' pulls (the structure's internal forces)."""
    i, j = model.springs[:, 0], model.springs[:, 1]
    d = x[j] - x[i]
    e = d / np.linalg.norm(d, axis=1)[:, None]
    f = spring_tensions(model, x, None, slack)[:, None] * e
    out = np.zeros_like(x)
    np.add.at(out, i, f)
    np.add.at(out, j, -f)
    return out


def test_anchors_balance_the_fluid_gravity_buoyancy_and_seabed_loads():
    """At the farm's steady state the lines' pull on the anchors (the moorings' record of
    the anchor lines) equals the sum of the loads on every free node — fluid, gravity,
    buoyancy, seabed — to 0.1 % of the loads (no other node may hold the farm)."""
    model, sim = relax_scene(scene_from_dict(farm_1x1()))
    x = sim.positions()
    sim.evaluate_forces(1.0, 0)
    total = sim.force.to_numpy()
    internal = _node_spring_forces(model, x, sim.slack)
    free = ~model.fixed
    loads = (total - internal)[free].sum(axis=0)
    anchors = [ln["anchor"] for ln in model.info["moorings"]]
    pull = internal[anchors].sum(axis=0)
    weight = np.abs((model.mass_kg - 1025.0 * model.volume_m3) * 9.81).sum()
    drag = np.abs(sim.hydro.to_numpy()).sum()
    assert np.abs(pull - loads).max() <= 1e-3 * max(weight, drag)
    assert abs(pull[0]) > 0.5 * abs(sim.hydro.to_numpy()[:, 0].sum())  # the anchors hold it


def _two_in_a_row(wakes: bool):
    data = farm_1x1()
    data["farm"]["grid"].update(rows=1, columns=2)
    data["farm"]["anchor_lines"] = edge_lines(1, 2)
    data["farm"]["wakes"] = wakes
    scene = scene_from_dict(data)
    model, sim = relax_scene(scene)
    return scene, model, sim


def test_wakes_lower_the_downstream_cage_drag():
    """Two cages in a row along the current: with ``farm.wakes`` the downstream cage's centre
    sees the current through both net layers of the upstream cage as well as its own (Kim's
    factor per crossed layer, 002 eq. 10), and its drag falls; ``wakes: false`` leaves each
    cage in the free stream behind its own upstream net only."""
    out = {}
    for wakes in (True, False):
        scene, model, sim = _two_in_a_row(wakes)
        out[wakes] = cage_results(scene, model, sim.positions(), sim.hydro.to_numpy(),
                                  physics_options(scene))
    r = float(kim2009_factor(scene_from_dict(farm_1x1()).cage.net.fouled_solidity))
    up, down = "cage_r0c0", "cage_r0c1"
    # the upstream cage's two layers to 1 % of a layer each: beside the fold lines of its
    # curved nets the ray counts neighbouring panels' fringes, whose crossings lie a few
    # centimetres apart along the flow against slabs two meshes thick (docs/physics.md §6.2)
    behind = out[True][down]["flow_factor_centre"] / out[False][down]["flow_factor_centre"]
    assert abs(np.log(behind) - 2 * np.log(r)) <= 0.01 * 2 * abs(np.log(r))
    own = out[False][down]["flow_factor_centre"]
    assert abs(np.log(own) - np.log(r)) <= 0.01 * abs(np.log(r))
    assert out[True][down]["drag_N"][0] < 0.95 * out[False][down]["drag_N"][0]
    assert out[True][down]["drag_N"][0] < out[True][up]["drag_N"][0]


@pytest.mark.parametrize("patch, needle", [
    ({"bridles": {"length_m": 10.0}}, "farm.bridles.length_m: 10 m is shorter than its span"),
    ({"grid": {"cell_size_m": 13.0}}, "farm.grid.cell_size_m: the cage's collar"),
    ({"anchor_lines": [{"node": [0, 0], "line_type": "chain22", "length_m": 90.0,
                        "anchor": {"position_m": [-5.0, -5.0]}}]},
     "farm.anchor_lines.0.anchor: (-5, -5) lies inside the grid"),
    ({"anchor_lines": [{"node": [0, 0], "line_type": "chain22", "length_m": 20.0,
                        "anchor": {"angle_deg": 225.0, "distance_m": 80.0}}]},
     "farm.anchor_lines.0.length_m: 20 m is shorter than the straight distance"),
    ({"anchor_lines": [{"node": [0, 0], "line_type": "wire", "length_m": 90.0,
                        "anchor": {"angle_deg": 225.0, "distance_m": 80.0}}]},
     "farm.anchor_lines.0.line_type: 'wire' is not a key of moorings.line_types"),
    ({"buoys": {"net_buoyancy_N": 3.0e4}}, "farm.buoys.net_buoyancy_N: a 1.6 m buoy displaces"),
    ({"cells": [{"cell": [0, 1]}]}, "farm.cells.0.cell: [0, 1] is not a cell of the grid"),
    ({"cells": [{"cell": [0, 0], "empty": True}]}, "farm.cells: every cell is empty"),
    ({"grid": {"frame_depth_m": 40.0}}, "farm.grid.frame_depth_m: the frame (40 m)"),
    ({"cells": [{"cell": [0, 0], "net": {"fouling": {"solidity_increase": 0.95}}}]},
     "farm.cells.0.net.fouling: the fouled net would be closed"),
])
def test_impossible_layouts_are_refused_with_one_line_naming_the_key(patch, needle):
    data = farm_1x1()
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(data["farm"].get(key), dict):
            data["farm"][key].update(value)
        else:
            data["farm"][key] = value
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_a_fixed_collar_or_mooring_lines_beside_the_farm_are_refused():
    data = farm_1x1()
    data["cage"]["upper_rim"]["free"] = False
    with pytest.raises(SceneError, match="cage.upper_rim.free: a farm's cages float"):
        scene_from_dict(data)
    data = farm_1x1()
    data["moorings"]["lines"] = [{"line_type": "chain22", "length_m": 90.0,
                                  "anchor": {"radius_m": 80.0}, "fairlead": {"position_m":
                                                                              [0, 0, -1]}}]
    with pytest.raises(SceneError, match="moorings.lines: a farm is moored by farm.anchor"):
        scene_from_dict(data)


def test_every_cage_in_its_cell_with_its_own_node_sets():
    """Numpy only: the 2 x 4 farm places a cage at every cell's centre, names its node sets
    after the cell, and an empty cell holds none."""
    from taichi_cage.builders import build_structure

    data = read_scene_yaml(SCENES / "farm_2x4.yaml")
    data["farm"]["cells"] = [{"cell": [1, 2], "empty": True}]
    model = build_structure(scene_from_dict(data))
    cages = {c["name"]: c for c in model.info["farm"]["cages"]}
    assert len(cages) == 7 and "cage_r1c2" not in cages
    for name, cage in cages.items():
        ring = model.position_m[model.node_sets[f"farm.{name}.cage_net.top_ring"]]
        assert ring[:, :2].mean(axis=0) == pytest.approx(cage["centre_m"], abs=1e-9)
    r, c = cages["cage_r0c3"]["cell"]
    assert cages["cage_r0c3"]["centre_m"] == pytest.approx([-48 + 24 * c + 12, -24 + 12])
    assert not any(k.startswith("collar.") for k in model.node_sets)


def test_a_farm_too_large_for_the_limits_is_refused_naming_its_size_keys():
    from taichi_cage.checks.limits import check_size

    """Every cage of the farm counts against ``limits.max_nodes`` (the template's nodes times
    the occupied cells), before anything is built."""
    data = farm_1x1()
    data["limits"] = {"max_nodes": 10 * 349}  # about ten 1 x 1 farms
    data["farm"]["grid"].update(rows=5, columns=5, cell_size_m=24.0)
    data["farm"]["anchor_lines"] = edge_lines(5, 5)
    with pytest.raises(SceneError, match="farm.grid.rows/columns, cage.meshes_around"):
        check_size(scene_from_dict(data))  # what run, validate and a sweep check first
    data["farm"]["cells"] = [{"cell": [r, c], "empty": True} for r in range(5)
                             for c in range(5) if r * 5 + c >= 4]
    check_size(scene_from_dict(data))  # four cages fit


def test_a_cell_with_another_net_gets_that_net():
    """Numpy only: the cell's net replaces the template's in that cage alone (its panels'
    solidity is the fouled net's)."""
    from taichi_cage.builders import build_structure

    data = farm_1x1()
    data["farm"]["grid"].update(columns=2)
    data["farm"]["anchor_lines"] = edge_lines(1, 2)
    data["farm"]["cells"] = [{"cell": [0, 1], "net": {"fouling": {"solidity_increase": 0.15}}}]
    scene = scene_from_dict(data)
    model = build_structure(scene)
    cages = {c["name"]: c for c in model.info["farm"]["cages"]}
    clean = scene.cage.net.fouled_solidity
    for name, want in (("cage_r0c0", clean), ("cage_r0c1", clean + 0.15)):
        c = cages[name]
        mine = np.all((model.triangles >= c["first"]) & (model.triangles < c["last"]), axis=1)
        assert np.allclose(model.triangle_solidity[mine], want, rtol=1e-12)


def test_a_buoy_under_water_is_warned_and_grid_displacements_reported():
    """Numpy only: a buoy whose top is below the surface gets a warning naming it; a buoy
    at the surface is half wet (the circular segment's law) and not warned."""
    from taichi_cage.builders import build_structure
    from taichi_cage.output.farm_results import farm_results

    model = build_structure(scene_from_dict(farm_1x1()))
    x = model.position_m.copy()
    sunk = model.info["farm"]["buoys"][0]
    x[sunk["node"], 2] = -sunk["radius_m"] - 0.5
    grid = np.asarray(model.info["farm"]["grid_nodes"])
    x[grid[1, 1], 0] += 2.0
    out, warnings = farm_results(model, x, 0.0)
    assert len(warnings) == 1 and sunk["name"] in warnings[0] and "under water" in warnings[0]
    assert out["buoys"][sunk["name"]]["submerged_fraction"] == 1.0
    other = model.info["farm"]["buoys"][1]["name"]
    assert out["buoys"][other]["submerged_fraction"] == pytest.approx(0.5, abs=1e-12)
    assert out["grid_nodes"]["1_1"]["displacement_m"] == pytest.approx([2.0, 0.0, 0.0])
    assert out["grid_nodes"]["0_0"]["displacement_m"] == pytest.approx([0.0, 0.0, 0.0])


def test_an_anchor_line_from_inside_the_grid_is_refused():
    data = farm_1x1()
    data["farm"]["grid"].update(rows=2, columns=2)
    data["farm"]["anchor_lines"] = edge_lines(2, 2) + [
        {"node": [1, 1], "line_type": "chain22", "length_m": 90.0,
         "anchor": {"angle_deg": 0.0, "distance_m": 80.0}}]
    with pytest.raises(SceneError, match=r"farm.anchor_lines.12.node: \[1, 1\] is inside"):
        scene_from_dict(data)


def test_buoys_are_built_as_buoys_not_sinkers():
    """Numpy only: every grid buoy is a BUOY node and the only ones (a farm has no sinker
    nodes: the cages' sinkers are loads on their net's nodes); the downlines are lines
    (MOORING, with the frame ropes); the render gets the buoys' diameter."""
    from taichi_cage.builders import build_structure
    from taichi_cage.components import Component
    from taichi_cage.run import drawing_info

    scene = scene_from_dict(farm_1x1())
    model = build_structure(scene)
    buoys = model.info["farm"]["buoys"]
    assert len(buoys) == 4
    nodes = model.node_component
    assert sorted(np.flatnonzero(nodes == int(Component.BUOY))) == sorted(b["node"] for b in buoys)
    assert not np.any(nodes == int(Component.SINKER))
    for b in buoys:
        assert np.all(model.spring_component[b["downline"]] == int(Component.MOORING))
    assert drawing_info(scene, model.info)["buoy_diameter_m"] == scene.farm.buoys.diameter_m
