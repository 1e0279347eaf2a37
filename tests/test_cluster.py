"""Sweeps on Ray (issue: sweeps on a cluster): same table as the process pool, a killed
worker's run retried on another worker, a sweep that resumes without repeating runs."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from taichi_cage.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[1]
SPEEDS = [0.1, 0.2, 0.3, 0.4]


def _sweep_file(tmp_path: Path) -> Path:
    p = tmp_path / "small_sweep.yaml"
    p.write_text(f"""base: {ROOT / "scenes" / "model_cage.yaml"}
groups:
  - name: model
    set:
      cage.meshes_around: 12
      cage.meshes_deep: 4
      cage.bottom_meshes_radial: 3
      output.snapshots: 2
      output.render: false
    vary:
      current.speed_m_s: {SPEEDS}
""")
    return p


def _table(out: Path) -> list[dict]:
    """results.csv without the wall times (the only column that may differ)."""
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return sorted(({k: v for k, v in r.items() if k != "wall_time_s"} for r in rows),
                  key=lambda r: float(r["current.speed_m_s"]))


@pytest.fixture(scope="module")
def pool_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pool")
    sweep = _sweep_file(tmp)
    run_sweep(sweep, tmp / "out", workers=2, quiet=True)
    return sweep, tmp / "out"


def _ray_tasks() -> list[int]:
    """PIDs of Ray workers now executing a run (Ray titles them ray::<function>), from
    /proc (no procps needed)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(b"ray::_task"):
                pids.append(int(d.name))
    return sorted(pids)


def _sweep_cli(sweep: Path, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "taichi_cage.cli", "sweep", str(sweep), "--out", str(out),
           "--backend", "ray", "--workers", "2", "--quiet", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _kill_first_running_task(proc: subprocess.Popen, timeout: float = 300) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        pids = _ray_tasks()
        if pids:
            time.sleep(0.5)  # let it get into the run (Taichi compiling, relaxing)
            try:
                os.kill(pids[0], signal.SIGKILL)
            except ProcessLookupError:
                continue
            return pids[0]
        time.sleep(0.05)
    raise AssertionError("no Ray task was seen running")


def test_ray_table_matches_the_pool_and_resumes(pool_sweep, tmp_path):
    sweep, pool_out = pool_sweep
    out = tmp_path / "ray"
    rows = run_sweep(sweep, out, workers=2, quiet=True, backend="ray", keep="summaries")
    assert len(rows) == len(SPEEDS) and all(r["converged"] is True for r in rows)
    assert _table(out) == _table(pool_out)
    # keep=summaries: only the summary and the time series stay in a run folder
    for run in (out / "model").iterdir():
        assert sorted(p.name for p in run.iterdir()) == ["summary.json", "timeseries.csv"]
    # a second call finds every run finished and runs none (no Ray is even started)
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("model/*/summary.json")}
    seen = []
    from taichi_cage.cluster import run_jobs_ray
    from taichi_cage.sweep import expand

    run_jobs_ray(expand(sweep, out), workers=2, on_result=lambda j, s, skipped:
                 seen.append(skipped))
    assert seen == [True] * len(SPEEDS)
    assert {p: p.stat().st_mtime_ns for p in out.glob("model/*/summary.json")} == stamps


def test_killed_worker_is_retried_and_the_sweep_completes(pool_sweep, tmp_path):
    sweep, pool_out = pool_sweep
    out = tmp_path / "ray_killed"
    proc = _sweep_cli(sweep, out)
    _kill_first_running_task(proc)
    log, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, log
    assert _table(out) == _table(pool_out)


def test_run_whose_worker_dies_is_a_failed_row_then_resumed(pool_sweep, tmp_path):
    sweep, pool_out = pool_sweep
    out = tmp_path / "ray_failed"
    proc = _sweep_cli(sweep, out, "--max-retries", "0")
    _kill_first_running_task(proc)
    log, _ = proc.communicate(timeout=600)
    assert proc.returncode == 3, log  # not every run converged
    rows = _table(out)
    assert len(rows) == len(SPEEDS)  # the sweep finished with the other rows
    failed = [r for r in rows if r["converged"] != "True"]
    assert len(failed) == 1 and "worker failed 1 times" in failed[0]["error"], failed
    good = {r["current.speed_m_s"] for r in rows} - {failed[0]["current.speed_m_s"]}
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("model/*/summary.json")}
    # resume: only the failed run is run again, and the table is then the pool's
    proc = _sweep_cli(sweep, out)
    log, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, log
    assert _table(out) == _table(pool_out)
    for p, t in stamps.items():
        assert p.stat().st_mtime_ns == t  # finished runs were not repeated
    assert len(stamps) == len(good)
