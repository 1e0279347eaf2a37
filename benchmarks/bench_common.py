"""What every part of the benchmark shares: the environment and sizes, the benchmark structures
(net panel, hanging chain) with their time steps and perturbed states, and the timing
primitives (``measure``: warm-up, step count for a target time, repeats; rates per second).

Imported by ``bench.py`` and its parts (``bench_workers``, ``bench_peers``, ``bench_moordyn``,
``bench_roofline``); imports none of them. The solver comparisons (``steady_solvers``,
``implicit_vs_explicit``, ``linear_step``, ``block_descent``) take their machine description
from it; ``linear_step`` and ``block_descent`` also their best-of timing and one-case-per-process
runs.
"""

import importlib
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

# environment of every benchmark structure
RHO, NU, G = 1025.0, 1.19e-6, 9.81
PANEL_CURRENT = (0.5, 0.0, 0.0)  # m/s, normal to the panel
CHAIN = dict(length_m=100.0, span_m=80.0, depth_m=50.0, diameter_m=0.03, mass_kg_m=1.5,
             ea_N=1.0e5, normal_cd=1.2, tangential_cd=0.1, added_mass_coefficient=1.0)
#: chain time step as a fraction of the symplectic-Euler limit sqrt(m/k); rounded down to a power
#: of two so MoorDyn's sub-stepping of a Step() call adds up exactly. Explicit (forward) Euler,
#: MoorDyn's one-evaluation scheme, grows every undamped mode by 1 + (ω dt)²/2 a step: a small
#: step keeps a few thousand steps finite.
CHAIN_DT_FRACTION = 0.02
PANEL_DT_FRACTION = 0.5

FULL = dict(panel_sides=[32, 100, 317, 1000], chain_nodes=[1_000, 10_000, 100_000],
            profile_side=100, rk4_chain_nodes=10_000, repeats=5, target_s=0.15,
            stream_elems=1 << 24, rounds=2, jobs=1, quiet_wait_s=15.0, quiet_budget_s=120.0)
QUICK = dict(panel_sides=[8, 16], chain_nodes=[50, 200], profile_side=16, rk4_chain_nodes=200,
             repeats=2, target_s=0.01, stream_elems=1 << 21, rounds=1, jobs=2,
             quiet_wait_s=0.0, quiet_budget_s=0.0)

