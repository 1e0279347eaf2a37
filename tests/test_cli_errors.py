"""Every command answers unusable input with one ``error:`` line and exit code 2, never a
traceback: flags that do not apply, folders with nothing to render or plot, output folders
that cannot take a run or hold another one (replaced only with ``--overwrite``)."""

from __future__ import annotations

import json
import os

import pytest

import taichi_cage.run as run_mod
from taichi_cage import __version__
from taichi_cage.cli import main

SCENE = ("name: tiny\ncage:\n  meshes_around: 12\n  meshes_deep: 4\n"
         "  bottom_meshes_radial: 4\noutput:\n  snapshots: 0\n")


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE)
    return path


@pytest.fixture
def fake_run(monkeypatch):
    """``run_scene`` replaced by one that writes a summary and a snapshot (no Taichi)."""
    calls = []

    def run_scene(scene, out, **kwargs):
        from pathlib import Path

        out = Path(out)
        (out / "snapshots").mkdir(parents=True, exist_ok=True)
        (out / "snapshots" / "final.vtu").write_text("new")
        (out / "summary.json").write_text(json.dumps({"converged": True}))
        calls.append(out)
        return {"converged": True}

    monkeypatch.setattr(run_mod, "run_scene", run_scene)
    return calls


def bad(capsys, argv, *needles):
    code = main(argv)
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2, (code, err)
    assert err.startswith("error: ") and "\n" not in err, err
    assert "Traceback" not in captured.err
    for needle in needles:
        assert needle in err, err
    return err


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"taichi-cage {__version__}"


def test_compare_without_egg_net_needs_an_egg_net(capsys, tmp_path, scene, fake_run):
    bad(capsys, ["run", str(scene), "--out", str(tmp_path / "o"), "--quiet",
                 "--compare-without-egg-net"], "--compare-without-egg-net", "no egg net")
    assert not fake_run and not (tmp_path / "o").exists()


def test_out_naming_a_file(capsys, tmp_path, scene, fake_run):
    target = tmp_path / "file.txt"
    target.write_text("x")
    bad(capsys, ["run", str(scene), "--out", str(target), "--quiet"], "is a file")
    assert not fake_run


def test_out_in_a_folder_that_cannot_be_written(capsys, tmp_path, scene, fake_run,
                                                monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() == 0:  # root writes anywhere: make the permission check say no
        real = os.access
        monkeypatch.setattr(os, "access",
                            lambda p, mode: False if str(p) == str(ro) else real(p, mode))
    else:
        ro.chmod(0o500)
    try:
        bad(capsys, ["run", str(scene), "--out", str(ro / "run"), "--quiet"],
            "is not writable")
    finally:
        ro.chmod(0o700)
    assert not fake_run


def test_out_holding_a_run_needs_overwrite(capsys, tmp_path, scene, fake_run):
    """Into a finished run: refused; with --overwrite the old run's files are removed before
    the new run writes (no old snapshot left to mix with the new ones); other files stay."""
    out = tmp_path / "o"
    (out / "snapshots").mkdir(parents=True)
    (out / "snapshots" / "step_00000500.vtu").write_text("old")
    (out / "snapshots" / "final.vtu").write_text("old")
    (out / "summary.json").write_text("{}")
    (out / "notes.txt").write_text("mine")
    bad(capsys, ["run", str(scene), "--out", str(out), "--quiet"], "holds another run",
        "--overwrite")
    assert not fake_run and (out / "snapshots" / "step_00000500.vtu").exists()
    assert main(["run", str(scene), "--out", str(out), "--quiet", "--overwrite"]) == 0
    assert fake_run == [out]
    assert sorted(p.name for p in (out / "snapshots").iterdir()) == ["final.vtu"]
    assert (out / "snapshots" / "final.vtu").read_text() == "new"
    assert (out / "notes.txt").read_text() == "mine"


def test_overlay_needs_two_folders(capsys, tmp_path):
    bad(capsys, ["render", "--overlay", str(tmp_path)], "--overlay needs two or more")


def test_render_a_folder_without_final_snapshot(capsys, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    bad(capsys, ["render", str(empty)], "no snapshots/final.vtu to render", "not a run folder")
    stopped = tmp_path / "stopped"
    (stopped / "snapshots").mkdir(parents=True)
    (stopped / "snapshots" / "last_good.vtu").write_text("")
    (stopped / "summary.json").write_text("{}")
    bad(capsys, ["render", str(stopped)], "no snapshots/final.vtu", "--which last_good")
    bad(capsys, ["render", str(tmp_path / "missing")], "no such run folder")


def test_grid_on_a_sweep_that_is_not_the_egg_net_study(capsys, tmp_path):
    sweep = tmp_path / "sweep"
    run = sweep / "speeds" / "current.speed_m_s=0.2"
    (run / "snapshots").mkdir(parents=True)
    (run / "snapshots" / "final.vtu").write_text("")
    bad(capsys, ["render", "--grid", str(sweep)], "no group folder 'egg_net'")
    bad(capsys, ["render", "--grid", "--group", "speeds", str(sweep)],
        "no finished runs in 'speeds' named by speed_m_s and sinker_weight_N")


def test_plot_without_results_csv(capsys, tmp_path):
    bad(capsys, ["plot", str(tmp_path)], "no results.csv")


def test_plot_a_runs_time_series(capsys, tmp_path):
    ts = tmp_path / "timeseries.csv"
    ts.write_text("iteration,volume_m3\n0,1.0\n")
    bad(capsys, ["plot", str(ts)], "a run's time series", "no 'converged' column")


def test_plot_with_nothing_converged(capsys, tmp_path):
    csv_path = tmp_path / "results.csv"
    csv_path.write_text("group,converged,volume_ratio\ncage_only,False,0.9\n")
    bad(capsys, ["plot", str(tmp_path)], "no converged runs to plot")
