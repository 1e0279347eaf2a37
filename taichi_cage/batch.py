"""Run many scenes in parallel worker processes (one Taichi runtime per worker).

Each job is a scene file plus ``--set`` overrides and an output folder. A job whose folder
already holds a finished ``summary.json`` is not run again, so an interrupted batch resumes.
Workers are separate processes started with ``spawn``: Taichi keeps one runtime per process and
compiles kernels from module source, so each worker imports the library and initialises Taichi
once (one thread each: at cage sizes one process per core beats threads within a process).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path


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


def _run_job(job: Job) -> dict:
    from .run import RunFailed, run_scene
    from .scene import SceneError, load_scene

    try:
        scene = load_scene(job.scene_path, job.overrides)
        summary = run_scene(scene, job.out_dir, quiet=True, threads=1,
                            scene_path=job.scene_path)
    except (RunFailed, SceneError) as exc:
        summary = finished_summary(job.out_dir) or {}
        summary.update(converged=False, error=str(exc))
    return summary


def run_jobs(jobs: Iterable[Job], workers: int | None = None,
             on_result: Callable[[Job, dict, bool], None] | None = None) -> list[dict]:
    """Run every job (skipping finished ones); returns summaries in job order.

    ``on_result(job, summary, skipped)`` is called as each job finishes (progress, streaming).
    """
    jobs = list(jobs)
    results: dict[int, dict] = {}
    todo = []
    for k, job in enumerate(jobs):
        done = finished_summary(job.out_dir)
        if done is not None and "error" not in done:
            results[k] = done
            if on_result:
                on_result(job, done, True)
        else:
            todo.append(k)
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
    if todo:
        ctx = mp.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(_run_job, jobs[k]): k for k in todo}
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
