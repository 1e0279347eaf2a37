"""Throughput of the explicit mass-spring step: Taichi (the library's own kernels), numpy, numba
and MoorDyn side by side, against the machine's measured memory bandwidth.

    .venv/bin/python benchmarks/bench.py --out benchmarks/results/bench_cpu.json   # ~8 min
    .venv/bin/python benchmarks/bench.py --quick --out /tmp/x.json                 # ~30 s
    .venv/bin/python benchmarks/bench.py --reanalyse benchmarks/results/bench_cpu.json

What is measured (every figure: median and min over repeats after a warm-up; compile time apart):

1. Symplectic-Euler step on a square net panel with its edges held (~1e3 … 1e6 nodes) and on a
   hanging chain (1e3 … 1e5 nodes), 1 and 2 threads, f64 and f32 (``--precisions``), by
   ``SymplecticEulerIntegrator.step`` one launch a step (ping-pong buffers), by the solver's
   parallel path (``step`` + two ``copy_from``) and by the serial batch ``steps_serial``. The
   library's step is two loops in one launch: ``SpringForces.evaluate`` evaluates every spring
   once (tension vector on its first end into ``tension``, half bar drag into ``bar_load``),
   then each node gathers ``adj_sign · tension + bar_load`` over its CSR slots and updates
   itself. The chain, a model that is one line, takes the library's line step: one loop over
   blocks of nodes, each block evaluating its springs, then gathering (without the CSR) and
   updating its nodes; its serial batch ping-pongs instead of copying back. Same bits.
   RK4 (``RK4Integrator.stage`` × 4, ``steps_serial``) on one chain.
2. Roofline: bytes a step must move (every field the kernel touches streamed once), the
   bandwidth of a numpy STREAM-like copy and triad on arrays far larger than the caches, and an
   arithmetic bound (flops of the spring pass, the gather and the node update × the measured
   scalar rate on the spring's op mix).
3. The same step in vectorised numpy (springs scattered with ``np.bincount``), checked against
   the Taichi step to round-off (f64; also timed in f32 for the f32 rows' ratio); MoorDyn-C
   (``tScheme`` Euler and RK4, double precision) on the same chain.
4. numba (f64): the same step with ``prange``, three layouts: two gathers that evaluate each
   spring from both ends (``slot``, ``sid``) and the library's algorithm (``once``: a loop over
   springs writing spring-force arrays, then a loop over nodes gathering them in CSR order);
   per-step calls and a fused loop.
5. Profile of a cage-size step (1e4 nodes): empty and trivial launches, the spring pass alone,
   forces alone, update alone, the whole step per launch and in the serial batch.
6. Thread scaling (analysis): each multi-thread row's speed-up over the 1-thread row, flagged
   below 1, with the threads' gain within their process (serial batch / one launch a step)
   and the same serial batch's time across the two processes.

Taichi can be initialised once per process with one thread count and one default float type, so
each (kind, thread count, precision) runs in its own worker process (``bench.py --worker
taichi|numba|reference``), twice (the best round is kept, all rounds' medians beside it), each
after waiting for the machine to be quiet; the CPU time other processes used meanwhile is
recorded. A Taichi worker asked for f32 checks the library's field type (``Simulation.x.dtype``)
and, where the library kept f64, records "f32 unavailable" instead of timing. The parent
measures the bandwidth, collects the workers' JSON and writes the result atomically. Drag is on
in every implementation with the same law (the library's cross-flow bar drag; Choo & Casarella
C_n on the panel, constant C_n on the chain); the chain hangs in still water (MoorDyn's current
needs a grid file). numba and MoorDyn are optional: without them their parts read "unavailable".

Files (this one is the entry point; the others are imported as ``benchmarks.bench_*``):

    bench.py           command line, worker processes and their rounds, quiet-machine wait and
                       contention record, the JSON file, the summary table
    bench_workers.py   what each worker process runs: the library's kernels timed, the profile
                       and the arithmetic rate (Taichi); the numba and the reference workers
    bench_peers.py     the step again in numpy (the round-off reference) and numba
    bench_moordyn.py   MoorDyn-C on the chains
    bench_roofline.py  bytes and flops a step, STREAM bandwidth, the analysis against both bounds
    bench_common.py    environment, sizes, the benchmark structures, timing primitives
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.bench_common import (  # noqa: E402
    CHAIN,
    FULL,
    NU,
    PANEL_CURRENT,
    QUICK,
    RHO,
    G,
    _rel,
    _stable_dt,
    chain_dt,
    chain_model,
    perturbed_state,
)
from benchmarks.bench_contention import Contention, wait_quiet  # noqa: E402
from benchmarks.bench_moordyn import moordyn_runs  # noqa: E402
from benchmarks.bench_peers import NumpyStep, build_numba  # noqa: E402
from benchmarks.bench_roofline import (  # noqa: E402
    BYTES_NODE,
    BYTES_NODE_WRITE_ALLOCATE,
    BYTES_SPRING,
    BYTES_SPRING_RE,
    BYTES_SPRING_WRITE_ALLOCATE,
    FLOPS_GATHER_SLOT,
    FLOPS_NODE,
    FLOPS_SPRING,
    FLOPS_SPRING_RE,
    NODE_FLOATS,
    NODE_INTS,
    SPRING_FLOATS,
    SPRING_INTS,
    SPRING_RE_FLOATS,
    SPRING_RE_INTS,
    analyse,
    step_bytes,
    step_flops,
    stream,
    thread_scaling,
)
from benchmarks.bench_workers import (  # noqa: E402
    library_precision,
    worker_numba,
    worker_reference,
    worker_taichi,
)
from taichi_cage.output.files import write_text  # noqa: E402

#: names of the parts that callers of this module use (the tests load bench.py by its path)
__all__ = ["G", "NU", "QUICK", "RHO", "NumpyStep", "_rel", "_stable_dt", "analyse",
           "thread_scaling",
           "build_numba", "chain_dt", "chain_model", "library_precision", "main",
           "moordyn_runs", "perturbed_state", "step_bytes", "step_flops", "summary_table",
           "worker_numba"]

SCHEMA = "taichi_cage.bench/2"

# ---------------------------------------------------------------------------------- driver
def machine_info() -> dict:
    info = {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor(), "python": platform.python_version(),
            "cpu_count": os.cpu_count(), "numpy": np.__version__}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu_model"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        info["load_average_1_5_15"] = list(os.getloadavg())
    except OSError:
        pass
    return info


def run_worker(kind: str, spec: dict, timeout_s: float) -> dict:
    """Run ``bench.py --worker KIND`` in a fresh process; its JSON, or a record of the error."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result.json"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", kind,
               "--spec", json.dumps(spec), "--result", str(out)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                                  cwd=str(ROOT))
        except subprocess.TimeoutExpired:
            return {"error": f"worker {kind} timed out after {timeout_s:.0f} s",
                    "threads": spec.get("threads")}
        wall = time.perf_counter() - t0
        if proc.returncode != 0 or not out.exists():
            tail = (proc.stderr or proc.stdout)[-3000:]
            return {"error": f"worker {kind} failed (rc {proc.returncode}): {tail}",
                    "threads": spec.get("threads")}
        res = json.loads(out.read_text())
        res["worker_wall_s"] = wall
        return res


