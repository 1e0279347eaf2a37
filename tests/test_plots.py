"""Sweep figures are written from a small results table (PNG and SVG, every figure)."""

import csv

from taichi_cage.output.plots import eq21, plot_results


def test_plots_from_small_results_table(tmp_path):
    rows = []
    for u in (0.2, 0.4, 0.6):
        rows.append({"group": "cage_only", "current.speed_m_s": u, "converged": True,
                     "volume_ratio": eq21(u) / 100})
        for group in ("egg_net", "egg_net_no_egg_wake"):
            for w in (0.0, 78.5):
                rows.append({"group": group, "current.speed_m_s": u,
                             "egg_net.sinker_weight_N": w, "converged": True,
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
    from taichi_cage.sweep import _add_volume_differences, write_results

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
