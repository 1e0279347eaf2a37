"""A farm's figures and a sweep's worst case per line: the plan view's data and bars follow
the summary, the plan geometry the summary keeps is the model's, each line's tension against
the current's direction, and the worst run of each line (largest tension, ties to the first
run, failed runs left out). Synthetic tables and summaries; one tiny farm sweep end to end."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from table_helpers import write_table

from taichi_cage.output.farm_plots import direction_series, plan_data
from taichi_cage.output.plots import plot_results, plot_run
from taichi_cage.sweep_table import TIE_RTOL, WORST_CASES, worst_case_line, worst_cases

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def farm_summary() -> dict:
    """A 1 x 1 farm's summary: three anchor lines listed b, a, c (not sorted), the current
    towards +y."""
    corners = {"0_0": [-12.0, -12.0], "0_1": [12.0, -12.0], "1_0": [-12.0, 12.0],
               "1_1": [12.0, 12.0]}
    tension = {"b": 3000.0, "a": 5000.0, "c": 2000.0}
    return {
        "scene": "farm_test", "solver": "steady", "current_speed_m_s": 0.5,
        "current_velocity_m_s": [0.0, 0.5, 0.0], "converged": True,
        "moorings": {
            "lines": {n: {"fairlead_tension_N": t, "anchor_tension_N": t / 2}
                      for n, t in tension.items()},
            "strength": {"b": {"max_tension_N": 3000.0, "mbl_N": 1e5, "utilisation": 0.03},
                         "a": {"max_tension_N": 5000.0, "mbl_N": None},
                         "c": {"max_tension_N": 2000.0, "mbl_N": 1e5, "utilisation": 0.02}}},
        "cages": {"cage_r0c0": {"cell": [0, 0], "volume_ratio": 0.8,
                                "plan_centre_m": [0.5, 0.0], "plan_radius_m": 6.5}},
        "farm": {
            "grid_nodes": {k: {"position_m": [*xy, -6.0]} for k, xy in corners.items()},
            "frame": {"f0": {"grid_nodes": [[0, 0], [0, 1]]},
                      "f1": {"grid_nodes": [[0, 1], [1, 1]]}},
            "bridles": {"l0": {"ends_m": [[-12.0, -12.0, -6.0], [-4.0, -4.0, 0.0]]}},
            "anchor_lines": {
                "a": {"grid_node": [0, 0], "path_m": [[-80.0, -12.0, -30.0],
                                                      [-12.0, -12.0, -6.0]]},
                "b": {"grid_node": [0, 1], "path_m": [[80.0, -12.0, -30.0],
                                                      [12.0, -12.0, -6.0]]},
                "c": {"grid_node": [1, 1], "path_m": [[12.0, 80.0, -30.0],
                                                      [12.0, 12.0, -6.0]]}}},
    }


def write_run(folder: Path, summary: dict) -> Path:
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps(summary))
    (folder / "timeseries.csv").write_text("iteration,residual_N\n1,1.0\n2,0.5\n")
    return folder


def test_the_plan_data_follows_the_summary():
    """Lines in the order of ``moorings.lines``, their tensions in kN and utilisation (None
    without an MBL), paths from anchor to fairlead in plan; the frame between its grid
    nodes; the current's direction in plan."""
    data = plan_data(farm_summary())
    assert [ln["name"] for ln in data["lines"]] == ["b", "a", "c"]
    assert [ln["fairlead_kN"] for ln in data["lines"]] == [3.0, 5.0, 2.0]
    assert [ln["anchor_kN"] for ln in data["lines"]] == [1.5, 2.5, 1.0]
    assert [ln["utilisation"] for ln in data["lines"]] == [0.03, None, 0.02]
    assert data["lines"][0]["path_xy"] == [(80.0, -12.0), (12.0, -12.0)]
    assert data["frame"] == [((-12.0, -12.0), (12.0, -12.0)), ((12.0, -12.0), (12.0, 12.0))]
    assert data["cages"] == [{"name": "cage_r0c0", "centre": (0.5, 0.0), "radius": 6.5,
                              "volume_ratio": 0.8}]
    assert data["current"] == ((0.0, 1.0), 0.5)
    single = farm_summary()
    del single["cages"]
    assert plan_data(single) is None  # not a farm


