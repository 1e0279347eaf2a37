"""Impossible mooring geometry is refused with one line naming the key (exit 2, before any
kernel compiles); lines that start taut are flagged; line strength (MBL) follows the chain
standards. All numpy only: no Taichi run."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from taichi_cage.builders import build_structure
from taichi_cage.builders.mooring import CHAIN_GRADE_FACTOR_KN, chain_mbl_N, line_properties
from taichi_cage.cli import main
from taichi_cage.output.mooring_results import anchor_uplifts, line_strength, strength_warnings
from taichi_cage.scene import SceneError, scene_from_dict

#: an 80 m studless chain (Ø 50 mm, grade R3 by default) from a seabed anchor 20 m deep to a
#: fixed fairlead 70 m away at 2 m depth, 20 segments
LINE = {
    "name": "line",
    "cage": {"enabled": False},
    "water": {"depth_m": 20.0},
    "hydrodynamics": {"shielding": "none"},
    "output": {"snapshots": 0},
    "moorings": {
        "line_types": {"chain": {"preset": "studless_chain", "diameter_m": 0.05}},
        "lines": [{"name": "L0", "line_type": "chain", "length_m": 80.0, "segments": 20,
                   "anchor": {"position_m": [0.0, 0.0]},
                   "fairlead": {"position_m": [70.0, 0.0, -2.0]}}],
    },
}


def line_scene(**patch) -> dict:
    data = copy.deepcopy(LINE)
    data["moorings"]["lines"][0].update(patch)
    return data



def cli(capsys, tmp_path, data: dict, command: str = "run", *extra: str):
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    args = [command, str(path), *extra]
    if command == "run":
        args += ["--out", str(out), "--quiet"]
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.err.strip(), out


IMPOSSIBLE = [
    ("fairlead below the seabed", {"fairlead": {"position_m": [70.0, 0.0, -25.0]}},
     ["moorings.lines.0.fairlead.position_m", "below the seabed", "-20 <= z <= 0"]),
    ("fairlead above the surface", {"fairlead": {"position_m": [70.0, 0.0, 1.0]}},
     ["moorings.lines.0.fairlead.position_m", "above the water surface"]),
    ("anchor above the surface", {"anchor": {"position_m": [0.0, 0.0, 5.0]}},
     ["moorings.lines.0.anchor.position_m", "above the water surface"]),
    ("anchor below the seabed", {"anchor": {"position_m": [0.0, 0.0, -21.0]}},
     ["moorings.lines.0.anchor.position_m", "below the seabed"]),
    ("fairlead on its anchor", {"fairlead": {"position_m": [0.0, 0.0, -20.0]}},
     ["moorings.lines.0", "zero-length line"]),
    ("300 m chain on a 400 m span", {"length_m": 300.0, "anchor": {"position_m": [0.0, 0.0]},
                                     "fairlead": {"position_m": [400.0, 0.0, -2.0]}},
     ["moorings.lines.0.length_m", "strain of 33.5 %", "× its MBL", "allowed length_m >="]),
]


@pytest.mark.parametrize("patch,needles", [c[1:] for c in IMPOSSIBLE],
                         ids=[c[0] for c in IMPOSSIBLE])
def test_impossible_geometry_is_refused(capsys, tmp_path, no_taichi, patch, needles):
    for command in ("run", "validate"):
        code, err, out = cli(capsys, tmp_path, line_scene(**patch), command)
        assert code == 2, err
        assert err.startswith("error: ") and "\n" not in err, err
        for needle in needles:
            assert needle in err, err
        assert not out.exists()


def test_bridle_legs_too_short_to_reach_are_refused():
    data = copy.deepcopy(LINE)
    data["moorings"]["lines"][0].pop("fairlead")
    data["moorings"]["lines"][0]["bridle"] = {
        "leg_length_m": 1.0, "legs": [{"position_m": [70.0, -10.0, -2.0]},
                                      {"position_m": [70.0, 10.0, -2.0]}]}
    with pytest.raises(SceneError, match=r"moorings\.lines\.0\.bridle\.legs\.0\.length_m"):
        build_structure(scene_from_dict(data))


def test_taut_start_is_a_warning_not_an_error(capsys, tmp_path, no_taichi):
    """70.2 m of chain between ends 72.3 m apart: 3 % strain, 0.66 × the R3 MBL of a Ø50 mm
    chain with the line's own EA, so it is built but flagged; the slack 80 m line is not."""
    data = line_scene(length_m=70.2)
    data["moorings"]["line_types"]["chain"]["axial_stiffness_N"] = 5e7
    code, err, _ = cli(capsys, tmp_path, data, "validate")
    assert code == 0, err
    assert "warning: moorings.lines.0.length_m (line 'L0'): taut from the start" in err
    assert "strain 2.96 %" in err
    code, err, _ = cli(capsys, tmp_path, line_scene(), "validate")
    assert code == 0 and "warning" not in err, err


