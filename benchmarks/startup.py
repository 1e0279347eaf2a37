"""Start-up of ``taichi-cage run``: wall time from process start to the end of the first
Newton step, with a cold and a warm kernel cache, with and without Python's bytecode cache.

    .venv/bin/python benchmarks/startup.py [--scene scenes/tuna_cage.yaml] [--repeat 3]

Each sample is a fresh process running the command line's ``main`` on the scene (``--set
current.speed_m_s=0.6``, one thread) into a temporary folder; the first Newton step's end
(its step matrix solved and the trial state's forces evaluated) is stamped and the process
leaves there; its wall time from the parent's start of the process and the process's own
CPU time (steadier on a shared machine) are recorded. "cold": Taichi's offline cache
(``TI_OFFLINE_CACHE_FILE_PATH``) an empty folder; "warm": the same folder again after a run
of two steps filled it (Taichi writes the cache as a process ends). Each sample runs in both
bytecode modes, side by side: "source" with ``PYTHONDONTWRITEBYTECODE=1`` (the package's
modules compiled from source at every import, as in a checkout that keeps no ``.pyc``) and
"bytecode" without it (the ``.pyc`` files written by the runs before, as a user has them).
Also recorded: the modules the process had imported by then, those of them a run does not
need (matplotlib, open3d, ray), the Taichi kernels it had compiled (each a pass of Taichi's
Python front end, which runs in every process: the offline cache saves only the code
generation), the cache's size after one run and the kernels a second run added to it (none:
every kernel came from the cache). Writes ``benchmarks/results/startup.json`` (machine,
threads, precision) and prints a Markdown table.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_common import machine_info  # noqa: E402

from taichi_cage.output.files import write_text  # noqa: E402

#: the child: stamps the first Newton step's end and the unneeded modules imported, then exits
CHILD = r"""
import os, sys, time, json
from taichi_cage.solvers import newton  # Taichi loads behind the package's front-end hook
from taichi.lang import kernel_impl
compiled = []
materialize = kernel_impl.Kernel.materialize
def counted(self, key=None, args=None, arg_features=None):
    if key is None or key not in self.compiled_kernels:
        compiled.append(self.func.__qualname__)
    return materialize(self, key, args, arg_features)
kernel_impl.Kernel.materialize = counted
first = newton.NewtonSolver._solve
def stamped(self, *args, **kwargs):
    original = self._forces
    calls = []
    def forces():
        out = original()
        calls.append(1)
        if len(calls) == 2:  # the first trial state's forces: the first step is done
            print("STAMP " + json.dumps({"t": time.time(), "cpu": time.process_time(),
                                         "modules": len(sys.modules), "kernels": compiled,
                                         "heavy": [
                m for m in ("matplotlib", "open3d", "ray") if m in sys.modules]}),
                flush=True)
            os._exit(0)
        return out
    self._forces = forces
    return first(self, *args, **kwargs)
newton.NewtonSolver._solve = stamped
from taichi_cage.cli import main
sys.exit(main(sys.argv[1:]))
"""
#: the bytecode modes: whether ``PYTHONDONTWRITEBYTECODE`` is set in the child
MODES = {"source": True, "bytecode": False}


def _env(cache: str, mode: str) -> dict:
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=cache, PYTHONPATH=str(ROOT),
               OMP_NUM_THREADS="1")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if MODES[mode]:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _args(scene: str, out: str) -> list[str]:
    return ["run", scene, "--out", out, "--set", "current.speed_m_s=0.6", "--threads", "1"]


def fill(scene: str, cache: str, out: str, mode: str) -> None:
    """A whole run of two Newton steps: Taichi writes its offline cache when the process
    ends normally (not at the stamped exit of :func:`sample`)."""
    subprocess.run([sys.executable, "-m", "taichi_cage.cli", *_args(scene, out),
                    "--set", "solver.max_newton_steps=2", "--quiet"], env=_env(cache, mode),
                   capture_output=True, text=True, cwd=ROOT)


def sample(scene: str, cache: str, out: str, mode: str) -> dict:
    start = time.time()
    proc = subprocess.run([sys.executable, "-c", CHILD, *_args(scene, out)],
                          env=_env(cache, mode), capture_output=True, text=True, cwd=ROOT)
    line = [x for x in proc.stdout.splitlines() if x.startswith("STAMP ")]
    if not line:
        raise RuntimeError(f"no first step: {proc.stdout[-500:]} {proc.stderr[-2000:]}")
    stamp = json.loads(line[0][6:])
    return {"startup_s": stamp["t"] - start, "cpu_s": stamp["cpu"],
            "modules": stamp["modules"], "kernels": stamp["kernels"],
            "unneeded_modules": stamp["heavy"]}


def cache_size(path: str) -> int:
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="scenes/tuna_cage.yaml")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for _ in range(args.repeat):
        for mode in MODES:
            rows.append(_one(args.scene, mode))
    result = {"machine": machine_info(1, "f64"), "threads": 1, "precision": "f64",
              "scene": args.scene, "current_speed_m_s": 0.6,
              "modes": {m: {"PYTHONDONTWRITEBYTECODE": v} for m, v in MODES.items()},
              "samples": rows}
    for mode in MODES:
        mine = [r for r in rows if r["mode"] == mode]
        result[mode] = {k: min(r[k] for r in mine)
                        for k in ("cold_s", "warm_s", "cold_cpu_s", "warm_cpu_s")}
    write_text(ROOT / "benchmarks" / "results" / "startup.json",
               json.dumps(result, indent=2) + "\n")
    print("| sample | bytecode | cold cache: wall / CPU (s) | warm cache: wall / CPU (s) "
          "| modules | kernels compiled | cache (MB) | compiled again | unneeded |")
    print("|---|---|---|---|---|---|---|---|---|")
    for i, r in enumerate(rows):
        print(f"| {i // len(MODES)} | {r['mode']} | {r['cold_s']:.2f} / {r['cold_cpu_s']:.2f} "
              f"| {r['warm_s']:.2f} / {r['warm_cpu_s']:.2f} | {r['modules']} "
              f"| {len(r['kernels'])} | {r['cache_bytes'] / 1e6:.1f} "
              f"| {r['kernels_compiled_by_second_run']} "
              f"| {', '.join(r['unneeded_modules']) or 'none'} |")


def _one(scene: str, mode: str) -> dict:
    """A cold and a warm sample in one bytecode mode, each in a fresh cache folder."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        cold = sample(scene, cache, os.path.join(out, "cold"), mode)
        fill(scene, cache, os.path.join(out, "fill"), mode)
        size, files = cache_size(cache), set(os.listdir(cache))
        warm = sample(scene, cache, os.path.join(out, "warm"), mode)
        fill(scene, cache, os.path.join(out, "fill_again"), mode)
        compiled = len(set(os.listdir(cache)) - files)
    return {"mode": mode, "cold_s": cold["startup_s"], "warm_s": warm["startup_s"],
            "cold_cpu_s": cold["cpu_s"], "warm_cpu_s": warm["cpu_s"],
            "modules": warm["modules"], "kernels": warm["kernels"], "cache_bytes": size,
            "kernels_compiled_by_second_run": compiled,
            "unneeded_modules": warm["unneeded_modules"]}

if __name__ == "__main__":
    main()
