"""The benchmark script: ``bench.py --quick`` runs end to end and writes the JSON it promises, and
its numpy step is the library's step to round-off (a consistency check of the physics the
benchmark times, not a speed check: nothing here asserts on timings).

numba and MoorDyn are optional for ``bench.py`` (it records ``unavailable`` without them; that
path is checked in-process with ``BENCH_DISABLE``), but not for this suite: the tests need the
``bench`` extra (``pip install -e '.[bench]'``, which ``scripts/bootstrap.sh`` installs), and
fail naming it when a peer is missing, so the numba and MoorDyn checks never skip silently.

The library's step evaluates each spring once (``SpringForces.evaluate``) and gathers the
stored forces per node (``Simulation.node_force``). If the force law there changes, ``NumpyStep``
(and the numba kernels) in ``benchmarks/bench_peers.py`` must follow, or
``test_numpy_step_matches_taichi_step`` fails. ``bench.py`` re-exports the names used here.

The quick run times Taichi in f64 and f32; an f32 worker whose library kept f64 fields must
record "f32 unavailable" rather than a timing (``test_f32_unavailable_is_recorded``).
"""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks" / "bench.py"

ROUND_OFF = 1e-10
MISSING = "not installed: pip install -e '.[bench]' (scripts/bootstrap.sh installs the extra)"


@pytest.mark.parametrize("peer", ["numba", "moordyn"])
def test_bench_peers_are_installed(peer):
    """The numba and MoorDyn checks below need their packages: fail, naming the fix."""
    if importlib.util.find_spec(peer) is None:
        pytest.fail(f"{peer} {MISSING}")


