"""Renders of a moored cage (synthetic snapshots, no physics): the moorings frame holds every
anchor and the seabed, with a depth axis; the title names the sea state, fouling and every
sinker group; each drawn part has its own legend entry and colour; the iso view under waves
keeps the structure's colours."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from render_helpers import H, W, red_mask, rgb_channels, save, synthetic_cage

from taichi_cage.components import Component
from taichi_cage.output.snapshots import Snapshot, read_snapshot

# big enough that the legend (fonts of at least 11 px) leaves the anchors uncovered
WB, HB = 960, 540


def load_png(path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))

DEPTH = 60.0
ANCHORS = np.array([[260.0 * np.cos(np.radians(a)), 260.0 * np.sin(np.radians(a)), -DEPTH]
                    for a in (180.0, 60.0, 300.0)])


def moored_cage() -> Snapshot:
    """The synthetic cage with three 20-segment lines from its rim to anchors 260 m out on a
    60 m seabed (a straight line down, then along the bottom)."""
    cage = synthetic_cage()
    pts = [cage.points]
    ncomp = [cage.node_component]
    springs = [cage.springs]
    scomp = [cage.spring_component]
    n = len(cage.points)
    for anchor in ANCHORS:
        d = anchor[:2] / np.linalg.norm(anchor[:2])
        top = np.array([*(12.5 * d), 0.0])
        touch = np.array([*(60.0 * d), -DEPTH])
        line = np.concatenate([np.linspace(top, touch, 11), np.linspace(touch, anchor, 11)[1:]])
        k = len(line)
        pts.append(line)
        ncomp.append(np.full(k, int(Component.MOORING), np.int32))
        springs.append(np.stack([n + np.arange(k - 1), n + np.arange(1, k)], 1))
        scomp.append(np.full(k - 1, int(Component.MOORING), np.int32))
        n += k
    return Snapshot(points=np.concatenate(pts), springs=np.concatenate(springs),
                    spring_component=np.concatenate(scomp),
                    node_component=np.concatenate(ncomp), time_s=cage.time_s)


DRAWING = {"water_depth_m": DEPTH, "lower_rim_weight_N": 30000.0,
           "bottom_sinkers": [2, 245.3], "lower_edge_sinkers": [16, 4.9],
           "egg_net_sinker_weight_N": 19.6,
           "fouling": {"solidity_increase": 0.15, "added_diameter_m": 0.0}}


def moored_run(tmp_path: Path, drawing=None, **summary) -> Path:
    run = tmp_path / "run"
    snap = moored_cage()
    save(snap, run / "snapshots" / "initial.vtu")
    save(snap, run / "snapshots" / "final.vtu")
    (run / "summary.json").write_text(json.dumps({
        "scene": "moored", "current_speed_m_s": 0.5, "current_velocity_m_s": [0.5, 0, 0],
        "solver": "steady", "drawing": DRAWING if drawing is None else drawing, **summary}))
    return run


def _frame(run, view, frame="moorings", width=WB, height=HB):
    from taichi_cage.output.render import runs

    snaps = [read_snapshot(run / "snapshots" / "final.vtu")]
    bounds = runs.frame_bounds(run, snaps, frame, DEPTH)
    return runs.run_frame(run, view, bounds, frame, width, height)


def grey_mask(img):  # mooring lines
    r, g, b = rgb_channels(img)
    return (np.abs(r - g) < 12) & (np.abs(g - b) < 12) & (r > 100) & (r < 200)


def brown_mask(img):  # seabed
    r, g, b = rgb_channels(img)
    return (r - b > 40) & (r > g) & (g > b)


@pytest.mark.parametrize("view", ["side", "iso"])
def test_moorings_frame_holds_every_anchor_and_the_seabed(render, tmp_path, view):
    """Default for a run with lines: every anchor projects inside the image and the line's
    grey is drawn there; the seabed (brown) is in the picture below the cage; the cage
    frame, kept as an option, leaves anchors out."""
    run = moored_run(tmp_path)
    (path,) = render.render_run(run, views=(view,), width=WB, height=HB)
    img = load_png(path)
    px = _frame(run, view).project(ANCHORS)
    assert np.all((px[:, 0] > 2) & (px[:, 0] < WB - 2) & (px[:, 1] > 2) & (px[:, 1] < HB - 2))
    grey = grey_mask(img)
    for x, y in np.round(px).astype(int):
        assert grey[max(0, y - 4): y + 5, max(0, x - 4): x + 5].any(), (view, x, y)
    seabed_px = _frame(run, view).project([[0.0, 0.0, -DEPTH]])[0]
    assert 0 < seabed_px[1] < HB
    assert brown_mask(img).sum() > (WB // 3 if view == "side" else 500)
    cage = _frame(run, view, "cage").project(ANCHORS)
    assert np.any((cage[:, 0] < 0) | (cage[:, 0] > WB) | (cage[:, 1] < 0) | (cage[:, 1] > HB))


def test_moorings_frame_has_a_depth_axis(render, tmp_path):
    """The side view's depth axis: a black vertical line at the image's left running from
    the surface's row down to the seabed's row."""
    run = moored_run(tmp_path)
    (path,) = render.render_run(run, views=("side",), width=W, height=H)
    img = load_png(path)
    frame = _frame(run, "side", width=W, height=H)
    (_, y0), (_, y1) = frame.project([[0, 0, 0.0], [0, 0, -DEPTH]])
    black = img.sum(axis=2) < 150
    cols = black[int(y0) + 2: int(y1) - 2, : W // 8].all(axis=0)
    assert cols.any(), "no depth axis along the image's left"


def test_title_names_sea_state_fouling_and_every_sinker_group():
    from taichi_cage.output.render.runs import run_title

    snap = synthetic_cage(time_s=12.0)
    waves = {**DRAWING, "sea_state": {"kind": "regular", "height_m": 2.5, "period_s": 6.0}}
    title = run_title({"scene": "s", "solver": "rk4", "drawing": waves}, snap, "final")
    for part in ("regular waves H 2.5 m, T 6 s", "fouling +0.15 solidity",
                 "bottom sinkers 2 x 245.3 N", "lower-edge sinkers 16 x 4.9 N",
                 "lower rim 30 kN", "egg-net sinkers 19.6 N"):
        assert part in title, (part, title)
    irregular = {"sea_state": {"kind": "jonswap", "significant_height_m": 3.0,
                               "peak_period_s": 8.0}}
    assert "jonswap waves Hs 3 m, Tp 8 s" in run_title({"drawing": irregular}, snap, "final")
    plain = run_title({"scene": "s", "drawing": {}}, snap, "final")
    assert "waves" not in plain and "fouling" not in plain and "sinkers" not in plain


def test_legend_one_entry_per_part_with_distinct_colours(render):
    """Ropes, collar, lower rim, sinkers and mooring lines each get their own swatch, all
    colours apart (no two within 0.15 in RGB)."""
    from taichi_cage.output.render.annotate import legend_for

    snap = moored_cage()
    extra_pts = len(snap.points)
    snap = Snapshot(points=np.concatenate([snap.points, [[0, 0, -16.0], [1, 0, -16.0]]]),
                    springs=np.concatenate([snap.springs, [[extra_pts, extra_pts + 1]]]),
                    spring_component=np.concatenate([snap.spring_component,
                                                     [int(Component.LOWER_RIM)]]),
                    node_component=np.concatenate([snap.node_component,
                                                   [int(Component.LOWER_RIM)] * 2]))
    legend = legend_for([snap], render.PALETTES)
    names = [n for n, _ in legend]
    for name in ("ropes", "upper rim / collar", "lower rim", "sinkers", "mooring lines"):
        assert names.count(name) == 1, (name, names)
    cols = np.array([c for _, c in legend])
    dist = np.linalg.norm(cols[:, None] - cols[None], axis=2)
    assert dist[np.triu_indices(len(cols), 1)].min() > 0.15, legend


def test_iso_under_waves_keeps_the_colours(render):
    """The translucent sea surface seen from above does not bleach what lies under it: the
    egg net 4 m down keeps as much of its red as under still water."""
    from taichi_cage.output.render.runs import _surface

    snap = synthetic_cage(time_s=3.0)
    waves = {"waves": {"amplitude_m": [2.0], "omega_rad_s": [2 * np.pi / 8],
                       "k_rad_m": [0.063], "phase_rad": [0.0], "direction_deg": 0.0}}
    calm = render.render_image(snap, "iso", width=W, height=H)
    rough = render.render_image(snap, "iso", width=W, height=H, surface=_surface(waves, 3.0))
    assert red_mask(calm).sum() > 20
    assert red_mask(rough).sum() >= 0.8 * red_mask(calm).sum()
    # the sea still tints the background
    r, g, b = rough[:10, :10].reshape(-1, 3).astype(int).mean(axis=0)
    assert b > r + 8


def test_legend_leaves_a_drawn_corner_for_an_empty_one():
    """A line in the top-right corner (an anchor's, say): the legend goes to the bottom
    right instead; on a blank image it stays at the top right."""
    from taichi_cage.output.render.annotate import annotate
    from taichi_cage.output.render.camera import Frame

    frame = Frame(np.array([-12.5, -12.5, -15.0]), np.array([12.5, 12.5, 0.0]), "side",
                  (1, 0, 0), W, H)
    legend = [("net", (0.10, 0.30, 0.85))] * 3
    img = np.full((H, W, 3), 255, np.uint8)
    img[20:60, W - 60:W - 8] = (140, 140, 140)
    out = annotate(img, frame, None, legend)
    r, g, b = rgb_channels(out)
    blue = (b - r > 70) & (b - g > 40)
    assert blue[H // 2:, 2 * W // 3:].sum() > 10 and blue[: H // 2].sum() == 0
    out = annotate(np.full((H, W, 3), 255, np.uint8), frame, None, legend)
    r, g, b = rgb_channels(out)
    assert ((b - r > 70) & (b - g > 40))[: H // 3, 2 * W // 3:].sum() > 10


def test_buoys_have_their_own_legend_entry_colour_and_spheres():
    """No renderer needed: a snapshot with buoy nodes (a farm's, on MOORING downlines) and
    one sinker lists "buoys" in the legend beside "sinkers", in a colour of their own; the
    buoys are drawn as spheres of their diameter (a sinker's size where that is smaller, or
    where the diameter is not known), the sinker at a sinker's size."""
    from taichi_cage.output.render.annotate import legend_for
    from taichi_cage.output.render.draw import PALETTES, sphere_parts

    points = np.array([[0, 0, -5.0], [0, 0, 0.0], [10, 0, -5.0], [10, 0, 0.0], [5, 0, -8.0]])
    snap = Snapshot(points=points, springs=np.array([[0, 1], [2, 3]]),
                    spring_component=np.full(2, int(Component.MOORING)),
                    node_component=np.array([int(Component.MOORING), int(Component.BUOY)] * 2
                                            + [int(Component.SINKER)]))
    legend = dict(legend_for([snap], PALETTES))
    assert {"buoys", "sinkers", "mooring lines"} <= set(legend), legend
    buoy = np.array(legend["buoys"])
    assert np.allclose(buoy, PALETTES[0][Component.BUOY])
    assert min(np.linalg.norm(buoy - np.array(c)) for n, c in legend.items() if n != "buoys") > 0.15
    for k in range(len(PALETTES)):  # every overlay layer tells buoys from sinkers
        assert np.linalg.norm(np.subtract(PALETTES[k][Component.BUOY],
                                          PALETTES[k][Component.SINKER])) > 0.15
    parts = {c: (centres, r) for c, centres, r in sphere_parts(snap, 0.3, 1.6)}
    assert set(parts) == {Component.BUOY, Component.SINKER}
    assert np.array_equal(parts[Component.BUOY][0], points[[1, 3]])
    assert parts[Component.BUOY][1] == 0.8 and parts[Component.SINKER][1] == 0.3
    assert {c: r for c, _, r in sphere_parts(snap, 1.0, 1.6)}[Component.BUOY] == 1.0
    assert {c: r for c, _, r in sphere_parts(snap, 0.3)}[Component.BUOY] == 0.3
    # without buoys nothing of them is drawn or listed
    plain = Snapshot(points=points[:1], springs=np.zeros((0, 2), int),
                     spring_component=np.zeros(0, int), node_component=np.array([5]))
    assert "buoys" not in dict(legend_for([plain], PALETTES))
    assert [c for c, _, _ in sphere_parts(plain, 0.3, 1.6)] == [Component.SINKER]
