"""Command-line flags checked before anything runs (no Taichi at import): the sweep's
``--out``, ``--workers``, ``--max-retries``, ``--task-cpus`` and ``--task-gpus`` before a
worker or Ray starts; ``--arch gpu`` by starting Taichi on the GPU and compiling one kernel
there before the output folder is touched. Each problem is one line for ``error:``."""

from __future__ import annotations

from pathlib import Path

#: ``--threads``: Taichi's CPU thread pool (the range of ``solver.threads``)
MAX_THREADS = 256


def flag_problem(args) -> str | None:
    """The sweep's flags: the one line to refuse them with, or None."""
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        return f"--out {out}: is a file, not a folder"
    if args.workers is not None and args.workers < 1:
        return f"--workers {args.workers}: must be 1 or more"
    if args.max_retries < 0:
        return f"--max-retries {args.max_retries}: must be 0 or more"
    if not args.task_cpus > 0:  # NaN too
        return f"--task-cpus {args.task_cpus:g}: must be more than 0"
    if not args.task_gpus >= 0:
        return f"--task-gpus {args.task_gpus:g}: must be 0 or more"
    return None


def taichi_arch() -> str:
    """The backend Taichi started on (``vulkan``, ``cuda``, ``x64``)."""
    import taichi as ti

    return str(ti.lang.impl.current_cfg().arch).rpartition(".")[2]


def gpu_kernel_check() -> None:
    """Compile and run one f64 kernel of the operations the solvers use (atomics, log,
    sqrt, exp): Vulkan without f64 support fails here ("Instruction Log(28) does not
    64bits operation"), not at ``ti.init``."""
    import taichi as ti

    f = ti.field(ti.f64, shape=4)

    @ti.kernel
    def probe():
        for i in f:
            ti.atomic_add(f[(i + 1) % 4], ti.log(1.0 + ti.sqrt(ti.exp(0.5 * f[i]))))

    ti.set_logging_level(ti.CRITICAL)  # the failure is reported in one line, not also logged
    try:
        probe()
        ti.sync()
    finally:
        ti.set_logging_level(ti.WARN)


def gpu_problem() -> str | None:
    """``--arch gpu``: Taichi started on a GPU backend that compiles the solvers' f64
    kernels, or the one line to refuse the run with."""
    from .output.run_folder import one_line
    from .physics import runtime

    try:
        runtime.init(arch="gpu")
        arch = taichi_arch()
        if arch in ("x64", "arm64"):
            return ("--arch gpu: Taichi found no GPU backend (it fell back to the CPU); "
                    "run without --arch gpu")
        gpu_kernel_check()
    except Exception as exc:  # noqa: BLE001 - Taichi's init and codegen raise RuntimeError
        return (f"--arch gpu: Taichi cannot run the solvers' f64 kernels on its {arch_or(exc)} "
                f"backend ({one_line(exc)}); run without --arch gpu, or on a CUDA GPU")
    return None


def arch_or(exc: BaseException) -> str:
    """The backend's name for the message, when Taichi got as far as starting one."""
    try:
        return taichi_arch()
    except Exception:  # noqa: BLE001 - init itself failed
        return "GPU"
