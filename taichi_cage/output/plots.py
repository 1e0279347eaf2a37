"""Sweep figures from ``results.csv`` (matplotlib, PNG and SVG), read like 002's figures.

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

from .files import write_with  # noqa: E402

SPEED = "current.speed_m_s"
SINKER = "egg_net.sinker_weight_N"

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
    out_dir.mkdir(parents=True, exist_ok=True)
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


def plot_results(results_csv: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Write every figure the table supports; returns the files written."""
    results_csv = Path(results_csv)
    out = Path(out_dir) if out_dir else results_csv.parent / "plots"
    rows = read_results(results_csv)
    written: list[Path] = []
    if not rows:
        raise PlotInputError(f"{results_csv}: no converged runs to plot")

    # volume ratio vs speed (Fig. 11a)
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, pts in _series(rows, _label, SPEED, "volume_ratio").items():
        ax.plot([p[0] for p in pts], [100 * p[1] for p in pts], "o-", label=name)
    xs = [0.2 + 0.01 * k for k in range(41)]
    ax.plot(xs, [eq21(x) for x in xs], "k--", label="002 eq. 21")
    ax.set_xlabel("current speed (m/s)")
    ax.set_ylabel("volume ratio (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    written += _save(fig, out, "volume_ratio")

    # volume-ratio loss caused by the egg net (Fig. 11b)
    loss = [r for r in rows if isinstance(r.get("volume_ratio_loss_pp"), float)]
    if loss:
        fig, ax = plt.subplots(figsize=(6, 4))
        for name, pts in _series(loss, _label, SPEED, "volume_ratio_loss_pp").items():
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=name)
        ax.axhspan(0.01, 0.54, color="0.85", label="002: 0.01–0.54 %")
        ax.set_xlabel("current speed (m/s)")
        ax.set_ylabel("volume-ratio loss from the egg net (pp)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        written += _save(fig, out, "volume_ratio_loss")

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