def test_a_slack_line_right_above_its_anchor_starts_slack():
    """A 30 m chain hanging from a fairlead 18 m right above its anchor: the start shape lays
    the excess on the seabed (no straight, compressed start), every segment at most its rest
    length, the path as long as the line, the ends where they belong."""
    data = line_scene(length_m=30.0, fairlead={"position_m": [0.0, 0.0, -2.0]})
    model = build_structure(scene_from_dict(data))
    nodes = model.node_sets["moorings.L0.all"]
    x = model.position_m[nodes]
    seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
    assert seg.max() <= 30.0 / 20 * (1 + 1e-9)
    assert seg.sum() == pytest.approx(30.0, rel=0.05)  # one segment cuts the corner
    assert np.allclose(x[0], [0, 0, -20]) and np.allclose(x[-1], [0, 0, -2])
    assert x[:, 2].min() >= -20.0 - 1e-9


def test_chain_mbl_follows_the_grade_formula():
    """DNV-OS-E302 / ISO 1704: MBL = c d² (44 − 0.08 d) kN, d in mm. R3 Ø100 mm: 0.0223 ×
    10⁴ × 36 = 8028 kN; R4 Ø76 mm: 0.0274 × 5776 × 37.92 = 6001.3 kN; grade 3 Ø50 mm:
    0.0196 × 2500 × 40 = 1960 kN. The scene's own MBL wins over the preset's."""
    assert chain_mbl_N(0.100, "R3") == pytest.approx(8028e3, rel=1e-9)
    assert chain_mbl_N(0.076, "R4") == pytest.approx(0.0274 * 76**2 * (44 - 0.08 * 76) * 1e3)
    assert chain_mbl_N(0.076, "R4") == pytest.approx(6001.3e3, rel=1e-4)
    assert chain_mbl_N(0.050, "3") == pytest.approx(1960e3, rel=1e-9)
    assert [CHAIN_GRADE_FACTOR_KN[g] for g in ("R3", "R3S", "R4", "R4S", "R5")] == \
        [0.0223, 0.0249, 0.0274, 0.0304, 0.0320]
    model = build_structure(scene_from_dict(LINE))
    assert model.info["moorings"][0]["mbl_N"] == pytest.approx(chain_mbl_N(0.05, "R3"))
    data = copy.deepcopy(LINE)
    data["moorings"]["line_types"]["chain"].update(grade="R5", minimum_breaking_load_N=1e6)
    model = build_structure(scene_from_dict(data))
    assert model.info["moorings"][0]["mbl_N"] == 1e6


def test_rope_without_mbl_is_flagged():
    data = copy.deepcopy(LINE)
    data["moorings"]["line_types"]["chain"] = {"preset": "rope", "diameter_m": 0.04}
    model = build_structure(scene_from_dict(data))
    assert model.info["moorings"][0]["mbl_N"] is None
    assert any("minimum_breaking_load_N: not given for this rope" in w
               for w in model.info["warnings"])
    strength = line_strength(model, model.position_m)
    assert strength["L0"]["mbl_N"] is None and "utilisation" not in strength["L0"]


