"""A sweep computes each run from the scene it hashed (frozen when it was planned), reuses a
result only for the same resolved scene and the same code, leaves no old file beside a new
result, folds -0.0 into 0.0 and writes strict JSON."""

from __future__ import annotations

import copy
import csv
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import taichi_cage.run_inputs as run_inputs
import taichi_cage.sweep as sweep_module
from taichi_cage.batch import Job, finished_summary, pending_jobs, reusable, run_job, write_summary
from taichi_cage.run_inputs import scene_inputs
from taichi_cage.scene import SceneError, load_scene, scene_from_dict
from taichi_cage.scene.loader import assign
from taichi_cage.sweep import expand, run_sweep

ROOT = Path(__file__).resolve().parents[1]
MODEL_CAGE = ROOT / "scenes" / "model_cage.yaml"
COARSE = ["cage.meshes_around=8", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3",
          "output.snapshots=0"]
SPEEDS = [0.2, 0.3]


def _base(tmp_path: Path) -> Path:
    base = tmp_path / "base.yaml"
    base.write_text(MODEL_CAGE.read_text())
    return base


def _sweep(tmp_path: Path, base: Path, speeds=SPEEDS, extra_set: str = "",
           name: str = "sweep.yaml") -> Path:
    sets = "".join(f"      {s.replace('=', ': ')}\n" for s in COARSE)
    p = tmp_path / name
    p.write_text(f"base: {base}\ngroups:\n  - name: g\n    set:\n{sets}{extra_set}"
                 f"    vary:\n      current.speed_m_s: {json.dumps(speeds)}\n")
    return p


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def _edit(base: Path) -> None:
    """The issue's edit: the sinkers 5.35 -> 50 N and the scene's name."""
    text = base.read_text()
    assert "weight_in_water_N: 5.35" in text and "name: model_cage_lader" in text
    base.write_text(text.replace("weight_in_water_N: 5.35", "weight_in_water_N: 50.0")
                    .replace("name: model_cage_lader", "name: edited_cage"))


# --- the base scene edited while the sweep runs -------------------------------------------

def test_an_edit_to_the_base_scene_during_the_sweep_reaches_no_run(tmp_path, monkeypatch):
    """The base file is edited after the sweep was planned and before its worker starts; the
    runs still compute the planned (original) scene, and after the file is put back a resume
    reuses every row, each holding the original scene's results (a direct run's)."""
    from taichi_cage.run import simulate

    base = _base(tmp_path)
    original = base.read_text()
    sweep, out = _sweep(tmp_path, base), tmp_path / "out"
    launch = sweep_module.run_jobs

    def edit_then_launch(jobs, *args, **kwargs):
        _edit(base)  # planned already: the jobs hold their scenes
        return launch(jobs, *args, **kwargs)

    monkeypatch.setattr(sweep_module, "run_jobs", edit_then_launch)
    first = run_sweep(sweep, out, workers=1, quiet=True)
    monkeypatch.undo()
    assert [r["status"] for r in first] == ["ran", "ran"]
    base.write_text(original)
    again = run_sweep(sweep, out, workers=1, quiet=True)
    assert [r["status"] for r in again] == ["reused", "reused"]
    rows = _rows(out)
    direct = {}
    for speed in SPEEDS:
        scene = load_scene(base, COARSE + [f"current.speed_m_s={speed}"])
        direct[speed] = simulate(scene, None, quiet=True, threads=1).summary["volume_ratio"]
    # to the steady solver's resolution (0.01 pp of volume from starts perturbed by 1e-9,
    # tests/test_newton_balance.py), which the sweep's worker threads may round differently;
    # the edited scene's rows are 14-31 % away
    for r, speed in zip(rows, SPEEDS, strict=True):
        assert float(r["volume_ratio"]) == pytest.approx(direct[speed], rel=1e-4), (r, direct)
    assert {r["scene"] for r in rows} == {"model_cage_lader"}  # never the edited scene's name


