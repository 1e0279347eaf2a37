"""Renders of run folders: a run's snapshots, several runs superimposed, a time-lapse GIF and
a sweep's final shapes on a grid.

Every image of a run is framed by the run's initial snapshot (``snapshots/initial.vtu``) and
oriented by the current in its ``summary.json``, so renders of one run, and of runs of the same
scene, line up (see :mod:`.camera`).
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from taichi_cage.components import Component
from taichi_cage.output.files import below, check_dirs, write_with, writes_below
from taichi_cage.output.run_folder import read_summary
from taichi_cage.output.snapshots import (
    SNAPSHOT_DIR,
    Snapshot,
    list_snapshots,
    read_snapshot,
)

from .camera import Frame, scene_bounds
from .draw import render_image, render_snapshots, save_png

log = logging.getLogger(__name__)


def _run_current_dir(run_dir: Path) -> tuple[float, float, float]:
    """Current velocity from ``summary.json`` (``current_velocity_m_s``); +x when absent."""
    path = Path(run_dir) / "summary.json"
    try:
        data = json.loads(path.read_text())
        vel = data["current_velocity_m_s"]
        vec = tuple(float(x) for x in vel)
        if len(vec) != 3:
            raise ValueError(vec)
        return vec  # type: ignore[return-value]
    except FileNotFoundError:
        return (1.0, 0.0, 0.0)
    except (KeyError, TypeError, ValueError, json.JSONDecodeError):
        log.warning("%s has no usable current_velocity_m_s; assuming +x", path)
        return (1.0, 0.0, 0.0)


def _snapshot_file(run_dir: Path, name: str) -> Path:
    path = Path(run_dir) / SNAPSHOT_DIR / f"{name}.vtu"
    if not path.is_file():
        raise FileNotFoundError(f"snapshot {path} not found")
    return path


def _run_bounds(run_dir: Path, fallback: Snapshot) -> np.ndarray:
    initial = Path(run_dir) / SNAPSHOT_DIR / "initial.vtu"
    snap = read_snapshot(initial) if initial.is_file() else fallback
    return scene_bounds(snap)


def _union_bounds(boxes: Iterable[np.ndarray]) -> np.ndarray:
    """The box (2, 3) holding every (2, 3) box: one camera for several runs."""
    arr = np.array(list(boxes))
    return np.stack([arr[:, 0].min(axis=0), arr[:, 1].max(axis=0)])


def _label_font(size: int):
    """Pillow's default font at ``size`` pixels (its fixed bitmap font before Pillow 10.1)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


def _summary(run_dir: Path) -> dict:
    """The run's summary ({} without one); a malformed one is a RunFileError."""
    return read_summary(run_dir, required=False)


def _sinker_parts(draw: dict) -> list[str]:
    """Every weight hung on the structure, as the title names it."""
    parts = []
    if draw.get("bottom_sinkers"):
        n, w = draw["bottom_sinkers"]
        parts.append(f"bottom sinkers {n} x {w:g} N")
    if draw.get("lower_edge_sinkers"):
        n, w = draw["lower_edge_sinkers"]
        parts.append(f"lower-edge sinkers {n} x {w:g} N")
    if draw.get("lower_rim_weight_N"):
        parts.append(f"lower rim {draw['lower_rim_weight_N'] / 1e3:g} kN")
    if "egg_net_sinker_weight_N" in draw:
        parts.append(f"egg-net sinkers {draw['egg_net_sinker_weight_N']:g} N")
    return parts


def _sea_part(draw: dict) -> str | None:
    sea = draw.get("sea_state")
    if not sea:
        return None
    if sea.get("kind") == "regular":
        return f"regular waves H {sea['height_m']:g} m, T {sea['period_s']:g} s"
    return (f"{sea.get('kind', 'irregular')} waves Hs {sea['significant_height_m']:g} m, "
            f"Tp {sea['peak_period_s']:g} s")


def _fouling_part(draw: dict) -> str | None:
    f = draw.get("fouling")
    if not f:
        return None
    if f.get("solidity_increase"):
        return f"fouling +{f['solidity_increase']:g} solidity"
    return f"fouling +{1e3 * f.get('added_diameter_m', 0.0):g} mm twine"


