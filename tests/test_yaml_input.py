"""The YAML of scene files, ``--set`` values and sweep files: YAML 1.2 core scalars (``yes``
is a string, no sexagesimal numbers), a key given twice refused, no booleans for numbers, and
limits on size, depth and aliases checked before anything is built: each a one-line error and
exit code 2, quickly."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from test_scene_errors import assert_bad_input, run_cli, write

from taichi_cage.cli import main
from taichi_cage.scene import SceneError, load_scene, yaml_input
from taichi_cage.scene.yaml_input import MAX_BYTES, MAX_DEPTH, YamlRefused, parse_text
from taichi_cage.sweep import expand

MODEL_CAGE = str(Path(__file__).resolve().parents[1] / "scenes" / "model_cage.yaml")
COARSE = ["--set", "cage.meshes_around=8", "--set", "cage.meshes_deep=3",
          "--set", "cage.bottom_meshes_radial=3"]
DEEP = 1200  # the depth that ended in a RecursionError


def nested(depth: int = DEEP) -> str:
    return "[" * depth + "]" * depth


def sweep_file(tmp_path, base: str, groups: str):
    return write(tmp_path, f"base: {base}\ngroups:\n{groups}", "sweep.yaml")


def cli_bad(capsys, argv, *needles, within_s: float | None = None):
    start = time.perf_counter()
    code = main(argv)
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err.strip()
    assert code == 2, (code, err)
    assert err.startswith("error: ") and "\n" not in err, err
    for needle in needles:
        assert needle in err, err
    if within_s is not None:
        assert elapsed < within_s, f"refused after {elapsed:.2f} s"
    return err


# --- YAML 1.2 core scalars ----------------------------------------------------------------

SCALARS = [("yes", "yes"), ("no", "no"), ("on", "on"), ("off", "off"), ("y", "y"),
           ("1:30", "1:30"), ("-1:30", "-1:30"), ("190:20:30.15", "190:20:30.15"),
           ("2024-01-01", "2024-01-01"), ("1_000", "1_000"), ("0b101", "0b101"),
           ("true", True), ("False", False), ("TRUE", True), ("~", None), ("null", None),
           ("", None), ("012", 12), ("0o17", 15), ("0x1F", 31), ("-3", -3), ("+4", 4),
           ("1e3", 1000.0), ("3.4e8", 3.4e8), (".5", 0.5), ("1.", 1.0), ("-.inf", -math.inf),
           (".Inf", math.inf), ("'1:30'", "1:30"), ("!!float 3", 3.0), ("!!str 1", "1"),
           ("<<", "<<")]


@pytest.mark.parametrize("text,value", SCALARS, ids=[c[0] or "empty" for c in SCALARS])
def test_scalars_are_read_by_yaml_1_2_core_rules(text, value):
    got = parse_text(f"a: {text}")["a"]
    assert got == value and type(got) is type(value), got


@pytest.mark.parametrize("text,why", [
    ("!!int 1:30", "not an integer"), ("!!float 1:30", "not a number"),
    ("!!bool yes", "not a boolean"), ("!!binary aGk=", "core schema"),
    ("!!set {x}", "core schema"), ("!!timestamp 2024-01-01", "core schema")])
def test_tags_outside_the_core_schema_are_refused(text, why):
    with pytest.raises(YamlRefused, match=why):
        parse_text(f"a: {text}")


def test_nan_is_a_float():
    assert math.isnan(parse_text("a: .nan")["a"])


def test_speed_given_as_yes_is_refused(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "name: s\ncurrent:\n  speed_m_s: yes\n")
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path), "current.speed_m_s:", "'yes'")


def test_speed_set_to_on_is_refused(capsys, no_taichi):
    cli_bad(capsys, ["validate", MODEL_CAGE, *COARSE, "--set", "current.speed_m_s=on"],
            "current.speed_m_s:", "'on'")


def test_sexagesimal_end_time_is_refused(capsys, no_taichi):
    cli_bad(capsys, ["validate", MODEL_CAGE, *COARSE, "--set", "solver.kind=rk4",
                     "--set", "solver.t_end_s=1:30"], "solver.t_end_s:", "'1:30'")


def test_sexagesimal_in_a_scene_file_is_refused(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "name: s\nsolver:\n  kind: rk4\n  t_end_s: 1:30\n")
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, "solver.t_end_s:", "'1:30'")


# --- booleans are not numbers -------------------------------------------------------------

@pytest.mark.parametrize("item,key,why", [
    ("solver.max_newton_steps=true", "solver.max_newton_steps", ">= 1"),
    ("current.speed_m_s=true", "current.speed_m_s", "<= 5"),
    ("water.depth_m=false", "water.depth_m", "> 0"),
    ("cage.meshes_around=true", "cage.meshes_around", ">= 3"),
    ("current.profile.points=[[0, true]]", "current.profile.points", "item 0.1"),
])
def test_a_boolean_for_a_number_is_refused(capsys, no_taichi, item, key, why):
    cli_bad(capsys, ["validate", MODEL_CAGE, *COARSE, "--set", item], f"{key}:",
            "not true or false", why)


def test_numbers_and_booleans_where_they_belong_still_load():
    scene = load_scene(MODEL_CAGE, ["current.speed_m_s=0", "water.depth_m=10",
                                    "hydrodynamics.egg_net_shields=true",
                                    "cage.upper_rim.free=false"])
    assert scene.current.speed_m_s == 0.0 and type(scene.current.speed_m_s) is float
    assert scene.water.depth_m == 10.0
    assert scene.hydrodynamics.egg_net_shields is True


# --- duplicate keys -----------------------------------------------------------------------

def test_a_duplicate_key_in_a_scene_file_is_refused(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "name: d\ncurrent:\n  speed_m_s: 0.2\n  direction_deg: 10\n"
                           "current:\n  speed_m_s: 0.9\n")
    code, captured, out = run_cli(capsys, tmp_path, path)
    assert_bad_input(code, captured, out, str(path), "duplicate key 'current'", "line 5",
                     "first at line 2")


def test_a_duplicate_key_is_refused_by_validate(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "name: d\ncage:\n  depth_m: 1.0\n  depth_m: 1.2\n")
    cli_bad(capsys, ["validate", str(path)], "duplicate key 'depth_m'", "line 4")


def test_a_duplicate_key_in_a_set_value_is_refused(capsys, no_taichi):
    cli_bad(capsys, ["validate", MODEL_CAGE, *COARSE, "--set",
                     "current={speed_m_s: 0.2, speed_m_s: 0.9}"],
            "--set current:", "duplicate key 'speed_m_s'")


@pytest.mark.parametrize("groups,key", [
    ("  - name: a\n    vary:\n      current.speed_m_s: [0.2]\n"
     "  - name: b\n    vary:\n      current.speed_m_s: [0.3]\n"
     "    vary:\n      current.speed_m_s: [0.9]\n", "vary"),
    ("  - name: a\n    set:\n      current.speed_m_s: 0.2\n      current.speed_m_s: 0.3\n",
     "current.speed_m_s"),
])
def test_a_duplicate_key_in_a_sweep_file_is_refused(capsys, tmp_path, groups, key):
    sweep = sweep_file(tmp_path, MODEL_CAGE, groups)
    with pytest.raises(SceneError, match=f"duplicate key '{key}'") as err:
        expand(sweep, tmp_path / "out")
    assert str(sweep) in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()


def test_a_string_value_of_a_sweep_stays_a_string(tmp_path):
    """A sweep writes its values as text and reads them back: '1e3' and '09' (numbers by YAML
    1.2, not by 1.1) come back as the names given."""
    base = write(tmp_path, "name: x\ncage:\n  meshes_around: 8\n  meshes_deep: 3\n"
                           "  bottom_meshes_radial: 3\n", "base.yaml")
    sweep = sweep_file(tmp_path, base.name, "  - name: g\n    vary:\n"
                                            "      name: ['1e3', '09', 'yes']\n")
    jobs = expand(sweep, tmp_path / "out")
    assert [j.label["name"] for j in jobs] == ["1e3", "09", "yes"]
    names = [load_scene(base, j.overrides).name for j in jobs]
    assert names == ["1e3", "09", "yes"]


# --- depth, size, aliases -----------------------------------------------------------------

def test_deep_nesting_in_a_scene_file_is_refused_quickly(capsys, tmp_path, no_taichi):
    path = write(tmp_path, f"name: x\ndescription: {nested()}\n")
    cli_bad(capsys, ["validate", str(path)], str(path), f"deeper than {MAX_DEPTH}",
            "line 2", within_s=1.0)


def test_deep_block_nesting_is_refused(capsys, tmp_path, no_taichi):
    lines = "".join(" " * (i + 1) + "k:\n" for i in range(DEEP))
    path = write(tmp_path, f"name: x\ncage:\n{lines}")
    cli_bad(capsys, ["validate", str(path)], f"deeper than {MAX_DEPTH}", within_s=1.0)


def test_deep_nesting_in_a_set_value_is_refused_quickly(capsys, no_taichi):
    cli_bad(capsys, ["validate", MODEL_CAGE, "--set", f"description={nested()}"],
            "--set description:", f"deeper than {MAX_DEPTH}", within_s=1.0)


def test_deep_nesting_in_a_sweep_file_is_refused_quickly(capsys, tmp_path, no_taichi):
    sweep = sweep_file(tmp_path, MODEL_CAGE,
                       f"  - name: a\n    vary:\n      current.speed_m_s: [{nested()}]\n")
    cli_bad(capsys, ["sweep", str(sweep), "--out", str(tmp_path / "out"), "--quiet"],
            str(sweep), f"deeper than {MAX_DEPTH}", within_s=1.0)
    assert not (tmp_path / "out").exists()


def test_deep_nesting_in_a_sweeps_base_scene_is_refused_quickly(capsys, tmp_path, no_taichi):
    base = write(tmp_path, f"name: x\ndescription: {nested()}\n", "base.yaml")
    sweep = sweep_file(tmp_path, base.name,
                       "  - name: a\n    vary:\n      current.speed_m_s: [0.2]\n")
    cli_bad(capsys, ["sweep", str(sweep), "--out", str(tmp_path / "out"), "--quiet"],
            str(base), f"deeper than {MAX_DEPTH}", within_s=1.0)


def test_nesting_up_to_the_limit_loads():
    assert parse_text("[" * MAX_DEPTH + "]" * MAX_DEPTH) is not None
    with pytest.raises(YamlRefused, match="deeper"):
        parse_text("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1))


@pytest.fixture
def no_parse(monkeypatch):
    """Make parsing any YAML an error: a refusal must come before it."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the text was parsed")

    monkeypatch.setattr(yaml_input, "_check_shape", forbidden)
    monkeypatch.setattr(yaml_input, "_Loader", forbidden)


