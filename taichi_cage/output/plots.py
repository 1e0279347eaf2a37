"""Figures (matplotlib, PNG and SVG) of a sweep's ``results.csv`` and of a single run.

A single run (:func:`plot_run`, its ``summary.json`` and ``timeseries.csv``): ``history``
(volume ratio, drag, largest tension over time, or over a steady solve's iterations with its
residual), ``line_tensions`` (every mooring line's fairlead and anchor tension) and
``collar`` (a free collar's heave, surge and pitch), ``farm_plan`` for a farm (its plan with
every anchor line's fairlead tension: :mod:`.farm_plots`). Forces and tensions are in kN in every
figure; line-tension plots carry the MBL and the allowable tension, time histories shade the
load ramp.

Any sweep (:func:`plot_results`): ``Y_vs_X`` for a chosen pair of columns (``--x``, ``--y``,
``--hue``), and by default the volume ratio, drag and largest tension against each varied
key; a sweep over ``current.direction_deg`` with lines, ``line_tension_vs_direction`` (every
line's largest tension against the direction: :mod:`.farm_plots`). The 002 study's own
figures, only for sweeps of the 002 scenes:

* ``volume_ratio``: cage volume ratio vs current speed per group / sinker weight, with 002
  eq. 21 drawn alongside (Fig. 11a);
* ``volume_ratio_loss``: volume-ratio loss caused by the egg net vs speed per sinker weight
  (Fig. 11b), when the sweep has a ``cage_only`` group;
* ``egg_net_depth_vs_speed`` / ``egg_net_depth_vs_sinker``: depth of the egg net's lower edge,
  upstream and downstream (Figs. 7, 9, 10), with the paper's reported points.
No Taichi here.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .files import below, make_dirs, write_with, writes_below  # noqa: E402

SPEED = "current.speed_m_s"
DIRECTION = "current.direction_deg"
SINKER = "egg_net.sinker_weight_N"
#: scenes whose sweeps get 002's figures (the paper's curve and reported points)
EGG_NET_STUDY_SCENES = ("tuna_cage_002", "tuna_cage_egg_net_002")
#: columns drawn against each varied key by default
DEFAULT_Y = ("volume_ratio", "drag_x_N", "max_tension_N")
#: axis labels of the common columns
LABELS = {"volume_ratio": "volume ratio", "drag_x_N": "drag along x (kN)",
          "max_tension_N": "largest tension (kN)", SPEED: "current speed (m/s)",
          SINKER: "egg-net sinker weight (N)"}


def _kn(key: str) -> bool:
    """A result column of forces in N (drag, tensions), drawn in kN like the run plots; a
    scene key (a sinker's weight) keeps its own unit."""
    return key.endswith("_N") and "." not in key

#: 002 eq. 21: volume ratio (%) vs speed x (m/s), fitted to 002's simulations
EQ21 = (-147.921407, 38.843447, 88.269740)
#: egg-net lower-edge depths reported in 002 §3 (speed m/s, sinker N, depth m)
#: the sweep group whose egg-net figures carry no suffix (002's study as written)
MAIN_GROUP = "egg_net"
PAPER_DEPTHS = {
    "downstream": [(0.2, 0.0, 0.26), (0.6, 78.5, 1.18), (0.6, 19.6, 0.533), (0.6, 0.0, 0.0)],
    "upstream": [(0.2, 0.0, 1.61)],
}


def eq21(x: float) -> float:
    a, b, c = EQ21
    return a * x * x + b * x + c


def _float(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


class PlotInputError(ValueError):
    """The table cannot be plotted (not a sweep's results.csv, nothing converged); the message
    is one line naming the file."""


def read_results(path: str | Path) -> list[dict]:
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            header = reader.fieldnames or []
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise PlotInputError(f"{path}: cannot read it as a CSV table ({exc})") from None
    if "converged" not in header:
        what = ("a run's time series" if {"step", "iteration"} & set(header)
                else "not a sweep's results table")
        raise PlotInputError(f"{path}: {what} (no 'converged' column); plot takes a sweep "
                             "folder or its results.csv (taichi-cage sweep)")
    for r in rows:
        for k, v in list(r.items()):
            f = _float(v)
            if f is not None and k not in ("group",):
                r[k] = f
    # steady runs that converged and transients that completed
    return [r for r in rows if str(r.get("converged") or r.get("completed"))
            in ("True", "1.0", "1")]


def _save(fig, out_dir: Path, name: str) -> list[Path]:
    make_dirs(out_dir)
    paths = []
    for ext in ("png", "svg"):
        p = out_dir / f"{name}.{ext}"
        write_with(p, lambda tmp, ext=ext: fig.savefig(
            tmp, format=ext, dpi=120, bbox_inches="tight",
            metadata={"Date": None} if ext == "svg" else None))
        paths.append(p)
    plt.close(fig)
    return paths


def _series(rows, key_of, x_key, y_key):
    groups = defaultdict(list)
    for r in rows:
        x, y = r.get(x_key), r.get(y_key)
        if isinstance(x, float) and isinstance(y, float):
            groups[key_of(r)].append((x, y))
    return {k: sorted(v) for k, v in sorted(groups.items(), key=lambda kv: str(kv[0]))}


def _label(r) -> str:
    group = r.get("group")
    if group == "cage_only":
        return "cage only"
    w = r.get(SINKER)
    if not isinstance(w, float):
        return str(group or "runs")
    return f"sinker {w:g} N" if group in (None, "", MAIN_GROUP) else f"{group}: {w:g} N"


def varied_keys(results_csv: str | Path) -> list[str]:
    """The sweep's varied keys: the table's columns between ``group`` and ``status`` (in a
    table without ``status``, its dotted scene keys)."""
    with open(results_csv, newline="") as fh:
        header = next(csv.reader(fh), [])
    if "status" not in header:
        return [k for k in header if "." in k]
    start = 1 if header[:1] == ["group"] else 0
    return header[start:header.index("status")]


def columns(results_csv: str | Path) -> list[str]:
    with open(results_csv, newline="") as fh:
        return next(csv.reader(fh), [])


def _name(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def plot_xy(rows: list[dict], out: Path, x: str, y: str, hue: str | None = None,
            name: str | None = None) -> list[Path]:
    """``y`` against ``x``, one line per value of ``hue`` (and per group where the table has
    several), from the rows where both are numbers."""
    groups = {r.get("group") for r in rows}

    def key_of(r):
        parts = []
        if len(groups) > 1:
            parts.append(str(r.get("group")))
        if hue:
            v = r.get(hue)
            parts.append(f"{_name(hue)} = {v:g}" if isinstance(v, float) else
                         f"{_name(hue)} = {v}")
        return ", ".join(parts)

    series = _series(rows, key_of, x, y)
    if not series:
        raise PlotInputError(f"no rows with numbers in both {x!r} and {y!r} to plot")
    fig, ax = plt.subplots(figsize=(6, 4))
    fx, fy = (1e-3 if _kn(k) else 1.0 for k in (x, y))
    for label, pts in series.items():
        ax.plot([fx * p[0] for p in pts], [fy * p[1] for p in pts], "o-", label=label or None)
    ax.set_xlabel(LABELS.get(x, f"{x} (kN)" if _kn(x) else x))
    ax.set_ylabel(LABELS.get(y, f"{y} (kN)" if _kn(y) else y))
    ax.grid(alpha=0.3)
    if any(series):
        ax.legend(fontsize=8)
    return _save(fig, out, name or f"{_name(y)}_vs_{_name(x)}")


@writes_below(lambda a: below(a["out_dir"] or Path(a["results_csv"]).parent / "plots",
                              Path(a["results_csv"]).parent))  # no link below it followed
def plot_results(results_csv: str | Path, out_dir: str | Path | None = None, *,
                 x: str | None = None, y: str | None = None,
                 hue: str | None = None) -> list[Path]:
    """Write the figures of a sweep's table; returns the files written. With ``x`` and
    ``y`` (column names: a varied key, a result column) only that figure, one line per value
    of ``hue``; without them ``volume_ratio``, ``drag_x_N`` and ``max_tension_N`` against
    each numeric varied key (the next varied key as hue), every line's tension against
    ``current.direction_deg`` where the sweep varies it, plus 002's figures for a sweep of
    the 002 scenes."""
    results_csv = Path(results_csv)
    out = Path(out_dir) if out_dir else results_csv.parent / "plots"
    rows = read_results(results_csv)
    if not rows:
        raise PlotInputError(f"{results_csv}: no converged runs to plot")
    have = columns(results_csv)
    for flag, key in (("--x", x), ("--y", y), ("--hue", hue)):
        if key is not None and key not in have:
            raise PlotInputError(f"{flag} {key}: not a column of {results_csv} (have: "
                                 f"{', '.join(have)})")
    if (x is None) != (y is None):
        raise PlotInputError("--x and --y go together (the column across and the one up)")
    if x is not None:
        return plot_xy(rows, out, x, y, hue)
    written: list[Path] = []
    keys = [k for k in varied_keys(results_csv)
            if any(isinstance(r.get(k), float) for r in rows)]
    for key in keys:
        others = [o for o in keys if o != key]
        for col in DEFAULT_Y:
            if col in have and any(isinstance(r.get(col), float) for r in rows):
                written += plot_xy(rows, out, key, col, others[0] if others else None)
    if DIRECTION in keys:  # each line's tension against the current's direction
        from .farm_plots import line_tension_vs_direction_figure

        fig = line_tension_vs_direction_figure(rows, DIRECTION)
        written += _save(fig, out, "line_tension_vs_direction") if fig is not None else []
    if SPEED in keys and rows[0].get("scene") and \
            {r.get("scene") for r in rows} <= set(EGG_NET_STUDY_SCENES):
        written += _egg_net_study_plots(rows, out)
    if not written:
        raise PlotInputError(f"{results_csv}: no varied numeric key to plot against (give "
                             "--x and --y)")
    return written


def _against_speed(rows: list[dict], column: str, scale: float, ylabel: str, out: Path,
                   name: str, paper) -> list[Path]:
    """``column`` (× ``scale``) against the current speed, a line a series, with the paper's
    values drawn by ``paper(ax)``; written as ``name``.png and .svg."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for series, pts in _series(rows, _label, SPEED, column).items():
        ax.plot([p[0] for p in pts], [scale * p[1] for p in pts], "o-", label=series)
    paper(ax)
    ax.set_xlabel("current speed (m/s)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out, name)


def _egg_net_study_plots(rows: list[dict], out: Path) -> list[Path]:
    """002's figures: Fig. 11a (with eq. 21), 11b, and the egg net's depths (Figs. 7, 9,
    10)."""
    xs = [0.2 + 0.01 * k for k in range(41)]

    def fit(ax):  # Fig. 11a: the paper's fit of the volume ratio
        ax.plot(xs, [eq21(x) for x in xs], "k--", label="002 eq. 21")

    def reported(ax):  # Fig. 11b: the loss the paper reports
        ax.axhspan(0.01, 0.54, color="0.85", label="002: 0.01–0.54 %")

    written = _against_speed(rows, "volume_ratio", 100.0, "volume ratio (%)", out,
                             "volume_ratio", fit)
    loss = [r for r in rows if isinstance(r.get("volume_ratio_loss_pp"), float)]
    if loss:  # the volume-ratio loss the egg net causes
        written += _against_speed(loss, "volume_ratio_loss_pp", 1.0,
                                  "volume-ratio loss from the egg net (pp)", out,
                                  "volume_ratio_loss", reported)

    # egg-net lower-edge depth (Figs. 7, 9, 10)
    egg_all = [r for r in rows if isinstance(r.get("egg_net_bottom_depth_upstream_m"), float)]
    groups = sorted({r.get("group") or "" for r in egg_all}, key=lambda g: g != MAIN_GROUP)
    for group in groups:
        egg = [r for r in egg_all if (r.get("group") or "") == group]
        suffix = "" if group in ("", MAIN_GROUP) else f"_{group}"
        for x_key, other, name in ((SPEED, SINKER, "egg_net_depth_vs_speed" + suffix),
                                   (SINKER, SPEED, "egg_net_depth_vs_sinker" + suffix)):
            fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
            for ax, side in zip(axes, ("upstream", "downstream"), strict=True):
                series = _series(egg, lambda r, o=other: r.get(o), x_key,
                                 f"egg_net_bottom_depth_{side}_m")
                for key, pts in series.items():
                    unit = "m/s" if other == SPEED else "N"
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-",
                            label=f"{key:g} {unit}")
                paper = [(s, w, d) for s, w, d in PAPER_DEPTHS[side]]
                if paper:
                    px = [s if x_key == SPEED else w for s, w, d in paper]
                    ax.plot(px, [d for *_, d in paper], "k*", ms=10, label="002 reported")
                ax.set_title(f"{side} lower edge")
                ax.set_xlabel("current speed (m/s)" if x_key == SPEED else "sinker weight (N)")
                ax.grid(alpha=0.3)
                ax.legend(fontsize=7)
            axes[0].set_ylabel("depth of the lower edge (m)")
            axes[0].invert_yaxis()
            written += _save(fig, out, name)
    return written


# ------------------------------------------------------------------------ a single run
class RunPlotInputError(PlotInputError):
    pass


def read_timeseries(path: Path) -> dict[str, list[float]]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        cols: dict[str, list[float]] = {k: [] for k in reader.fieldnames or []}
        for r in reader:
            for k in cols:
                f = _float(r.get(k))
                cols[k].append(f if f is not None else float("nan"))
    return cols


def _title(summary: dict) -> str:
    speed = summary.get("current_speed_m_s")
    parts = [str(summary.get("scene", "run"))]
    if speed is not None:
        parts.append(f"current {speed:g} m/s")
    parts.append(str(summary.get("solver", "")))
    return ", ".join(p for p in parts if p)


def _shade_ramp(ax, ramp_s) -> None:
    """The load ramp (the current and waves rising from 0 over ``solver.ramp_s``) shaded:
    values inside it are not the sea state's."""
    if ramp_s:
        ax.axvspan(0.0, float(ramp_s), color="0.9", zorder=0, label="ramp")


def _strength_lines(ax, summary: dict, lines: list[str]) -> None:
    """Each distinct MBL of the plotted lines, and the allowable tension MBL / the required
    safety factor (``moorings.safety_factor``), as horizontal lines (kN)."""
    strength = (summary.get("moorings") or {}).get("strength") or {}
    sf = (summary.get("drawing") or {}).get("mooring_safety_factor")
    mbls = sorted({float(strength[n]["mbl_N"]) for n in lines
                   if isinstance((strength.get(n) or {}).get("mbl_N"), int | float)})
    for mbl in mbls:
        ax.axhline(mbl / 1e3, color="k", ls="--", lw=1, label=f"MBL {mbl / 1e3:.0f} kN")
        if sf:
            ax.axhline(mbl / 1e3 / sf, color="tab:red", ls=":", lw=1.2,
                       label=f"allowable MBL / {sf:g} = {mbl / 1e3 / sf:.0f} kN")


@writes_below(lambda a: below(a["out_dir"] or Path(a["run_dir"]) / "plots", a["run_dir"]))
def plot_run(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """The figures of one run folder (``summary.json`` and ``timeseries.csv``): ``history``
    — a transient's volume ratio, drag (x, z) and largest tension against time, a steady
    solve's residual (log scale), volume ratio and drag against its iterations;
    ``line_tensions`` with moorings — each line's fairlead and anchor tension in kN, with
    the lines' MBL and allowable tension (MBL / ``moorings.safety_factor``) where the
    summary has them; ``collar`` with a free collar — heave, surge and pitch; ``farm_plan``
    with a farm (:func:`taichi_cage.output.farm_plots.farm_plan_figure`). A transient's load
    ramp (``solver.ramp_s``) is shaded. Returns the files written."""
    from .run_folder import RunFileError, read_summary

    run = Path(run_dir)
    out = Path(out_dir) if out_dir else run / "plots"
    try:
        summary = read_summary(run)
    except RunFileError as exc:
        raise RunPlotInputError(str(exc)) from None
    ts = read_timeseries(run / "timeseries.csv")
    steady = "iteration" in ts
    t_key = "iteration" if steady else "time_s"
    if t_key not in ts or not ts[t_key]:
        raise RunPlotInputError(f"{run}: timeseries.csv has no rows to plot")
    t = ts[t_key]
    t_label = "iteration" if steady else "time (s)"
    title = _title(summary)
    written: list[Path] = []
    v0 = summary.get("volume_initial_m3")
    panels = []
    if steady and "residual_N" in ts:
        panels.append(("residual (N)", [("largest residual", ts["residual_N"])], True))
    if v0 and "volume_m3" in ts:
        panels.append(("volume ratio", [("V / V0", [v / v0 for v in ts["volume_m3"]])],
                       False))
    drag = [(f"{c}", [v / 1e3 for v in ts[f"drag_{c}_N"]]) for c in ("x", "z")
            if f"drag_{c}_N" in ts]
    if drag:
        panels.append(("drag (kN)", drag, False))
    if "max_tension_N" in ts:
        panels.append(("largest tension (kN)", [("any spring", [v / 1e3 for v in
                                                               ts["max_tension_N"]])], False))
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.2 * len(panels)), sharex=True,
                             squeeze=False)
    ramp = None if steady else (summary.get("drawing") or {}).get("ramp_s")
    for ax, (label, lines, log) in zip(axes[:, 0], panels, strict=True):
        _shade_ramp(ax, ramp)
        for name, values in lines:
            ax.plot(t, values, label=name)
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if len(lines) > 1:
            ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel(t_label)
    axes[0, 0].set_title(title, fontsize=10)
    written += _save(fig, out, "history")

    lines = sorted({k[len("fairlead_tension_"):-2] for k in ts if
                    k.startswith("fairlead_tension_")})
    if lines:
        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        for ax, end in zip(axes, ("fairlead", "anchor"), strict=True):
            _shade_ramp(ax, ramp)
            for name in lines:
                key = f"{end}_tension_{name}_N"
                if key in ts:
                    ax.plot(t, [v / 1e3 for v in ts[key]], label=name)
            _strength_lines(ax, summary, lines)
            ax.set_ylabel(f"{end} tension (kN)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=min(len(lines), 4), loc="best")
        axes[-1].set_xlabel(t_label)
        axes[0].set_title(title, fontsize=10)
        written += _save(fig, out, "line_tensions")

    motions = [(k, lab) for k, lab in (("collar_heave_m", "heave (m)"),
                                       ("collar_surge_m", "surge (m)"),
                                       ("collar_pitch_deg", "pitch (°)")) if k in ts]
    if motions:
        fig, axes = plt.subplots(len(motions), 1, figsize=(7, 2.2 * len(motions)),
                                 sharex=True, squeeze=False)
        for ax, (k, lab) in zip(axes[:, 0], motions, strict=True):
            _shade_ramp(ax, ramp)
            ax.plot(t, ts[k])
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel(t_label)
        axes[0, 0].set_title(f"{title}: collar", fontsize=10)
        written += _save(fig, out, "collar")
    if summary.get("cages"):  # a farm: its plan with the anchor lines' tensions
        from .farm_plots import farm_plan_figure

        fig = farm_plan_figure(summary, title)
        written += _save(fig, out, "farm_plan") if fig is not None else []
    return written
