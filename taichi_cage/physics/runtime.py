"""The one place where Taichi is initialised.

Kernels are compiled per runtime; fields never outlive the runtime that made them. f64 by
default: cage coordinates are tens of metres while twine strains are ~1e-4.
"""

from __future__ import annotations

import os

import taichi as ti

_state: dict = {"arch": None, "threads": None, "precision": None}

#: below this many nodes one thread beats two: each parallel loop costs ~0.1 ms to wake the
#: thread pool on these 2-vCPU machines, more than the work in a cage-size step
SERIAL_NODE_LIMIT = 50_000


def default_threads(n_nodes: int) -> int:
    cores = os.cpu_count() or 1
    return 1 if n_nodes < SERIAL_NODE_LIMIT else cores


def init(arch: str = "cpu", threads: int | None = None, precision: str = "f64",
         quiet: bool = True) -> None:
    """Initialise Taichi once per process (re-initialises only if the settings change)."""
    want = (arch, threads, precision)
    if _state["arch"] is not None and (_state["arch"], _state["threads"],
                                       _state["precision"]) == want:
        return
    kwargs = dict(default_fp=ti.f64 if precision == "f64" else ti.f32,
                  log_level=ti.WARN if quiet else ti.INFO, random_seed=0)
    if arch == "cpu":
        kwargs["arch"] = ti.cpu
        if threads:
            kwargs["cpu_max_num_threads"] = int(threads)
    elif arch == "gpu":
        kwargs["arch"] = ti.gpu
    else:
        raise ValueError(f"unknown arch {arch!r} (cpu or gpu)")
    ti.init(**kwargs)
    _state.update(arch=arch, threads=threads, precision=precision)


def current() -> dict:
    return dict(_state)
