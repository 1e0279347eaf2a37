"""Figures of a farm (matplotlib, PNG and SVG, as :mod:`.plots`): a run's plan view and a
direction sweep's line tensions.

* ``farm_plan`` (:func:`farm_plan_figure`, from ``summary.json`` alone): the final state seen
  from above — the grid's frame ropes and buoy nodes, each cage's outline and volume ratio,
  the bridles, and every anchor line from its anchor to its fairlead coloured and widened by
  its fairlead tension (colour bar in kN), with the current's direction as an arrow; beside
  it a bar chart of the same tensions, one bar a line in the summary's order (with each
  line's utilisation where it has an MBL). The data it draws is :func:`plan_data`.
* ``line_tension_vs_direction`` (:func:`line_tension_vs_direction_figure`, from a sweep's
  ``results.csv``): every line's largest tension (``max_tension_<line>_N``, the one its
  utilisation is of) against the current's direction, one curve a line (and a group, where
  the table has several); the data is :func:`direction_series`.

Forces in kN, lengths in m, directions in degrees anticlockwise from +x (the scene's
``current.direction_deg``). The figures are saved by :mod:`.plots`; imported only by it
(matplotlib is not loaded by a run).
"""

from __future__ import annotations

import math
from collections import defaultdict

from .result import line_names

#: the varied key of a direction sweep
DIRECTION = "current.direction_deg"
#: a line's width in the plan, from the least to the largest fairlead tension (points)
LINE_WIDTH_PT = (1.0, 5.0)


def plan_data(summary: dict) -> dict | None:
    """What the plan view draws, from a farm run's ``summary.json``: ``lines`` (in the order
    of ``moorings.lines``: name, fairlead and anchor tension in kN, utilisation or None, the
    line's nodes in plan from anchor to fairlead), ``grid_nodes`` and ``frame`` (segments
    between grid nodes), ``bridles`` (segments), ``cages`` (name, centre, radius, volume
    ratio) and ``current`` (unit vector in plan and speed, or None in still water). None for
    a run without a farm or whose summary has no plan geometry (``farm.anchor_lines``)."""
    farm, cages = summary.get("farm"), summary.get("cages")
    if not cages or not isinstance(farm, dict) or "anchor_lines" not in farm:
        return None
    moorings = summary.get("moorings") or {}
    strength = moorings.get("strength") or {}
    paths = farm["anchor_lines"]
    lines = []
    for name, entry in (moorings.get("lines") or {}).items():
        if name not in paths:
            continue
        lines.append({"name": name, "fairlead_kN": entry["fairlead_tension_N"] / 1e3,
                      "anchor_kN": entry["anchor_tension_N"] / 1e3,
                      "utilisation": (strength.get(name) or {}).get("utilisation"),
                      "path_xy": [tuple(p[:2]) for p in paths[name]["path_m"]]})
    nodes = {key: tuple(v["position_m"][:2]) for key, v in farm["grid_nodes"].items()}
    frame = [tuple(nodes[f"{i}_{j}"] for i, j in f["grid_nodes"])
             for f in farm["frame"].values()]
    bridles = [tuple(tuple(p[:2]) for p in b["ends_m"]) for b in farm["bridles"].values()]
    outlines = [{"name": name, "centre": tuple(c["plan_centre_m"][:2]),
                 "radius": c["plan_radius_m"], "volume_ratio": c.get("volume_ratio")}
                for name, c in cages.items()]
    v = summary.get("current_velocity_m_s") or [0.0, 0.0, 0.0]
    speed = math.hypot(v[0], v[1])
    current = ((v[0] / speed, v[1] / speed), speed) if speed > 0 else None
    return {"lines": lines, "grid_nodes": nodes, "frame": frame, "bridles": bridles,
            "cages": outlines, "current": current}


#: a line's label starts this fraction of its length in plan beyond its anchor; the plan's
#: limits leave room for LABEL_ROOM of it (a label of about 20 characters at 6 pt)
LABEL_GAP, LABEL_ROOM = 0.03, 0.55


def _label_at(path: list[tuple], reach: float = LABEL_GAP) -> tuple[tuple, float, str]:
    """Where a line's label goes: ``reach`` of its length in plan beyond its anchor along the
    chord (the labels of parallel lines do not overlap), the chord's angle in degrees turned
    to read left to right, and the alignment that starts the text at the line's end."""
    (ax_, ay), (fx, fy) = path[0], path[-1]
    dx, dy = ax_ - fx, ay - fy
    angle = math.degrees(math.atan2(dy, dx))
    ha = "left"
    if angle > 90.0:
        angle, ha = angle - 180.0, "right"
    elif angle <= -90.0:
        angle, ha = angle + 180.0, "right"
    return (ax_ + reach * dx, ay + reach * dy), angle, ha


