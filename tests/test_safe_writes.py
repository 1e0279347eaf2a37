"""No write goes through a link below the output root (taichi_cage/output/files.py): a link
planted in a run's folder, a run folder swapped for a link after the sweep was planned, or a
folder swapped while a file is written is refused with one line, and nothing lands at the
link's target."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import pytest

from taichi_cage import batch, cli, cluster
from taichi_cage import run as run_mod
from taichi_cage import sweep as sweep_mod
from taichi_cage.output import files
from taichi_cage.physics import runtime
from taichi_cage.scene import SceneError, load_scene
from taichi_cage.sweep import expand, run_sweep
from taichi_cage.sweep_table import row_status

ROOT = Path(__file__).resolve().parents[1]
MODEL_CAGE = ROOT / "scenes" / "model_cage.yaml"
COARSE = ["cage.meshes_around=8", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3"]


def _everything(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text
    return text


# --- the writer ---------------------------------------------------------------------------

@pytest.mark.parametrize("planted", ["link", "dangling link", "file"])
def test_a_link_or_file_below_the_root_is_refused_and_nothing_lands_at_its_target(tmp_path,
                                                                                 planted):
    root, outside = tmp_path / "out", tmp_path / "outside"
    (root / "run").mkdir(parents=True)
    outside.mkdir()
    where = root / "run" / "snapshots"
    if planted == "file":
        where.write_text("not a folder")
    else:
        where.symlink_to(outside if planted == "link" else tmp_path / "nowhere")
    with pytest.raises(files.UnsafeOutput) as err:
        files.write_text(where / "final.vtu", "data", root=root)
    text = _one_line(err.value)
    assert str(where) in text
    assert ("a link (to" in text) if planted != "file" else ("not a folder" in text)
    assert _everything(outside) == []
    assert not (tmp_path / "nowhere").exists()
    # the same with the root set around the call, as the run and the sweep set it
    with files.output_root(root), pytest.raises(files.UnsafeOutput):
        files.make_dirs(where / "deeper")
    assert _everything(outside) == []


def test_the_root_itself_may_be_a_link_and_missing_folders_are_made_below_it(tmp_path):
    real = tmp_path / "scratch"
    real.mkdir()
    root = tmp_path / "out"
    root.symlink_to(real)  # the user's own choice of output folder
    files.write_text(root / "a" / "b" / "x.txt", "ok", root=root)
    assert (real / "a" / "b" / "x.txt").read_text() == "ok"
    assert _everything(real) == ["a", "a/b", "a/b/x.txt"]  # no temporary left


@pytest.mark.parametrize("when", ["before the writer writes", "after the writer wrote"])
def test_a_folder_swapped_for_a_link_while_the_file_is_written_is_caught(tmp_path, when):
    root, outside = tmp_path / "out", tmp_path / "outside"
    snaps = root / "snapshots"
    snaps.mkdir(parents=True)
    outside.mkdir()

    def swap() -> None:  # what another process may do between the check and the write
        snaps.rename(root / "moved")
        snaps.symlink_to(outside)

    def writer(tmp: Path) -> None:
        if when == "before the writer writes":
            swap()
        tmp.write_text("snapshot")
        if when == "after the writer wrote":
            swap()

    with pytest.raises(files.UnsafeOutput, match="changed") as err:
        files.write_with(snaps / "final.vtu", writer, root=root)
    assert str(snaps) in _one_line(err.value)
    assert _everything(outside) == []
    assert _everything(root / "moved") == []  # the temporary file was removed


# --- runs and sweeps ----------------------------------------------------------------------

def _sweep_jobs(tmp_path: Path, out: Path):
    sweep = tmp_path / "sweep.yaml"
    sets = "".join(f"      {s.replace('=', ': ')}\n" for s in COARSE)
    sweep.write_text(f"base: {MODEL_CAGE}\ngroups:\n  - name: g\n    set:\n{sets}"
                     "      output.snapshots: 2\n    vary:\n      current.speed_m_s: [0.2]\n")
    return sweep, expand(sweep, out)


def test_a_snapshots_link_planted_as_a_sweep_run_starts_is_refused(tmp_path, monkeypatch):
    """The link appears in the run's folder after the sweep cleared it, as the run starts:
    the run fails with one line naming it, its row says failed, nothing is written there."""
    out, outside = tmp_path / "out", tmp_path / "outside"
    outside.mkdir()
    _, jobs = _sweep_jobs(tmp_path, out)
    folder = Path(jobs[0].out_dir)
    real_simulate = run_mod.simulate

    def planted_then_simulate(scene, out_dir=None, **kwargs):
        (Path(out_dir) / "snapshots").symlink_to(outside)
        return real_simulate(scene, out_dir, **kwargs)

    monkeypatch.setattr(run_mod, "simulate", planted_then_simulate)
    summary = batch.run_job(jobs[0], "snapshots")
    assert row_status(summary) == "failed"
    assert "snapshots is a link" in _one_line(summary["error"])
    assert _everything(outside) == []
    on_disk = json.loads((folder / "summary.json").read_text())
    assert on_disk["error"] == summary["error"]


def test_a_run_folder_replaced_by_a_link_after_planning_fails_its_row(tmp_path, monkeypatch):
    """Between planning and the run (the pool's start) the run's folder becomes a link out of
    ``--out``: the worker refuses it before writing anything, its row says failed."""
    out, outside = tmp_path / "out", tmp_path / "outside"
    outside.mkdir()
    for name in ("keep.txt", "summary.json"):  # a run's name too: never removed there
        (outside / name).write_text("theirs")
    sweep, _ = _sweep_jobs(tmp_path, out)
    real_run_jobs = sweep_mod.run_jobs

    def swapped_then_run(jobs, *args, **kwargs):
        folder = Path(jobs[0].out_dir)
        folder.parent.mkdir(parents=True, exist_ok=True)
        folder.symlink_to(outside)
        return real_run_jobs(jobs, *args, **kwargs)

    monkeypatch.setattr(sweep_mod, "run_jobs", swapped_then_run)
    run_sweep(sweep, out, workers=1, quiet=True)
    with open(out / "results.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert row["status"] == "failed"
    assert "is a link" in row["error"]
    assert _everything(outside) == ["keep.txt", "summary.json"]
    assert all(p.read_text() == "theirs" for p in outside.iterdir())


def test_the_ray_driver_writes_no_summary_through_a_run_folder_link(tmp_path):
    out, outside = tmp_path / "out", tmp_path / "outside"
    (out / "g").mkdir(parents=True)
    outside.mkdir()
    (out / "g" / "r").symlink_to(outside)
    job = batch.Job("scene.yaml", str(out / "g" / "r"), out_root=str(out))

    class FinishedTask:  # ray.get of a task that finished before the folder was swapped
        @staticmethod
        def get(ref):
            return {"converged": True, "diverged": False}

    summary = cluster._result(FinishedTask, None, job, 0)
    assert row_status(summary) == "failed"
    assert "is a link" in summary["error"]
    assert _everything(outside) == []


def _forbid_compiling(monkeypatch) -> None:
    def forbidden(*args, **kwargs):
        raise AssertionError("the run reached Taichi")

    monkeypatch.setattr(runtime, "init", forbidden)


def test_a_dangling_snapshots_link_is_refused_before_anything_compiles(tmp_path, monkeypatch,
                                                                       capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "snapshots").symlink_to(tmp_path / "nowhere")
    _forbid_compiling(monkeypatch)
    with pytest.raises(files.UnsafeOutput) as err:
        run_mod.run_scene(load_scene(MODEL_CAGE, COARSE), out, quiet=True, threads=1)
    assert isinstance(err.value, SceneError)
    assert f"{out / 'snapshots'} is a link (to {tmp_path / 'nowhere'})" in _one_line(err.value)
    assert not (tmp_path / "nowhere").exists()
    # the command line: one line, exit 2, whether --overwrite is given or not
    for extra in ([], ["--overwrite"]):
        if not os.path.lexists(out / "snapshots"):
            (out / "snapshots").symlink_to(tmp_path / "nowhere")
        monkeypatch.setattr(run_mod, "clear_run_outputs", lambda out: [], raising=False)
        args = ["run", str(MODEL_CAGE), "--out", str(out), "--quiet", "--threads", "1",
                *extra] + [a for s in COARSE for a in ("--set", s)]
        assert cli.main(args) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), lines
        assert "snapshots" in lines[0]
    assert not (tmp_path / "nowhere").exists()


def test_a_renders_link_is_refused_before_the_run(tmp_path, monkeypatch):
    out, outside = tmp_path / "run", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    (out / "renders").symlink_to(outside)
    _forbid_compiling(monkeypatch)
    with pytest.raises(files.UnsafeOutput, match="renders is a link"):
        run_mod.run_scene(load_scene(MODEL_CAGE, COARSE), out, render=True, quiet=True,
                          threads=1)
    assert _everything(outside) == []


# --- a normal run ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def normal_run(tmp_path_factory):
    """A run through the command line into an output folder that is itself a link."""
    base = tmp_path_factory.mktemp("normal")
    (base / "scratch").mkdir()
    (base / "out").symlink_to(base / "scratch")
    args = ["run", str(MODEL_CAGE), "--out", str(base / "out"), "--quiet", "--threads", "1",
            "--set", "output.snapshots=4"] + [a for s in COARSE for a in ("--set", s)]
    assert cli.main(args) == 0
    return base / "out"


def test_a_normal_run_writes_every_file_and_no_temporary(normal_run):
    names = _everything(normal_run)
    assert {"summary.json", "timeseries.csv", "snapshots", "snapshots/initial.vtu",
            "snapshots/final.vtu"} <= set(names)
    steps = [n for n in names if n.startswith("snapshots/step_")]
    assert 2 <= len(steps) <= 4  # thinned to the asked number (old ones removed)
    assert not [n for n in names if n.endswith(".tmp")]
    assert json.loads((normal_run / "summary.json").read_text())["converged"] is True
    assert oct((normal_run / "summary.json").stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def test_plots_go_through_no_link_in_the_run_folder(normal_run, tmp_path):
    from taichi_cage.output.plots import plot_run

    outside = tmp_path / "outside"
    outside.mkdir()
    (normal_run / "plots").symlink_to(outside)
    try:
        with pytest.raises(files.UnsafeOutput, match="plots is a link"):
            plot_run(normal_run)
        assert _everything(outside) == []
    finally:
        (normal_run / "plots").unlink()
    written = plot_run(normal_run)
    assert written and all(p.is_file() and p.parent == normal_run / "plots" for p in written)


def test_a_renders_link_in_a_run_folder_is_refused_before_any_image_is_drawn(normal_run,
                                                                            tmp_path,
                                                                            monkeypatch):
    from taichi_cage.output.render import runs as render_runs

    def forbidden(*args, **kwargs):
        raise AssertionError("an image was drawn")

    monkeypatch.setattr(render_runs, "decorated_image", forbidden)
    (normal_run / "renders").symlink_to(tmp_path / "nowhere")
    try:
        with pytest.raises(files.UnsafeOutput, match="renders is a link"):
            render_runs.render_run(normal_run, views=("side",))
    finally:
        (normal_run / "renders").unlink()
    assert not (tmp_path / "nowhere").exists()


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m