def run_title(summary: dict, snap: Snapshot, which: str) -> str:
    """``scene, current 0.5 m/s (power law profile), regular waves H 2.5 m, T 6 s, fouling
    +0.15 solidity, bottom sinkers 2 x 245.3 N, lower rim 30 kN, steady, final``, or the
    snapshot's time for a transient."""
    draw = summary.get("drawing") or {}
    parts = [str(summary.get("scene") or "run")]
    speed = summary.get("current_speed_m_s")
    if speed is not None:
        prof = draw.get("current_profile")
        parts.append(f"current {speed:g} m/s" + (
            f" ({prof.replace('_', ' ')} profile)" if prof and prof != "uniform" else ""))
    parts += [p for p in (_sea_part(draw), _fouling_part(draw)) if p]
    parts += _sinker_parts(draw)
    from ...solvers.registry import REGISTRY

    solver = summary.get("solver")
    steady = solver in REGISTRY and not REGISTRY[solver].transient
    parts.append(("steady, " if steady else f"{solver}, t = {snap.time_s:.2f} s, ") + which
                 if solver else which)
    return ", ".join(parts)


def _surface(draw: dict, time_s: float):
    """η(x, y) at ``time_s`` from the summary's wave components, or None."""
    w = draw.get("waves")
    if not w:
        return None
    a = np.asarray(w["amplitude_m"], float)
    om = np.asarray(w["omega_rad_s"], float)
    k = np.asarray(w["k_rad_m"], float)
    ph = np.asarray(w["phase_rad"], float)
    d = np.radians(float(w["direction_deg"]))

    def eta(x, y):
        s = np.asarray(x) * np.cos(d) + np.asarray(y) * np.sin(d)
        return np.sum(a * np.cos(s[..., None] * k - om * time_s + ph), axis=-1)

    return eta


#: ``--frame`` choices: ``moorings`` (every anchor and the seabed), ``cage`` / ``deformed``
#: (the structure without its lines, grown to hold the drawn shapes), ``initial``
FRAMES = ("moorings", "cage", "deformed", "initial")


def has_moorings(snaps: Sequence[Snapshot]) -> bool:
    return any(np.any(np.asarray(s.node_component) == int(Component.MOORING)) for s in snaps)


def run_frame(run_dir: Path, view: str, bounds, frame: str, width: int,
              height: int) -> Frame:
    """The camera a run's image of ``view`` is drawn with (as :func:`decorated_image` sets it
    up), ``bounds`` from :func:`frame_bounds`."""
    lo, hi = np.asarray(bounds)[0], np.asarray(bounds)[1]
    return Frame(lo, hi, view, _run_current_dir(run_dir), width, height,
                 trail=frame != "moorings")


def decorated_image(snaps: list[Snapshot], run_dir: Path, view: str, bounds, which: str,
                    width: int, height: int, supersample: int, *, title: bool = True,
                    summary: dict | None = None, frame_kind: str = "deformed") -> np.ndarray:
    """A run's image for a report: the snapshots, rims as tubes of their diameter, the
    water surface at the first snapshot's time, the seabed, and a title, scale bar, depth
    axis and legend."""
    from .annotate import annotate, legend_for
    from .draw import ARROW_COLOR, PALETTES, WATERLINE_COLOR
    from .sea import SEABED_COLOR

    summary = _summary(run_dir) if summary is None else summary
    draw = summary.get("drawing") or {}
    tubes = {}
    if draw.get("lower_rim_tube_diameter_m"):
        tubes[int(Component.LOWER_RIM)] = float(draw["lower_rim_tube_diameter_m"])
    depth = draw.get("water_depth_m")
    current = _run_current_dir(run_dir)
    surface = _surface(draw, snaps[0].time_s)
    frame = run_frame(run_dir, view, bounds, frame_kind, width, height)
    # the seabed where it falls inside the image: a line (side), a grid (iso; top with
    # the moorings frame, where it is the ground the anchors stand on)
    seabed = None
    if depth:
        py = frame.project([[*frame.centre[:2], -float(depth)]])[0, 1]
        if (view == "top" and frame_kind == "moorings") or (view != "top" and py < height):
            seabed = -float(depth)
    img = render_image(snaps, view=view, bounds=bounds, current_dir=current, width=width,
                       height=height, supersample=supersample, tubes=tubes, seabed_z=seabed,
                       surface=surface, trail=frame_kind != "moorings",
                       buoy_diameter_m=draw.get("buoy_diameter_m"))
    extra = []
    if frame.has_current:
        extra.append(("current", ARROW_COLOR))
    extra.append(("water surface" + (" (waves)" if surface else ""), WATERLINE_COLOR))
    if seabed is not None:
        extra.append(("seabed", SEABED_COLOR))
    legend = legend_for(snaps, PALETTES, extra)
    axis = None if view == "top" else (0.0, seabed if seabed is not None else
                                       float(np.asarray(bounds)[0, 2]))
    return annotate(img, frame, run_title(summary, snaps[0], which) if title else None,
                    legend, depth_axis=axis)


