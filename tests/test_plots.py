"""Figures: a sweep's from a small results table (PNG and SVG, every figure; 002's only for
002's scenes), any pair of columns with a hue, and a single run's histories."""

import csv
import json

import numpy as np
import pytest
from table_helpers import write_table

from taichi_cage.output.plots import PlotInputError, eq21, plot_results, plot_run


def test_plots_from_small_results_table(tmp_path):
    rows = []
    for u in (0.2, 0.4, 0.6):
        rows.append({"group": "cage_only", "current.speed_m_s": u, "converged": True,
                     "volume_ratio": eq21(u) / 100, "scene": "tuna_cage_002"})
        for group in ("egg_net", "egg_net_no_egg_wake"):
            for w in (0.0, 78.5):
                rows.append({"group": group, "current.speed_m_s": u,
                             "egg_net.sinker_weight_N": w, "converged": True,
                             "scene": "tuna_cage_egg_net_002",
                             "volume_ratio": eq21(u) / 100 - 0.003,
                             "egg_net_bottom_depth_upstream_m": 1.6 - u,
                             "egg_net_bottom_depth_downstream_m": 0.2 + w / 100})
    path = tmp_path / "results.csv"
    keys = sorted({k for r in rows for k in r})
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    # the sweep adds the loss column; do the same here
    from taichi_cage.sweep_table import _add_volume_differences, write_results

    table = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            r = {k: (float(v) if k in ("current.speed_m_s", "volume_ratio") and v else v)
                 for k, v in r.items()}
            table.append(r)
    _add_volume_differences(table)
    write_results(path, table)
    files = plot_results(path, tmp_path / "plots")
    names = sorted(p.name for p in files)
    # one pair of depth figures per egg-net group (the study's own without a suffix)
    for stem in ("volume_ratio", "volume_ratio_loss", "egg_net_depth_vs_speed",
                 "egg_net_depth_vs_sinker", "egg_net_depth_vs_speed_egg_net_no_egg_wake",
                 "egg_net_depth_vs_sinker_egg_net_no_egg_wake"):
        assert f"{stem}.png" in names and f"{stem}.svg" in names
    assert all(p.stat().st_size > 1000 for p in files)


def rim_sweep(tmp_path):
    """A 002-cage sweep over the lower rim's weight at two speeds (the issue's example)."""
    rows = [{"group": "rim", "cage.lower_rim.weight_in_water_N": w, "current.speed_m_s": u,
             "status": "ran", "scene": "tuna_cage_002", "converged": True,
             "volume_ratio": 0.9 - 0.5 * u + w / 1e6, "drag_x_N": 1e4 * u,
             "max_tension_N": 1e3 + w / 10}
            for w in (10000.0, 20000.0, 30000.0) for u in (0.3, 0.5)]
    return write_table(tmp_path / "results.csv", rows)


def test_any_sweep_gets_figures_of_its_own_keys(tmp_path, figures):
    """Against each varied key, the other as hue; the 002 volume-ratio figure (with eq. 21)
    only with speed varied on 002's scenes: here it is, with two speeds."""
    plot_results(rim_sweep(tmp_path), tmp_path / "plots")
    fig = figures["volume_ratio_vs_weight_in_water_N"]
    ax = fig.axes[0]
    assert len(ax.lines) == 2  # one line per speed
    assert sorted(len(line.get_xdata()) for line in ax.lines) == [3, 3]
    assert ax.get_xlabel() == "cage.lower_rim.weight_in_water_N"
    assert {"drag_vs_speed_m_s", "max_tension_N_vs_weight_in_water_N"} <= set(figures) or \
        {"drag_x_N_vs_speed_m_s", "max_tension_N_vs_weight_in_water_N"} <= set(figures)
    assert "volume_ratio" in figures  # speed varied on the 002 cage: Fig. 11a


def test_no_002_figure_for_another_scene_or_without_speed(tmp_path, figures):
    path = rim_sweep(tmp_path)
    text = path.read_text().replace("tuna_cage_002", "my_40m_cage")
    path.write_text(text)
    plot_results(path, tmp_path / "plots")
    assert "volume_ratio" not in figures and "volume_ratio_vs_speed_m_s" in figures


def test_chosen_columns_with_hue(tmp_path, figures):
    plot_results(rim_sweep(tmp_path), tmp_path / "plots", x="current.speed_m_s",
                 y="max_tension_N", hue="cage.lower_rim.weight_in_water_N")
    assert list(figures) == ["max_tension_N_vs_speed_m_s"]
    ax = figures["max_tension_N_vs_speed_m_s"].axes[0]
    assert len(ax.lines) == 3
    labels = sorted(t.get_text() for t in ax.get_legend().get_texts())
    assert labels[0] == "weight_in_water_N = 10000"
    with pytest.raises(PlotInputError, match=r"--y max_tensoin_N: not a column"):
        plot_results(rim_sweep(tmp_path), tmp_path, x="current.speed_m_s",
                     y="max_tensoin_N")


