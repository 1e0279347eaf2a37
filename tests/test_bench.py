"""The benchmark script: ``bench.py --quick`` runs end to end and writes the JSON it promises, and
its numpy step is the library's step to round-off (a consistency check of the physics the
benchmark times, not a speed check: nothing here asserts on timings).

numba and MoorDyn are optional: the quick run uses them when installed and records
``unavailable`` otherwise; the skip path is checked in-process with ``BENCH_DISABLE``.

If the force law in :meth:`CageSystem.node_force` changes, ``NumpyStep`` (and the numba kernel)
in ``benchmarks/bench.py`` must follow, or ``test_numpy_step_matches_taichi_step`` fails.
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
    proc = subprocess.run([sys.executable, str(BENCH), "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=str(ROOT))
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
    assert r["precision"] == "f64"
    assert r["threads"] == sorted(set(r["threads"])) and 1 in r["threads"]
    for th in r["threads"]:
        st = r["stream"][f"threads_{th}"]
        assert st["bandwidth_B_s"] > 0
        for k in ("copy", "triad"):
            _timing_keys = {"median_s", "min_s", "bandwidth_B_s_best"}
            assert _timing_keys <= set(st[k])
        w = r["taichi"][f"threads_{th}"]
        assert "error" not in w, w.get("error")
        assert w["threads"] == th and w["precision"] == "f64"
        kinds = {(c["kind"], c["n_nodes"]) for c in w["cases"]}
        assert {k for k, _ in kinds} == {"panel", "chain"}
        for c in w["cases"]:
            for mode in ("per_step_launch", "solver_parallel_path", "serial_batch"):
                _timing(c["se"][mode])
                assert c["se"][mode]["node_updates_per_s_best"] > 0
                assert c["se"][mode]["spring_evaluations_per_s_best"] > 0
        prof = w["profile"]
        for k in ("empty_kernel", "parallel_loop_64", "serial_loop_64",
                  "parallel_loop_64_4_template_args", "se_step_4_nodes", "forces_only",
                  "update_only", "se_step_per_launch", "se_serial_batch"):
            _timing(prof[k])
        for k in ("spring_eval_const", "spring_eval_re"):
            assert w["arithmetic"][k]["flop_rate_best"] > 0
        nb = r["numba"][f"threads_{th}"]
        assert nb["status"] in ("ok", "unavailable")
        if nb["status"] == "ok":
            for c in nb["cases"]:
                for k in ("slot_per_step_call", "sid_per_step_call", "slot_fused"):
                    _timing(c[k])
    assert r["numpy"]["cases"]
    for c in r["numpy"]["cases"]:
        _timing(c["numpy"])
    md = r["moordyn"]
    assert md["status"] in ("ok", "unavailable")
    if md["status"] == "ok":
        schemes = {m["scheme"] for m in md["chain"]}
        assert schemes == {"Euler", "RK4"}
        for m in md["chain"]:
            _timing(m)
            assert np.isfinite(m["mid_node_z_m"])
    rows = r["analysis"]["rows"]
    assert len(rows) == len(r["threads"]) * len(r["taichi"]["threads_1"]["cases"])
    for row in rows:
        for k in ("node_updates_per_s_best", "spring_evaluations_per_s_best", "bytes_per_node",
                  "memory_bound_s", "arithmetic_bound_s", "fraction_of_bandwidth",
                  "binding_bound", "taichi_vs_numpy"):
            assert k in row, k
        if md["status"] == "ok" and row["kind"] == "chain":
            assert row["taichi_vs_moordyn"] > 0


def test_quick_consistency_recorded(quick):
    """The run's own check: the numpy (and numba) step equals the Taichi step to round-off."""
    c = quick["consistency"]["taichi_vs_numpy"]
    for case in ("panel", "chain"):
        for k in ("force_rel", "v_rel", "x_step_rel"):
            assert c[case][k] < ROUND_OFF, (case, k, c[case][k])
    nb = quick["consistency"]["numba_vs_numpy"]
    if nb != "unavailable":
        for case in ("panel", "chain"):
            for layout in ("slot", "sid"):
                assert nb[case][layout]["v_rel"] < ROUND_OFF
                assert nb[case][layout]["x_step_rel"] < ROUND_OFF


@pytest.mark.parametrize("structure", ["panel_knots_slack", "chain"])
def test_numpy_step_matches_taichi_step(bench, structure):
    """In this process (the session's one-thread runtime): forces and one symplectic-Euler step
    from a perturbed state, library kernel vs the benchmark's numpy mirror, with sphere drag,
    Choo & Casarella C_n and the slack-spring regularisation all active on the panel."""
    import taichi as ti

    from taichi_cage.build.primitives import net_panel
    from taichi_cage.physics.system import CageSystem
    from taichi_cage.scene.schema import Twine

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
    s = CageSystem(model, water_density=bench.RHO, viscosity=bench.NU, gravity=bench.G,
                   slack_stiffness_fraction=slack)
    s.set_current(current)
    s.set_state(x0, v0)
    s.compute_forces(1.0, 1)
    s.se_step(s.x, s.v, s.xa, s.va, dt, 1.0)
    ti.sync()
    ref = bench.NumpyStep(model, current, slack=slack)
    f_np = ref.forces(x0, v0)
    x_np, v_np = ref.step(x0, v0, dt)
    f_ti = s.force.to_numpy()
    assert bench._rel(f_np, f_ti) < ROUND_OFF
    assert bench._rel(v_np, s.va.to_numpy()) < ROUND_OFF
    assert bench._rel(x_np, s.xa.to_numpy(), np.max(np.abs(x_np - x0))) < ROUND_OFF
    # held nodes stay put and at rest in both
    assert np.array_equal(x_np[model.fixed], x0[model.fixed])
    assert not np.any(v_np[model.fixed])
    if structure != "chain":
        wet = ref.wetted(x0[:, 2])
        assert np.any((wet > 0) & (wet < 1))  # the wetted band is exercised


def test_bytes_and_flops_model(bench):
    """The roofline's byte count is what the docstring says it is."""
    b = bench.step_bytes(10, 20, reynolds=False)
    assert b["bytes_per_step"] == 10 * bench.BYTES_NODE + 20 * bench.BYTES_SPRING
    # x, v in and out (4 × 24), mass, volume, cda, shield, added (5 × 8), fixed, adj_off, ke
    assert bench.BYTES_NODE == 4 * 24 + 5 * 8 + 4 + 4 + 8
    assert (bench.step_bytes(10, 20, True)["bytes_per_step"] - b["bytes_per_step"]
            == 20 * bench.BYTES_SPRING_RE)
    assert bench.step_flops(1, 1, False) == bench.FLOPS_NODE + 2 * bench.FLOPS_SLOT


def test_optional_peers_unavailable(bench, monkeypatch):
    """Without numba or MoorDyn the parts that need them report 'unavailable'."""
    monkeypatch.setenv("BENCH_DISABLE", "numba,moordyn")
    assert bench.build_numba() is None
    cfg = dict(bench.QUICK)
    assert bench.worker_numba({"threads": 1, "cfg": cfg})["status"] == "unavailable"
    assert bench.moordyn_runs(cfg) == {"status": "unavailable"}
