"""The one place where Taichi is initialised.

Kernels are compiled per runtime; fields never outlive the runtime that made them. f64 by
default: cage coordinates are tens of metres while twine strains are ~1e-4 (in f32 a 25 m
coordinate carries ~2e-6 m of round-off, a few per cent of a 0.5 m bar's strain; f32 is there
for the throughput benchmark).
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import time

import numpy as np
import taichi as ti

from .uploads import packable, write_fields

_state: dict = {"arch": None, "threads": None, "precision": None, "released": False}

#: below this many nodes one thread beats two: waking the thread pool for each parallel loop
#: costs more than the work of a cage-size step (docs/architecture.md, Runtime). A run given
#: more threads still has its explicit steps batched serially where that is faster
#: (:func:`faster_mode`)
SERIAL_NODE_LIMIT = 50_000


#: Taichi's offline kernel cache is guarded by a lock file that a process holds only while it
#: reads or writes the cache's index (well under a second). A process killed in that window
#: (a sweep worker stopped, Ctrl-C) leaves the file behind, and from then on every run warns
#: "Lock ... failed", cannot record its kernels and compiles them all again (the cost:
#: docs/architecture.md, Runtime). A lock older than this is such a leftover
STALE_CACHE_LOCK_S = 60.0


def clear_stale_cache_lock(cache_dir: str | None = None) -> bool:
    """Remove the offline cache's lock file if a killed process left it (older than
    ``STALE_CACHE_LOCK_S``); True if one was removed. ``cache_dir`` defaults to where
    Taichi will look (``TI_OFFLINE_CACHE_FILE_PATH`` or its default)."""
    if cache_dir is None:
        from taichi.lang import impl

        cache_dir = (os.environ.get("TI_OFFLINE_CACHE_FILE_PATH")
                     or impl.default_cfg().offline_cache_file_path)
    lock = os.path.join(cache_dir, "ticache.lock")
    try:
        age = time.time() - os.path.getmtime(lock)
        if age <= STALE_CACHE_LOCK_S:
            return False
        os.remove(lock)
    except OSError:  # no lock, or another process removed it first
        return False
    print(f"taichi_cage: removed a stale kernel-cache lock ({lock}, {age:.0f} s old)",
          file=sys.stderr)
    return True


def single_threaded_blas() -> None:
    """Limit numpy's and scipy's BLAS (each wheel ships its own OpenBLAS) to one thread. The
    sparse LU and GMRES of the Newton solvers call BLAS on small blocks, where a second
    OpenBLAS thread only spins and takes CPU from the other runs of a sweep
    (docs/architecture.md, Runtime). The number of BLAS threads also changes the round-off
    of its reductions, so one thread keeps a result independent of the machine's core
    count. The solvers'
    parallelism is Taichi's (``solver.threads``)."""
    import scipy.sparse.linalg  # noqa: F401  (loads scipy's OpenBLAS, so that it is limited too)
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


#: a trial of :func:`faster_mode`: each mode timed on batches of steps of at least this long
#: [s], interleaved, the least time a step over this many batches
MODE_TRIAL_S = 0.05
MODE_TRIAL_REPEATS = 5


def parallel_threads() -> int:
    """Threads a parallel loop of the present runtime runs on (``threads`` of :func:`init`;
    every core if it was left to Taichi)."""
    return int(_state["threads"] or os.cpu_count() or 1)


def faster_mode(runs: dict) -> str:
    """The name of the fastest of ``runs`` (name → ``run(k)``: k steps, done on return),
    timed side by side on this machine as it is now. Which of a serial batch of steps (one
    launch) and one launch a step (each parallel loop handed to the thread pool) is faster
    depends on the size of a step against the fixed cost of a launch and of waking the
    threads, which differ by CPU and with what else runs: a fixed node count cannot say
    (docs/solvers.md, Speed of the explicit step). Each run is first called twice (compiles
    its kernels, estimates a step), then timed on batches of ``MODE_TRIAL_S``, interleaved,
    ``MODE_TRIAL_REPEATS`` times."""
    per_step = {}
    for name, run in runs.items():
        run(2)
        t0 = time.perf_counter()
        run(2)
        per_step[name] = max((time.perf_counter() - t0) / 2, 1e-7)
    steps = {name: max(2, int(MODE_TRIAL_S / t)) for name, t in per_step.items()}
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(MODE_TRIAL_REPEATS):
        for name, run in runs.items():
            t0 = time.perf_counter()
            run(steps[name])
            best[name] = min(best[name], (time.perf_counter() - t0) / steps[name])
    return min(best, key=best.get)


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
    clear_stale_cache_lock()
    single_threaded_blas()
    # a worker's next run: Taichi's "Starting on arch" line was printed at its first
    with (contextlib.redirect_stdout(io.StringIO()) if _state["released"]
          else contextlib.nullcontext()):
        ti.init(**kwargs)
    _state.update(arch=arch, threads=threads, precision=precision)


