"""Sweeps on a Ray cluster (``pip install taichi-cage[cluster]``).

One Ray task per run. Ray keeps its worker processes alive between tasks, so a worker
initialises Taichi once (:func:`taichi_cage.physics.runtime.init` is a no-op after the first
call with the same settings) and runs every job it is given in that runtime. Each task asks
for ``task_cpus`` CPUs (and ``task_gpus`` GPUs; with a GPU the run uses Taichi's GPU backend).

Results stream back with :func:`ray.wait` as they finish and go to the caller's ``on_result``
(the sweep rewrites ``results.csv`` atomically each time). A task whose worker process dies
(killed, out of memory) is retried by Ray on another worker up to ``max_retries`` times; after
that the run is recorded as failed with the reason, and the other results stand. The driver
writes the run's ``summary.json`` itself, so a sweep resumes (finished runs are skipped) even
when the workers' disks are not the driver's. On a real cluster the run folders of
``keep="snapshots"`` are written by the workers: give them a shared filesystem or keep only
summaries.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

from .batch import Job, finished_summary, pending_jobs, run_job
from .run import write_json

#: Ray's exceptions that mean the worker, not the run, failed (retried by Ray first)
_WORKER_FAILURES = ("WorkerCrashedError", "OutOfMemoryError", "NodeDiedError",
                    "ActorDiedError", "TaskUnschedulableError", "ObjectLostError")


class RayUnavailable(RuntimeError):
    """Ray is not installed; message says how to install it."""


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailable("the Ray backend needs Ray: pip install 'taichi-cage[cluster]'") \
            from exc
    return ray


def _task(job: Job, keep: str, arch: str) -> dict:
    summary = run_job(job, keep, arch)
    summary["worker_pid"] = os.getpid()
    return summary


def run_jobs_ray(jobs: Iterable[Job], *, address: str | None = None,
                 workers: int | None = None, task_cpus: float = 1.0, task_gpus: float = 0.0,
                 max_retries: int = 2, keep: str = "snapshots",
                 on_result: Callable[[Job, dict, bool], None] | None = None) -> list[dict]:
    """Run every unfinished job as a Ray task; returns summaries in job order.

    ``address``: None starts a local Ray instance with ``workers`` CPUs (default: all cores);
    ``"auto"``, ``"host:6379"`` or ``"ray://head:10001"`` joins a running cluster."""
    ray = _import_ray()
    jobs = list(jobs)
    results: dict[int, dict] = {}
    todo = pending_jobs(jobs, results, on_result)
    if not todo:
        return [results[k] for k in range(len(jobs))]
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers or os.cpu_count() or 1, include_dashboard=False,
                     log_to_driver=False, object_store_memory=100 * 1024**2)
    try:
        remote = ray.remote(_task).options(num_cpus=task_cpus, num_gpus=task_gpus,
                                           max_retries=max_retries, retry_exceptions=False)
        arch = "gpu" if task_gpus > 0 else "cpu"
        pending = {remote.remote(jobs[k], keep, arch): k for k in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            ref = ready[0]
            k = pending.pop(ref)
            try:
                summary = ray.get(ref)
            except Exception as exc:  # noqa: BLE001 - a failed task is a failed row
                summary = {"converged": False, "error": _failure_reason(exc, max_retries)}
            else:
                # the driver's copy marks the run finished for a resume
                if "error" not in summary and finished_summary(jobs[k].out_dir) is None:
                    write_json(Path(jobs[k].out_dir) / "summary.json", summary)
            results[k] = summary
            if on_result:
                on_result(jobs[k], summary, False)
    finally:
        if started_here:
            ray.shutdown()
    return [results[k] for k in range(len(jobs))]


def _failure_reason(exc: Exception, max_retries: int) -> str:
    name = type(exc).__name__
    first = (str(exc).strip().splitlines() or [""])[0][:200]
    if any(w in name for w in _WORKER_FAILURES):
        return f"worker failed {max_retries + 1} times ({name}): {first}"
    return f"{name}: {first}"