def frame_bounds(run_dir: Path, snaps: list[Snapshot], frame: str,
                 depth_m: float | None = None) -> np.ndarray:
    """``initial``: the undeformed structure's box (renders of runs line up); ``deformed`` or
    ``cage``: that box grown to hold the drawn shapes too (a moored cage that surges stays in
    view); ``moorings``: every node drawn, mooring lines and their anchors included, down to
    the seabed at ``depth_m`` and up to the surface."""
    bounds = _run_bounds(run_dir, snaps[0])
    if frame == "initial":
        return bounds
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {', '.join(FRAMES)}, not {frame!r}")
    box = _union_bounds([bounds] + [scene_bounds(s) for s in snaps])
    if frame != "moorings":
        return box
    initial = Path(run_dir) / SNAPSHOT_DIR / "initial.vtu"
    full = [scene_bounds(s, include_mooring=True) for s in snaps]
    if initial.is_file():
        full.append(scene_bounds(read_snapshot(initial), include_mooring=True))
    box = _union_bounds([box] + full)
    box[1, 2] = max(box[1, 2], 0.0)
    if depth_m:
        box[0, 2] = min(box[0, 2], -float(depth_m))
    return box


@writes_below(lambda a: below(a["out_dir"], a["run_dir"]))  # no link below the run followed
def render_run(
    run_dir: str | os.PathLike,
    views: Sequence[str] = ("side", "iso"),
    which: str = "final",
    width: int = 1280,
    height: int = 720,
    *,
    supersample: int = 2,
    out_dir: str | os.PathLike | None = None,
    frame: str | None = None,
) -> list[Path]:
    """Render a run directory to ``<out_dir>/<which>_<view>.png`` (``out_dir`` default
    ``run_dir/renders``); returns the paths.

    ``which``: ``final`` | ``initial`` | a snapshot stem such as ``step_000100`` |
    ``compare`` (final in the paper colours over initial in overlay palette 1: orange nets,
    grey rims). ``frame``: ``moorings`` (the default when the run has mooring lines: every
    anchor and the seabed in view), ``deformed`` or ``cage`` (the default otherwise: the
    camera holds the undeformed and the drawn shapes, lines left out) or ``initial`` (the
    undeformed box only, so that renders of runs of one scene line up). Each image has a
    title (scene, current, waves, fouling, every sinker group, solver, time), a scale bar
    in metres, a depth axis (side, iso) and a legend; rims are tubes of their real diameter,
    the water surface is drawn at the snapshot's time (waves), the seabed where it falls
    inside the image.
    """
    run_dir = Path(run_dir)
    if which == "compare":
        snaps = [read_snapshot(_snapshot_file(run_dir, "final")),
                 read_snapshot(_snapshot_file(run_dir, "initial"))]
    else:
        snaps = [read_snapshot(_snapshot_file(run_dir, which))]
    if frame is None:
        frame = "moorings" if has_moorings(snaps) else "deformed"
    summary = _summary(run_dir)
    bounds = frame_bounds(run_dir, snaps, frame,
                          (summary.get("drawing") or {}).get("water_depth_m"))
    target = Path(out_dir) if out_dir is not None else run_dir / "renders"
    check_dirs(target)  # a link on the way refused before any image is drawn
    out = []
    for view in views:
        img = decorated_image(snaps, run_dir, view, bounds, which, width, height, supersample,
                              summary=summary, frame_kind=frame)
        out.append(save_png(img, target / f"{which}_{view}.png"))
    return out


