"""The moored 50 m Mediterranean tuna cage of 000 §3.5 (scenes/mediterranean_tuna_50m.yaml) on
a coarse grid: it builds with its eight lines on the collar, mirror lines carry equal
tensions at rest, and a current loads the upstream lines more than the downstream ones."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from steady_helpers import relax_scene

from taichi_cage.build import build_structure
from taichi_cage.build.mooring import end_tensions
from taichi_cage.run import run_scene
from taichi_cage.scene import load_scene

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "mediterranean_tuna_50m.yaml"
#: 16 columns (a collar node every 22.5°, so one at each line's angle), 3 rings, 3 bottom rings
COARSE = ["cage.meshes_around=16", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3",
          "cage.lower_edge_sinkers.count=16", "cage.lower_edge_sinkers.weight_in_water_N=801.75",
          "output.snapshots=0"]
NAMES = [f"m{a:03d}" for a in range(0, 360, 45)]
MIRRORS = [("m045", "m315"), ("m090", "m270"), ("m135", "m225")]


def coarse(*sets):
    return load_scene(SCENE, COARSE + list(sets))


def test_scene_builds_with_eight_lines_on_the_collar():
    scene = coarse()
    model = build_structure(scene)
    outer = set(model.node_sets["collar.outer"].tolist())
    for name in NAMES:
        top = int(model.node_sets[f"moorings.{name}.fairlead"][0])
        assert top in outer
        p = model.position_m[top]
        assert math.degrees(math.atan2(p[1], p[0])) % 360 == pytest.approx(int(name[1:]),
                                                                           abs=1e-6)
        anchor = model.position_m[int(model.node_sets[f"moorings.{name}.anchor"][0])]
        assert anchor[2] == -80.0 and np.hypot(anchor[0], anchor[1]) == pytest.approx(255.0)
        assert len(model.node_sets[f"moorings.{name}.all"]) == 17  # 16 of 000's 15.5 m


def test_mirror_lines_carry_equal_tensions_at_rest():
    """Still water, steady relaxation: each line pair mirrored about the current axis (and,
    with eight-fold symmetry, every line) carries the same tension, near the 1.1 kN of the
    elastic catenary the anchors' radius was chosen for."""
    scene = coarse("waves.kind=none", "current.speed_m_s=0", "solver.kind=steady",
                   "solver.residual_tol_N=0.5", "solver.max_iterations=400000")
    model, s = relax_scene(scene)
    t = end_tensions(model, s.positions())
    for a, b in MIRRORS:
        assert t[f"fairlead_tension_{a}_N"] == pytest.approx(t[f"fairlead_tension_{b}_N"],
                                                             rel=1e-6)
    f = [t[f"fairlead_tension_{n}_N"] for n in NAMES]
    assert max(f) - min(f) < 1e-3 * max(f)
    assert 500.0 < np.mean(f) < 2000.0


def test_current_loads_the_upstream_lines_more(tmp_path):
    """The moored cage's steady state in the 0.7 m/s current (coming from 180°): the upstream
    lines carry far more than the downstream ones, and mirror lines about the current axis
    carry the same tension (the steady state keeps the scene's symmetry). Dynamic relaxation:
    the Newton solver does not yet reach its strict stop here (the collar submerges)."""
    scene = coarse("waves.kind=none", "solver.kind=relaxation", "solver.residual_tol_N=1",
                   "solver.max_iterations=400000")
    summary = run_scene(scene, tmp_path, quiet=True, threads=1)
    assert summary["converged"], summary["message"]
    t = {n: v["fairlead_tension_N"] for n, v in summary["moorings"]["lines"].items()}
    up = t["m135"] + t["m180"] + t["m225"]
    down = t["m315"] + t["m000"] + t["m045"]
    assert up > 5.0 * down
    assert t["m180"] > t["m000"]
    for a, b in MIRRORS:
        assert t[a] == pytest.approx(t[b], rel=1e-3)