def test_utilisation_and_warnings_from_the_largest_tension():
    """Utilisation = largest tension / MBL and safety factor its inverse; a line above its
    MBL and one below the chosen safety factor each get a warning line."""
    data = copy.deepcopy(LINE)
    data["moorings"]["line_types"]["chain"]["minimum_breaking_load_N"] = 1000.0
    model = build_structure(scene_from_dict(data))
    x = model.position_m
    s = line_strength(model, x, series_max={"fairlead_tension_L0_N": 5000.0})["L0"]
    assert s["max_tension_N"] == 5000.0  # the time series' largest, above the start state's
    assert s["utilisation"] == pytest.approx(5.0) and s["safety_factor"] == pytest.approx(0.2)
    (w,) = strength_warnings({"L0": s}, 1.67)
    assert "exceeds its minimum breaking load" in w
    ok = dict(s, max_tension_N=500.0, utilisation=0.5, safety_factor=2.0)
    assert strength_warnings({"L0": ok}, 1.67) == []
    (w,) = strength_warnings({"L0": ok}, 3.0)
    assert "below moorings.safety_factor = 3" in w


def test_anchor_uplift_is_the_vertical_pull_on_a_seabed_anchor():
    """The line's first segment turned up by 30° from the anchor pulls it up by T sin 30° less
    the half segment's weight; lying on the seabed it does not lift it."""
    model = build_structure(scene_from_dict(LINE))
    ln = model.info["moorings"][0]
    x = model.position_m.copy()
    seg = 80.0 / 20
    a = x[ln["anchor"]]
    x[ln["anchor_next"]] = a + 1.01 * seg * np.array([np.cos(np.pi / 6), 0, np.sin(np.pi / 6)])
    props = line_properties(scene_from_dict(LINE).moorings.line_types["chain"], 1025.0, 9.81)
    t = props["ea_N"] * 0.01
    lift = anchor_uplifts(model, x)["anchor_uplift_L0_N"]
    assert lift == pytest.approx(t * 0.5 - ln["half_weight_N"], rel=1e-9)
    x[ln["anchor_next"]] = a + 1.01 * seg * np.array([1.0, 0, 0])
    assert anchor_uplifts(model, x)["anchor_uplift_L0_N"] == 0.0


@pytest.mark.parametrize("patch,needles", [
    ({"moorings": {"body": {"position_m": [0.0, 0.0, -30.0], "mass_kg": 1e3,
                            "volume_m3": 1.0}}},
     ["moorings.body.position_m", "below the seabed"]),
    ({"moorings": {"body": {"position_m": [0.0, 0.0, 2.0], "mass_kg": 1e3, "volume_m3": 1.0}}},
     ["moorings.body.position_m", "above the water surface"]),
    ({"cage": {"enabled": True, "depth_m": 25.0}},
     ["cage.depth_m", "below the seabed (water.depth_m = 20)"]),
], ids=["body below the seabed", "body above the surface", "cage deeper than the water"])
def test_structure_out_of_the_water_is_refused(capsys, tmp_path, no_taichi, patch, needles):
    data = copy.deepcopy(LINE)
    for key, value in patch.items():
        data[key] = {**data[key], **value}
    code, err, out = cli(capsys, tmp_path, data, "validate")
    assert code == 2 and "\n" not in err, err
    for needle in needles:
        assert needle in err, err


def test_size_limit_names_the_lines_when_they_make_the_nodes(capsys, tmp_path, no_taichi):
    data = line_scene(segments=500)
    data["limits"] = {"max_nodes": 400}
    code, err, _ = cli(capsys, tmp_path, data, "validate")
    assert code == 2, err
    assert err.endswith("moorings.lines.*.segments: about 501 nodes, above limits.max_nodes = "
                        "400 (raise it to run this on purpose)"), err