def merge_rounds(runs: list) -> dict:
    """Best of several rounds of one worker: every timing record (a dict with ``median_s``) is
    the round with the lowest median, with all rounds' medians and minima kept beside it;
    ``contention_rounds``: every round's contention record (the first round as it is when no
    round succeeded)."""
    ok = [r for r in runs if isinstance(r, dict) and "error" not in r and
          r.get("status", "ok") == "ok"]
    if not ok:
        merged = runs[0]
    else:
        merged = _merge(ok) if len(ok) > 1 else dict(ok[0])
        merged["rounds"] = len(ok)
        merged["rounds_failed"] = [r.get("error") for r in runs if r not in ok]
    merged["contention_rounds"] = [r.get("contention") for r in runs]
    return merged


def _merge(objs):
    first = objs[0]
    if isinstance(first, dict) and "median_s" in first:
        best = dict(min(objs, key=lambda o: o["median_s"]))
        best["round_medians_s"] = [o["median_s"] for o in objs]
        best["round_mins_s"] = [o["min_s"] for o in objs]
        return best
    if isinstance(first, dict):
        return {k: (_merge([o[k] for o in objs])
                    if all(isinstance(o, dict) and k in o for o in objs) else v)
                for k, v in first.items()}
    if isinstance(first, list) and all(isinstance(o, list) and len(o) == len(first)
                                       for o in objs):
        return [_merge([o[i] for o in objs]) for i in range(len(first))]
    return first


