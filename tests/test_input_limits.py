"""Counts derived from an input, impossible geometry and unusable files or flags: each
refused with one ``error:`` line naming the key (or file, or flag) and exit code 2, before
anything is allocated, compiled or written."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import pytest
from test_cli_errors import bad, fake_run, scene  # noqa: F401  (fixtures)
from test_scene_errors import assert_bad_input, run_cli, write

import taichi_cage.cli_checks as checks
from taichi_cage.cli import main

MODEL = "scenes/model_cage.yaml"
COARSE = ["--set", "cage.meshes_around=8", "--set", "cage.meshes_deep=3",
          "--set", "cage.bottom_meshes_radial=3"]
#: the model cage with a free collar of two tubes (it has none of its own)
COLLAR = ("cage:\n  diameter_m: 1.435\n  depth_m: 1.435\n  meshes_around: 8\n"
          "  meshes_deep: 3\n  bottom_meshes_radial: 3\n  upper_rim:\n    free: true\n"
          "    tubes:\n      - {tube_diameter_m: 0.03, circle_diameter_m: 1.5}\n"
          "      - {tube_diameter_m: 0.03, circle_diameter_m: 1.6}\n")


def refused(capsys, tmp_path, *sets, path=MODEL):
    """``run`` of ``path`` with the coarse mesh and ``sets``: exit 2, one line, no folder."""
    argv = [a for s in sets for a in ("--set", s)]
    return run_cli(capsys, tmp_path, path, *COARSE, *argv)


# ------------------------------------------------------------- counts derived from a key
def test_bracket_spacing_of_a_nanometre_refused_in_under_a_second(capsys, tmp_path, no_taichi,
                                                                  monkeypatch):
    import taichi_cage.builders as build_pkg

    def no_build(*a, **k):
        raise AssertionError("built before the bracket count was checked")

    monkeypatch.setattr(build_pkg, "build_structure", no_build)
    path = write(tmp_path, COLLAR)
    t0 = time.perf_counter()
    result = run_cli(capsys, tmp_path, path, "--set", "cage.upper_rim.bracket_spacing_m=1e-9")
    assert time.perf_counter() - t0 < 1.0
    assert_bad_input(*result, "cage.upper_rim.bracket_spacing_m:", "8 stations",
                     "allowed: at least 0.589 m")


def test_bracket_spacing_of_a_station_arc_is_accepted(capsys, tmp_path, no_taichi):
    path = write(tmp_path, COLLAR)
    assert main(["validate", str(path), "--set", "cage.upper_rim.bracket_spacing_m=0.6"]) == 0
    assert main(["validate", str(path), "--set", "cage.upper_rim.bracket_spacing_m=0.5"]) == 2
    assert "bracket_spacing_m" in capsys.readouterr().err


def test_side_ropes_above_the_columns_refused(capsys, tmp_path, no_taichi):
    assert_bad_input(*refused(capsys, tmp_path, "cage.side_ropes.count=1000"),
                     "cage.side_ropes.count:", "1000 ropes on 8 columns", "allowed 0 to 8")


def test_side_ropes_left_out_follow_the_columns(capsys, tmp_path, no_taichi):
    """Left out: 002's 24 on a fine cage, one on every column of a coarse one (not refused);
    a count up to the columns is placed as given."""
    from taichi_cage.builders import build_structure
    from taichi_cage.scene import load_scene

    def ropes(*sets):
        model = build_structure(load_scene("scenes/tuna_cage.yaml", list(sets)))
        return len(model.node_sets["side_ropes.stations"])

    assert ropes("cage.meshes_around=12", "cage.meshes_deep=3",
                 "cage.bottom_meshes_radial=3") == 12
    assert ropes("cage.meshes_around=48", "cage.meshes_deep=3",
                 "cage.bottom_meshes_radial=3") == 24
    assert ropes("cage.meshes_around=12", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3",
                 "cage.side_ropes.count=5") == 5


def test_time_series_of_every_step_refused(capsys, tmp_path, no_taichi):
    """9e8 steps sampled at every step would keep ~1 TB of rows in memory; 9e5 pass."""
    sets = ["solver.kind=rk4", "solver.dt_s=1e-4", "solver.check_interval=1"]
    assert_bad_input(*refused(capsys, tmp_path, *sets, "solver.t_end_s=9e4"),
                     "solver.check_interval:", "9e+08 time-series rows",
                     "above limits.max_memory_GB = 16")
    assert main(["validate", MODEL, *COARSE, *[a for s in sets for a in ("--set", s)],
                 "--set", "solver.t_end_s=90"]) == 0


# ---------------------------------------------------------------- impossible geometry
def test_lower_rim_below_the_seabed_refused(capsys, tmp_path, no_taichi):
    assert_bad_input(*refused(capsys, tmp_path, "water.depth_m=3", "cage.lower_rim.enabled=true",
                              "cage.lower_rim.hang_length_m=500"),
                     "cage.lower_rim.hang_length_m:", "water.depth_m = 3",
                     "allowed hang_length_m < 1.29 m")


def test_egg_net_below_the_seabed_refused(capsys, tmp_path, no_taichi):
    path = write(tmp_path, "water:\n  depth_m: 20\ncage:\n  meshes_around: 12\n"
                           "  meshes_deep: 3\n  bottom_meshes_radial: 3\n  depth_m: 15\n"
                           "egg_net:\n  enabled: true\n  height_m: 25\n")
    assert_bad_input(*run_cli(capsys, tmp_path, path), "egg_net.height_m:",
                     "allowed egg_net.height_m < 20")


def test_knot_as_large_as_the_bar_refused(capsys, tmp_path, no_taichi):
    assert_bad_input(*refused(capsys, tmp_path, "cage.net.mesh_bar_m=0.035",
                              "cage.net.diameter_m=0.004", "cage.net.knot_diameter_m=0.19"),
                     "cage.net.knot_diameter_m:", "less than the mesh bar mesh_bar_m = 0.035")


@pytest.mark.parametrize("sets", [["cage.net.diameter_m=0.02"],
                                  ["cage.net.diameter_m=0.016"]],
                         ids=["bar thinner than the twine", "closed clean net"])
def test_closed_clean_net_names_the_twine_keys(capsys, tmp_path, no_taichi, sets):
    """No fouling set: the message names the bar and the twine, not fouling."""
    code, captured, out = refused(capsys, tmp_path, *sets)
    assert_bad_input(code, captured, out, "cage.net.mesh_bar_m:", "diameter_m")
    assert "fouling" not in captured.err


def test_check_interval_above_max_iterations_refused(capsys, tmp_path, no_taichi):
    assert_bad_input(*refused(capsys, tmp_path, "solver.kind=relaxation",
                              "solver.max_iterations=10", "solver.check_interval=1000"),
                     "solver.check_interval:", "at most solver.max_iterations = 10")


# ------------------------------------------------------------- a schema needing a mass
def test_lower_rim_without_weight_refused(capsys, tmp_path, no_taichi):
    assert_bad_input(*refused(capsys, tmp_path, "cage.lower_rim.enabled=true",
                              "cage.lower_rim.weight_in_water_N=0"),
                     "cage.lower_rim.weight_in_water_N:", "greater than 0")


def test_nothing_to_simulate_refused(capsys, tmp_path, no_taichi):
    assert_bad_input(*refused(capsys, tmp_path, "cage.enabled=false"), "cage.enabled:",
                     "nothing to simulate")


# ------------------------------------------------------------------ run folders
@pytest.fixture
def run_folder(tmp_path):
    """A run folder whose files the tests spoil (a real snapshot from the writer)."""
    import numpy as np

    from taichi_cage.output.snapshots import write_snapshot

    run = tmp_path / "run"
    (run / "snapshots").mkdir(parents=True)
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, -1]])
    write_snapshot(run / "snapshots" / "final.vtu", pts, np.array([[0, 1], [1, 2]]),
                   np.zeros(2, np.int32), np.zeros(3, np.int32))
    (run / "summary.json").write_text(json.dumps({"scene": "s", "converged": True}))
    (run / "timeseries.csv").write_text("iteration,residual_N\n0,1.0\n1,0.5\n")
    return run


@pytest.mark.parametrize("text,why", [("[1, 2, 3]", "got a list"),
                                      ("{not json", "not valid JSON"),
                                      ('{"current_speed_m_s": "fast"}', "a number expected")])
@pytest.mark.parametrize("command", ["render", "plot"])
def test_malformed_summary_refused(capsys, run_folder, command, text, why):
    (run_folder / "summary.json").write_text(text)
    bad(capsys, [command, str(run_folder)], "summary.json", why)


def test_corrupt_snapshot_refused(capsys, run_folder):
    vtu = run_folder / "snapshots" / "final.vtu"
    vtu.write_bytes(vtu.read_bytes()[:300])
    bad(capsys, ["render", str(run_folder)], "final.vtu", "not a readable VTU snapshot")


# ---------------------------------------------------------------------- flags
def test_threads_below_one_refused(capsys, tmp_path, scene, fake_run):  # noqa: F811
    bad(capsys, ["run", str(scene), "--out", str(tmp_path / "o"), "--threads", "-1"],
        "--threads -1", "1 to 256")
    assert not fake_run and not (tmp_path / "o").exists()


SWEEP = "base: scene.yaml\ngroups:\n  - name: {name}\n    vary:\n      current.speed_m_s: [0.1]\n"


@pytest.fixture
def sweep_file(tmp_path, scene):  # noqa: F811
    path = tmp_path / "sweep.yaml"
    path.write_text(SWEEP.format(name="speeds"))
    return path


@pytest.fixture
def no_workers(monkeypatch):
    """Starting a pool or Ray is an error: the flags must be refused before."""
    import taichi_cage.sweep as sweep_mod

    def forbidden(*a, **k):
        raise AssertionError("a worker was started")

    monkeypatch.setattr(sweep_mod, "run_jobs", forbidden)
    monkeypatch.setattr(sweep_mod, "_plan", forbidden)
    import taichi_cage.cluster as cluster

    monkeypatch.setattr(cluster, "run_jobs_ray", forbidden)


@pytest.mark.parametrize("flags,needles", [
    (["--task-cpus", "-1", "--backend", "ray"], ["--task-cpus -1", "more than 0"]),
    (["--task-gpus", "-1", "--backend", "ray"], ["--task-gpus -1", "0 or more"]),
    (["--workers", "0"], ["--workers 0", "1 or more"]),
    (["--max-retries", "-1"], ["--max-retries -1", "0 or more"]),
])
def test_sweep_flags_refused_before_workers(capsys, tmp_path, sweep_file, no_workers, flags,
                                            needles, monkeypatch):
    import taichi_cage.cluster as cluster

    monkeypatch.setattr(cluster, "import_ray", lambda: (_ for _ in ()).throw(
        AssertionError("Ray imported before the flags were checked")))
    bad(capsys, ["sweep", str(sweep_file), "--out", str(tmp_path / "o"), *flags], *needles)


def test_sweep_out_naming_a_file_refused(capsys, tmp_path, sweep_file, no_workers):
    target = tmp_path / "file.txt"
    target.write_text("x")
    bad(capsys, ["sweep", str(sweep_file), "--out", str(target)], "--out", "is a file")
    assert target.read_text() == "x"


@pytest.mark.parametrize("name", ["results.csv", "worst_cases.csv", "plots", "renders"])
def test_group_named_like_the_sweeps_files_refused(capsys, tmp_path, scene, name):  # noqa: F811
    path = tmp_path / "sweep.yaml"
    path.write_text(SWEEP.format(name=name))
    bad(capsys, ["sweep", str(path), "--out", str(tmp_path / "o")], "groups.0.name",
        repr(name), "results.csv, worst_cases.csv, plots, renders")
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------- --arch gpu
def _gpu_args(scene_path, tmp_path):
    return ["run", str(scene_path), "--out", str(tmp_path / "o"), "--quiet", "--arch", "gpu"]


def test_gpu_backend_that_cannot_compile_refused(capsys, tmp_path, scene, fake_run,  # noqa: F811
                                                 monkeypatch):
    """Vulkan without f64 (Mesa's lavapipe): ti.init succeeds, the first kernel does not."""
    import taichi_cage.physics.runtime as runtime_mod

    monkeypatch.setattr(runtime_mod, "init", lambda **k: None)
    monkeypatch.setattr(checks, "taichi_arch", lambda: "vulkan")

    def codegen():
        raise RuntimeError("[spirv_codegen.cpp:visit@956] Instruction Log(28) does not 64bits "
                           "operation\nmore detail")

    monkeypatch.setattr(checks, "gpu_kernel_check", codegen)
    bad(capsys, _gpu_args(scene, tmp_path), "--arch gpu", "vulkan", "Log(28)")
    assert not fake_run and not (tmp_path / "o").exists()


def test_gpu_init_failure_refused(capsys, tmp_path, scene, fake_run, monkeypatch):  # noqa: F811
    import taichi_cage.physics.runtime as runtime_mod

    def init(**k):
        raise RuntimeError("no device")

    monkeypatch.setattr(runtime_mod, "init", init)
    monkeypatch.setattr(checks, "taichi_arch", init)
    bad(capsys, _gpu_args(scene, tmp_path), "--arch gpu", "GPU backend (no device)")
    assert not fake_run


def test_gpu_fallback_to_cpu_refused(capsys, tmp_path, scene, fake_run, monkeypatch):  # noqa: F811
    import taichi_cage.physics.runtime as runtime_mod

    monkeypatch.setattr(runtime_mod, "init", lambda **k: None)
    monkeypatch.setattr(checks, "taichi_arch", lambda: "x64")
    bad(capsys, _gpu_args(scene, tmp_path), "--arch gpu", "fell back to the CPU")
    assert not fake_run


def test_gpu_probe_kernel_compiles(taichi_runtime):
    """The probe itself is valid Taichi (here on the session's CPU runtime): on a GPU it can
    fail only for the backend's sake."""
    checks.gpu_kernel_check()
    assert checks.taichi_arch() in ("x64", "arm64")


def test_flag_problem_accepts_the_defaults(tmp_path):
    args = argparse.Namespace(out=str(tmp_path / "o"), workers=None, max_retries=2,
                              task_cpus=1.0, task_gpus=0.0)
    assert checks.flag_problem(args) is None


def test_every_path_that_builds_a_scene_refuses_its_size_first(tmp_path, no_taichi, monkeypatch):
    """The loader reads a scene's keys; whoever builds it next checks its sizes against
    ``limits.*`` before anything is allocated: the Python interface's solve and a sweep's
    plan (``run`` and ``validate``: the tests above), each with one line naming the key."""
    import taichi_cage as tc
    import taichi_cage.builders as builders
    import taichi_cage.run as run_mod
    from taichi_cage.sweep import expand

    def forbidden(*args, **kwargs):
        raise AssertionError("a scene above its limits was built")

    monkeypatch.setattr(builders, "build_structure", forbidden)
    monkeypatch.setattr(run_mod, "build_structure", forbidden)
    big = tc.load(MODEL, {"limits.max_nodes": 10})
    with pytest.raises(tc.SceneError, match=r"^scene: cage\.meshes_around/meshes_deep/"
                                            r"bottom_meshes_radial: about [\d,]+ nodes, above "
                                            r"limits\.max_nodes = 10 \("):
        tc.solve(big)
    sweep = tmp_path / "sweep.yaml"
    root = Path(__file__).resolve().parents[1]
    sweep.write_text(f"base: {root / MODEL}\ngroups:\n  - name: big\n"
                     "    set: {limits.max_nodes: 10}\n"
                     "    vary:\n      current.speed_m_s: [0.2, 0.3]\n")
    with pytest.raises(tc.SceneError, match=r"groups\.0 \(big\) current\.speed_m_s=0\.2: .*"
                                            r"above limits\.max_nodes = 10 \("):
        expand(sweep, tmp_path / "out")
