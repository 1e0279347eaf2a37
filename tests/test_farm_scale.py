"""The 20-cage farm (``scenes/farm_4x5.yaml``): it validates, holds a cage in every cell, and
its anchor lines are laid out as the 2 x 4 farm's (one outward from every edge node of the
grid, two from each corner) and mirror-symmetric about both axes of the grid, so that a
current along an axis loads mirror lines alike. No solve here (benchmarks/farm_scale.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from taichi_cage.cli import main
from taichi_cage.scene.farm_schema import anchor_line_length, anchor_xyz, grid_node_xy
from taichi_cage.scene.loader import load_scene

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "farm_4x5.yaml"


def test_the_20_cage_farm_validates(no_taichi, capsys):
    assert main(["validate", str(SCENE)]) == 0
    assert "ok:" in capsys.readouterr().out


def _line_layout(scene) -> list[tuple]:
    """Each anchor line as (fairlead x, y, anchor x, y, z, line type, length, segments)."""
    grid = scene.farm.grid
    out = []
    for ln in scene.farm.anchor_lines:
        anchor = anchor_xyz(grid, ln, -scene.water.depth_m)
        out.append((*grid_node_xy(grid, *ln.node), *anchor, ln.line_type,
                    anchor_line_length(ln, scene.water.depth_m), ln.segments))
    return out


def _mirrored(line: tuple, sx: float, sy: float) -> tuple:
    fx, fy, ax, ay, az, *rest = line
    return (sx * fx, sy * fy, sx * ax, sy * ay, az, *rest)


def _rounded(line: tuple) -> tuple:
    return tuple(round(v, 6) if isinstance(v, float) else v for v in line)


@pytest.mark.parametrize("sx, sy", [(-1.0, 1.0), (1.0, -1.0)], ids=["about_y", "about_x"])
def test_the_line_layout_is_mirror_symmetric_about_both_axes(sx, sy):
    scene = load_scene(SCENE)
    assert tuple(scene.farm.grid.centre_m) == (0.0, 0.0)
    lines = [_rounded(ln) for ln in _line_layout(scene)]
    mirrored = sorted(_rounded(_mirrored(ln, sx, sy)) for ln in _line_layout(scene))
    assert sorted(lines) == mirrored


def test_one_line_outward_from_every_edge_node_two_from_each_corner():
    scene = load_scene(SCENE)
    grid = scene.farm.grid
    rows, cols = grid.rows, grid.columns
    assert (rows, cols) == (4, 5) and not scene.farm.cells  # twenty cages, none left out
    outward = {}
    for ln in scene.farm.anchor_lines:
        i, j = ln.node
        outward.setdefault((i, j), []).append(ln.anchor.angle_deg % 360.0)
    expected = {}
    for i in range(rows + 1):
        for j in range(cols + 1):
            dirs = ([270.0] if i == 0 else []) + ([90.0] if i == rows else []) \
                + ([180.0] if j == 0 else []) + ([0.0] if j == cols else [])
            if dirs:
                expected[(i, j)] = dirs
    assert {k: sorted(v) for k, v in outward.items()} \
        == {k: sorted(v) for k, v in expected.items()}


def test_the_docs_farm_scale_table_is_the_shipped_benchmark_result(no_taichi):
    """docs/validation.md's farm-scale table is benchmarks/results/farm_scale.json as
    benchmarks/farm_scale.py prints it: rerunning the benchmark and not the table (or the
    other way round) fails here."""
    import importlib.util
    import json

    root = SCENE.parents[1]
    spec = importlib.util.spec_from_file_location("farm_scale",
                                                  root / "benchmarks" / "farm_scale.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rows = json.loads((root / "benchmarks" / "results" / "farm_scale.json").read_text())
    page = (root / "docs" / "validation.md").read_text()
    assert {r["case"] for r in rows["cases"]} >= {"farm_2x4", "farm_4x5"}
    assert bench.table(rows["cases"]) in page
