"""Roofline of the step: the bytes and flops one step must move and do, the machine's memory
bandwidth (a STREAM-like copy and triad in numpy), and the analysis that sets every Taichi
timing against the memory bound and the arithmetic bound (flops × the scalar rate the Taichi
worker measured on the spring's op mix, ``bench_workers.arithmetic_rates``) and against the
peers.
"""

import time

import numpy as np

from benchmarks.bench_common import _stats

# ----------------------------------------------------------------------------- bytes and flops
# The step (SymplecticEulerIntegrator.step) is two loops in one launch:
# ``SpringForces.evaluate`` over springs, then ``_node`` over nodes (node_force's gather + the
# update). Bytes are counted as STREAM counts
# them: every field the step touches is streamed once per step (stores counted once, no
# write-allocate); what a loop reads through an index (neighbour x, v, shield in the spring
# pass, spring_t/spring_h at the gather's second slot of a spring) is assumed to hit in cache,
# and x, v, shield, read by both loops, are counted once: a lower bound on the traffic. Counts
# are in words of the float type (8 B in f64, 4 B in f32) and 4 B integers.
#: per node: xin, vin (3 + 3), mass, volume, cda, shield, added (5), xout, vout (3 + 3), ke_node
#: (1) floats; fixed, adj_off (2) integers. (adj_o is no longer read by the step.)
NODE_FLOATS, NODE_INTS = 3 + 3 + 5 + 3 + 3 + 1, 2
#: per spring: l0, ea, width, cn, ct (5); spring_t + spring_h written by the spring pass (6) and
#: read back by the gather (6); adj_sign for its two CSR slots (2) floats. spring_i, spring_j
#: (2), tonly (1), adj_s for its two CSR slots (2) integers.
SPRING_FLOATS, SPRING_INTS = 5 + 6 + 6 + 2, 2 + 1 + 2
#: extra per spring when C_n depends on Re (a compile-time switch, ``has_re``): dtw (1 float)
#: and use_re (1 integer)
SPRING_RE_FLOATS, SPRING_RE_INTS = 1, 1
#: stores that also cost a read for ownership (write-allocate): xout, vout, ke_node per node,
#: spring_t + spring_h per spring (floats)
NODE_WRITE_FLOATS, SPRING_WRITE_FLOATS = 3 + 3 + 1, 6
FLOAT_BYTES = {"f64": 8, "f32": 4}
INT_BYTES = 4


def _bytes(floats: int, ints: int, precision: str = "f64") -> int:
    return floats * FLOAT_BYTES[precision] + ints * INT_BYTES


#: the same counts in f64 bytes: 152 per node, 172 per spring (+12 with Re)
BYTES_NODE = _bytes(NODE_FLOATS, NODE_INTS)
BYTES_SPRING = _bytes(SPRING_FLOATS, SPRING_INTS)
BYTES_SPRING_RE = _bytes(SPRING_RE_FLOATS, SPRING_RE_INTS)
BYTES_NODE_WRITE_ALLOCATE = _bytes(NODE_WRITE_FLOATS, 0)
BYTES_SPRING_WRITE_ALLOCATE = _bytes(SPRING_WRITE_FLOATS, 0)

#: flops of one spring evaluation (constant C_n, wet bar), counted from
#: SpringForces.evaluate: d 3, |d| 6 (1 sqrt), e 4 (3 div), strain 2, tension 1, spring_t =
#: tension e 3, wetted 6, current at the midpoint 5, relative velocity 15 (both ends' v ×
#: use_vel), v_t 8, v_n 3, |v_n| 6 (sqrt), prefactor 4, C_n|v_n|v_n 4, C_t|v_t|v_t 10 (sqrt),
#: sum 3, scale 3. ``spring_eval`` (the arithmetic-rate kernel) counts the same 86: its
#: velocities carry no use_vel factor (−3) and it returns f + fh (+3).
FLOPS_SPRING = 86
#: extra for Choo & Casarella C_n (Re = |v_n| d / ν: mul, div; the Re > 30 branch: max, min,
#: sqrt, div, add)
FLOPS_SPRING_RE = 7
#: the gather, per CSR slot (2 per spring): adj_sign × spring_t 3, f += 3, fh += 3
FLOPS_GATHER_SLOT = 9
#: per node: weight and buoyancy 6, wetted 4, current × ramp × shield 6, v × use_vel 3, f + fh
#: 3, inertia 6, update 9 + 6, kinetic energy 7
FLOPS_NODE = 50


