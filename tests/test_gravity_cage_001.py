"""001's 1:20 gravity cage in waves (scenes/gravity_cage_1to20_waves.yaml) on a coarse grid:
the scene builds as laid out (collar, bottom collar on 5 cm lines, four lines just taut),
the mooring is symmetric (mirror lines carry equal tensions at rest and in a current), a
short wave run writes the mooring and collar columns, and the sweep picks up the transient
statistics (``taichi_cage.sweep_table.statistic_columns``) and the 001 sweep expands to 24 runs."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from steady_helpers import relax_scene

from taichi_cage.builders import build_structure
from taichi_cage.output.mooring_results import end_tensions
from taichi_cage.run import run_scene
from taichi_cage.scene import apply_overrides, scene_from_dict
from taichi_cage.scene.loader import read_scene_yaml
from taichi_cage.sweep import expand
from taichi_cage.sweep_table import results_rows, statistic_columns

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "gravity_cage_1to20_waves.yaml"
SWEEP = ROOT / "scenes" / "sweeps" / "gravity_cage_1to20.yaml"
#: 8 columns (a station every 45 deg for the fairleads) x 3 rings, 4 segments per line
COARSE = ["cage.meshes_around=8", "cage.meshes_deep=3",
          *(f"moorings.lines.{k}.segments=4" for k in range(4))]
LINES = ("up_left", "up_right", "down_left", "down_right")


def coarse(*sets: str):
    data = apply_overrides(read_scene_yaml(SCENE), [*COARSE, *sets])
    return scene_from_dict(data)


def test_scene_builds_as_laid_out():
    """Fairleads on the outer pipe at 45/135/225/315 deg, anchors at (±3.223, ±0.97, -0.97):
    each line's chord is its 3.152 m length within 0.1 % (just taut, see the scene); the
    bottom collar hangs 5 cm below the net and weighs 25 g in water."""
    scene = coarse()
    m = build_structure(scene)
    x = m.position_m
    for name in LINES:
        a = x[m.node_sets[f"moorings.{name}.anchor"][0]]
        f = x[m.node_sets[f"moorings.{name}.fairlead"][0]]
        assert abs(a[0]) == pytest.approx(3.223) and abs(a[1]) == pytest.approx(0.97)
        assert a[2] == pytest.approx(-0.97)
        assert np.hypot(f[0], f[1]) == pytest.approx(0.423)
        assert np.sign(f[:2]).tolist() == np.sign(a[:2]).tolist()
        assert np.linalg.norm(a - f) == pytest.approx(3.152, rel=1e-3)
    rim = m.node_sets["lower_rim.all"]
    top = x[rim, 2].max()
    assert top == pytest.approx(-0.43 - 0.05, abs=1e-9)
    w = ((m.mass_kg[rim] - 998.2 * m.volume_m3[rim]) * 9.81).sum()
    assert w == pytest.approx(0.25, rel=0.05)  # rim (0.245 N) plus half its hanging lines


def _steady(scene):
    model, s = relax_scene(scene)
    return end_tensions(model, s.positions(), s.slack)


@pytest.mark.parametrize("speed", [0.0, 0.08])
def test_mirror_lines_carry_equal_tensions(speed):
    """Steady balance without waves: lines mirrored about the current axis (y -> -y) carry
    the same tension to 1e-3 relative; at rest all four do; in the 8 cm/s current the upstream
    pair holds the cage (more than the downstream pair)."""
    scene = coarse("waves.kind=none", f"current.speed_m_s={speed}", "solver.kind=steady",
                   "solver.residual_tol_N=1e-4")
    tens = _steady(scene)
    t = {n: tens[f"anchor_tension_{n}_N"] for n in LINES}
    assert t["up_left"] == pytest.approx(t["up_right"], rel=1e-3, abs=1e-6)
    assert t["down_left"] == pytest.approx(t["down_right"], rel=1e-3, abs=1e-6)
    if speed == 0.0:
        assert t["up_left"] == pytest.approx(t["down_left"], rel=1e-2, abs=1e-4)
    else:
        assert t["up_left"] > t["down_left"] + 0.05


def test_short_wave_run_writes_mooring_and_collar_columns(tmp_path):
    """0.6 s of the default wave case: every time-series row has the four lines' tensions and
    the collar's motions, ``statistics`` summarises them, and the sweep's columns follow."""
    scene = coarse("solver.t_end_s=0.6", "solver.ramp_s=0.2", "solver.dt_s=1e-4")
    summary = run_scene(scene, tmp_path / "run", quiet=True, threads=1)
    with open(tmp_path / "run" / "timeseries.csv") as fh:
        rows = list(csv.DictReader(fh))
    cols = ["collar_heave_m", "collar_surge_m", "collar_pitch_deg", "volume_m3",
            *(f"anchor_tension_{n}_N" for n in LINES),
            *(f"fairlead_tension_{n}_N" for n in LINES)]
    assert rows and all(c in rows[0] for c in cols)
    assert all(math.isfinite(float(r[c])) for r in rows for c in cols)
    stats = summary["statistics"]
    assert stats["samples"] > 10
    for c in cols:
        assert stats[c]["max"] >= stats[c]["min"]
    extra = statistic_columns(summary)
    for n in LINES:
        assert extra[f"max_anchor_tension_{n}_N"] == stats[f"anchor_tension_{n}_N"]["max"]
    assert extra["max_anchor_tension_N"] == max(stats[f"anchor_tension_{n}_N"]["max"]
                                                for n in LINES)
    assert extra["max_collar_pitch_deg"] == stats["collar_pitch_deg"]["max"]
    assert extra["min_collar_pitch_deg"] == stats["collar_pitch_deg"]["min"]
    assert extra["min_volume_ratio"] == stats["volume_ratio"]["min"]


def test_sweep_rows_carry_statistics_columns_for_every_run(tmp_path):
    """A steady run has no statistics, a transient one does: both rows get the union of the
    columns (empty where a run has none), so the CSV header covers every run."""
    jobs = expand(SWEEP, tmp_path)
    assert len(jobs) == 24
    summaries = {
        0: {"converged": True},
        1: {"converged": True, "statistics": {
            "collar_pitch_deg": {"max": 9.0, "min": -8.0, "mean": 0.1, "std": 5.0},
            "anchor_tension_up_left_N": {"max": 2.5, "min": 0.0, "mean": 1.0, "std": 1.0},
            "anchor_tension_up_right_N": {"max": 2.4, "min": 0.0, "mean": 1.0, "std": 1.0}}},
    }
    rows = results_rows(jobs, summaries)
    assert list(rows[0]) == list(rows[1])
    assert rows[0]["max_anchor_tension_N"] == ""
    assert rows[1]["max_anchor_tension_N"] == 2.5
    assert rows[1]["max_anchor_tension_up_right_N"] == 2.4
    assert rows[1]["min_collar_pitch_deg"] == -8.0
    assert statistic_columns({"converged": True}) == {}
    # the 12 cases of 001 Table 2 on both currents
    cases = {(j.label["group"], j.label["current.speed_m_s"]) for j in jobs}
    assert len(cases) == 24