def test_a_farm_run_gets_its_plan_with_the_bars_of_the_summary(tmp_path, figures):
    """``plot RUN`` on a farm draws ``farm_plan``: the bar chart's bars are the summary's
    fairlead tensions in kN, first line on top; a run without ``cages`` gets none."""
    run = write_run(tmp_path / "run", farm_summary())
    plot_run(run)
    assert "farm_plan" in figures
    bars = figures["farm_plan"].axes[1]
    order = sorted(bars.patches, key=lambda p: p.get_y())  # y grows downwards (inverted)
    assert [p.get_width() for p in order] == [3.0, 5.0, 2.0]
    assert [t.get_text() for t in bars.get_yticklabels()] == ["b", "a", "c"]
    assert bars.yaxis_inverted()
    assert figures["farm_plan"].axes[2].get_ylabel() == "fairlead tension (kN)"  # colour bar
    figures.clear()
    single = farm_summary()
    del single["cages"]
    plot_run(write_run(tmp_path / "single", single))
    assert "farm_plan" not in figures


def test_the_plan_is_written_as_png_and_svg(tmp_path):
    written = plot_run(write_run(tmp_path / "run", farm_summary()))
    names = {p.name for p in written}
    assert {"farm_plan.png", "farm_plan.svg"} <= names
    assert (tmp_path / "run" / "plots" / "farm_plan.png").stat().st_size > 1000


def test_the_summary_keeps_the_models_plan_geometry():
    """Numpy only, at the built (unloaded) state: each anchor line's path runs from its
    anchor (``anchor_xyz``) to its grid node; the frame ropes join neighbouring grid nodes;
    each bridle runs from a grid corner to the collar; the cage's plan outline is its cell
    centre and its outer collar pipe (13.0 m circle; ``collar.outer``)."""
    from taichi_cage.builders import build_structure
    from taichi_cage.output.farm_results import farm_results, plan_outline
    from taichi_cage.scene.farm_schema import anchor_xyz
    from taichi_cage.scene.loader import read_scene_yaml, scene_from_dict

    scene = scene_from_dict(read_scene_yaml(SCENES / "farm_1x1.yaml"))
    model = build_structure(scene)
    x = model.position_m.copy()
    out, _ = farm_results(model, x, 0.0)
    bed = -scene.water.depth_m
    assert list(out["anchor_lines"]) == [ln.name for ln in scene.farm.anchor_lines]
    for line in scene.farm.anchor_lines:
        entry = out["anchor_lines"][line.name]
        assert entry["grid_node"] == list(line.node)
        assert entry["path_m"][0] == pytest.approx(list(anchor_xyz(scene.farm.grid, line, bed)))
        node = out["grid_nodes"][f"{line.node[0]}_{line.node[1]}"]["position_m"]
        assert entry["path_m"][-1] == node
        assert len(entry["path_m"]) == line.segments + 1
    for rope in out["frame"].values():
        (i, j), (k, m) = rope["grid_nodes"]
        assert abs(i - k) + abs(j - m) == 1
    corners = [v["position_m"] for v in out["grid_nodes"].values()]
    for leg in out["bridles"].values():
        assert leg["ends_m"][0] in corners and leg["ends_m"][1][2] > -1.0  # collar at z ~ 0
    cage = model.info["farm"]["cages"][0]
    outline = plan_outline(model, x, cage)
    assert outline["plan_centre_m"] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert outline["plan_radius_m"] == pytest.approx(13.0 / 2, rel=1e-9)