#: what the line step (a model that is one line, the chain) does not stream: adj_off per node
#: (1 integer); per spring the read-back of spring_t + spring_h (6 floats: each block gathers
#: its own springs while they are in cache), adj_sign (2 floats) and adj_s (2 integers)
LINE_NODE_INTS_SAVED = 1
LINE_SPRING_FLOATS_SAVED, LINE_SPRING_INTS_SAVED = 6 + 2, 2


def step_bytes(n_nodes: int, n_springs: int, reynolds: bool, precision: str = "f64",
               line: bool = False) -> dict:
    """Bytes a step streams; ``line``: the line step's (``SymplecticEulerIntegrator``'s on a
    line model: 148 B per node, 100 B per spring in f64)."""
    per_node = _bytes(NODE_FLOATS, NODE_INTS - (LINE_NODE_INTS_SAVED if line else 0),
                      precision)
    per_spring = _bytes(SPRING_FLOATS + (SPRING_RE_FLOATS if reynolds else 0)
                        - (LINE_SPRING_FLOATS_SAVED if line else 0),
                        SPRING_INTS + (SPRING_RE_INTS if reynolds else 0)
                        - (LINE_SPRING_INTS_SAVED if line else 0), precision)
    b = n_nodes * per_node + n_springs * per_spring
    wa = (n_nodes * _bytes(NODE_WRITE_FLOATS, 0, precision)
          + n_springs * _bytes(SPRING_WRITE_FLOATS, 0, precision))
    return {"bytes_per_step": b, "bytes_per_step_write_allocate": b + wa,
            "bytes_per_node": b / n_nodes, "bytes_node": per_node, "bytes_spring": per_spring}


def step_flops(n_nodes: int, n_springs: int, reynolds: bool) -> int:
    """Flops a step: each spring evaluated once, gathered at its two ends, plus the nodes."""
    per_spring = FLOPS_SPRING + (FLOPS_SPRING_RE if reynolds else 0) + 2 * FLOPS_GATHER_SLOT
    return n_nodes * FLOPS_NODE + n_springs * per_spring