def test_single_run_histories(tmp_path, figures):
    """A transient's volume ratio, drag and largest tension against time; each line's
    fairlead and anchor tension; the collar's heave, surge and pitch. A steady run's
    residual on a log scale against iterations."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({
        "scene": "example_40m", "solver": "rk4", "current_speed_m_s": 0.5,
        "volume_initial_m3": 100.0}))
    rows = [{"step": k, "time_s": 0.1 * k, "volume_m3": 100.0 - k, "drag_x_N": 10.0 * k,
             "drag_y_N": 0.0, "drag_z_N": 1.0, "max_tension_N": 5.0 * k,
             **{f"{end}_tension_{n}_N": 1.0 * k for end in ("fairlead", "anchor")
                for n in ("l0", "l1", "l2")},
             "collar_heave_m": 0.01 * k, "collar_surge_m": 0.1 * k, "collar_pitch_deg": k}
            for k in range(5)]
    write_table(run / "timeseries.csv", rows)
    plot_run(run)
    assert set(figures) == {"history", "line_tensions", "collar"}
    hist = figures["history"].axes
    assert [a.get_ylabel() for a in hist] == ["volume ratio", "drag (kN)",
                                              "largest tension (kN)"]
    assert list(hist[0].lines[0].get_ydata()) == [1.0, 0.99, 0.98, 0.97, 0.96]
    assert "example_40m, current 0.5 m/s" in hist[0].get_title()
    assert [len(a.lines) for a in figures["line_tensions"].axes] == [3, 3]
    assert [a.get_ylabel() for a in figures["collar"].axes] == ["heave (m)", "surge (m)",
                                                                "pitch (°)"]
    figures.clear()
    write_table(run / "timeseries.csv", [{"iteration": k, "volume_m3": 90.0, "drag_x_N": 1.0,
                                     "residual_N": 10.0 ** -k, "max_tension_N": 2.0}
                                    for k in range(4)])
    plot_run(run)
    assert set(figures) == {"history"}
    res = figures["history"].axes[0]
    assert res.get_yscale() == "log" and res.get_xlabel() == ""
    assert figures["history"].axes[-1].get_xlabel() == "iteration"


def test_cli_plots_a_run_folder_and_refuses_sweep_flags(tmp_path, capsys):
    """``taichi-cage plot RUN`` takes a run folder (summary.json + timeseries.csv) and writes
    its history into RUN/plots; --x on a single run is a one-line error."""
    from taichi_cage.cli import main

    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"scene": "s", "solver": "steady",
                                                  "volume_initial_m3": 10.0}))
    write_table(run / "timeseries.csv", [{"iteration": k, "volume_m3": 9.0, "drag_x_N": 1.0,
                                     "residual_N": 1.0 / (k + 1), "max_tension_N": 2.0}
                                    for k in range(3)])
    assert main(["plot", str(run)]) == 0
    assert (run / "plots" / "history.png").stat().st_size > 1000
    assert main(["plot", str(run), "--x", "a", "--y", "b"]) == 2
    assert "a single run; --x, --y and --hue are for a sweep" in capsys.readouterr().err


def _moored_transient(tmp_path, ramp_s=2.0):
    run = tmp_path / "moored"
    run.mkdir(parents=True)
    strength = {n: {"max_tension_N": 60e3, "mbl_N": 1318961.152} for n in ("up", "down")}
    (run / "summary.json").write_text(json.dumps({
        "scene": "moored", "solver": "rk4", "current_speed_m_s": 0.5,
        "volume_initial_m3": 100.0, "moorings": {"strength": strength},
        "drawing": {"mooring_safety_factor": 1.67, "ramp_s": ramp_s}}))
    write_table(run / "timeseries.csv", [
        {"step": k, "time_s": 0.5 * k, "volume_m3": 100.0, "drag_x_N": 1e3 * k,
         "max_tension_N": 5e4 + k, **{f"{end}_tension_{n}_N": 4e4 + 1e3 * k
                                      for end in ("fairlead", "anchor") for n in ("up", "down")}}
        for k in range(10)])
    return run


def test_line_tensions_in_kN_with_mbl_and_allowable(tmp_path, figures):
    """Line tensions in kN with the MBL (1319 kN) and the allowable MBL / 1.67 (790 kN) as
    horizontal lines; the ramp (2 s) shaded on every time history."""
    plot_run(_moored_transient(tmp_path))
    for ax in figures["line_tensions"].axes:
        assert ax.get_ylabel().endswith("(kN)")
        assert max(max(line.get_ydata()) for line in ax.lines[:2]) < 100  # kN, not N
        levels = sorted(line.get_ydata()[0] for line in ax.lines
                        if len(set(line.get_ydata())) == 1 and len(line.get_ydata()) == 2)
        assert levels == pytest.approx([1318.961152 / 1.67, 1318.961152])
    for name in ("history", "line_tensions"):
        for ax in figures[name].axes:
            spans = [p.get_x() + p.get_width() if hasattr(p, "get_width") else
                     max(np.asarray(p.get_xy())[:, 0]) for p in ax.patches]
            assert pytest.approx(2.0) in spans, name


def test_no_ramp_shade_for_a_steady_run_or_without_ramp(tmp_path, figures):
    plot_run(_moored_transient(tmp_path, ramp_s=0.0))
    assert figures and all(not ax.patches for f in figures.values() for ax in f.axes)
    figures.clear()
    run = _moored_transient(tmp_path / "steady")
    summary = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**summary, "solver": "steady"}))
    write_table(run / "timeseries.csv", [{"iteration": k, "volume_m3": 90.0, "drag_x_N": 1.0,
                                     "residual_N": 10.0 ** -k, "max_tension_N": 2.0}
                                    for k in range(4)])
    plot_run(run)
    assert figures and all(not ax.patches for f in figures.values() for ax in f.axes)


def test_sweep_forces_in_kN(tmp_path, figures):
    """A sweep's drag and largest tension are drawn in kN, as in the run plots."""
    plot_results(rim_sweep(tmp_path), tmp_path / "plots", x="current.speed_m_s",
                 y="max_tension_N")
    ax = figures["max_tension_N_vs_speed_m_s"].axes[0]
    assert ax.get_ylabel() == "largest tension (kN)"
    assert max(max(line.get_ydata()) for line in ax.lines) == pytest.approx(4.0)
