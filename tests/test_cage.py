"""Whole-cage physics on coarse model-scale cages: symmetry, solver agreement, refinement,
regularisation, determinism, the divergence guard and the output contract."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from taichi_cage.builders import build_structure
from taichi_cage.cli import main as cli
from taichi_cage.physics.shielding import crossed_layers, kim2009_factor
from taichi_cage.run import RunFailed, run_scene
from taichi_cage.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
MODEL_CAGE = ROOT / "scenes" / "model_cage.yaml"
COARSE = ["cage.meshes_around=12", "cage.meshes_deep=4", "cage.bottom_meshes_radial=3",
          "output.snapshots=0"]


def _run(tmp_path, name, overrides):
    scene = load_scene(MODEL_CAGE, overrides)
    out = tmp_path / name
    summary = run_scene(scene, out, quiet=True, threads=1)
    from taichi_cage.output.snapshots import read_snapshot

    snap = read_snapshot(out / "snapshots" / "final.vtu")
    return summary, snap.points, out


@pytest.fixture(scope="module")
def steady_coarse(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("steady"), "steady", COARSE)


def test_output_contract(steady_coarse):
    summary, _, out = steady_coarse
    for key in ("scene", "solver", "converged", "sim_time_s", "wall_time_s", "steps", "n_nodes",
                "n_springs", "volume_initial_m3", "volume_m3", "volume_ratio", "drag_N",
                "max_tension_N"):
        assert key in summary, key
    assert summary["converged"] is True
    assert len(summary["drag_N"]) == 3
    assert (out / "timeseries.csv").read_text().startswith("iteration,volume_m3")
    assert (out / "snapshots" / "initial.vtu").is_file()
    assert not list(out.rglob(".*.tmp*")), "temporary files left behind"


def test_steady_state_balances_loads(steady_coarse):
    """At the steady state the load on the fixed rim balances the drag and the weight in
    water: rim load = drag (x) and drag_z − weight in water (z), to the residual."""
    summary, _, _ = steady_coarse
    scene = load_scene(MODEL_CAGE, COARSE)
    model = build_structure(scene)
    w = model.weight_in_water_N(scene.water.density_kg_m3, scene.water.gravity_m_s2)
    drag = np.array(summary["drag_N"])
    rim = np.array(summary["rim_load_N"])
    tol = 1e-3 * np.abs(drag).max()
    assert abs(rim[0] - drag[0]) < tol
    assert abs(rim[2] - (drag[2] - w)) < tol


def test_symmetric_about_current_axis(steady_coarse, mirror_error):
    """The cage and the current are symmetric under y → −y; so must the deformed shape be."""
    _, x, _ = steady_coarse
    scene = load_scene(MODEL_CAGE, COARSE)
    x0 = build_structure(scene).position_m
    err = mirror_error(x0, x)
    assert err < 1e-4 * scene.cage.diameter_m, err
    assert np.abs(x[:, 0] - x0[:, 0]).max() > 0.05  # it did deform downstream


def test_steady_solver_matches_long_rk4(tmp_path, steady_coarse):
    """Dynamic relaxation and a long RK4 transient reach the same shape: positions within 1 %
    of the cage diameter, volume ratio within 0.5 pp (docs/validation.md's claim). The
    transient really came to rest: over its last 5 s the volume drifts by less than a tenth
    of that tolerance and the kinetic energy has fallen below 1e-6 of its peak."""
    import csv

    s_steady, x_steady, _ = steady_coarse
    s_rk4, x_rk4, out = _run(tmp_path, "rk4", COARSE + [
        "solver.kind=rk4", "solver.dt_s=5e-4", "solver.t_end_s=25", "solver.ramp_s=2",
        "solver.check_interval=5000", "solver.shielding_interval=1000"])
    d = load_scene(MODEL_CAGE).cage.diameter_m
    assert np.abs(x_rk4 - x_steady).max() < 0.01 * d
    assert abs(s_rk4["volume_ratio"] - s_steady["volume_ratio"]) < 0.005
    with open(out / "timeseries.csv") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["time_s"]) for r in rows])
    vol = np.array([float(r["volume_m3"]) for r in rows])
    ke = np.array([float(r["kinetic_energy_J"]) for r in rows])
    last = t >= t[-1] - 5.0 - 1e-9
    assert np.ptp(vol[last]) / s_rk4["volume_initial_m3"] < 0.1 * 0.005
    assert ke[-1] < 1e-6 * ke.max()
    assert s_rk4["volume_ratio"] < 0.99  # and it did deform


def test_symplectic_euler_matches_steady(tmp_path, steady_coarse):
    s_steady, x_steady, _ = steady_coarse
    s_se, x_se, _ = _run(tmp_path, "se", COARSE + [
        "solver.kind=symplectic_euler", "solver.dt_s=2e-4", "solver.t_end_s=25",
        "solver.ramp_s=2", "solver.check_interval=10000", "solver.shielding_interval=1000"])
    d = load_scene(MODEL_CAGE).cage.diameter_m
    assert np.abs(x_se - x_steady).max() < 0.01 * d
    assert abs(s_se["volume_ratio"] - s_steady["volume_ratio"]) < 0.005


def test_transient_started_from_the_steady_state_stays_there(tmp_path, steady_coarse):
    """``solver.start_from: steady``: the steady state in the current is an equilibrium of the
    transient equations (the structure at rest sees the same relative flow), so a symplectic-
    Euler run from it without waves stays there: positions within 1 mm of the steady shape
    over 2 s, and the current is on in full from the first step (no second ramp-up)."""
    s_steady, x_steady, _ = steady_coarse
    s_se, x_se, out = _run(tmp_path, "se_from_steady", COARSE + [
        "solver.kind=symplectic_euler", "solver.dt_s=2e-4", "solver.t_end_s=2",
        "solver.ramp_s=2", "solver.check_interval=1000", "solver.start_from=steady",
        "solver.shielding_interval=1000"])
    assert s_se["solver_steady_start"]["converged"]
    assert np.abs(x_se - x_steady).max() < 1e-3
    rows = (out / "timeseries.csv").read_text().splitlines()
    first_drag = float(rows[2].split(",")[3])  # drag x after the first check interval
    assert first_drag == pytest.approx(s_steady["drag_N"][0], rel=0.01)


def test_volume_ratio_converges_with_refinement(tmp_path):
    """Volume ratio at 0.3 m/s for three mesh resolutions (virtual meshes × 1, 1.5, 2):
    the change from medium to fine is smaller than from coarse to medium, and below the
    bound of docs/validation.md on the mesh effect (≤ 0.6 pp: 48 → 72 → 96 meshes, 002 cage)."""
    ratios = []
    for k, (na, nd, nb) in enumerate([(12, 4, 4), (16, 6, 6), (24, 9, 9)]):
        s, _, _ = _run(tmp_path, f"ref{k}", [
            f"cage.meshes_around={na}", f"cage.meshes_deep={nd}",
            f"cage.bottom_meshes_radial={nb}", "current.speed_m_s=0.3", "output.snapshots=0"])
        assert s["converged"], s["message"]
        ratios.append(s["volume_ratio"])
    d1, d2 = abs(ratios[1] - ratios[0]), abs(ratios[2] - ratios[1])
    assert d2 < d1, ratios
    assert d2 < 0.006, ratios


def test_slack_regularisation_moves_volume_less_than_the_readme_claims(tmp_path):
    """Compressed netting keeping 1e-5 of its EA (the default) against none, on the 002 cage
    at its default resolution and 0.6 m/s (where the most netting is slack): the volume ratio
    moves by less than docs/validation.md's 0.05 pp ("moves no volume ratio by more than 0.05 pp
    against none at all")."""
    runs = {}
    for reg in ("1e-5", "0"):
        scene = load_scene(ROOT / "scenes" / "tuna_cage.yaml", [
            "current.speed_m_s=0.6", f"solver.slack_stiffness_fraction={reg}",
            "output.snapshots=0", "output.render=false"])
        runs[reg] = run_scene(scene, tmp_path / f"reg{reg}", quiet=True, threads=1)
        assert runs[reg]["converged"], runs[reg]["message"]
    assert abs(runs["0"]["volume_ratio"] - runs["1e-5"]["volume_ratio"]) < 0.0005


def test_same_scene_same_numbers(tmp_path, steady_coarse):
    _, x1, _ = steady_coarse
    _, x2, _ = _run(tmp_path, "again", COARSE)
    assert np.array_equal(x1, x2)


def test_shielding_counts_layers_from_geometry():
    """Rear half of the undeformed side net sits behind one layer of the front half: its
    velocity factor is 002 eq. 10 for the net's solidity; the front half sees the free stream."""
    scene = load_scene(MODEL_CAGE, COARSE)
    m = build_structure(scene)
    side = m.node_sets["cage_net.all"]
    x = m.position_m
    nodes, tris, cover = crossed_layers(x, m.triangles, np.array([1.0, 0, 0]))
    crossings = np.bincount(nodes, minlength=len(x))
    # the rear net is fully behind the front (to round-off: the shares of a ray through shared
    # edges add up to 1)
    assert np.allclose(cover[np.isin(nodes, side)], 1.0, rtol=0, atol=1e-12)
    ring = side[(np.abs(x[side, 2]) > 1e-9) & (np.abs(x[side, 1]) < 0.9 * scene.cage.diameter_m
                                               / 2)]
    front = ring[x[ring, 0] < 0]
    rear = ring[x[ring, 0] > 0]
    assert np.all(crossings[front] == 0)
    assert np.all(crossings[rear] == 1)
    assert np.isclose(kim2009_factor(0.2135), 0.8404, atol=5e-4)  # 002 §2.1: ≈ 0.84


def test_a_net_edge_on_to_the_current_does_not_shield_by_round_off():
    """The bottom net as built lies in the plane of the horizontal current: its panels are
    edge-on, the rays from its nodes run inside that plane, and it leaves no wake to cross.
    Perturbing every position by a random 1e-9 relative (another CPU's last bits) tilts the
    panels by about that much: the factors stay within 1e-4 of the exact shape's (with the
    panels counted fully once tilted, 22 nodes of the model cage moved by up to 0.24). A
    single panel inclined α to the flow counts sin α / sin 1° below 1°, fully above."""
    from taichi_cage.physics.shielding import shielding_factors, shielding_for
    from taichi_cage.scene.options import physics_options

    scene = load_scene(MODEL_CAGE)
    model = build_structure(scene)
    options = physics_options(scene)
    x = model.position_m
    exact = shielding_for(model, options, x)
    from taichi_cage.components import Component

    bottom = model.node_component == int(Component.BOTTOM_NET)
    assert bottom.sum() > 10 and np.ptp(x[bottom, 2]) == 0.0  # flat: in the current's plane
    for seed in (1, 2):
        tilted = x * (1.0 + 1e-9 * np.random.default_rng(seed).standard_normal(x.shape))
        # 1e-4 moves a node's drag by 2e-4 relative: far below what the round-off checks
        # allow a balance (docs/validation.md, round-off); the tilt itself moves the factors
        # by ~1e-6
        assert np.abs(shielding_for(model, options, tilted) - exact).max() < 1e-4

    def factor(alpha_deg: float) -> float:
        a = np.radians(alpha_deg)
        panel = np.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0],
                          [-2.0 * np.cos(a), 0.0, 2.0 * np.sin(a)]])
        node = np.array([[5.0, 0.0, 0.6 * np.sin(a)]])  # inside the panel's shadow
        return shielding_factors(np.vstack([panel, node]), np.array([[0, 1, 2]]), [0.2],
                                 np.array([1.0, 0.0, 0.0]), mode="constant",
                                 constant_factor=0.85)[3]

    assert factor(2.0) == pytest.approx(0.85, rel=1e-12)
    for alpha in (0.5, 1e-7):
        weight = np.sin(np.radians(alpha)) / np.sin(np.radians(1.0))
        assert factor(alpha) == pytest.approx(0.85 ** weight, rel=1e-9)