@writes_below(lambda a: below(Path(a["out_png"]).parent, next(iter(a["run_dirs"]), None)))
def render_overlay(
    run_dirs: Sequence[str | os.PathLike],
    out_png: str | os.PathLike,
    view: str = "side",
    which: str = "final",
    width: int = 1280,
    height: int = 720,
    *,
    supersample: int = 2,
) -> Path:
    """Superimpose the ``which`` snapshot of several runs (run k in palette k).

    The camera is framed on the union of the runs' initial boxes, the current direction is
    the first run's.
    """
    run_dirs = [Path(r) for r in run_dirs]
    if not run_dirs:
        raise ValueError("no run directories")
    snaps = [read_snapshot(_snapshot_file(r, which)) for r in run_dirs]
    bounds = _union_bounds(_run_bounds(r, s) for r, s in zip(run_dirs, snaps, strict=True))
    return render_snapshots(
        snaps,
        out_png,
        view=view,
        bounds=bounds,
        current_dir=_run_current_dir(run_dirs[0]),
        width=width,
        height=height,
        supersample=supersample,
    )


def _timelapse_snapshots(run_dir: Path) -> list[tuple[str, Snapshot]]:
    """(label, snapshot) in time order: initial, steps by step number, final.

    A run writes its snapshots in that order, so the file order is the time order; it is
    also right for steady (pseudo-time) solvers whose stored times need not increase.
    """
    paths = list_snapshots(run_dir)
    if not paths:
        raise FileNotFoundError(f"no snapshots under {run_dir / SNAPSHOT_DIR}")
    out = []
    for p in paths:
        s = read_snapshot(p)
        name = p.stem.replace("_", " ")
        out.append((f"{name}   t = {s.time_s:.2f} s", s))
    return out