def _load_bench():
    spec = importlib.util.spec_from_file_location("taichi_cage_bench", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def bench():
    return _load_bench()


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "x.json"
    # one thread: the layout and the checks are the same, at half the worker start-ups
    proc = subprocess.run([sys.executable, str(BENCH), "--quick", "--threads", "1", "--out",
                           str(out)],
                          capture_output=True, text=True, timeout=600, cwd=str(ROOT))
    assert proc.returncode == 0, (proc.stdout[-2000:], proc.stderr[-4000:])
    assert not list(out.parent.glob("*.tmp")), "temporary file left behind"
    return json.loads(out.read_text())


def _timing(rec):
    for key in ("median_s", "min_s", "compile_s", "repeats", "steps_per_repeat"):
        assert key in rec, key
    assert 0 < rec["min_s"] <= rec["median_s"]


def test_quick_json_layout(quick):
    r = quick
    assert r["schema"].startswith("taichi_cage.bench/")
    assert r["quick"] is True
    assert {"platform", "cpu_count", "python"} <= set(r["machine"])
    assert r["precisions"] == ["f64", "f32"]
    assert r["threads"] == sorted(set(r["threads"])) and 1 in r["threads"]
    assert "what_if" not in json.dumps(r)  # the obsolete what-if mode is gone everywhere
    n_ok = 0
    for th in r["threads"]:
        st = r["stream"][f"threads_{th}"]
        assert st["bandwidth_B_s"] > 0
        for k in ("copy", "triad"):
            _timing_keys = {"median_s", "min_s", "bandwidth_B_s_best"}
            assert _timing_keys <= set(st[k])
        for prec in r["precisions"]:
            w = r["taichi"][f"{prec}_threads_{th}"]
            assert "error" not in w, w.get("error")
            assert w["threads"] == th and w["precision"] == prec
            if w["status"] != "ok":
                # only f32 may be missing, and then for the honest reason
                assert prec == "f32" and w["status"] == "unavailable"
                dtype = w["library_precision"]["field_dtype"]
                assert w["reason"] == f"f32 unavailable: fields are {dtype}"
                assert "cases" not in w
                continue
            n_ok += 1
            assert w["library_precision"]["field_dtype"] == prec
            kinds = {(c["kind"], c["n_nodes"]) for c in w["cases"]}
            assert {k for k, _ in kinds} == {"panel", "chain"}
            for c in w["cases"]:
                for mode in ("per_step_launch", "solver_parallel_path", "serial_batch"):
                    rec = c["se"][mode]
                    _timing(rec)
                    assert rec["node_updates_per_s_best"] > 0
                    # each spring evaluated once a step: evaluations = springs applied
                    assert rec["spring_evaluations_per_s_best"] == rec["springs_per_s_best"] > 0
            prof = w["profile"]
            for k in ("empty_kernel", "parallel_loop_64", "serial_loop_64",
                      "parallel_loop_64_4_template_args", "se_step_4_nodes", "spring_pass_only",
                      "forces_only", "update_only", "se_step_per_launch", "se_serial_batch"):
                _timing(prof[k])
            for k in ("spring_eval_const", "spring_eval_re"):
                assert w["arithmetic"][k]["flop_rate_best"] > 0
        nb = r["numba"][f"threads_{th}"]
        assert nb["status"] == "ok", f"numba peer {nb['status']}: numba {MISSING}"
        for c in nb["cases"]:
            for k in ("once_per_step_call", "once_fused", "slot_per_step_call",
                      "sid_per_step_call", "slot_fused"):
                _timing(c[k])
                evals = 1 if k.startswith("once") else 2
                assert c[k]["spring_evaluations_per_spring"] == evals
    assert r["taichi"]["f64_threads_1"]["status"] == "ok"
    assert r["numpy"]["cases"]
    for c in r["numpy"]["cases"]:
        _timing(c["numpy"])
        assert c["numpy"]["state_dtype"] == "float64"
        _timing(c["numpy_f32"])
        assert c["numpy_f32"]["state_dtype"] == "float32"
    md = r["moordyn"]
    assert md["status"] == "ok", f"MoorDyn peer {md['status']}: moordyn {MISSING}"
    schemes = {m["scheme"] for m in md["chain"]}
    assert schemes == {"Euler", "RK4"}
    for m in md["chain"]:
        _timing(m)
        assert np.isfinite(m["mid_node_z_m"])
    rows = r["analysis"]["rows"]
    assert len(rows) == n_ok * len(r["taichi"]["f64_threads_1"]["cases"])
    for row in rows:
        for k in ("precision", "node_updates_per_s_best", "spring_evaluations_per_s_best",
                  "bytes_per_node", "memory_bound_s", "arithmetic_bound_s",
                  "fraction_of_bandwidth", "fraction_of_roofline", "roofline_s",
                  "binding_bound", "taichi_vs_numpy"):
            assert k in row, k
        assert row["roofline_s"] == max(row["memory_bound_s"], row["arithmetic_bound_s"])
        assert row["numpy_precision"] == row["precision"]
        assert row["taichi_vs_numba"] > 0
        if row["kind"] == "chain":
            assert row["taichi_vs_moordyn"] > 0
    f64_panel = [x for x in rows if x["precision"] == "f64" and x["kind"] == "panel"][0]
    f32_panel = [x for x in rows if x["precision"] == "f32" and x["kind"] == "panel"]
    if f32_panel:  # f32 halves the float words, not the integers
        assert f32_panel[0]["bytes_per_node"] < f64_panel["bytes_per_node"]


def test_quick_consistency_recorded(quick):
    """The run's own check: the numpy (and numba) step equals the Taichi step to round-off."""
    c = quick["consistency"]["taichi_vs_numpy"]
    for case in ("panel", "chain"):
        assert c[case]["field_dtype"] == "f64"
        for k in ("force_rel", "v_rel", "x_step_rel"):
            assert c[case][k] < ROUND_OFF, (case, k, c[case][k])
    nb = quick["consistency"]["numba_vs_numpy"]
    assert nb != "unavailable", f"numba {MISSING}"
    for case in ("panel", "chain"):
        for layout in ("once", "slot", "sid"):
            assert nb[case][layout]["v_rel"] < ROUND_OFF
            assert nb[case][layout]["x_step_rel"] < ROUND_OFF
    # f32 is recorded against the f64 reference (not asserted to round-off: it is f32)
    c32 = quick["consistency"]["taichi_f32_vs_numpy_f64"]
    if isinstance(c32, dict):
        assert c32["panel"]["field_dtype"] == "f32"
        assert c32["panel"]["force_rel"] < 1e-3
    else:
        assert c32.startswith("f32 unavailable")


def test_f32_unavailable_is_recorded(bench, quick):
    """In this process the runtime is f64: a worker asking the library for f32 finds f64
    fields and reports so; the analysis keeps such a worker out of the rows and the table
    says why."""
    lib = bench.library_precision("f32")
    assert lib == {"status": "unavailable", "field_dtype": "f64",
                   "reason": "f32 unavailable: fields are f64"}
    assert bench.library_precision("f64")["status"] == "ok"
    r = json.loads(json.dumps(quick))
    r["taichi"] = {"f64_threads_1": r["taichi"]["f64_threads_1"],
                   "f32_threads_1": {"threads": 1, "precision": "f32", **lib}}
    an = bench.analyse(r)
    assert {row["precision"] for row in an["rows"]} == {"f64"}
    assert an["unavailable"] == [{"worker": "f32_threads_1", "threads": 1, "precision": "f32",
                                  "reason": "f32 unavailable: fields are f64"}]
    r["analysis"] = an
    table = bench.summary_table(r)
    assert "f32, 1 thread(s): f32 unavailable: fields are f64" in table
    assert "what-if" not in table.lower()


@pytest.mark.parametrize("structure", ["panel_knots_slack", "chain"])
def test_numpy_step_matches_taichi_step(bench, structure):
    """In this process (the session's one-thread runtime): forces and one symplectic-Euler step
    from a perturbed state, library kernel vs the benchmark's numpy mirror, with sphere drag,
    Choo & Casarella C_n and the slack-spring regularisation all active on the panel."""
    import taichi as ti

    from taichi_cage.builders.primitives import net_panel
    from taichi_cage.physics.options import PhysicsOptions
    from taichi_cage.physics.system import make_simulation
    from taichi_cage.scene.schema import Twine
    from taichi_cage.solvers.explicit import SymplecticEulerIntegrator

    slack = 0.0
    if structure == "chain":
        model = bench.chain_model(40)
        current = (0.0, 0.0, 0.0)
        dt = bench.chain_dt(model.n_nodes)
    else:
        # top row 2 cm above the still-water surface, inside the wetted band; knots for
        # sphere drag
        model = net_panel(3.0, 2.0, 6, 4, Twine(knot_diameter_m=0.012), centre=(0.0, 0.0, -0.98),
                          fixed="edges", reynolds_cd=True)
        current = (0.4, 0.1, 0.0)
        dt = 0.5 * bench._stable_dt(model)
        slack = 1e-3
    assert structure == "chain" or model.sphere_cda_m2.max() > 0
    x0, v0 = bench.perturbed_state(model, seed=3)
    s = make_simulation(model, PhysicsOptions(water_density=bench.RHO, viscosity=bench.NU,
                                              gravity=bench.G, slack_stiffness_fraction=slack))
    s.set_current(current)
    s.set_state(x0, v0)
    s.evaluate_forces(1.0, 1)
    se = SymplecticEulerIntegrator(s)
    se.step(s.x, s.v, se.scratch.x, se.scratch.v, dt, 1.0)
    ti.sync()
    ref = bench.NumpyStep(model, current, slack=slack)
    f_np = ref.forces(x0, v0)
    x_np, v_np = ref.step(x0, v0, dt)
    f_ti = s.force.to_numpy()
    assert bench._rel(f_np, f_ti) < ROUND_OFF
    assert bench._rel(v_np, se.scratch.v.to_numpy()) < ROUND_OFF
    assert bench._rel(x_np, se.scratch.x.to_numpy(), np.max(np.abs(x_np - x0))) < ROUND_OFF
    # held nodes stay put and at rest in both
    assert np.array_equal(x_np[model.fixed], x0[model.fixed])
    assert not np.any(v_np[model.fixed])
    if structure != "chain":
        wet = ref.wetted(x0[:, 2])
        assert np.any((wet > 0) & (wet < 1))  # the wetted band is exercised


def test_bytes_and_flops_model(bench):
    """The roofline's byte and flop counts are what the comments say they are."""
    b = bench.step_bytes(10, 20, reynolds=False)
    assert b["bytes_per_step"] == 10 * bench.BYTES_NODE + 20 * bench.BYTES_SPRING
    # per node: x, v in and out (4 × 24), mass, volume, cda, shield, added (5 × 8), fixed,
    # adj_off (2 × 4), ke_node (8)
    assert bench.BYTES_NODE == 4 * 24 + 5 * 8 + 2 * 4 + 8 == 152
    # per spring: spring_i, spring_j (2 × 4), l0, ea, width, cn, ct (5 × 8), tonly (4),
    # spring_t + spring_h written (48) and gathered back (48), adj_s + adj_sign at both CSR
    # slots (2 × (4 + 8))
    assert bench.BYTES_SPRING == 2 * 4 + 5 * 8 + 4 + 48 + 48 + 2 * (4 + 8) == 172
    # with Re-dependent C_n: dtw (8) and use_re (4)
    assert bench.BYTES_SPRING_RE == 12
    assert (bench.step_bytes(10, 20, True)["bytes_per_step"] - b["bytes_per_step"]
            == 20 * bench.BYTES_SPRING_RE)
    assert (b["bytes_per_step_write_allocate"] - b["bytes_per_step"]
            == 10 * bench.BYTES_NODE_WRITE_ALLOCATE + 20 * bench.BYTES_SPRING_WRITE_ALLOCATE)
    # f32 halves the float words, the integers stay 4 B
    b32 = bench.step_bytes(1, 0, False, "f32")
    assert b32["bytes_node"] == bench.NODE_FLOATS * 4 + bench.NODE_INTS * 4 == 80
    assert bench.step_bytes(1, 1, True, "f32")["bytes_spring"] == (19 + 1) * 4 + (5 + 1) * 4
    # the line step (the chain) streams neither adj_off, nor adj_s + adj_sign, nor the spring
    # forces back (each block gathers its own springs from cache): 148 B a node, 100 a spring
    line = bench.step_bytes(10, 9, False, line=True)
    assert (line["bytes_node"], line["bytes_spring"]) == (152 - 4, 172 - 48 - 2 * (4 + 8))
    # flops: each spring evaluated once, gathered at its two ends, plus the node
    assert bench.step_flops(1, 1, False) == (bench.FLOPS_NODE + bench.FLOPS_SPRING
                                             + 2 * bench.FLOPS_GATHER_SLOT)
    assert bench.step_flops(1, 1, True) - bench.step_flops(1, 1, False) == bench.FLOPS_SPRING_RE


def test_optional_peers_unavailable(bench, monkeypatch):
    """Without numba or MoorDyn the parts that need them report 'unavailable'."""
    monkeypatch.setenv("BENCH_DISABLE", "numba,moordyn")
    assert bench.build_numba() is None
    cfg = dict(bench.QUICK)
    assert bench.worker_numba({"threads": 1, "cfg": cfg})["status"] == "unavailable"
    assert bench.moordyn_runs(cfg) == {"status": "unavailable"}


def _row(kind, n, threads, best_s, mode="per_step_launch", precision="f64", serial_s=None):
    serial_s = best_s if serial_s is None else serial_s
    per_step = best_s if mode == "per_step_launch" else 2 * best_s
    return {"kind": kind, "n_nodes": n, "threads": threads, "precision": precision,
            "taichi_best_s_min": best_s, "taichi_best_mode": mode,
            "taichi_serial_s_min": serial_s, "taichi_per_step_s_min": per_step}


def test_thread_scaling_flags_a_slower_second_thread(bench):
    """The analysis gives each multi-thread row its speed-up over the same structure, size and
    precision at one thread, and flags one below 1 (a second thread must never lose: the
    serial batch is open to a 2-thread runtime too); the summary names the slow rows."""
    rows = [_row("panel", 100_489, 1, 5.75e-3, "serial_batch"),
            _row("panel", 100_489, 2, 7.19e-3, serial_s=8.0e-3),
            _row("chain", 10_000, 1, 2.8e-4, "serial_batch"),
            _row("chain", 10_000, 2, 1.4e-4, serial_s=2.8e-4),
            _row("chain", 10_000, 2, 2.0e-4, precision="f32"),  # no 1-thread f32 row
            _row("chain", 1_000, 2, 3e-5)]  # nor 1-thread row of this size
    scaling = bench.thread_scaling(rows)
    got = {(s["kind"], s["n_nodes"], s["precision"]): s for s in scaling}
    assert set(got) == {("panel", 100_489, "f64"), ("chain", 10_000, "f64")}
    panel, chain = got[("panel", 100_489, "f64")], got[("chain", 10_000, "f64")]
    assert panel["speedup_vs_1_thread"] == pytest.approx(5.75 / 7.19)
    assert panel["slower_than_one_thread"] is True
    assert (panel["mode"], panel["mode_1_thread"]) == ("per_step_launch", "serial_batch")
    # the 2-thread process ran the same serial batch 0.72× as fast: a process effect
    assert panel["serial_across_processes"] == pytest.approx(5.75 / 8.0)
    assert panel["parallel_gain_in_process"] == pytest.approx(8.0 / 7.19)
    assert chain["speedup_vs_1_thread"] == pytest.approx(2.0)
    assert chain["slower_than_one_thread"] is False
    lines = "\n".join(bench._scaling_lines(scaling))
    assert "Slower than 1 thread:** panel 100,489 f64 at 2 threads (0.80×" in lines
    assert "chain 10,000 f64 2 thr 2.00× (2.00×, 1.00)" in lines
    assert "Slower" not in "\n".join(bench._scaling_lines(scaling[1:]))