def test_a_worker_runs_the_frozen_scene_not_the_file(tmp_path, monkeypatch):
    """What a worker is handed is the planned scene itself: with the file since changed (or
    gone), the run computes the planned scene and records its hash."""
    from taichi_cage import run as run_module

    base = _base(tmp_path)
    job = expand(_sweep(tmp_path, base), tmp_path / "out")[0]
    planned = load_scene(base, job.overrides)
    _edit(base)
    seen = []

    def fake_run_scene(scene, out, **kwargs):
        seen.append(scene)
        return {"converged": True}

    monkeypatch.setattr(run_module, "run_scene", fake_run_scene)
    summary = run_job(job, "summaries")
    base.unlink()
    run_job(job, "summaries")
    assert seen == [planned, planned]
    assert summary["inputs"]["sha256"] == scene_inputs(planned, job.overrides)["sha256"]


# --- what the reuse hash covers -----------------------------------------------------------

def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list) and node:
        for i, v in enumerate(node):
            yield from _leaves(v, (*path, str(i)))
    else:
        yield path, node


def _changed(v):
    """Other values for a leaf, the first the scene accepts is used."""
    if isinstance(v, bool):
        return [not v]
    if isinstance(v, int):
        return [v + 1, v - 1, v * 2]
    if isinstance(v, float):
        return [v * 1.01, v + 0.01, v * 0.99, v - 0.01, v * 2 + 1, v * 0.5 + 1e-4]
    if isinstance(v, str):
        return [v + "x"]
    return [1.0, 0.5, 10.0, 1, True, "x", []]  # None or an empty list


def test_every_value_of_the_resolved_scene_changes_the_reuse_hash():
    """Mutation check: each leaf of the resolved scene (the file's values, the defaults, the
    overrides), changed to another valid value, gives another hash, so its run reruns."""
    scene = load_scene(MODEL_CAGE, COARSE)
    data = json.loads(scene.model_dump_json())
    want = scene_inputs(scene, COARSE)
    summary = {"converged": True, "inputs": want}
    leaves = list(_leaves(data))
    changed = 0
    for path, value in leaves:
        tries = [c for c in _changed(value) if c != value]
        for new in tries:
            try:
                other = scene_from_dict(assign(copy.deepcopy(data), ".".join(path), new))
            except SceneError as exc:
                # a choice of names: the others it lists
                if isinstance(value, str) and "Input should be" in str(exc) and len(tries) == 1:
                    tries += [c for c in re.findall(r"'([^']*)'", str(exc).split(
                        "Input should be", 1)[1]) if c != value][:3]
                continue
            job = Job("s", "o", COARSE, inputs=scene_inputs(other, COARSE))
            assert not reusable(job, summary), path
            changed += 1
            break
    # 134 of 148 (the steady solver's own keys): the rest cannot change alone (an empty list
    # or None needing a structure, a key another one rules, such as the fixed collar, or
    # solver.kind beside the steady solver's keys)
    assert len(leaves) > 140 and changed > 0.9 * len(leaves), (changed, len(leaves))


def _finish_all(jobs: list[Job]) -> None:
    for job in jobs:
        out = Path(job.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(
            {"converged": True, "volume_ratio": 0.5, "inputs": job.inputs}))


def _todo(sweep: Path, out: Path, overrides=()) -> list[int]:
    return pending_jobs(expand(sweep, out, overrides=overrides), {}, None)


