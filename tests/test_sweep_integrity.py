"""Sweeps that stay inside --out, never reuse a stale or failed result, are checked whole before
the first run, stop cleanly on Ctrl-C and SIGTERM, survive a killed worker, and write a CSV that
a spreadsheet reads as data (issue 17)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from taichi_cage.batch import Job, pending_jobs, reusable
from taichi_cage.scene import SceneError
from taichi_cage.sweep import _plan, describe_size, expand, run_sweep, run_tag, size_estimate
from taichi_cage.sweep_table import ResultsTable, results_rows, write_results

ROOT = Path(__file__).resolve().parents[1]
MODEL_CAGE = ROOT / "scenes" / "model_cage.yaml"
COARSE_SET = """      cage.meshes_around: 12
      cage.meshes_deep: 4
      cage.bottom_meshes_radial: 3
      output.snapshots: 0
"""


def _sweep(tmp_path: Path, groups: str, name: str = "sweep.yaml") -> Path:
    p = tmp_path / name
    p.write_text(f"base: {MODEL_CAGE}\ngroups:\n{groups}")
    return p


def _group(name: str, vary: str, extra_set: str = "") -> str:
    # a key of extra_set replaces COARSE_SET's (a key given twice in one mapping is refused)
    given = {line.split(":")[0].strip() for line in extra_set.splitlines()}
    coarse = "".join(f"{line}\n" for line in COARSE_SET.splitlines()
                     if line.split(":")[0].strip() not in given)
    return f"  - name: {name}\n    set:\n{coarse}{extra_set}    vary:\n{vary}"


# --- folders ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["../../escaped_group", "/tmp/escaped_group", "..", ".hidden",
                                  "a/b", "x" * 65])
def test_group_names_outside_the_safe_alphabet_are_refused(tmp_path, name):
    sweep = _sweep(tmp_path, _group(json.dumps(name), "      current.speed_m_s: [0.2]\n"))
    with pytest.raises(SceneError, match=r"groups\.0\.name: .*letters, digits") as err:
        expand(sweep, tmp_path / "out")
    assert "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()


def test_values_with_path_parts_stay_inside_out(tmp_path):
    """A value with ``../`` or ``/`` (the scene name is free text) is percent-encoded into one
    folder name under OUT/group."""
    names = '      name: ["../../escaped", "/abs/path", "..", "a,b=c"]\n'
    sweep = _sweep(tmp_path, _group("g", names))
    out = tmp_path / "out"
    jobs = expand(sweep, out)
    root = out.resolve() / "g"
    for j in jobs:
        p = Path(j.out_dir)
        assert p.parent == root, p  # one level below the group folder, inside OUT
    assert [Path(j.out_dir).name for j in jobs] == [
        "name=..%2F..%2Fescaped", "name=%2Fabs%2Fpath", "name=..", "name=a%2Cb%3Dc"]


def test_group_folder_that_is_a_link_outside_out_is_refused(tmp_path):
    sweep = _sweep(tmp_path, _group("g", "      current.speed_m_s: [0.2]\n"))
    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (out / "g").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(SceneError, match="is not inside"):
        expand(sweep, out)


def test_distinct_values_get_distinct_folders_and_duplicates_are_refused(tmp_path,
                                                                          monkeypatch):
    speeds = "      current.speed_m_s: [0.2000001, 0.2000004, 0.2, 0.0, 1]\n"
    sweep = _sweep(tmp_path, _group("g", speeds))
    jobs = expand(sweep, tmp_path / "out")
    assert [Path(j.out_dir).name for j in jobs] == [
        "speed_m_s=0.2000001", "speed_m_s=0.2000004", "speed_m_s=0.2", "speed_m_s=0",
        "speed_m_s=1"]
    # 1 and 1.0 are one run: refused, as a value listed twice, and a text that YAML leaves a
    # string but the scene reads as the same number (another folder, the same scene)
    for k, values in enumerate(["[0.2000001, 0.2000004, 1, 1.0]", "[0.2, 0.3, 0.2]",
                                "[0.1, '1e-1']"]):
        dup = _sweep(tmp_path, _group("g", f"      current.speed_m_s: {values}\n"), f"{k}.yaml")
        with pytest.raises(SceneError, match="same (run folder|scene) as") as err:
            expand(dup, tmp_path / "out")
        assert "\n" not in str(err.value)
    # two varied keys with the same last part keep their full names
    assert run_tag({"a.weight_N": 1, "b.weight_N": 2}) == "a.weight_N=1,b.weight_N=2"
    # a long tag is cut and ends in a hash: still one folder per combination
    long = [run_tag({"name": "x" * 200 + str(i)}) for i in range(3)]
    assert len(set(long)) == 3 and all(len(t) <= 120 for t in long)
    # should two different scenes ever get one folder name, they are refused, never run there
    import taichi_cage.sweep as sweep_module

    monkeypatch.setattr(sweep_module, "run_tag", lambda params: "same")
    with pytest.raises(SceneError, match="same run folder as"):
        expand(sweep, tmp_path / "out")
    monkeypatch.undo()
    twice = _sweep(tmp_path, _group("g", "      current.speed_m_s: [0.2]\n")
                   + _group("g", "      current.speed_m_s: [0.3]\n"), "twice.yaml")
    with pytest.raises(SceneError, match=r"groups\.1\.name: 'g' is also groups\.0"):
        expand(twice, tmp_path / "out")


# --- checked before the first run ---------------------------------------------------------

def test_a_typo_in_a_key_stops_the_sweep_before_any_run(tmp_path):
    sweep = _sweep(tmp_path, _group("g", "      current.sped_m_s: [0.2, 0.3]\n"))
    out = tmp_path / "out"
    with pytest.raises(SceneError, match=r"groups\.0 \(g\) current\.sped_m_s=0\.2: .*sped_m_s"):
        run_sweep(sweep, out, quiet=True)
    assert not out.exists()  # nothing started, not even a folder
    bad_value = _sweep(tmp_path, _group("g", "      current.speed_m_s: [0.2, -5]\n"), "v.yaml")
    with pytest.raises(SceneError, match=r"current\.speed_m_s=-5"):
        run_sweep(bad_value, out, quiet=True)
    assert not out.exists()


def test_a_huge_sweep_needs_confirmation_and_says_its_size(tmp_path):
    values = list(range(1000))
    sweep = _sweep(tmp_path, _group("g", f"      cage.lower_rim.weight_in_water_N: {values}\n"
                                         f"      egg_net.sinker_weight_N: {values}\n"))
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match=r"1000000 runs \(g: 1000 x 1000\).*--yes"):
        run_sweep(sweep, tmp_path / "out", quiet=True)
    assert time.perf_counter() - t0 < 5  # refused at once, not after checking 10^6 scenes
    small = _sweep(tmp_path, _group("g", "      current.speed_m_s: [0.2, 0.3]\n"), "s.yaml")
    jobs, work, structures = _plan(small, tmp_path / "out")
    size = size_estimate(work, structures)
    # the steady solver's steps: solver.max_newton_steps (not the relaxation's max_iterations)
    assert size["runs"] == 2 and size["nodes_max"] > 0 and size["steps_max"] == 2000
    assert size["node_steps"] == 2 * size["nodes_max"] * 2000
    assert describe_size(size).startswith("2 runs x ")


# --- reuse only what is this run's clean result -------------------------------------------

def _fake_finished(job: Job, **extra) -> None:
    out = Path(job.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"converged": True, "diverged": False, "volume_ratio": 0.5, "drag_N": [1.0, 0, 0],
               "inputs": job.inputs, **extra}
    (out / "summary.json").write_text(json.dumps(summary))


def test_resume_reuses_only_clean_results_of_the_same_inputs(tmp_path):
    """Summaries written as the runs would: the reused rows are said so in the table; a changed
    ``set``, an interrupted, diverged or failed run, or a summary without inputs is run again."""
    vary = "      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6, 0.7]\n"
    sweep = _sweep(tmp_path, _group("g", vary))
    out = tmp_path / "out"
    jobs = expand(sweep, out)
    _fake_finished(jobs[0])
    _fake_finished(jobs[1], converged=False, interrupted=True, diverged=False)
    _fake_finished(jobs[2], converged=False, diverged=True, message="diverged at step 10")
    _fake_finished(jobs[3], converged=False, error="unstable time step")
    _fake_finished(jobs[4], inputs=None)  # a summary from before inputs were recorded
    _fake_finished(jobs[5], converged=False)  # ran to its iteration limit: a clean result
    results: dict[int, dict] = {}
    todo = pending_jobs(expand(sweep, out), results, None)
    assert todo == [1, 2, 3, 4]
    assert sorted(results) == [0, 5]
    rows = results_rows(jobs, results, every_job=True)
    assert [r["status"] for r in rows] == ["reused", "not started", "not started",
                                           "not started", "not started", "reused"]
    # the lower rim's weight changed in the group's set: nothing is reused
    changed = _sweep(tmp_path, _group("g", vary, "      cage.lower_rim.weight_in_water_N: 1\n"),
                     "changed.yaml")
    assert pending_jobs(expand(changed, out), {}, None) == [0, 1, 2, 3, 4, 5]
    # and a base scene edited the same way
    assert not reusable(expand(changed, out)[0], json.loads(
        (Path(jobs[0].out_dir) / "summary.json").read_text()))


def test_failed_rows_keep_their_error_in_the_table(tmp_path):
    jobs = [Job("s", str(tmp_path / "a"), [], {"group": "g"}),
            Job("s", str(tmp_path / "b"), [], {"group": "g"})]
    rows = results_rows(jobs, {0: {"converged": False, "diverged": True, "error": "diverged"},
                               1: {"converged": False, "interrupted": True,
                                   "error": "interrupted"}})
    assert [(r["status"], r["error"]) for r in rows] == [("failed", "diverged"),
                                                        ("interrupted", "interrupted")]


# --- the table ----------------------------------------------------------------------------

def test_cells_a_spreadsheet_would_run_are_escaped(tmp_path):
    path = tmp_path / "results.csv"
    write_results(path, [{"name": "=HYPERLINK(\"http://x\")", "a": "+1+cmd", "b": "@SUM(A1)",
                          "c": "-2", "d": -1.5, "e": "-cmd", "f": "plain", "g": "\tx"}])
    with open(path, newline="") as f:
        row = next(csv.DictReader(f))
    assert row == {"name": "'=HYPERLINK(\"http://x\")", "a": "'+1+cmd", "b": "'@SUM(A1)",
                   "c": "-2", "d": "-1.5", "e": "'-cmd", "f": "plain", "g": "'\tx"}


def test_the_table_is_rewritten_at_intervals_not_per_run(tmp_path):
    n = 3000
    jobs = [Job("s", str(tmp_path / str(k)), [], {"group": "g", "k": k}) for k in range(n)]
    table = ResultsTable(tmp_path / "results.csv", jobs)
    t0 = time.perf_counter()
    for k in range(n):
        table.add(k, {"converged": True, "volume_ratio": 0.5, "drag_N": [1.0, 0, 0]})
    rows = table.write(every_job=True)
    assert table.writes <= 3, table.writes
    assert time.perf_counter() - t0 < 10
    assert len(rows) == n
    with open(tmp_path / "results.csv", newline="") as f:
        assert sum(1 for _ in csv.DictReader(f)) == n


# --- stopping, and a killed worker (real runs of a tiny cage) -------------------------------

def _long_sweep(tmp_path: Path, speeds: str = "[0.1, 0.2, 0.3]") -> Path:
    # never converges (the relaxation with a tolerance far below reach): each run goes on
    # until it is stopped
    extra = ("      output.snapshots: 2\n      solver.kind: relaxation\n"
             "      solver.residual_tol_N: 1.0e-12\n      solver.volume_tol: 1.0e-14\n"
             "      solver.max_iterations: 100000000\n")
    return _sweep(tmp_path, _group("g", f"      current.speed_m_s: {speeds}\n", extra))


def _cli(sweep: Path, out: Path, *extra: str, new_session: bool = False) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "taichi_cage.cli", "sweep", str(sweep), "--out", str(out),
           "--quiet", *extra]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=new_session)


def _wait_for(pattern: str, root: Path, proc: subprocess.Popen, timeout: float = 240) -> Path:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        found = sorted(root.glob(pattern))
        if found:
            return found[0]
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    raise AssertionError(f"no {pattern} under {root}")


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_ctrl_c_and_sigterm_stop_the_sweep_and_leave_a_complete_table(tmp_path):
    """One worker, three long runs: the signal comes while the first run is in its solver. No
    other run starts, the first is stopped and marked interrupted, results.csv has every
    combination, one line says so, the exit code is 128 + the signal, and a resume reruns the
    interrupted run."""
    cases = {}
    for name, sig in (("term", signal.SIGTERM), ("int", signal.SIGINT)):
        (tmp_path / name).mkdir()
        sweep = _long_sweep(tmp_path / name)
        out = tmp_path / name / "out"
        cases[name] = (sig, sweep, out, _cli(sweep, out, "--workers", "1",
                                             new_session=sig == signal.SIGINT))
    for _name, (sig, _sweep_path, out, proc) in cases.items():
        _wait_for("g/*/snapshots/step_*.vtu", out, proc)
        if sig == signal.SIGINT:  # Ctrl-C in a terminal: the whole foreground process group
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
    t_signal = time.monotonic()
    for _name, (sig, sweep, out, proc) in cases.items():
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 128 + sig, (stdout, stderr)
        assert "Traceback" not in stderr, stderr
        lines = [ln for ln in stderr.splitlines() if ln.startswith("interrupted:")]
        assert len(lines) == 1 and signal.Signals(sig).name in lines[0], stderr
        assert "1 interrupted, 2 not started" in lines[0], lines
        rows = _rows(out)
        assert [r["status"] for r in rows] == ["interrupted", "not started", "not started"]
        started = [p.parent for p in out.glob("g/*/summary.json")]
        assert len(started) == 1  # the queued runs never started
        summary = json.loads((started[0] / "summary.json").read_text())
        assert summary["interrupted"] is True and summary["inputs"]["sha256"]
        assert pending_jobs(expand(sweep, out), {}, None) == [0, 1, 2]  # all to run again
    assert time.monotonic() - t_signal < 60


def test_a_run_asked_to_stop_keeps_its_state_and_one_asked_before_it_begins_never_starts(
        tmp_path, monkeypatch):
    """The Ray driver's stop (the whole path is tested in test_cluster.py): a run whose stop
    callback says so at a solver check stops as on Ctrl-C, keeping its time series and last
    state; a job whose stop file exists before it begins writes nothing and reads as not
    started; a job given a stop file asks for exactly that file."""
    from taichi_cage import run as run_module
    from taichi_cage.batch import run_job
    from taichi_cage.scene import load_scene

    job = expand(_long_sweep(tmp_path, "[0.1]"), tmp_path / "sweep")[0]  # never converges
    asked = []

    def third_check():
        asked.append(1)
        assert len(asked) <= 10, "the run went on after it was asked to stop"
        return len(asked) >= 3

    with pytest.raises(run_module.RunFailed, match="interrupted after step"):
        run_module.run_scene(load_scene(job.scene_path, job.overrides), tmp_path / "run",
                             quiet=True, threads=1, render=False, stop_requested=third_check)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["interrupted"] is True and len(asked) == 3
    assert (tmp_path / "run" / "snapshots" / "last_good.vtu").is_file()

    stop = tmp_path / ".stop-test"
    stop.touch()
    job = Job(job.scene_path, str(tmp_path / "queued"), job.overrides)
    assert run_job(job, "summaries", stop_file=str(stop))["cancelled"] is True
    assert not (tmp_path / "queued").exists()

    seen = {}

    def fake_run_scene(scene, out, **kwargs):
        seen["before"] = kwargs["stop_requested"]()
        stop.touch()
        seen["after"] = kwargs["stop_requested"]()
        return {"converged": True}

    stop.unlink()
    monkeypatch.setattr(run_module, "run_scene", fake_run_scene)
    run_job(job, "summaries", stop_file=str(stop))
    assert seen == {"before": False, "after": True}


def test_a_killed_worker_does_not_fail_the_queue(tmp_path):
    """SIGKILL to a worker in the middle of its run: the pool starts another worker, the run is
    retried, and the queued runs still run: every row converged."""
    sweep = _sweep(tmp_path, _group("g", "      current.speed_m_s: [0.2, 0.3, 0.4]\n",
                                    "      output.snapshots: 2\n"))
    out = tmp_path / "out"
    proc = _cli(sweep, out, "--workers", "2")
    _wait_for("g/*/snapshots/step_*.vtu", out, proc)
    workers = _spawned_workers(proc.pid)
    assert workers, "no worker process seen"
    os.kill(workers[0], signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, (stdout, stderr)
    rows = _rows(out)
    assert len(rows) == 3 and all(r["converged"] == "True" and r["status"] == "ran"
                                  for r in rows), rows
    # every run finished on a live worker (the killed run was done again elsewhere)
    pids = {json.loads(p.read_text()).get("worker_pid") for p in out.glob("g/*/summary.json")}
    assert workers[0] not in pids


def _children(pid: int) -> list[int]:
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(d.name))
    return kids


def _spawned_workers(driver: int) -> list[int]:
    """The driver's own worker processes (children started by multiprocessing's spawn)."""
    out = []
    for pid in _children(driver):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd:
            out.append(pid)
    return sorted(out)


def test_sweep_wide_overrides_reach_every_run_and_may_not_fight_the_groups(tmp_path):
    sweep = _sweep(tmp_path, _group("a", "      current.speed_m_s: [0.2, 0.3]\n")
                   + _group("b", "      cage.meshes_deep: [4]\n"))
    jobs = expand(sweep, tmp_path / "out", overrides=["solver.kind=relaxation"])
    assert len(jobs) == 3
    assert all(j.overrides[0] == "solver.kind=relaxation" for j in jobs)
    plain = {j.out_dir: j.inputs for j in expand(sweep, tmp_path / "out")}
    # the override is part of each run's inputs: a resume never reuses the other kind's result
    assert all(j.inputs["scene_sha256"] != plain[j.out_dir]["scene_sha256"] for j in jobs)
    with pytest.raises(SceneError, match=r"--set cage\.meshes_deep: .*groups\.0\.set \(a\)"):
        expand(sweep, tmp_path / "out", overrides=["cage.meshes_deep=5"])
    with pytest.raises(SceneError, match=r"--set current\.speed_m_s: .*groups\.0\.vary"):
        expand(sweep, tmp_path / "out", overrides=["current.speed_m_s=0.5"])
    with pytest.raises(SceneError, match=r"--set 'solver': expected dotted\.key=value"):
        expand(sweep, tmp_path / "out", overrides=["solver"])
    with pytest.raises(SceneError, match=r"solver\.kind"):
        expand(sweep, tmp_path / "out", overrides=["solver.kind=warp_drive"])
