"""Run many scenes in parallel worker processes (one Taichi runtime per worker).

Each job is a scene file plus ``--set`` overrides and an output folder. A job whose folder
already holds a finished ``summary.json`` is not run again, so an interrupted batch resumes.
Workers are separate processes started with ``spawn``: Taichi keeps one runtime per process and
compiles kernels from module source, so each worker imports the library and initialises Taichi
once (one thread each: at cage sizes one process per core beats threads within a process).

``keep``: ``"snapshots"`` keeps each run's whole folder (snapshots, renders); ``"summaries"``
runs in a scratch folder and keeps only ``summary.json`` and ``timeseries.csv``, so a large
sweep does not fill the disk. The Ray backend for clusters is :mod:`taichi_cage.cluster`.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from .output.files import copy_file


@dataclass
class Job:
    scene_path: str
    out_dir: str
    overrides: list[str] = field(default_factory=list)
    label: dict = field(default_factory=dict)  # parameters to report beside the results


def finished_summary(out_dir: str | Path) -> dict | None:
    p = Path(out_dir) / "summary.json"
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return None


KEEP_CHOICES = ("snapshots", "summaries")
#: the files a ``keep="summaries"`` run leaves in its folder
SUMMARY_FILES = ("timeseries.csv", "summary.json")  # summary last: it marks the run finished


def run_job(job: Job, keep: str = "snapshots", arch: str = "cpu") -> dict:
    """Run one job in this process (one thread); returns its summary. A failed run (diverged,
    bad scene) returns ``converged: False`` and ``error``; other exceptions propagate."""
    from .run import RunFailed, run_scene
    from .scene import SceneError, load_scene

    if keep not in KEEP_CHOICES:
        raise ValueError(f"keep must be one of {KEEP_CHOICES}, not {keep!r}")
    out = Path(job.out_dir)
    work = out if keep == "snapshots" else Path(tempfile.mkdtemp(prefix="taichi-cage-run-"))
    try:
        try:
            scene = load_scene(job.scene_path, job.overrides)
            summary = run_scene(scene, work, quiet=True, threads=1, arch=arch,
                                scene_path=job.scene_path,
                                render=None if keep == "snapshots" else False)
        except (RunFailed, SceneError) as exc:
            summary = finished_summary(work) or {}
            summary.update(converged=False, error=str(exc))
        if work != out:
            out.mkdir(parents=True, exist_ok=True)
            for name in SUMMARY_FILES:
                if (work / name).is_file():
                    copy_file(work / name, out / name)
    finally:
        if work != out:
            shutil.rmtree(work, ignore_errors=True)
    return summary


def pending_jobs(jobs: list[Job], results: dict[int, dict],
                 on_result: Callable[[Job, dict, bool], None] | None) -> list[int]:
    """Indices of the jobs still to run; finished ones (a ``summary.json`` without an error)
    go into ``results`` and are reported as skipped."""
    todo = []
    for k, job in enumerate(jobs):
        done = finished_summary(job.out_dir)
        if done is not None and "error" not in done:
            results[k] = done
            if on_result:
                on_result(job, done, True)
        else:
            todo.append(k)
    return todo


def run_jobs(jobs: Iterable[Job], workers: int | None = None,
             on_result: Callable[[Job, dict, bool], None] | None = None,
             keep: str = "snapshots") -> list[dict]:
    """Run every job (skipping finished ones) in a local process pool; returns summaries in
    job order. ``on_result(job, summary, skipped)`` is called as each job finishes."""
    jobs = list(jobs)
    results: dict[int, dict] = {}
    todo = pending_jobs(jobs, results, on_result)
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
    if todo:
        ctx = mp.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(run_job, jobs[k], keep): k for k in todo}
            for fut in as_completed(futures):
                k = futures[fut]
                try:
                    summary = fut.result()
                except Exception as exc:  # noqa: BLE001 - a crashed worker is a failed row
                    summary = {"converged": False, "error": f"{type(exc).__name__}: {exc}"}
                results[k] = summary
                if on_result:
                    on_result(jobs[k], summary, False)
    return [results[k] for k in range(len(jobs))]