# ------------------------------------------------------------------------------- bandwidth
def stream(n_elems: int, repeats: int) -> dict:
    """STREAM-like copy and triad in numpy on arrays far larger than the caches, 1 and 2 threads
    (numpy releases the GIL in its loops; each thread takes a contiguous half). Bytes counted as
    STREAM does (no write-allocate): copy 16 B/element; the triad a = b + s c runs as two numpy
    passes (a = s c; a += b) that move 40 B/element."""
    from concurrent.futures import ThreadPoolExecutor
    a = np.ones(n_elems)
    b = np.full(n_elems, 2.0)
    c = np.full(n_elems, 0.5)
    out = {"array_bytes": a.nbytes, "elements": n_elems}
    for threads in (1, 2):
        pool = ThreadPoolExecutor(threads) if threads > 1 else None
        parts = [slice(q * n_elems // threads, (q + 1) * n_elems // threads)
                 for q in range(threads)]

        def par(fn, parts=parts, pool=pool):
            if pool is None:
                fn(parts[0])
            else:
                list(pool.map(fn, parts))

        def copy(sl):
            np.copyto(b[sl], a[sl])

        def triad(sl):
            np.multiply(c[sl], 3.0, out=a[sl])
            np.add(a[sl], b[sl], out=a[sl])

        rec = {}
        for name, fn, nbytes in (("copy", copy, 16), ("triad", triad, 40)):
            par(fn)
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                par(fn)
                times.append(time.perf_counter() - t0)
            st = _stats(times)
            st["bytes_per_element"] = nbytes
            st["bandwidth_B_s_median"] = nbytes * n_elems / st["median_s"]
            st["bandwidth_B_s_best"] = nbytes * n_elems / st["min_s"]
            rec[name] = st
        rec["bandwidth_B_s"] = max(rec["copy"]["bandwidth_B_s_best"],
                                   rec["triad"]["bandwidth_B_s_best"])
        out[f"threads_{threads}"] = rec
        if pool is not None:
            pool.shutdown()
    return out

# ---------------------------------------------------------------------------------- analysis
def _by_case(cases) -> dict:
    return {(c["kind"], c["n_nodes"]): c for c in cases}


def thread_scaling(rows: list[dict]) -> list[dict]:
    """Taichi's speed-up from one thread to each larger thread count, per structure, size and
    precision: the 1-thread best step time over the n-thread one (each the faster of its two
    modes). ``slower_than_one_thread`` flags a speed-up below 1: more threads must never lose,
    since the serial batch runs as fast in a many-thread runtime as in a 1-thread one.

    Each thread count is its own process, and the same serial code can run at different speeds
    in two processes (memory placement): ``serial_across_processes`` is the 1-thread
    process's serial batch over the n-thread one's (1 if the processes ran alike), and
    ``parallel_gain_in_process`` the n-thread process's serial batch over its one launch a
    step, the threads' gain measured within one process."""
    one = {(r["kind"], r["n_nodes"], r["precision"]): r for r in rows if r["threads"] == 1}
    out = []
    for r in rows:
        base = one.get((r["kind"], r["n_nodes"], r["precision"]))
        if r["threads"] == 1 or base is None:
            continue
        speedup = base["taichi_best_s_min"] / r["taichi_best_s_min"]
        out.append({"kind": r["kind"], "n_nodes": r["n_nodes"], "precision": r["precision"],
                    "threads": r["threads"], "speedup_vs_1_thread": speedup,
                    "mode": r["taichi_best_mode"], "mode_1_thread": base["taichi_best_mode"],
                    "serial_across_processes":
                        base["taichi_serial_s_min"] / r["taichi_serial_s_min"],
                    "parallel_gain_in_process":
                        r["taichi_serial_s_min"] / r["taichi_per_step_s_min"],
                    "slower_than_one_thread": bool(speedup < 1.0)})
    return out


def analyse(result: dict) -> dict:
    """One row per structure, thread count and precision: Taichi's best time (one launch a step
    or the serial batch), the memory and arithmetic bounds in that precision, and the ratios to
    numpy (same precision where timed), numba and MoorDyn (both f64)."""
    bw = result["stream"]
    numpy_cases = _by_case(result.get("numpy", {}).get("cases", []))
    md = result.get("moordyn", {})
    md_euler = {m["n_nodes"]: m for m in md.get("chain", []) if m["scheme"] == "Euler"}
    rows, unavailable = [], []
    for key, w in result["taichi"].items():
        if "error" in w:
            continue
        th = w["threads"]
        prec = w.get("precision", "f64")
        if w.get("status", "ok") != "ok":
            unavailable.append({"worker": key, "threads": th, "precision": prec,
                                "reason": w.get("reason", w.get("status"))})
            continue
        nbw = result.get("numba", {}).get(f"threads_{th}", {})
        nb_cases = _by_case(nbw.get("cases", [])) if nbw.get("status") == "ok" else {}
        bandwidth = bw[f"threads_{th}"]["bandwidth_B_s"]
        ar = w["arithmetic"]
        for rec in w["cases"]:
            reynolds = rec["kind"] == "panel"
            nn, ns = rec["n_nodes"], rec["n_springs"]
            by = step_bytes(nn, ns, reynolds, prec, line=rec["kind"] == "chain")
            flops = step_flops(nn, ns, reynolds)
            per = rec["se"]["per_step_launch"]
            ser = rec["se"]["serial_batch"]
            best_t = min(per["min_s"], ser["min_s"])
            best_median = min(per["median_s"], ser["median_s"])
            rate = ar["spring_eval_re" if reynolds else "spring_eval_const"]["flop_rate_best"]
            row = {"kind": rec["kind"], "n_nodes": nn, "n_springs": ns, "threads": th,
                   "precision": prec,
                   "taichi_per_step_s_median": per["median_s"], "taichi_per_step_s_min":
                   per["min_s"], "taichi_serial_s_median": ser["median_s"],
                   "taichi_serial_s_min": ser["min_s"], "taichi_best_s_min": best_t,
                   "taichi_best_s_median": best_median,
                   "taichi_best_mode": "per_step_launch" if per["min_s"] <= ser["min_s"]
                   else "serial_batch",
                   "ns_per_node_best": 1e9 * best_t / nn,
                   "node_updates_per_s_best": nn / best_t,
                   "node_updates_per_s_median": nn / best_median,
                   # the step evaluates each spring once: evaluations = springs applied
                   "spring_evaluations_per_s_best": ns / best_t,
                   "springs_per_s_best": ns / best_t,
                   **by, "flops_per_step": flops, "bandwidth_B_s": bandwidth,
                   "memory_bound_s": by["bytes_per_step"] / bandwidth,
                   "memory_bound_write_allocate_s":
                       by["bytes_per_step_write_allocate"] / bandwidth,
                   "arithmetic_bound_s": flops / rate}
            row["achieved_B_s"] = by["bytes_per_step"] / best_t
            row["fraction_of_bandwidth"] = row["achieved_B_s"] / bandwidth
            # the binding roofline: the lower of the two limits, i.e. the longer time bound
            row["roofline_s"] = max(row["memory_bound_s"], row["arithmetic_bound_s"])
            row["fraction_of_roofline"] = row["roofline_s"] / best_t
            row["binding_bound"] = ("memory" if row["memory_bound_s"] >= row["arithmetic_bound_s"]
                                    else "arithmetic")
            if (rec["kind"], nn) in nb_cases:
                nbr = nb_cases[(rec["kind"], nn)]
                variants = {k: v for k, v in nbr.items() if isinstance(v, dict) and "min_s" in v}
                best = min(variants, key=lambda k: variants[k]["min_s"])
                row["numba_best_variant"] = best
                row["numba_s_min"] = variants[best]["min_s"]
                calls = [v["min_s"] for k, v in variants.items() if k.endswith("_per_step_call")]
                row["numba_per_step_call_s_min"] = min(calls)
                if "once_per_step_call" in variants:
                    row["numba_once_s_min"] = min(
                        v["min_s"] for k, v in variants.items() if k.startswith("once_"))
                row["taichi_vs_numba"] = row["numba_s_min"] / best_t
            if (rec["kind"], nn) in numpy_cases:
                npc = numpy_cases[(rec["kind"], nn)]
                row["numpy_f64_s_min"] = npc["numpy"]["min_s"]
                same = npc.get("numpy" if prec == "f64" else f"numpy_{prec}")
                row["numpy_precision"] = prec if same else "f64"
                row["numpy_s_min"] = (same or npc["numpy"])["min_s"]
                row["taichi_vs_numpy"] = row["numpy_s_min"] / best_t
                if prec != "f64":
                    row["taichi_vs_numpy_f64"] = row["numpy_f64_s_min"] / best_t
            if rec["kind"] == "chain" and nn in md_euler:
                row["moordyn_s_min"] = md_euler[nn]["min_s"]
                row["taichi_vs_moordyn"] = row["moordyn_s_min"] / best_t
            rows.append(row)
    rk4 = []
    md_rk4 = {m["n_nodes"]: m for m in md.get("chain", []) if m["scheme"] == "RK4"}
    for w in result["taichi"].values():
        for rec in w.get("cases", []):
            if "rk4" not in rec:
                continue
            best = min(rec["rk4"]["per_step_launch"]["min_s"], rec["rk4"]["serial_batch"]["min_s"])
            item = {"n_nodes": rec["n_nodes"], "threads": w["threads"],
                    "precision": w.get("precision", "f64"),
                    "taichi_per_step_s_min": rec["rk4"]["per_step_launch"]["min_s"],
                    "taichi_serial_s_min": rec["rk4"]["serial_batch"]["min_s"],
                    "node_updates_per_s_best": rec["n_nodes"] / best}
            if rec["n_nodes"] in md_rk4:
                item["moordyn_s_min"] = md_rk4[rec["n_nodes"]]["min_s"]
                item["taichi_vs_moordyn"] = item["moordyn_s_min"] / best
            rk4.append(item)
    return {"rows": rows, "rk4_chain": rk4, "unavailable": unavailable,
            "thread_scaling": thread_scaling(rows),
            "ratio_convention": "x = other's best step time / Taichi's best "
            "(min over repeats; Taichi: the faster of one launch a step and the serial batch "
            "at that thread count and precision); > 1 means Taichi is faster. numpy in the "
            "row's precision where it was timed (numpy_precision), numba and MoorDyn f64 in "
            "every row (MoorDyn is double precision)",
            "spring_evaluations": "the library's step evaluates each spring once (spring pass, "
            "then a gather of the stored forces): spring evaluations/s = springs applied/s"}
