"""The Taichi runtime's set-up: a kernel-cache lock left by a killed process is cleared, so
later runs keep their compiled kernels (physics/runtime.py, ``STALE_CACHE_LOCK_S``)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from taichi_cage.physics import runtime


def _lock(directory, age_s: float) -> str:
    path = os.path.join(directory, "ticache.lock")
    open(path, "w").close()
    then = time.time() - age_s
    os.utime(path, (then, then))
    return path


def test_a_lock_left_by_a_killed_process_is_removed_and_a_live_one_kept(tmp_path):
    old = _lock(tmp_path, 10 * runtime.STALE_CACHE_LOCK_S)
    assert runtime.clear_stale_cache_lock(str(tmp_path))
    assert not os.path.exists(old)
    live = _lock(tmp_path, 0.1 * runtime.STALE_CACHE_LOCK_S)
    assert not runtime.clear_stale_cache_lock(str(tmp_path))
    assert os.path.exists(live)
    os.remove(live)
    assert not runtime.clear_stale_cache_lock(str(tmp_path))  # no lock at all


def test_taichi_records_its_kernels_in_a_cache_that_had_a_stale_lock(tmp_path):
    """The lock cleared is the one Taichi itself reads (its cache path from the environment):
    with it cleared, a kernel run in a fresh process is written to the cache, no warning."""
    cache = tmp_path / "ticache"
    cache.mkdir()
    _lock(cache, 10 * runtime.STALE_CACHE_LOCK_S)
    script = ("import taichi as ti\n"
              "from taichi_cage.physics import runtime\n"
              "runtime.init()\n"
              "f = ti.field(float, 4)\n"
              "@ti.kernel\n"
              "def fill():\n"
              "    for i in f:\n"
              "        f[i] = i\n"
              "fill()\n")
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache))
    program = tmp_path / "kernel.py"  # Taichi reads a kernel's source from its file
    program.write_text(script)
    done = subprocess.run([sys.executable, str(program)], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Lock" not in done.stderr, done.stderr
    assert "stale kernel-cache lock" in done.stderr
    assert any(p.suffix == ".tic" for p in cache.iterdir())