def direction_rows(directions=(0.0, 90.0, 180.0, 270.0)) -> list[dict]:
    """A direction sweep of two lines: ``west`` pulled most at 0°, ``east`` at 180°."""
    return [{"group": "directions", "current.direction_deg": d, "status": "ran",
             "scene": "farm_test", "converged": True, "max_tension_N": 1e4,
             "max_tension_west_N": 5000.0 + 1000.0 * np.cos(np.radians(d)),
             "max_tension_east_N": 5000.0 - 1000.0 * np.cos(np.radians(d)),
             "utilisation_west": 0.05, "utilisation_east": 0.05}
            for d in directions]


def test_each_lines_tension_against_the_direction(tmp_path, figures):
    """``plot SWEEP`` of a direction sweep: one curve per line in kN against degrees,
    sorted by direction; a run that did not converge is left out."""
    rows = direction_rows()
    rows.insert(1, {**direction_rows((45.0,))[0], "converged": False,
                    "max_tension_west_N": 9e9})
    plot_results(write_table(tmp_path / "results.csv", rows), tmp_path / "plots")
    ax = figures["line_tension_vs_direction"].axes[0]
    curves = {ln.get_label(): ln for ln in ax.lines}
    assert set(curves) == {"west", "east"}
    assert list(curves["west"].get_xdata()) == [0.0, 90.0, 180.0, 270.0]
    assert list(curves["west"].get_ydata()) == pytest.approx([6.0, 5.0, 4.0, 5.0])
    assert ax.get_ylabel().endswith("(kN)")


def test_the_direction_figure_is_written(tmp_path):
    written = plot_results(write_table(tmp_path / "results.csv", direction_rows()),
                           tmp_path / "plots")
    assert (tmp_path / "plots" / "line_tension_vs_direction.png") in written
    assert (tmp_path / "plots" / "line_tension_vs_direction.svg").stat().st_size > 1000


def test_direction_series_labels_lines_by_group_where_there_are_several():
    rows = direction_rows((0.0, 180.0)) + [
        {**r, "group": "no_wakes"} for r in direction_rows((0.0, 180.0))]
    assert set(direction_series(rows)) == {"west (directions)", "east (directions)",
                                           "west (no_wakes)", "east (no_wakes)"}


def test_the_worst_run_of_each_line_is_its_largest_tension():
    """Per line, the run whose tension is largest, with that tension, the line's
    utilisation and the run's varied values and folder."""
    rows = direction_rows()
    runs = [f"directions/direction_deg={d:g}" for d in (0, 90, 180, 270)]
    worst = {w["line"]: w for w in worst_cases(rows, runs)}
    assert set(worst) == {"west", "east"}
    assert worst["west"]["current.direction_deg"] == 0.0
    assert worst["west"]["max_tension_N"] == pytest.approx(6000.0)
    assert worst["west"]["run"] == "directions/direction_deg=0"
    assert worst["east"]["current.direction_deg"] == 180.0
    assert worst["east"]["max_tension_N"] == pytest.approx(6000.0)
    assert worst["east"]["group"] == "directions" and worst["east"]["utilisation"] == 0.05
    assert worst["east"]["tied_with"] == ""


def test_a_failed_or_unconverged_run_is_not_a_worst_case():
    """A run that failed, did not converge or was not started is left out, however large
    its tension."""
    rows = direction_rows()
    rows[1] = {**rows[1], "status": "failed", "max_tension_west_N": 9e9}
    rows[2] = {**rows[2], "converged": False, "max_tension_east_N": 9e9}
    rows[3] = {**rows[3], "status": "not started", "max_tension_west_N": 9e9}
    worst = {w["line"]: w for w in worst_cases(rows)}
    assert worst["west"]["current.direction_deg"] == 0.0
    # east: 90° failed, 180° unconverged, 270° not started: 0° (4000 N) is all that is left
    assert worst["east"]["current.direction_deg"] == 0.0
    assert worst["east"]["max_tension_N"] == pytest.approx(4000.0)