def big_yaml(size: int = MAX_BYTES + 1) -> str:
    line = "# a comment line that is a valid YAML document of nothing at all\n"
    return "name: big\n" + line * (size // len(line) + 1)


def test_a_scene_file_over_the_size_limit_is_refused_before_parsing(capsys, tmp_path,
                                                                    no_taichi, no_parse):
    path = write(tmp_path, big_yaml())
    err = cli_bad(capsys, ["validate", str(path)], str(path), "bytes, more than",
                  f"{MAX_BYTES} (1 MiB)", within_s=0.5)
    assert "scene file" in err


def test_a_sweep_file_over_the_size_limit_is_refused_before_parsing(capsys, tmp_path,
                                                                    no_taichi, no_parse):
    sweep = write(tmp_path, big_yaml(), "sweep.yaml")
    cli_bad(capsys, ["sweep", str(sweep), "--out", str(tmp_path / "out"), "--quiet"],
            str(sweep), "bytes, more than", within_s=0.5)


def test_a_set_value_over_the_size_limit_is_refused_before_parsing(capsys, no_taichi,
                                                                   no_parse, monkeypatch):
    monkeypatch.setattr("taichi_cage.scene.loader.read_scene_yaml", lambda path: {})
    err = cli_bad(capsys, ["validate", MODEL_CAGE, "--set", "description=" + "x" * MAX_BYTES
                           + "x"], "--set description:", "bytes, more than", within_s=0.5)
    assert len(err) < 300  # the value itself is not echoed


def test_the_size_limit_counts_bytes(tmp_path, monkeypatch):
    monkeypatch.setattr(yaml_input, "MAX_BYTES", 1000)
    text = "name: é\n" + "#" * 990 + "\n"  # 1000 bytes, 999 characters
    assert len(text.encode()) == 1000
    assert yaml_input.load_file(write(tmp_path, text), "scene file") == {"name": "é"}
    with pytest.raises(YamlRefused, match="1001 bytes, more than"):
        yaml_input.load_file(write(tmp_path, text + "\n"), "scene file")
    with pytest.raises(YamlRefused, match="1001 bytes"):
        parse_text("a: é" + "x" * 996)


def test_an_alias_bomb_is_refused_quickly(capsys, tmp_path, no_taichi):
    rows = "".join(f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
                   for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    path = write(tmp_path, f"name: x\na: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n{rows}"
                           "current:\n  profile:\n    points: *i\n")
    cli_bad(capsys, ["validate", str(path)], "values with aliases expanded", within_s=1.0)


def test_an_alias_inside_its_own_anchor_is_refused(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "name: x\ncurrent:\n  profile:\n    points: &p [[0, 0.1], *p]\n")
    cli_bad(capsys, ["validate", str(path)], "line 4", "*p", "cycle")