def best_of(fn, repeat: int):
    """(the least wall time of ``repeat`` calls of ``fn``, the last call's result)."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def rows_from_children(script: str, children: list[list[str]], cwd) -> list[dict]:
    """Run ``script`` once per argument list in ``children``, each in its own process (a fresh
    Taichi runtime and heap), and return the JSON object each printed on its last line."""
    rows = []
    for args in children:
        proc = subprocess.run([sys.executable, script, *args], capture_output=True, text=True,
                              check=True, cwd=cwd)
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return rows


def machine_info(threads: int = 1, precision: str = "f64") -> dict:
    """The machine a result was measured on, for its JSON: node, CPU, CPU count, the threads
    a run used and the float precision."""
    return {"node": platform.node(), "cpu": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "threads": threads, "precision": precision}


def optional_import(name: str):
    """Import an optional peer (numba, moordyn); None when it is missing or listed in the
    BENCH_DISABLE environment variable (comma-separated; the tests use it)."""
    if name in os.environ.get("BENCH_DISABLE", "").split(","):
        return None
    try:
        return importlib.import_module(name)
    except Exception:  # noqa: BLE001 - any failure to import means "unavailable"
        return None

def _dist_version(name: str) -> str:
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:  # noqa: BLE001
        return "unknown"

# ------------------------------------------------------------------------------------ models
def panel_model(side: int):
    """Square net panel of side × side nodes (the cage's default netting, mesh grouping), edges
    held, hung normal to x in deep water; C_n from Choo & Casarella as in the cage baseline."""
    from taichi_cage.builders.primitives import net_panel
    from taichi_cage.scene.schema import Twine
    n = side - 1
    w = 0.5 * n
    return net_panel(w, w, n, n, Twine(), normal=(1.0, 0.0, 0.0),
                     centre=(0.0, 0.0, -(0.5 * w + 1.0)), fixed="edges", reynolds_cd=True)


def chain_model(n_nodes: int):
    """Hanging chain between two held ends (n_nodes - 1 equal segments), constant C_n."""
    from taichi_cage.builders.primitives import chain
    c = CHAIN
    area = math.pi * c["diameter_m"] ** 2 / 4
    half = 0.5 * c["span_m"]
    return chain([-half, 0.0, -c["depth_m"]], [half, 0.0, -c["depth_m"]], n_nodes - 1,
                 c["length_m"], c["ea_N"], c["mass_kg_m"], area, drag_width_m=c["diameter_m"],
                 added_mass_coefficient=c["added_mass_coefficient"],
                 normal_cd=c["normal_cd"], tangential_cd=c["tangential_cd"], reynolds_cd=False)


def chain_dt(n_nodes: int) -> float:
    """Chain step: CHAIN_DT_FRACTION × sqrt(m/k), rounded down to a power of two."""
    c = CHAIN
    l0 = c["length_m"] / (n_nodes - 1)
    area = math.pi * c["diameter_m"] ** 2 / 4
    m = (c["mass_kg_m"] + c["added_mass_coefficient"] * RHO * area) * l0
    dt = CHAIN_DT_FRACTION * math.sqrt(m / (c["ea_N"] / l0))
    return 2.0 ** math.floor(math.log2(dt))

def _stable_dt(model) -> float:
    """Simulation.stable_dt without a system (the same Gershgorin bound)."""
    k = model.axial_stiffness_N / model.rest_length_m
    stiff = np.zeros(model.n_nodes)
    np.add.at(stiff, model.springs[:, 0], k)
    np.add.at(stiff, model.springs[:, 1], k)
    m = model.mass_kg + model.added_mass_kg
    free = ~model.fixed & (stiff > 0)
    return float(np.min(np.sqrt(2 * m[free] / stiff[free])))

def perturbed_state(model, seed=0):
    """Positions jittered by 1 % of the mean spring length (held nodes stay put), random
    velocities of 0.3 m/s: every force branch is exercised, slack springs included."""
    rng = np.random.default_rng(seed)
    x0 = model.position_m + rng.normal(0.0, 0.01 * float(np.mean(model.rest_length_m)),
                                       model.position_m.shape)
    x0[model.fixed] = model.position_m[model.fixed]
    return x0, rng.normal(0.0, 0.3, x0.shape)

def _cases(cfg: dict):
    """(record, model, current, dt) for every benchmark structure, built one at a time."""
    for side in cfg["panel_sides"]:
        model = panel_model(side)
        dt = PANEL_DT_FRACTION * _stable_dt(model)
        yield ({"kind": "panel", "side": side, "n_nodes": model.n_nodes,
                "n_springs": model.n_springs, "dt_s": dt}, model, PANEL_CURRENT, dt)
    for nn in cfg["chain_nodes"]:
        model = chain_model(nn)
        dt = chain_dt(nn)
        yield ({"kind": "chain", "n_nodes": model.n_nodes, "n_springs": model.n_springs,
                "dt_s": dt}, model, (0.0, 0.0, 0.0), dt)

def _consistency_models(cfg: dict):
    side = cfg["panel_sides"][min(1, len(cfg["panel_sides"]) - 1)]
    pm = panel_model(side)
    cm = chain_model(cfg["chain_nodes"][0])
    return {"panel": (pm, PANEL_CURRENT, PANEL_DT_FRACTION * _stable_dt(pm)),
            "chain": (cm, (0.0, 0.0, 0.0), chain_dt(cm.n_nodes))}

# ------------------------------------------------------------------------------------ timing
def _stats(times: list[float]) -> dict:
    return {"median_s": statistics.median(times), "min_s": min(times), "all_s": times}


def measure(run, repeats: int, target_s: float, warm: int = 2, max_steps: int = 1 << 16) -> dict:
    """Time ``run(k)`` (k steps, synchronised on return). The first call of ``warm`` steps
    includes compilation; its excess over the steady time is reported as compile time."""
    t0 = time.perf_counter()
    run(warm)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    run(warm)
    est = (time.perf_counter() - t0) / warm
    k = max(1, min(max_steps, int(target_s / max(est, 1e-9))))
    if k % warm:
        k += warm - k % warm
    if est > 0.5:
        repeats = min(repeats, 3)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(k)
        times.append((time.perf_counter() - t0) / k)
    st = _stats(times)
    st.update(steps_per_repeat=k, repeats=repeats,
              compile_s=max(0.0, first - warm * st["median_s"]), first_call_s=first)
    return st


def throughput(st: dict, n_nodes: int, n_springs: int, evals_per_spring: int = 1) -> dict:
    """Rates from a step-time record: node updates/s, springs/s (each spring's force applied
    once a step) and spring evaluations/s: the library's step, numpy, MoorDyn and numba's
    ``once`` layout evaluate each spring once (evaluations = springs applied), numba's
    ``slot``/``sid`` gathers from both ends (``evals_per_spring`` 2)."""
    out = {}
    for tag, key in (("median", "median_s"), ("best", "min_s")):
        t = st[key]
        out[f"node_updates_per_s_{tag}"] = n_nodes / t
        out[f"springs_per_s_{tag}"] = n_springs / t
        out[f"spring_evaluations_per_s_{tag}"] = evals_per_spring * n_springs / t
    out["spring_evaluations_per_spring"] = evals_per_spring
    return out

def _add_rates(rec: dict, n, s, evals=None):
    """Rates into every timing record under ``rec``; ``evals(key)``: spring evaluations per
    spring of the record named ``key`` (1 unless given)."""
    for key, val in rec.items():
        if isinstance(val, dict) and "median_s" in val:
            val.update(throughput(val, n, s, evals(key) if evals else 1))
        elif isinstance(val, dict):
            _add_rates(val, n, s, evals)

def _rel(a, b, scale=None):
    scale = float(np.max(np.abs(b))) if scale is None else float(scale)
    return float(np.max(np.abs(a - b)) / max(scale, 1e-300))