def write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON to a temporary file next to ``path``, then rename it into place."""
    write_text(path, json.dumps(data, indent=1, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def _rel_path(p: str) -> str:
    """``p`` relative to the repository when it lies inside it (symlinks not followed)."""
    rel = os.path.relpath(os.path.abspath(p), ROOT)
    return p if rel.startswith("..") else rel


def _fmt_t(t: float) -> str:
    if t < 1e-3:
        return f"{t * 1e6:.1f} µs"
    if t < 1.0:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


def summary_table(result: dict) -> str:
    """Markdown table of the headline figures (benchmarks/README.md carries it), one block per
    precision."""
    an = result["analysis"]
    rows = an["rows"]
    precs = list(dict.fromkeys(r.get("precision", "f64") for r in rows))
    lines = []
    for prec in precs:
        if lines:
            lines.append("")
        lines += [f"{prec}:", "",
                  "| structure | nodes | thr | Taichi best step, median / min (mode) "
                  "| node upd/s | spring evals/s | of STREAM BW | of roofline (bound) "
                  "| vs numpy | vs numba | vs MoorDyn |",
                  "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
        for r in rows:
            if r.get("precision", "f64") != prec:
                continue

            def ratio(key, r=r):
                return f"{r[key]:.2f}×" if key in r else "–"
            mode = ("1 launch/step" if r["taichi_best_mode"] == "per_step_launch"
                    else "serial batch")
            np_ratio = ratio("taichi_vs_numpy")
            if "taichi_vs_numpy" in r and r.get("numpy_precision", "f64") != prec:
                np_ratio += " (numpy f64)"
            roof = (f"{100 * r['fraction_of_roofline']:.0f} % ({r['binding_bound'][:5]})"
                    if "fraction_of_roofline" in r else "–")
            lines.append(
                f"| {r['kind']} | {r['n_nodes']:,} | {r['threads']} | "
                f"{_fmt_t(r['taichi_best_s_median'])} / {_fmt_t(r['taichi_best_s_min'])} "
                f"({mode}) | {r['node_updates_per_s_best']:.3g} | "
                f"{r['spring_evaluations_per_s_best']:.3g} | "
                f"{100 * r['fraction_of_bandwidth']:.0f} % | {roof} | {np_ratio} | "
                f"{ratio('taichi_vs_numba')} | {ratio('taichi_vs_moordyn')} |")
    if rows:
        lines += ["", "Spring evals/s: each spring is evaluated once a step (spring pass, then "
                  "a gather of the stored forces), so this is springs applied per second. "
                  "numba and MoorDyn ratios are against their f64 runs in every block."]
    lines += _scaling_lines(an.get("thread_scaling", []))
    for u in an.get("unavailable", []):
        lines.append(f"{u['precision']}, {u['threads']} thread(s): {u['reason']}")
    return "\n".join(lines)


def _scaling_lines(scaling: list[dict]) -> list[str]:
    """The speed-up over one thread of every multi-thread row, those below 1 marked."""
    if not scaling:
        return []
    lines = ["", "Speed-up over 1 thread (Taichi best / best; in brackets the threads' gain "
             "within their process, serial batch / one launch a step, and the same serial "
             "batch's 1-thread / n-thread process time): " + ", ".join(
                 f"{s['kind']} {s['n_nodes']:,} {s['precision']} {s['threads']} thr "
                 f"{s['speedup_vs_1_thread']:.2f}× ({s['parallel_gain_in_process']:.2f}×, "
                 f"{s['serial_across_processes']:.2f})" for s in scaling)]
    slow = [s for s in scaling if s["slower_than_one_thread"]]
    if slow:
        lines.append("**Slower than 1 thread:** " + ", ".join(
            f"{s['kind']} {s['n_nodes']:,} {s['precision']} at {s['threads']} threads "
            f"({s['speedup_vs_1_thread']:.2f}×, {s['mode']})" for s in slow))
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/bench_cpu.json")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (seconds; for the tests)")
    ap.add_argument("--threads", type=int, nargs="*", default=None,
                    help="thread counts (default: 1 and 2, or 1 on a one-core machine)")
    ap.add_argument("--precisions", nargs="*", choices=["f64", "f32"], default=None,
                    help="Taichi float types (default: f64 f32); numba and MoorDyn stay f64")
    ap.add_argument("--repeats", type=int, default=None, help="timed repeats per figure")
    ap.add_argument("--rounds", type=int, default=None,
                    help="run the Taichi and numba workers this many times, keep the best")
    ap.add_argument("--no-moordyn", action="store_true", help="leave MoorDyn out")
    ap.add_argument("--no-numba", action="store_true", help="leave numba out")
    ap.add_argument("--reanalyse", type=Path, metavar="JSON",
                    help="recompute the analysis of an existing result file (in place)")
    ap.add_argument("--worker", choices=["taichi", "numba", "reference"], help=argparse.SUPPRESS)
    ap.add_argument("--spec", help=argparse.SUPPRESS)
    ap.add_argument("--result", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.worker:
        spec = json.loads(args.spec)
        fn = {"taichi": worker_taichi, "numba": worker_numba,
              "reference": worker_reference}[args.worker]
        write_json_atomic(Path(args.result), fn(spec))
        return 0

    if args.reanalyse:
        result = json.loads(args.reanalyse.read_text())
        if result.get("schema") != SCHEMA:
            print(f"bench: warning: {args.reanalyse} is {result.get('schema')}, not {SCHEMA}: "
                  "its timings are of an older step than this bytes/flops model describes",
                  file=sys.stderr)
        result["analysis"] = analyse(result)
        write_json_atomic(args.reanalyse, result)
        print(summary_table(result))
        return 0

    cfg = dict(QUICK if args.quick else FULL)
    if args.repeats:
        cfg["repeats"] = args.repeats
    if args.rounds:
        cfg["rounds"] = args.rounds
    threads = args.threads or sorted({1, min(2, os.cpu_count() or 1)})
    precisions = list(dict.fromkeys(args.precisions or ["f64", "f32"]))
    t_start = time.perf_counter()
    timeout = 300 if args.quick else 900
    result = {"schema": SCHEMA, "quick": bool(args.quick), "created_unix": time.time(),
              "command": " ".join([_rel_path(sys.executable), *sys.argv]),
              "machine": machine_info(), "config": cfg, "threads": threads,
              "precisions": precisions,
              "precision_note": "each Taichi worker runs runtime.init(precision=...) and checks "
                                "Simulation.x.dtype: where the library kept another float "
                                "type the worker records 'unavailable' instead of timing. "
                                "numba and MoorDyn are f64 (MoorDyn is double); numpy is "
                                "timed in f64 and, for the f32 rows, in f32.",
              "drag": "on in every implementation (same law); panel: current 0.5 m/s normal "
                      "to it, C_n from Choo & Casarella; chain: still water, constant C_n",
              "chain_parameters": CHAIN, "panel_current_m_s": PANEL_CURRENT,
              "environment": {"rho_kg_m3": RHO, "nu_m2_s": NU, "g_m_s2": G},
              "bytes_model": {"node": BYTES_NODE, "spring": BYTES_SPRING,
                              "spring_reynolds_extra": BYTES_SPRING_RE,
                              "node_write_allocate": BYTES_NODE_WRITE_ALLOCATE,
                              "spring_write_allocate": BYTES_SPRING_WRITE_ALLOCATE,
                              "line_node": step_bytes(1, 0, False, line=True)["bytes_node"],
                              "line_spring": step_bytes(1, 1, False,
                                                        line=True)["bytes_spring"],
                              "unit": "f64 bytes; f32 halves the float words",
                              "words": {"node_floats": NODE_FLOATS, "node_ints": NODE_INTS,
                                        "spring_floats": SPRING_FLOATS,
                                        "spring_ints": SPRING_INTS,
                                        "spring_reynolds_floats": SPRING_RE_FLOATS,
                                        "spring_reynolds_ints": SPRING_RE_INTS}},
              "flops_model": {"spring": FLOPS_SPRING, "spring_reynolds_extra": FLOPS_SPRING_RE,
                              "gather_slot": FLOPS_GATHER_SLOT, "slots_per_spring": 2,
                              "node": FLOPS_NODE},
              "step": "SymplecticEulerIntegrator.step: SpringForces.evaluate (each spring "
                      "evaluated once into tension, bar_load), then per node a gather of "
                      "adj_sign * tension + bar_load over its CSR slots and the update, one "
                      "launch; on the chain (a line model) one loop over blocks of nodes, each "
                      "evaluating its springs, then gathering and updating its nodes"}
    print(f"bench: STREAM ({cfg['stream_elems']:,} doubles per array)", flush=True)
    result["stream_wait"] = wait_quiet(cfg["quiet_wait_s"])
    with Contention() as c:
        result["stream"] = stream(cfg["stream_elems"], max(3, cfg["repeats"]))
    result["stream"]["contention"] = c.record
    jobs = [("taichi", {"threads": th, "precision": prec, "cfg": cfg})
            for prec in precisions for th in threads]
    if not args.no_numba:
        jobs += [("numba", {"threads": th, "cfg": cfg}) for th in threads]
    ref_precisions = ["f64"] + [p for p in precisions if p != "f64"]
    ref_job = ("reference", {"cfg": cfg, "no_moordyn": args.no_moordyn,
                             "precisions": ref_precisions})
    runs: dict = {}
    waited = {"s": 0.0}

    def one(job, r):
        kind, spec = job
        pre = {"waited_s": 0.0}
        if cfg["jobs"] == 1 and waited["s"] < cfg["quiet_budget_s"]:
            pre = wait_quiet(min(cfg["quiet_wait_s"], cfg["quiet_budget_s"] - waited["s"]))
            waited["s"] += pre["waited_s"]
        label = (f"{kind}" + (f", {spec['threads']} thread(s)" if "threads" in spec else "")
                 + (f", {spec['precision']}" if "precision" in spec else ""))
        print(f"bench: round {r + 1}: {label}", flush=True)
        with Contention() as c:
            res = run_worker(kind, spec, timeout)
        res["contention"] = {**c.record, "before": pre}
        return res

    schedule = [(job, r) for r in range(cfg["rounds"]) for job in jobs] + [(ref_job, 0)]
    if cfg["jobs"] > 1:
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(cfg["jobs"]) as pool:
            outs = list(pool.map(lambda a: one(*a), schedule))
    else:
        outs = [one(*a) for a in schedule]
    for (job, _), res in zip(schedule, outs, strict=True):
        key = (job[0], job[1].get("threads"), job[1].get("precision"))
        runs.setdefault(key, []).append(res)
    result["taichi"], result["numba"] = {}, {}
    for prec in precisions:
        for th in threads:
            result["taichi"][f"{prec}_threads_{th}"] = merge_rounds(runs[("taichi", th, prec)])
    for th in threads:
        if args.no_numba:
            result["numba"][f"threads_{th}"] = {"status": "skipped", "threads": th}
            continue
        result["numba"][f"threads_{th}"] = merge_rounds(runs[("numba", th, None)])
    ref = runs[("reference", None, None)][0]
    if "error" in ref:
        result["numpy"] = result["moordyn"] = ref
    else:
        result["numpy"], result["moordyn"] = ref["numpy"], ref["moordyn"]
        result["numpy"]["contention"] = ref["contention"]
    result["consistency"] = {
        "taichi_vs_numpy": result["taichi"].get("f64_threads_1", {}).get("consistency"),
        "numba_vs_numpy": (result["numba"].get("threads_1", {}).get("consistency")
                           or "unavailable")}
    if "f32_threads_1" in result["taichi"]:
        w32 = result["taichi"]["f32_threads_1"]
        result["consistency"]["taichi_f32_vs_numpy_f64"] = (
            w32.get("consistency") or w32.get("reason") or w32.get("error"))
    result["precision_status"] = {
        k: (w.get("reason") or w.get("error") or w.get("status", "ok"))
        for k, w in result["taichi"].items()}
    result["analysis"] = analyse(result)
    result["wall_time_s"] = time.perf_counter() - t_start
    write_json_atomic(args.out, result)
    print(summary_table(result))
    errors = [w["error"] for part in ("taichi", "numba") for w in result[part].values()
              if "error" in w]
    errors += [e for part in ("taichi", "numba") for w in result[part].values()
               for e in w.get("rounds_failed", []) if e]
    if "error" in ref:
        errors.append(ref["error"])
    for e in errors:
        print("bench: ERROR", e, file=sys.stderr)
    print(f"bench: wrote {args.out} in {result['wall_time_s']:.0f} s", flush=True)
    return 1 if errors else 0


if __name__ == "__main__":
    raise SystemExit(main())
