"""Renders for a report, on synthetic snapshots (no physics): the deformed frame holding a
surged cage, the title, scale bar and legend, a lattice rim drawn as its tube, the water line
in waves and the seabed, and ``render --out``.

The render tests need the Open3D off-screen renderer (CPU rendering through Mesa). When it
cannot start they fail with the RendererUnavailable message, which names the Debian packages
to install (scripts/bootstrap.sh installs them); they are not skipped (the ``render``
fixture is in conftest.py).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from render_helpers import H, W, blue_mask, load_png, rgb_channels, save, synthetic_cage

from taichi_cage.components import Component
from taichi_cage.output.snapshots import Snapshot


def lattice_rim(radius=12.5, z=-16.0, a=1.6, n=48) -> Snapshot:
    """A lower rim as builders.cage._lattice_ring makes it: four corners per station, added
    corner by corner, with edge springs, the square a = 1.6 m on a side."""
    theta = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    pts = []
    for dr, dz in ((-a / 2, a / 2), (a / 2, a / 2), (a / 2, -a / 2), (-a / 2, -a / 2)):
        pts += [[(radius + dr) * np.cos(t), (radius + dr) * np.sin(t), z + dz] for t in theta]
    ids = np.arange(4 * n).reshape(4, n)
    springs = np.concatenate([np.stack([ids.ravel(), np.roll(ids, -1, 1).ravel()], 1),
                              np.stack([ids[0], ids[2]], 1), np.stack([ids[1], ids[3]], 1)])
    return Snapshot(points=np.asarray(pts, float), springs=springs.astype(np.int64),
                    spring_component=np.full(len(springs), int(Component.LOWER_RIM), np.int32),
                    node_component=np.full(4 * n, int(Component.LOWER_RIM), np.int32))


def _run(tmp_path, final: Snapshot, initial: Snapshot, summary: dict) -> Path:
    run = tmp_path / "run"
    save(initial, run / "snapshots" / "initial.vtu")
    save(final, run / "snapshots" / "final.vtu")
    (run / "summary.json").write_text(json.dumps({"current_velocity_m_s": [0.5, 0, 0],
                                                  **summary}))
    return run


def dark_mask(img):
    return img.sum(axis=2) < 200


def test_deformed_frame_holds_a_surged_cage(render, tmp_path):
    """A cage that surges 30 m downstream: the default camera holds it whole (no net pixels
    at the image's right edge), the undeformed frame (kept for comparisons) cuts it off."""
    initial = synthetic_cage()
    surged = synthetic_cage()
    surged.points[:, 0] += 30.0
    run = _run(tmp_path, surged, initial, {"scene": "surge", "current_speed_m_s": 0.5,
                                           "solver": "steady"})
    (held,) = render.render_run(run, views=("side",), width=W, height=H)
    (cut,) = render.render_run(run, views=("side",), width=W, height=H, frame="initial",
                               out_dir=tmp_path / "initial_frame")
    def net(img):  # the net's blue, not the light-blue water line
        r, g, b = rgb_channels(img)
        return blue_mask(img) & (r < 90) & (g < 130)

    assert net(load_png(held))[:, -4:].sum() == 0 and net(load_png(held)).sum() > 100
    assert net(load_png(cut))[:, -4:].sum() > 0


def test_title_scale_bar_and_legend(render):
    """The scale bar is a round number of metres whose length in pixels is that over the
    frame's metres per pixel; the title's dark pixels sit at the top centre; the legend's
    net swatch in the top right corner."""
    from taichi_cage.output.render.annotate import annotate, nice_length
    from taichi_cage.output.render.camera import Frame

    assert [nice_length(x) for x in (7.3, 19.9, 0.42, 100.0)] == [5, 10, 0.2, 100]
    frame = Frame(np.array([-12.5, -12.5, -15.0]), np.array([12.5, 12.5, 0.0]), "side",
                  (1, 0, 0), W, H)
    blank = np.full((H, W, 3), 255, np.uint8)
    img = annotate(blank, frame, "a title", [("net", (0.10, 0.30, 0.85))])
    length = nice_length(0.2 * W * frame.m_per_px)
    rows = dark_mask(img)[H // 2:]
    bar = max(rows.sum(axis=1))  # the bar's row: its length plus the end ticks' width
    assert abs(bar - length / frame.m_per_px) <= 3
    assert dark_mask(img)[: H // 10, W // 3: 2 * W // 3].sum() > 10
    assert blue_mask(img)[: H // 3, 2 * W // 3:].sum() > 10


def test_lower_rim_is_drawn_as_its_tube(render, tmp_path):
    """A Ø 50 mm rim built as a 1.6 m lattice: drawn as a tube of its diameter its dark band
    in the side view is a few pixels high, not the truss's 1.6 m."""
    rim = lattice_rim()
    box = np.array([[-13.5, -13.5, -17.0], [13.5, 13.5, 0.0]])
    truss = render.render_image(rim, "side", bounds=box, width=W, height=H)
    tube = render.render_image(rim, "side", bounds=box, width=W, height=H,
                               tubes={int(Component.LOWER_RIM): 0.05})
    def rim(im):  # the lower rim's purple
        r, g, b = rgb_channels(im)
        return (r - g > 50) & (b - g > 50) & (np.abs(r - b) < 60)

    band = lambda im: np.nonzero(rim(im).sum(axis=1) > 20)[0]  # noqa: E731
    frame = render.camera.Frame(box[0], box[1], "side", (1, 0, 0), W, H)
    assert len(band(truss)) * frame.m_per_px > 1.2
    assert len(band(tube)) <= 4 and len(band(tube)) >= 1


def test_waves_and_seabed_drawn(render, tmp_path):
    """In waves the side view's water line follows η at the snapshot's time (a 4 m high
    wave moves it by tens of pixels across the image); the seabed is a brown line at its
    depth."""
    snap = synthetic_cage(time_s=3.0)
    summary = {"scene": "waves", "current_speed_m_s": 0.3, "solver": "rk4",
               "drawing": {"water_depth_m": 22.0, "waves": {
                   "amplitude_m": [2.0], "omega_rad_s": [2 * np.pi / 8], "k_rad_m": [0.063],
                   "phase_rad": [0.0], "direction_deg": 0.0}}}
    run = _run(tmp_path, snap, synthetic_cage(), summary)
    (path,) = render.render_run(run, views=("side",), width=W, height=H)
    img = load_png(path)
    r, g, b = rgb_channels(img)
    water = (b - r > 60) & (g - r > 40) & (b > 200) & (r < 160)  # the light-blue line
    cols = [np.nonzero(water[:, x])[0] for x in range(0, W, 8)]
    tops = [c.min() for c in cols if len(c)]
    assert max(tops) - min(tops) > 10
    brown = (r - b > 60) & (r > g) & (g > b)
    ys = np.nonzero(brown.sum(axis=1) > W // 3)[0]
    assert len(ys) and ys.mean() > 0.6 * H  # below the cage


def test_render_out_folder(render, tmp_path, capsys):
    from taichi_cage.cli import main

    run = _run(tmp_path, synthetic_cage(drift=2.0), synthetic_cage(), {"scene": "x"})
    out = tmp_path / "report"
    assert main(["render", str(run), "--view", "side", "--out", str(out)]) == 0
    assert (out / "final_side.png").is_file() and not (run / "renders").exists()