@writes_below(lambda a: below(Path(a["out_gif"]).parent, a["run_dir"]))
def render_timelapse(
    run_dir: str | os.PathLike,
    out_gif: str | os.PathLike,
    view: str = "side",
    width: int = 640,
    height: int = 360,
    *,
    frame_ms: int = 150,
    max_frames: int | None = 200,
    label: bool = True,
    supersample: int = 2,
) -> Path:
    """Animated GIF of all snapshots of a run in time order (fixed camera from initial).

    Frames: ``snapshots/initial.vtu``, ``step_*.vtu`` by step number, then ``final.vtu`` (or
    ``last_good.vtu``). ``max_frames`` thins long series evenly (first and last frame kept);
    ``label`` writes the snapshot name and stored time in the top-left corner; the last frame
    is held three times as long.
    """
    from PIL import Image, ImageDraw

    run_dir = Path(run_dir)
    items = _timelapse_snapshots(run_dir)
    if max_frames is not None and len(items) > max_frames > 1:
        idx = np.unique(np.round(np.linspace(0, len(items) - 1, max_frames)).astype(int))
        items = [items[i] for i in idx]
    bounds = _run_bounds(run_dir, items[0][1])
    current = _run_current_dir(run_dir)
    buoy_d = (_summary(run_dir).get("drawing") or {}).get("buoy_diameter_m")
    font = _label_font(max(10, height // 24))
    frames = []
    for text, s in items:
        img = render_image(s, view=view, bounds=bounds, current_dir=current, width=width,
                           height=height, supersample=supersample, buoy_diameter_m=buoy_d)
        im = Image.fromarray(img)
        if label:
            ImageDraw.Draw(im).text((8, 6), text, fill=(0, 0, 0), font=font)
        frames.append(im)
    durations = [int(frame_ms)] * len(frames)
    durations[-1] = 3 * int(frame_ms)

    out = Path(out_gif)
    write_with(out, lambda tmp: frames[0].save(
        tmp, format="GIF", save_all=True, append_images=frames[1:],
        duration=durations if len(frames) > 1 else durations[0], loop=0))
    return out


# --------------------------------------------------------------------------------------
# Sweep grids (002 Fig. 8: rows = current speeds, columns = sinker weights)
# --------------------------------------------------------------------------------------

#: units for the grid labels of the usual sweep keys (last part of the dotted key)
_GRID_UNITS = {"speed_m_s": "m/s", "sinker_weight_N": "N", "direction_deg": "°"}


def _parse_tag(name: str) -> dict[str, str]:
    """``speed_m_s=0.2,sinker_weight_N=19.6`` → {"speed_m_s": "0.2", ...} (sweep folders)."""
    out = {}
    for part in name.split(","):
        key, sep, value = part.partition("=")
        if sep:
            out[key] = value
    return out


def _grid_runs(group_dir: Path, row_key: str, col_key: str):
    runs = {}
    for run in sorted(p for p in group_dir.iterdir() if p.is_dir()):
        tag = _parse_tag(run.name)
        if row_key in tag and col_key in tag and (run / SNAPSHOT_DIR / "final.vtu").is_file():
            # a run that did not converge is left out (its cell stays blank)
            if read_summary(run, required=False).get("converged") is False:
                continue
            runs[(tag[row_key], tag[col_key])] = run
    if not runs:
        raise FileNotFoundError(f"no finished runs with {row_key} and {col_key} under "
                                f"{group_dir}")
    rows = sorted({r for r, _ in runs}, key=float)
    cols = sorted({c for _, c in runs}, key=float)
    return runs, rows, cols


@writes_below(lambda a: below(Path(a["out_png"]).parent, a["sweep_dir"]))
def render_sweep_grid(
    sweep_dir: str | os.PathLike,
    out_png: str | os.PathLike,
    group: str = "egg_net",
    row_key: str = "speed_m_s",
    col_key: str = "sinker_weight_N",
    view: str = "side",
    cell_width: int = 480,
    cell_height: int = 270,
    *,
    supersample: int = 2,
) -> Path:
    """One image of a sweep's final shapes on a grid, rows by ``row_key`` and columns by
    ``col_key`` (the last part of the swept dotted keys, as in the run folder names), every
    cell with the same camera (the union of the runs' initial boxes) — 002 Fig. 8 for the
    egg-net study. A missing or unconverged run leaves its cell blank."""
    from PIL import Image, ImageDraw

    runs, rows, cols = _grid_runs(Path(sweep_dir) / group, row_key, col_key)
    snaps = {k: read_snapshot(_snapshot_file(r, "final")) for k, r in runs.items()}
    bounds = _union_bounds(_run_bounds(runs[k], s) for k, s in snaps.items())
    current = _run_current_dir(next(iter(runs.values())))
    font_px = max(12, cell_height // 12)
    font = _label_font(font_px)
    left, top = 4 * font_px, 2 * font_px
    grid = Image.new("RGB", (left + len(cols) * cell_width, top + len(rows) * cell_height),
                     (255, 255, 255))
    draw = ImageDraw.Draw(grid)
    unit = {k: _GRID_UNITS.get(k, "") for k in (row_key, col_key)}
    for j, c in enumerate(cols):
        draw.text((left + j * cell_width + cell_width // 2, top // 2), f"{c} {unit[col_key]}",
                  fill=(0, 0, 0), font=font, anchor="mm")
    for i, r in enumerate(rows):
        draw.text((left // 2, top + i * cell_height + cell_height // 2),
                  f"{r}\n{unit[row_key]}", fill=(0, 0, 0), font=font, anchor="mm",
                  align="center")
        for j, c in enumerate(cols):
            if (r, c) not in snaps:
                continue
            img = render_image(snaps[(r, c)], view=view, bounds=bounds, current_dir=current,
                               width=cell_width, height=cell_height, supersample=supersample)
            grid.paste(Image.fromarray(img), (left + j * cell_width, top + i * cell_height))
    return save_png(np.asarray(grid), out_png)