def test_divergence_guard_keeps_last_good_state(tmp_path):
    out = tmp_path / "diverged"
    scene = load_scene(MODEL_CAGE, COARSE + [
        "solver.kind=symplectic_euler", "solver.dt_s=2e-4", "solver.t_end_s=5",
        "solver.check_interval=500", "solver.max_speed_m_s=0.001",
        "solver.shielding_interval=1000"])
    with pytest.raises(RunFailed, match=r"diverged at step 500 .*node \d+ .*last good state"):
        run_scene(scene, out, quiet=True, threads=1)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and summary["diverged"] is True
    assert (out / "snapshots" / "last_good.vtu").is_file()
    assert not (out / "snapshots" / "final.vtu").exists()


def test_unstable_time_step_is_refused(tmp_path, capsys):
    rc = cli(["run", str(MODEL_CAGE), "--out", str(tmp_path / "r"), "--quiet",
              *sum((["--set", o] for o in COARSE + ["solver.kind=rk4", "solver.dt_s=0.01"]),
                   [])])
    assert rc == 2  # unusable input, refused before anything is compiled
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "solver.dt_s" in err[0] and "stability limit" in err[0]


def test_sigterm_stops_a_run_and_keeps_its_files(tmp_path):
    """A transient stopped by SIGTERM (as a batch system stops a job) still writes its time
    series, a summary that says it was interrupted (not diverged) and the state it reached."""
    import signal
    import subprocess
    import sys

    out = tmp_path / "stopped"
    cmd = [sys.executable, "-m", "taichi_cage.cli", "run", str(MODEL_CAGE), "--out", str(out),
           *[f"--set={o}" for o in COARSE], "--set=solver.kind=symplectic_euler",
           "--set=solver.dt_s=2e-4", "--set=solver.t_end_s=1000", "--set=solver.threads=1",
           "--set=solver.check_interval=500", "--set=solver.shielding_interval=1000",
           "--set=output.progress_interval_s=0.01"]
    proc = subprocess.Popen(cmd, cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    for line in proc.stdout:  # wait until it is stepping
        if "symplectic_euler step" in line and " t=    0.000" not in line:
            break
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "interrupted after step" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["diverged"] is False
    assert summary["completed"] is False
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) >= 3  # header, t = 0 and at least one interval
    assert (out / "snapshots" / "last_good.vtu").is_file()
