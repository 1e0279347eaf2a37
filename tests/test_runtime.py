"""The Taichi runtime's set-up: a kernel-cache lock left by a killed process is cleared, so
later runs keep their compiled kernels (physics/runtime.py, ``STALE_CACHE_LOCK_S``)."""

from __future__ import annotations

import json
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


def test_a_worker_that_runs_job_after_job_does_not_grow(tmp_path):
    """A sweep's worker releases Taichi's runtime after every job (``run_job_in_worker``):
    it grows by less than 5 MB a run (docs/sweeps.md's claim; 1-2 MB measured), where without
    the release each run of this small model cage added 12-15 MB (fields and
    per-simulation kernels are never freed while a runtime lives). Run in its own process:
    the release frees every field of the process."""
    script = tmp_path / "worker.py"
    script.write_text(
        "import json, resource, sys\n"
        "from taichi_cage.batch import Job, run_job_in_worker\n"
        "from taichi_cage.physics import runtime\n"
        "sets = ['cage.meshes_around=12', 'cage.meshes_deep=4', 'output.snapshots=0',\n"
        "        'output.render=false']\n"
        "rows = []\n"
        "for k in range(3):\n"
        "    job = Job(sys.argv[1], f'{sys.argv[2]}/run{k}', sets)\n"
        "    summary = run_job_in_worker(job, 'summaries')\n"
        "    rows.append([bool(summary['converged']), runtime.current()['arch'],\n"
        "                 resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024])\n"
        "print(json.dumps(rows))\n")
    scene = os.path.join(os.path.dirname(__file__), "..", "scenes", "model_cage.yaml")
    done = subprocess.run([sys.executable, str(script), scene, str(tmp_path / "runs")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout.strip().splitlines()[-1])
    assert all(converged for converged, _, _ in rows)
    assert all(arch is None for _, arch, _ in rows)  # released after every job
    assert done.stdout.count("Starting on arch") == 1  # Taichi's banner at the first run only
    growth_mb = rows[-1][2] - rows[0][2]
    assert growth_mb < 5.0 * (len(rows) - 1), f"the worker grew by {growth_mb:.0f} MB"


def test_numpy_and_scipy_blas_run_on_one_thread_once_the_runtime_starts():
    """numpy's and scipy's OpenBLAS (one each, in their wheels) are held to one thread from
    the runtime's start: a second BLAS thread only spins on the solvers' small blocks (it
    took 40 % of a sweep worker's CPU), and the thread count changes BLAS's round-off."""
    import scipy.sparse.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    runtime.init("cpu", 1, "f64")
    blas = [lib for lib in threadpool_info() if lib["user_api"] == "blas"]
    assert len(blas) >= 2 and all(lib["num_threads"] == 1 for lib in blas), blas
