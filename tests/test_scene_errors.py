"""Bad scene input fails on the command line with one line naming the key, exit code 2,
before anything is built, compiled or written."""

from __future__ import annotations

import pytest

import taichi_cage.physics.runtime as runtime_mod
import taichi_cage.physics.system as system_mod
import taichi_cage.run as run_mod
from taichi_cage.cli import main


@pytest.fixture
def no_taichi(monkeypatch):
    """Make reaching Taichi (runtime set-up, system fields, the run itself) an error."""

    def forbidden(*args, **kwargs):
        raise AssertionError("bad input reached the Taichi run")

    monkeypatch.setattr(run_mod, "run_scene", forbidden)
    monkeypatch.setattr(runtime_mod, "init", forbidden)
    monkeypatch.setattr(system_mod, "make_simulation", forbidden)


def write(tmp_path, text: str, name: str = "scene.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run_cli(capsys, tmp_path, scene_path, *extra: str):
    out = tmp_path / "out"
    code = main(["run", str(scene_path), "--out", str(out), "--quiet", *extra])
    captured = capsys.readouterr()
    return code, captured, out


def assert_bad_input(code, captured, out, *needles: str):
    err = captured.err.strip()
    assert code == 2
    assert captured.out == ""
    assert err.startswith("error: ")
    assert "\n" not in err, err
    for needle in needles:
        assert needle in err, err
    assert not out.exists()


BAD_YAML = [
    ("unknown key", "cage:\n  nett:\n    diameter_m: 0.004\n", "cage.nett", "unknown key"),
    ("wrong type", "current:\n  speed_m_s: fast\n", "current.speed_m_s", "valid number"),
    ("zero twine diameter", "cage:\n  net:\n    diameter_m: 0\n", "cage.net.diameter_m",
     "greater than 0"),
    ("negative twine diameter", "cage:\n  net:\n    diameter_m: -0.004\n",
     "cage.net.diameter_m", "greater than 0"),
    ("negative rope diameter", "cage:\n  side_ropes:\n    diameter_m: -0.03\n",
     "cage.side_ropes.diameter_m", "greater than 0"),
    ("zero depth", "cage:\n  depth_m: 0\n", "cage.depth_m", "greater than 0"),
    ("negative rim weight", "cage:\n  lower_rim:\n    weight_in_water_N: -1\n",
     "cage.lower_rim.weight_in_water_N", "greater than or equal to 0"),
    ("zero twine density", "cage:\n  net:\n    density_kg_m3: 0\n", "cage.net.density_kg_m3",
     "greater than 0"),
    ("2 meshes around", "cage:\n  meshes_around: 2\n", "cage.meshes_around",
     "greater than or equal to 3"),
    ("2 meshes deep", "cage:\n  meshes_deep: 2\n", "cage.meshes_deep",
     "greater than or equal to 3"),
    ("2 bottom meshes", "cage:\n  bottom_meshes_radial: 2\n", "cage.bottom_meshes_radial",
     "greater than or equal to 3"),
    ("nan speed", "current:\n  speed_m_s: .nan\n", "current.speed_m_s", "finite"),
    ("inf speed", "current:\n  speed_m_s: .inf\n", "current.speed_m_s", "finite"),
    ("-inf speed", "current:\n  speed_m_s: -.inf\n", "current.speed_m_s", "finite"),
    ("unknown top-level key", "solvr:\n  kind: rk4\n", "solvr", "unknown key"),
    ("bad solver kind", "solver:\n  kind: euler\n", "solver.kind", "euler"),
]


@pytest.mark.parametrize("text,key,why", [c[1:] for c in BAD_YAML], ids=[c[0] for c in BAD_YAML])
def test_bad_value_names_key(capsys, tmp_path, no_taichi, text, key, why):
    path = write(tmp_path, text)
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path), f"{key}:", why)


def test_not_yaml(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "key: [unclosed\n")
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path), "not valid YAML", "line")


def test_binary_file(capsys, tmp_path, no_taichi):
    path = tmp_path / "scene.yaml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path))


def test_top_level_list(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "- cage\n- current\n")
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path), "top level must be a mapping", "list")


def test_top_level_scalar(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "just a string\n")
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path), "top level must be a mapping", "str")


def test_missing_file(capsys, tmp_path, no_taichi):
    path = tmp_path / "nowhere.yaml"
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path), "no such scene file")


def test_set_without_equals(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "{}\n")
    code, captured, out = run_cli(capsys, tmp_path, path, "--set", "cage.depth_m")
    assert_bad_input(code, captured, out, "--set", "cage.depth_m", "dotted.key=value")


@pytest.mark.parametrize("item,key,why", [
    ("cage.nett=3", "cage.nett", "unknown key"),
    ("cage.net.diamter_m=0.004", "cage.net.diamter_m", "unknown key"),
    ("current.speed_m_s=fast", "current.speed_m_s", "valid number"),
    ("current.speed_m_s=.nan", "current.speed_m_s", "finite"),
    ("cage.meshes_deep=2", "cage.meshes_deep", "greater than or equal to 3"),
    ("cage.depth_m.x=1", "cage.depth_m", "not a mapping"),
])
def test_bad_set_names_key(capsys, tmp_path, no_taichi, item, key, why):
    path = write(tmp_path, "cage:\n  depth_m: 15.0\n")
    code, captured, out = run_cli(capsys, tmp_path, path, "--set", item)
    assert_bad_input(code, captured, out, key, why)


