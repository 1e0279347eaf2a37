"""Sweeps on Ray (issue: sweeps on a cluster): same table as the process pool, a killed
worker's run retried on another worker, a sweep that resumes without repeating runs; a local
Ray listens on loopback only, with token authentication (issue 17). Only processes these tests
started are signalled."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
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


def _table(out: Path, drop: tuple[str, ...] = ("wall_time_s",)) -> list[dict]:
    """results.csv without the wall times (the only column that may differ between runs of
    the same inputs; ``status`` too after a resume)."""
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return sorted(({k: v for k, v in r.items() if k not in drop} for r in rows),
                  key=lambda r: float(r["current.speed_m_s"]))


@pytest.fixture(scope="module")
def pool_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pool")
    sweep = _sweep_file(tmp)
    run_sweep(sweep, tmp / "out", workers=2, quiet=True)
    return sweep, tmp / "out"


def _descendants(root: int) -> list[int]:
    """``root`` and every process below it, from /proc (no procps needed)."""
    kids: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            kids.setdefault(int(stat.rsplit(")", 1)[1].split()[1]), []).append(int(d.name))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo += kids.get(pid, [])
    return out


def _ray_tasks(driver: int) -> list[int]:
    """PIDs of the Ray workers below ``driver`` now executing a run (Ray titles them
    ray::<function>): never another user's Ray on a shared machine."""
    pids = []
    for pid in _descendants(driver):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if cmd.startswith(b"ray::_task"):
            pids.append(pid)
    return sorted(pids)


def _listening(pids: list[int]) -> set[tuple[str, int]]:
    """(address, port) of the TCP sockets in LISTEN state held by ``pids``."""
    import socket

    inodes = set()
    for pid in pids:
        try:
            fds = list(Path(f"/proc/{pid}/fd").iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = set()
    for name, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        for line in Path(f"/proc/net/{name}").read_text().splitlines()[1:]:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A: LISTEN
                continue
            hexip, port = f[1].split(":")
            raw = bytes.fromhex(hexip)
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            found.add((socket.inet_ntop(family, raw), int(port, 16)))
    return found


LOOPBACK = {"127.0.0.1", "::1", "::ffff:127.0.0.1"}


def _sweep_cli(sweep: Path, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "taichi_cage.cli", "sweep", str(sweep), "--out", str(out),
           "--backend", "ray", "--workers", "2", "--quiet", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _kill_first_running_task(proc: subprocess.Popen, timeout: float = 300) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        pids = _ray_tasks(proc.pid)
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
    # while the sweep runs: every socket that this process and the Ray it starts listen on,
    # and the environment of those processes
    seen_sockets: set = set()
    auth_modes: set = set()
    done = threading.Event()

    def watch():
        while not done.is_set():
            pids = _descendants(os.getpid())
            seen_sockets.update(_listening(pids))
            for pid in pids[1:]:
                try:
                    env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
                except OSError:
                    continue
                auth_modes.update(e for e in env if e.startswith(b"RAY_AUTH_MODE="))
            time.sleep(0.5)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        rows = run_sweep(sweep, out, workers=2, quiet=True, backend="ray", keep="summaries")
    finally:
        done.set()
        watcher.join()
    assert len(rows) == len(SPEEDS) and all(r["converged"] is True for r in rows)
    assert _table(out) == _table(pool_out)
    # a local Ray is bound to loopback (GCS, raylet, object manager, workers, this driver) and
    # started with token authentication
    assert len(seen_sockets) >= 3, seen_sockets
    assert {addr for addr, _ in seen_sockets} <= LOOPBACK, seen_sockets
    assert auth_modes == {b"RAY_AUTH_MODE=token"}, auth_modes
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
    assert _table(out, ("wall_time_s", "status")) == _table(pool_out, ("wall_time_s", "status"))
    status = {r["current.speed_m_s"]: r["status"] for r in _table(out)}
    assert status == {s: ("ran" if s == failed[0]["current.speed_m_s"] else "reused")
                      for s in status}
    for p, t in stamps.items():
        assert p.stat().st_mtime_ns == t  # finished runs were not repeated
    assert len(stamps) == len(good)


def test_sigterm_to_the_ray_driver_stops_the_sweep_with_a_complete_table(tmp_path):
    """One Ray worker, three runs that would not converge for minutes: SIGTERM to the driver
    while the first is in its solver cancels the queued ones and stops the running one, which
    keeps its state (its time series and its last state on disk, not a summary that says the
    state was lost); results.csv has every combination; exit code 128 + 15; the stop file is
    gone."""
    sweep = tmp_path / "long.yaml"
    # the relaxation with a tolerance far below reach never converges (Newton, the scene's
    # solver, would finish the tiny cage within a second of its first snapshot and race the
    # signal: a run that finished as it was cancelled read as never started)
    sweep.write_text(_sweep_file(tmp_path).read_text().replace(
        "output.snapshots: 2\n", "output.snapshots: 2\n      solver.kind: relaxation\n"
        "      solver.residual_tol_N: 1.0e-12\n      solver.volume_tol: 1.0e-14\n"
        "      solver.max_iterations: 100000000\n").replace(str(SPEEDS), "[0.1, 0.2, 0.3]"))
    out = tmp_path / "ray_term"
    cmd = [sys.executable, "-m", "taichi_cage.cli", "sweep", str(sweep), "--out", str(out),
           "--backend", "ray", "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not list(out.glob("model/*/snapshots/step_*.vtu")):
        assert proc.poll() is None and time.monotonic() - t0 < 300, proc.communicate()
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, (stdout, stderr)
    assert "interrupted: stopped by SIGTERM: 1 interrupted, 2 not started" in stderr, stderr
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["status"] for r in rows] == ["interrupted", "not started", "not started"]
    summaries = list(out.glob("model/*/summary.json"))
    assert len(summaries) == 1 and '"interrupted": true' in summaries[0].read_text()
    summary = json.loads(summaries[0].read_text())
    assert summary["error"].startswith("interrupted after step"), summary["error"]
    run = summaries[0].parent
    assert (run / "snapshots" / "last_good.vtu").is_file() and (run / "timeseries.csv").is_file()
    assert not list(out.rglob(".stop-*"))


def test_task_lookup_sees_only_this_drivers_processes():
    """A process titled like a Ray task that this test did not start below the driver (here a
    detached ``ray::_task`` decoy, as another user's Ray would be) is never picked."""
    start = ("import subprocess; print(subprocess.Popen(['ray::_task', '60'], "
             "executable='/bin/sleep', start_new_session=True, stdout=subprocess.DEVNULL, "
             "stderr=subprocess.DEVNULL).pid)")
    decoy = int(subprocess.run([sys.executable, "-c", start], check=True, capture_output=True,
                               text=True).stdout)  # its parent has exited: not below us
    try:
        assert Path(f"/proc/{decoy}/cmdline").read_bytes().startswith(b"ray::_task")
        assert decoy not in _descendants(os.getpid())  # detached: not ours
        assert _ray_tasks(os.getpid()) == []
    finally:
        os.kill(decoy, signal.SIGKILL)
