"""scenes/example_40m_three_lines.yaml, the 40 m cage written from the docs: it loads,
validates and builds as described (a free collar, three chains on bridles, a 1/7 current
profile), and (slow) a coarse version converges with the upstream line taking the load."""

from pathlib import Path

import pytest

import taichi_cage as tc
from taichi_cage.cli import main

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "example_40m_three_lines.yaml"


def test_example_scene_validates_as_described(no_taichi, capsys):
    assert main(["validate", str(SCENE)]) == 0
    assert "ok:" in capsys.readouterr().out
    scene = tc.load(SCENE)
    assert scene.cage.diameter_m == 40.0 and scene.cage.upper_rim.free
    assert [ln.name for ln in scene.moorings.lines] == ["upstream", "north", "south"]
    assert {scene.moorings.line_types[ln.line_type].preset for ln in scene.moorings.lines} \
        == {"studless_chain"}
    assert scene.current.profile.kind == "power_law" and scene.water.depth_m == 60.0
    from taichi_cage.builders import build_structure

    model = build_structure(scene)
    assert not model.info.get("warnings")


@pytest.mark.slow
def test_example_scene_coarse_run():
    coarse = {"cage.meshes_around": 24, "cage.meshes_deep": 3, "cage.bottom_meshes_radial": 3,
              **{f"moorings.lines.{k}.segments": 8 for k in range(3)}}
    r = tc.solve(tc.load(SCENE, coarse))
    lines = r["moorings"]["lines"]
    assert r.ok and not r["warnings"]
    assert lines["upstream"]["fairlead_tension_N"] > 3 * lines["north"]["fairlead_tension_N"]
    assert r["collar_surge_m"] > 5


def test_example_sweep_expands(no_taichi, tmp_path):
    """docs/sweeps.md's example sweep over the 40 m cage: 2 groups × 2 speeds × 3 rim
    weights, every combination a valid scene."""
    from taichi_cage.sweep import expand

    sweep = SCENE.parent / "sweeps" / "example_40m_rim_weight.yaml"
    jobs = expand(sweep, tmp_path / "out")
    assert len(jobs) == 12
    assert {j.label["group"] for j in jobs} == {"clean", "fouled"}