def _draw_plan(ax, data: dict, norm, cmap) -> None:
    from matplotlib.patches import Circle

    for a, b in data["frame"]:
        ax.plot([a[0], b[0]], [a[1], b[1]], color="k", lw=1.2, zorder=2)
    for a, b in data["bridles"]:
        ax.plot([a[0], b[0]], [a[1], b[1]], color="0.55", lw=0.6, zorder=1)
    xy = list(data["grid_nodes"].values())
    ax.plot([p[0] for p in xy], [p[1] for p in xy], "o", color="tab:orange", ms=4, zorder=3,
            label="grid nodes (buoys)")
    for c in data["cages"]:
        ax.add_patch(Circle(c["centre"], c["radius"], fill=False, color="tab:blue", lw=1.2,
                            zorder=2))
        if c["volume_ratio"] is not None:
            ax.text(*c["centre"], f"{c['volume_ratio']:.2f}", ha="center", va="center",
                    fontsize=7, color="tab:blue")
    lo_w, hi_w = LINE_WIDTH_PT
    for ln in data["lines"]:
        px, py = zip(*ln["path_xy"], strict=True)
        ax.plot(px, py, color=cmap(norm(ln["fairlead_kN"])), zorder=4, solid_capstyle="round",
                lw=lo_w + (hi_w - lo_w) * norm(ln["fairlead_kN"]))
        (lx, ly), angle, ha = _label_at(ln["path_xy"])
        ax.text(lx, ly, f"{ln['name']} {ln['fairlead_kN']:.1f} kN", fontsize=6, ha=ha,
                va="center", rotation=angle, rotation_mode="anchor", zorder=5)
    if data["current"] is not None:
        (ux, uy), speed = data["current"]
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        size = 0.12 * max(x1 - x0, y1 - y0)
        tail = (x0 + 0.12 * (x1 - x0) - 0.5 * size * ux, y1 - 0.12 * (y1 - y0) - 0.5 * size * uy)
        ax.annotate("", xy=(tail[0] + size * ux, tail[1] + size * uy), xytext=tail,
                    arrowprops=dict(arrowstyle="-|>", color="tab:green", lw=2))
        ax.text(tail[0], tail[1], f"current\n{speed:g} m/s", color="tab:green", fontsize=7,
                ha="center", va="top")


def farm_plan_figure(summary: dict, title: str = ""):
    """The plan view (see the module notes) as a matplotlib figure, saved by
    :func:`taichi_cage.output.plots.plot_run` as ``farm_plan``; None without
    :func:`plan_data`."""
    import matplotlib.pyplot as plt
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    data = plan_data(summary)
    if data is None or not data["lines"]:
        return None
    tensions = [ln["fairlead_kN"] for ln in data["lines"]]
    norm = Normalize(vmin=min(0.0, min(tensions)), vmax=max(max(tensions), 1e-12))
    cmap = colormaps["viridis"]
    fig, (ax, bars) = plt.subplots(1, 2, figsize=(12, 6),
                                   gridspec_kw={"width_ratios": [3, 1.2]})
    # the plan's extent first (the lines and their labels reach furthest), for the arrow
    for ln in data["lines"]:
        px, py = zip(*ln["path_xy"], _label_at(ln["path_xy"], LABEL_ROOM)[0], strict=True)
        ax.plot(px, py, alpha=0.0)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    _draw_plan(ax, data, norm, cmap)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.2)
    ax.set_title(f"{title}: plan, fairlead tensions" if title else "plan, fairlead tensions",
                 fontsize=10)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.8,
                 label="fairlead tension (kN)")
    names = [ln["name"] for ln in data["lines"]]
    ypos = list(range(len(names)))
    bars.barh(ypos, tensions, color=[cmap(norm(t)) for t in tensions])
    for y, ln in zip(ypos, data["lines"], strict=True):
        text = f" {ln['fairlead_kN']:.1f}"
        if ln["utilisation"] is not None:
            text += f" ({100 * ln['utilisation']:.1f} % MBL)"
        bars.text(ln["fairlead_kN"], y, text, va="center", fontsize=6)
    bars.set_yticks(ypos, names, fontsize=7)
    bars.invert_yaxis()  # the summary's first line on top
    bars.set_xlabel("fairlead tension (kN)")
    bars.set_xlim(0, 1.45 * max(max(tensions), 1e-12))
    bars.grid(axis="x", alpha=0.3)
    return fig


def direction_series(rows: list[dict], direction: str = DIRECTION) -> dict[str, list]:
    """``{label: [(direction °, largest tension kN), ...]}`` sorted by direction, one entry
    per line (``max_tension_<line>_N``), labelled ``<line>`` or, where the rows come from
    several groups, ``<line> (<group>)``; rows (a sweep's converged runs, as
    :func:`taichi_cage.output.plots.read_results` gives them) without a number in either
    column are left out."""
    names = line_names(list(rows[0])) if rows else []
    groups = {r.get("group") for r in rows}
    out: dict[str, list] = defaultdict(list)
    for r in rows:
        d = r.get(direction)
        if not isinstance(d, float):
            continue
        for line in names:
            t = r.get(f"max_tension_{line}_N")
            if isinstance(t, float) and math.isfinite(t):
                label = line if len(groups) < 2 else f"{line} ({r.get('group')})"
                out[label].append((d, t / 1e3))
    return {k: sorted(v) for k, v in out.items()}


def line_tension_vs_direction_figure(rows: list[dict], direction: str = DIRECTION):
    """Every line's tension against the direction (:func:`direction_series`) as a figure,
    saved by :func:`taichi_cage.output.plots.plot_results` as ``line_tension_vs_direction``;
    None when no row has both a direction and a line's tension."""
    import matplotlib.pyplot as plt

    series = direction_series(rows, direction)
    if not series:
        return None
    fig, ax = plt.subplots(figsize=(8, 4.5))
    styles = ("-", "--", ":", "-.")
    for k, (label, pts) in enumerate(series.items()):
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", ms=3,
                ls=styles[(k // 10) % len(styles)], label=label)
    ax.set_xlabel("current direction (° from +x)")
    ax.set_ylabel("largest tension of the line (kN)")
    ax.set_xticks(range(0, 361, 45))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=1 + len(series) // 12, loc="center left",
              bbox_to_anchor=(1.01, 0.5))
    return fig


__all__ = ["direction_series", "farm_plan_figure", "line_tension_vs_direction_figure",
           "plan_data"]