def test_validate_reports_bad_key(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "cage:\n  nett: 1\n")
    code = main(["validate", str(path)])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    err = captured.err.strip()
    assert "\n" not in err and "cage.nett:" in err


def test_validate_ok(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "name: small\ncage:\n  meshes_around: 16\n  meshes_deep: 4\n"
                           "  bottom_meshes_radial: 3\ncurrent:\n  speed_m_s: 0.3\n")
    code = main(["validate", str(path), "--set", "solver.kind=rk4"])
    captured = capsys.readouterr()
    assert code == 0 and captured.err == ""
    line = captured.out.strip()
    assert "\n" not in line
    assert line.startswith(f"ok: {path}: scene 'small'") and "solver rk4" in line
    assert list(tmp_path.iterdir()) == [path]  # validate writes nothing


WAVE_ERRORS = [
    ("waves without depth", "waves:\n  kind: regular\n  height_m: 0.2\nsolver:\n  kind: rk4\n",
     "waves.kind", "water.depth_m"),
    ("waves in the steady solver",
     "water:\n  depth_m: 20\nwaves:\n  kind: regular\n  height_m: 0.2\n", "waves.kind",
     "transient solver"),
    ("regular wave of no height",
     "water:\n  depth_m: 20\nwaves:\n  kind: regular\nsolver:\n  kind: rk4\n",
     "waves.height_m", "> 0"),
    ("wave blocked by the current",
     "water:\n  depth_m: 50\ncurrent:\n  speed_m_s: 2\n  direction_deg: 180\n"
     "waves:\n  kind: regular\n  height_m: 0.2\n  period_s: 1.2\n  direction_deg: 0\n"
     "solver:\n  kind: rk4\n", "waves.period_s", "blocked"),
    ("negative seabed stiffness", "water:\n  depth_m: 20\n  seabed:\n    stiffness_Pa_m: -1\n",
     "water.seabed.stiffness_Pa_m", "greater than 0"),
]


@pytest.mark.parametrize("text,key,why", [c[1:] for c in WAVE_ERRORS],
                         ids=[c[0] for c in WAVE_ERRORS])
def test_bad_wave_input_names_key(capsys, tmp_path, no_taichi, text, key, why):
    path = write(tmp_path, text)
    assert_bad_input(*run_cli(capsys, tmp_path, path), key, why)


COLLAR_ERRORS = [
    ("wall as thick as the pipe's radius",
     "cage:\n  upper_rim:\n    free: true\n    tubes:\n"
     "      - {tube_diameter_m: 0.4, circle_diameter_m: 25.4, wall_thickness_m: 0.2}\n",
     "cage.upper_rim.tubes.0.wall_thickness_m", "outer radius"),
    ("free collar without tubes", "cage:\n  upper_rim:\n    free: true\n    tubes: []\n",
     "cage.upper_rim.tubes", "at least one tube"),
    ("two tubes on one circle",
     "cage:\n  upper_rim:\n    free: true\n    tubes:\n"
     "      - {tube_diameter_m: 0.4, circle_diameter_m: 25.4}\n"
     "      - {tube_diameter_m: 0.3, circle_diameter_m: 25.4}\n",
     "cage.upper_rim.tubes", "same circle"),
    ("lattice smaller than the pipe", "cage:\n  upper_rim:\n    free: true\n"
     "    lattice_size_m: 0.1\n", "cage.upper_rim.lattice_size_m", "pipe diameter"),
    ("egg net on a free collar", "cage:\n  upper_rim:\n    free: true\negg_net:\n"
     "  enabled: true\n", "egg_net.enabled", "free collar"),
    ("zero bracket spacing", "cage:\n  upper_rim:\n    free: true\n    bracket_spacing_m: 0\n",
     "cage.upper_rim.bracket_spacing_m", "greater than 0"),
    ("negative pipe density", "cage:\n  upper_rim:\n    free: true\n    density_kg_m3: -950\n",
     "cage.upper_rim.density_kg_m3", "greater than 0"),
    ("free not a boolean", "cage:\n  upper_rim:\n    free: maybe\n", "cage.upper_rim.free",
     "boolean"),
    ("misspelt collar key", "cage:\n  upper_rim:\n    free: true\n    youngs_modulus: 1e9\n",
     "cage.upper_rim.youngs_modulus", "unknown key"),
]


@pytest.mark.parametrize("text,key,why", [c[1:] for c in COLLAR_ERRORS],
                         ids=[c[0] for c in COLLAR_ERRORS])
def test_bad_collar_input_names_key(capsys, tmp_path, no_taichi, text, key, why):
    path = write(tmp_path, text)
    assert_bad_input(*run_cli(capsys, tmp_path, path), key, why)