def test_a_tie_goes_to_the_first_run_in_the_tables_order():
    """Tensions within TIE_RTOL of the largest are a tie (mirror directions of a symmetric
    farm, equal to the solve's tolerance): the first run in the table's order is the worst,
    the others are listed."""
    rows = direction_rows()
    top = rows[0]["max_tension_west_N"]
    rows[2] = {**rows[2], "max_tension_west_N": top * (1 + 0.5 * TIE_RTOL)}
    rows[3] = {**rows[3], "max_tension_west_N": top * (1 - 0.5 * TIE_RTOL)}
    worst = {w["line"]: w for w in worst_cases(rows)}
    assert worst["west"]["current.direction_deg"] == 0.0
    assert worst["west"]["tied_with"] == "row 3 row 4"
    rows[2]["max_tension_west_N"] = top * (1 + 2 * TIE_RTOL)  # beyond it: no tie
    worst = {w["line"]: w for w in worst_cases(rows)}
    assert worst["west"]["current.direction_deg"] == 180.0


def test_a_sweep_without_lines_has_no_worst_cases(tmp_path):
    rows = [{"group": "g", "current.speed_m_s": 0.5, "status": "ran", "converged": True,
             "max_tension_N": 10.0}]
    assert worst_cases(rows) == []
    assert worst_case_line(rows, tmp_path / WORST_CASES) is None


def test_the_sweeps_last_line_names_the_largest_line_tension(tmp_path):
    """Of every line's worst case, the largest (not the first line of the table)."""
    rows = [{k: r[k] for k in ("group", "current.direction_deg", "status", "converged",
                               "max_tension_east_N", "max_tension_west_N")}
            for r in direction_rows()]
    for r in rows:
        r["max_tension_east_N"] *= 0.5
    text = worst_case_line(rows, tmp_path / WORST_CASES)
    assert text.startswith("largest line tension 6 kN: line west (group directions; "
                           "current.direction_deg=0)")
    assert text.endswith(str(tmp_path / WORST_CASES))


def test_a_farm_direction_sweep_end_to_end(tmp_path):
    """The 1 x 1 farm in the current from 0° and 180°: ``worst_cases.csv`` beside
    ``results.csv`` holds every line once with the tension of its worst run; the lines on
    the upstream side carry their largest tension when the current pushes the farm away
    from their anchors (west lines at 0°, east lines at 180°: Zhao et al. 2015, the upstream
    lines take the load); ``plot`` draws the direction figure and a run's plan."""
    from taichi_cage.sweep import run_sweep

    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"base: {SCENES / 'farm_1x1.yaml'}\ngroups:\n  - name: directions\n"
                     "    set: {output.snapshots: 0}\n"
                     "    vary:\n      current.direction_deg: [0, 180]\n")
    out = tmp_path / "out"
    rows = run_sweep(sweep, out, workers=1, quiet=True, keep="summaries")
    assert [r["status"] for r in rows] == ["ran", "ran"]
    with open(out / WORST_CASES, newline="") as fh:
        worst = {r["line"]: r for r in csv.DictReader(fh)}
    names = [n for n in rows[0] if n.startswith("max_tension_") and n != "max_tension_N"]
    assert len(worst) == len(names) == 8
    for name, w in worst.items():
        col = f"max_tension_{name}_N"
        assert float(w["max_tension_N"]) == pytest.approx(max(r[col] for r in rows),
                                                          rel=1e-7)  # 8 digits in the file
        if name.endswith("_west"):
            assert w["current.direction_deg"] == "0" and w["run"].startswith("directions/")
        if name.endswith("_east"):
            assert w["current.direction_deg"] == "180"
    figs = plot_results(out / "results.csv")
    assert out / "plots" / "line_tension_vs_direction.png" in figs
    run = out / worst["n00_west"]["run"]
    assert run / "plots" / "farm_plan.png" in plot_run(run)