def test_reuse_needs_the_same_resolved_scene_and_the_same_code(tmp_path, monkeypatch):
    base = _base(tmp_path)
    original = base.read_text()
    sweep, out = _sweep(tmp_path, base, [0.2, 0.3, 0.4]), tmp_path / "out"
    jobs = expand(sweep, out)
    _finish_all(jobs)
    assert _todo(sweep, out) == []
    # comments, blank lines and another order of the keys: the same resolved scene
    lines = original.splitlines()
    reordered = "\n".join(["# a comment", ""] + [ln + "   # note" if ln.startswith("name:")
                                                  else ln for ln in lines[1:]] + [lines[0]])
    base.write_text(reordered + "\n")
    assert load_scene(base) == load_scene(MODEL_CAGE)
    assert _todo(sweep, out) == []
    # any value of the base file, of the group's set, of the sweep's --set: every run reruns
    base.write_text(original.replace("weight_in_water_N: 5.35", "weight_in_water_N: 5.36"))
    assert _todo(sweep, out) == [0, 1, 2]
    base.write_text(original)
    assert _todo(_sweep(tmp_path, base, [0.2, 0.3, 0.4],
                        "      solver.displacement_tol_m: 2.0e-6\n", "set.yaml"),
                  out) == [0, 1, 2]
    assert _todo(sweep, out, ["water.density_kg_m3=1026"]) == [0, 1, 2]
    # one run's folder holding a result of another scene (the file edited while it ran)
    _edit(base)
    other = expand(sweep, out)[1]
    base.write_text(original)
    (Path(other.out_dir) / "summary.json").write_text(json.dumps(
        {"converged": True, "inputs": other.inputs}))
    assert _todo(sweep, out) == [1]
    _finish_all(jobs)
    # other code: another source hash, or another version, reruns every run
    monkeypatch.setattr(run_inputs, "source_sha256", lambda: "0" * 64)
    assert _todo(sweep, out) == [0, 1, 2]
    monkeypatch.undo()
    assert _todo(sweep, out) == []
    monkeypatch.setattr(run_inputs, "package_version", lambda: "9.9.9")
    assert _todo(sweep, out) == [0, 1, 2]


def test_the_source_hash_covers_every_source_file_of_the_package(tmp_path, monkeypatch):
    """Computed once per process, over each .py file's path and bytes."""
    first = run_inputs.source_sha256()
    assert run_inputs.source_sha256() is first  # once per process
    package = tmp_path / "taichi_cage"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_bytes(b"x = 1\n")
    (package / "sub" / "b.py").write_bytes(b"# b\n")
    (package / "data.txt").write_text("not source")
    hashes = []
    for change in (None, ("a.py", b"x = 1 \n"), ("sub/b.py", b"# c\n"), ("data.txt", b"y")):
        if change:
            (package / change[0]).write_bytes(change[1])
        monkeypatch.setattr(run_inputs, "__file__", str(package / "run_inputs.py"))
        monkeypatch.setattr(run_inputs, "_SOURCE_SHA", [])
        hashes.append(run_inputs.source_sha256())
    assert len(set(hashes[:3])) == 3 and hashes[3] == hashes[2]


# --- -0.0 ---------------------------------------------------------------------------------

def test_minus_zero_is_zero_one_folder_and_one_run(tmp_path):
    base = _base(tmp_path)
    with pytest.raises(SceneError, match="same run folder as") as err:
        expand(_sweep(tmp_path, base, [0.0, -0.0]), tmp_path / "out")
    assert "\n" not in str(err.value)
    minus = expand(_sweep(tmp_path, base, [-0.0]), tmp_path / "out")[0]
    plus = expand(_sweep(tmp_path, base, [0.0]), tmp_path / "out")[0]
    assert Path(minus.out_dir).name == "speed_m_s=0" == Path(plus.out_dir).name
    assert minus.inputs == plus.inputs and minus.label == plus.label
    assert math.copysign(1.0, minus.label["current.speed_m_s"]) == 1.0


# --- stale files --------------------------------------------------------------------------

def _old_run(folder: Path) -> None:
    for name in ("snapshots/final.vtu", "snapshots/step_00000200.vtu", "renders/side.png",
                 "plots/residual.png", "timeseries.csv", "summary.json",
                 "without_egg_net/summary.json"):
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text("old")
    (folder / "notes.txt").write_text("the user's")


@pytest.mark.parametrize("keep", ["summaries", "snapshots"])
def test_a_rerun_removes_the_old_outputs_of_its_folder(tmp_path, monkeypatch, keep):
    """A rerun (a resume, a changed input) leaves no file of the previous run beside the new
    summary (the old final.vtu would render the old shape); a file not a run's is kept."""
    from taichi_cage import run as run_module

    job = expand(_sweep(tmp_path, _base(tmp_path)), tmp_path / "out")[0]
    folder = Path(job.out_dir)
    _old_run(folder)

    def fake_run_scene(scene, out, **kwargs):
        (Path(out) / "timeseries.csv").write_text("new")
        return {"converged": True}

    monkeypatch.setattr(run_module, "run_scene", fake_run_scene)
    run_job(job, keep)
    left = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))
    assert left == ["notes.txt", "summary.json", "timeseries.csv"]
    assert (folder / "timeseries.csv").read_text() == "new"