def release() -> None:
    """Free the Taichi runtime — every field and compiled kernel; the next :func:`init`
    starts a fresh one. For a process that runs simulation after simulation (a sweep's
    local or Ray worker, :func:`taichi_cage.batch.run_job_in_worker`): a runtime never frees
    a field while it lives, and each ``Simulation`` compiles its kernels for itself, so
    without this a worker grows with every run (docs/sweeps.md, Crashed workers and memory).
    Never call it while a simulation is in use."""
    if _state["arch"] is None:
        return
    ti.reset()
    _state.update(arch=None, threads=None, precision=None, released=True)


def current() -> dict:
    return dict(_state)


def real():
    """The float type of fields and kernels: ``precision`` of :func:`init` (f64 unless a
    benchmark asks for f32; kernels write ``float``, Taichi's default float type)."""
    return ti.f32 if _state["precision"] == "f32" else ti.f64


#: host-to-field writes queued while an object's fields are being allocated (see
#: :func:`allocation`)
_queued: list | None = None


@contextlib.contextmanager
def allocation():
    """Allocate fields first, write them after. Taichi places the fields allocated since its
    last kernel launch into one tree and closes it at the next launch — and every host write
    (``from_numpy``, ``fill``, ``f[None] = v``) is a launch. Interleaving allocation and
    writes made one tree per component, and a process has room for only a few hundred trees
    (a test suite's hundreds of simulations ran out). Inside this context :func:`upload` and
    :func:`later` queue the writes; they run when it closes: the arrays of :func:`upload`
    and :func:`fill` first, in one launch, then the :func:`later` ones in order (a field is
    written by one or the other, never both)."""
    global _queued
    if _queued is not None:  # nested: the outermost context runs the queue
        yield
        return
    _queued = []
    try:
        yield
        ops = _queued
    finally:
        _queued = None
    # the arrays in one launch (physics/uploads.py), then the other writes (0-D fields')
    write_fields([(op.field, op.data) for op in ops if isinstance(op, _Upload)])
    for op in ops:
        if not isinstance(op, _Upload):
            op()


def allocating() -> bool:
    """Whether an :func:`allocation` context is open (its writes are queued)."""
    return _queued is not None


def later(op) -> None:
    """Run ``op()`` (a host write to a field) now, or at the end of :func:`allocation`."""
    if _queued is not None:
        _queued.append(op)
    else:
        op()


def upload(field, values) -> None:
    """``field.from_numpy`` in the field's own dtype (host arrays are f64; an f32 field would
    otherwise compile a converting kernel with a precision warning per upload)."""
    from taichi.lang.util import to_numpy_type

    if _queued is not None and packable(field):  # one kernel for all (physics/uploads.py)
        _queued.append(_Upload(field, np.array(values, np.float64)))
        return
    data = np.ascontiguousarray(values, dtype=to_numpy_type(field.dtype))
    later(lambda: field.from_numpy(data))


def fill(field, value: float) -> None:
    """``field.fill(value)``, queued with the uploads inside :func:`allocation`."""
    if _queued is not None and packable(field):
        comps = field.n if getattr(field, "ndim", 0) == 1 else 0
        shape = tuple(field.shape) + ((comps,) if comps else ())
        _queued.append(_Upload(field, np.full(shape, float(value))))
        return
    later(lambda: field.fill(value))


class _Upload:
    """A queued :func:`upload` that :func:`allocation` packs with its neighbours."""

    __slots__ = ("field", "data")

    def __init__(self, field, data: np.ndarray):
        self.field, self.data = field, data