def test_run_overwrite_clears_every_output_of_the_old_run(tmp_path):
    from taichi_cage.cli import UsageError, _prepare_out

    out = tmp_path / "run"
    (out / "plots").mkdir(parents=True)
    (out / "plots" / "residual.png").write_text("old")
    with pytest.raises(UsageError, match=r"holds another run \(plots\).*--overwrite"):
        _prepare_out(out, overwrite=False)
    _old_run(out)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "side.png").write_text("theirs")
    shutil.rmtree(out / "renders")
    (out / "renders").symlink_to(outside)  # a link among the outputs: removed, not followed
    _prepare_out(out, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert (outside / "side.png").read_text() == "theirs"


def test_run_out_into_a_sweeps_folder_is_refused(tmp_path, capsys):
    from taichi_cage.cli import main

    root = tmp_path / "sweep"
    (root / "g" / "speed_m_s=0.2").mkdir(parents=True)
    (root / "results.csv").write_text("group,status\r\ng,ran\r\n")
    (root / "g" / "speed_m_s=0.2" / "summary.json").write_text("{}")
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    for extra in ([], ["--overwrite"]):
        code = main(["run", str(MODEL_CAGE), "--out", str(root), "--quiet", *extra,
                     *(a for s in COARSE for a in ("--set", s))])
        err = capsys.readouterr().err.strip()
        assert code == 2 and "\n" not in err, err
        assert f"--out {root}: is a sweep's folder (results.csv)" in err
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before


# --- strict JSON --------------------------------------------------------------------------

def _strict(text: str):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")

    return json.loads(text, parse_constant=refuse)


def test_summaries_are_strict_json_with_null_for_a_missing_value(tmp_path, monkeypatch):
    """A NaN (a value that does not exist, e.g. a volume without volume rings) is written as
    null, the way run_scene's own summary.json has it, and a reused row reads it as the
    row that ran showed it."""
    from taichi_cage import run as run_module

    path = tmp_path / "summary.json"
    write_summary(path, {"volume_ratio": math.nan, "drag_N": [1.0, math.inf, np.float64("nan")],
                         "n": np.int64(3), "ok": np.bool_(True)})
    assert _strict(path.read_text()) == {"volume_ratio": None, "drag_N": [1.0, None, None],
                                         "n": 3, "ok": True}
    job = expand(_sweep(tmp_path, _base(tmp_path)), tmp_path / "out")[0]
    monkeypatch.setattr(run_module, "run_scene",
                        lambda scene, out, **kw: {"converged": True, "volume_ratio": math.nan})
    summary = run_job(job, "summaries")
    on_disk = _strict((Path(job.out_dir) / "summary.json").read_text())
    assert summary["volume_ratio"] is None and on_disk["volume_ratio"] is None
    assert finished_summary(job.out_dir)["inputs"] == summary["inputs"]


def test_the_table_reads_null_where_a_summary_has_no_value():
    """results.csv from a summary with nulls (a NaN written strictly): empty cells, and the
    largest line tension over the lines that have one."""
    from taichi_cage.sweep_table import results_rows

    stats = {"anchor_tension_a_N": {"max": None, "min": None},
             "anchor_tension_b_N": {"max": 5.0, "min": 1.0},
             "fairlead_tension_a_N": {"max": None, "min": None}}
    jobs = [Job("s", "a", [], {"group": "g"})]
    (row,) = results_rows(jobs, {0: {"completed": True, "volume_ratio": None,
                                     "drag_N": [None, 0.0, 0.0], "statistics": stats}})
    assert row["max_anchor_tension_N"] == 5.0 and row.get("max_fairlead_tension_N", "") == ""
    assert row["volume_ratio"] is None and row["drag_x_N"] is None
