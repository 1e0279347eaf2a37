"""Snapshot IO and off-screen renders, on synthetic snapshots (no physics).

The render tests need the Open3D off-screen renderer (CPU rendering through Mesa). When it
cannot start they fail with the RendererUnavailable message, which names the Debian packages
to install (scripts/bootstrap.sh installs them); they are not skipped.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from taichi_cage.components import Component
from taichi_cage.output.snapshots import (
    Snapshot,
    list_snapshots,
    read_snapshot,
    step_snapshot_path,
    write_snapshot,
)

W, H = 320, 240
ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------------------
# Synthetic structures
# --------------------------------------------------------------------------------------


def synthetic_cage(
    radius: float = 12.5,
    depth: float = 15.0,
    n_around: int = 24,
    n_down: int = 6,
    drift: float = 0.0,
    time_s: float = 0.0,
) -> Snapshot:
    """Cylinder of net lines with an upper rim, sinkers, and an egg-net ring below it.

    ``drift`` moves the lower part downstream (+x), growing with depth, like a net in a current.
    """
    pts, ncomp, springs, scomp = [], [], [], []

    def node(p, c):
        pts.append(p)
        ncomp.append(int(c))
        return len(pts) - 1

    def spring(a, b, c):
        springs.append((a, b))
        scomp.append(int(c))

    theta = np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False)
    grid = {}
    for j in range(n_down + 1):
        z = -depth * j / n_down
        dx = drift * (j / n_down) ** 2
        for i, t in enumerate(theta):
            c = Component.UPPER_RIM if j == 0 else Component.CAGE_NET
            grid[i, j] = node([radius * np.cos(t) + dx, radius * np.sin(t), z], c)
    for j in range(n_down + 1):
        ring = Component.UPPER_RIM if j == 0 else Component.CAGE_NET
        for i in range(n_around):
            spring(grid[i, j], grid[(i + 1) % n_around, j], ring)
            if j < n_down:
                spring(grid[i, j], grid[i, j + 1], Component.CAGE_NET)
    for i in range(0, n_around, 6):
        s = node([*np.asarray(pts[grid[i, n_down]])[:2], -depth - 2.0], Component.SINKER)
        spring(grid[i, n_down], s, Component.ROPE)
    egg = [
        node([0.4 * radius * np.cos(t) + drift, 0.4 * radius * np.sin(t), -depth - 4.0],
             Component.EGG_NET)
        for t in np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    ]
    for k in range(len(egg)):
        spring(egg[k], egg[(k + 1) % len(egg)], Component.EGG_NET)
    return Snapshot(
        points=np.asarray(pts, dtype=np.float64),
        springs=np.asarray(springs, dtype=np.int64),
        spring_component=np.asarray(scomp, dtype=np.int32),
        node_component=np.asarray(ncomp, dtype=np.int32),
        time_s=time_s,
    )


def save(snap: Snapshot, path: Path, **extra) -> Path:
    return write_snapshot(
        path,
        snap.points,
        snap.springs,
        snap.spring_component,
        snap.node_component,
        snap.triangles,
        snap.triangle_component,
        time_s=snap.time_s,
        **extra,
    )


# --------------------------------------------------------------------------------------
# Pixel classes (tolerant of anti-aliased edges blended with the white background)
# --------------------------------------------------------------------------------------


def _rgb(img: np.ndarray):
    a = img.astype(np.int32)
    return a[..., 0], a[..., 1], a[..., 2]


def blue_mask(img):  # cage/bottom net, paper colours
    r, g, b = _rgb(img)
    return (b - r > 70) & (b - g > 40)


def red_mask(img):  # egg net, paper colours
    r, g, b = _rgb(img)
    return (r - g > 70) & (r - b > 70) & (np.abs(g - b) < 40)


def orange_mask(img):  # cage net, overlay palette 1
    r, g, b = _rgb(img)
    return (r - b > 120) & (g - b > 50) & (r - g > 40)


def green_mask(img):  # current arrow
    r, g, b = _rgb(img)
    return (g - r > 60) & (g - b > 40)


def centroid(mask):
    ys, xs = np.nonzero(mask)
    assert len(xs), "no pixels in mask"
    return xs.mean(), ys.mean()


def load_png(path) -> np.ndarray:
    with Image.open(path) as im:
        assert im.size == (W, H)
        return np.asarray(im.convert("RGB"))


# --------------------------------------------------------------------------------------
# Snapshot IO
# --------------------------------------------------------------------------------------


def test_snapshot_roundtrip_exact(tmp_path):
    snap = synthetic_cage(drift=1.234567, time_s=12.345678901234567)
    rng = np.random.default_rng(3)
    snap.points = snap.points + rng.normal(scale=1e-3, size=snap.points.shape)
    n = snap.n_nodes
    tri = np.array([[0, 1, 7], [1, 2, 8]], dtype=np.int64)
    tri_comp = np.array([Component.CAGE_NET, Component.EGG_NET], dtype=np.int32)
    disp = rng.normal(size=(n, 3))
    tension = rng.random(n).astype(np.float32)
    path = write_snapshot(
        tmp_path / "snapshots" / "final.vtu",
        snap.points,
        snap.springs,
        snap.spring_component,
        snap.node_component,
        tri,
        tri_comp,
        time_s=snap.time_s,
        point_data={"displacement": disp, "tension": tension},
    )
    # written atomically: nothing but the file is left in the directory
    assert sorted(p.name for p in path.parent.iterdir()) == ["final.vtu"]

    back = read_snapshot(path)
    assert back.time_s == snap.time_s
    np.testing.assert_array_equal(back.points, snap.points)
    np.testing.assert_array_equal(back.springs, snap.springs)
    np.testing.assert_array_equal(back.spring_component, snap.spring_component)
    np.testing.assert_array_equal(back.node_component, snap.node_component)
    np.testing.assert_array_equal(back.triangles, tri)
    np.testing.assert_array_equal(back.triangle_component, tri_comp)
    assert set(back.point_data) == {"displacement", "tension"}
    np.testing.assert_array_equal(back.point_data["displacement"], disp)
    np.testing.assert_array_equal(back.point_data["tension"], tension)


def test_snapshot_without_triangles_and_listing(tmp_path):
    run = tmp_path / "run"
    snap = synthetic_cage()
    save(snap, run / "snapshots" / "initial.vtu")
    save(snap, step_snapshot_path(run, 20))
    save(snap, step_snapshot_path(run, 3, digits=6))
    save(snap, run / "snapshots" / "final.vtu")
    names = [p.name for p in list_snapshots(run)]
    assert names == ["initial.vtu", "step_000003.vtu", "step_00000020.vtu", "final.vtu"]
    back = read_snapshot(run / "snapshots" / "initial.vtu")
    assert back.triangles is None and back.triangle_component is None
    assert back.time_s == 0.0


def test_snapshot_rejects_bad_input(tmp_path):
    snap = synthetic_cage()
    with pytest.raises(ValueError, match="out of range"):
        write_snapshot(tmp_path / "x.vtu", snap.points, [[0, snap.n_nodes]], [0],
                       snap.node_component)
    with pytest.raises(ValueError, match="reserved"):
        write_snapshot(tmp_path / "x.vtu", snap.points, snap.springs, snap.spring_component,
                       snap.node_component, point_data={"component": snap.node_component})
    assert not list(tmp_path.iterdir())


# --------------------------------------------------------------------------------------
# Renders
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def render():
    from taichi_cage.output import render as module

    module.check_renderer()  # raises RendererUnavailable (with the apt-get line) if it cannot
    return module


def test_side_view_colours_and_layout(render, tmp_path):
    out = render.render_snapshots([synthetic_cage()], tmp_path / "side.png", "side",
                                  width=W, height=H)
    img = load_png(out)
    assert (img.sum(axis=2) < 700).mean() > 0.01, "image is blank"
    blue, red, green = blue_mask(img), red_mask(img), green_mask(img)
    assert blue.sum() > 200 and red.sum() > 20 and green.sum() > 50
    (bx, by), (rx, ry), (gx, _) = centroid(blue), centroid(red), centroid(green)
    # current +x: camera on the -y side, current to the right, arrow upstream on the left
    assert gx < 0.3 * W, "current arrow should sit on the left (upstream) side"
    assert bx > gx + 0.25 * W, "cage should sit right of (downstream of) the arrow"
    assert ry > by, "egg net hangs below the cage net (image y grows downwards)"
    assert abs(rx - bx) < 0.1 * W
    # black rim and ropes
    assert (img.sum(axis=2) < 150).sum() > 50


def test_iso_and_top_views(render, tmp_path):
    snap = synthetic_cage()
    for view in ("iso", "top"):
        img = render.render_image(snap, view, width=W, height=H)
        assert blue_mask(img).sum() > 100 or view == "top"
        assert red_mask(img).sum() > 20, view
        # the water plane tints the background faintly blue; it is not white any more
        corner = img[:10, -10:].reshape(-1, 3).astype(int)
        r, g, b = corner.mean(axis=0)
        assert 200 < r < 250 and b > r + 8, (view, corner.mean(axis=0))
    top = render.render_image(snap, "top", width=W, height=H)
    rx, ry = centroid(red_mask(top))
    assert abs(ry - H / 2) < 0.1 * H  # cage axis on the current's line through the centre
    gx, _ = centroid(green_mask(top))
    assert gx < rx


def test_overlay_has_both_palettes(render, tmp_path):
    first, second = synthetic_cage(), synthetic_cage(drift=3.0)
    out = render.render_snapshots([first, second], tmp_path / "overlay.png", "side",
                                  bounds=first, width=W, height=H)
    img = load_png(out)
    assert blue_mask(img).sum() > 100
    assert orange_mask(img).sum() > 100
    # the drifted net's orange lies further downstream (right) than the blue one
    assert centroid(orange_mask(img))[0] > centroid(blue_mask(img))[0]


def test_colors_override(render):
    img = render.render_image(synthetic_cage(), "side", width=W, height=H,
                              colors_override={Component.CAGE_NET: (0.95, 0.55, 0.05),
                                               "egg_net": (0.1, 0.3, 0.85)})
    assert orange_mask(img).sum() > 100
    assert red_mask(img).sum() == 0


def test_same_snapshot_renders_identically(render, tmp_path):
    snap = synthetic_cage(drift=2.0)
    a = render.render_snapshots(snap, tmp_path / "a.png", "iso", width=W, height=H)
    render.render_image(synthetic_cage(), "side", width=W, height=H)  # something in between
    b = render.render_snapshots(snap, tmp_path / "b.png", "iso", width=W, height=H)
    np.testing.assert_array_equal(load_png(a), load_png(b))
    assert a.read_bytes() == b.read_bytes()


def test_camera_fixed_by_bounds(render):
    """The camera depends on the bounds, not on the snapshot drawn."""
    initial, drifted = synthetic_cage(), synthetic_cage(drift=3.0)
    box = render.scene_bounds(initial)
    img_a = render.render_image(drifted, "side", bounds=box, width=W, height=H)
    img_b = render.render_image([drifted], "side", bounds=initial, width=W, height=H)
    np.testing.assert_array_equal(img_a, img_b)
    # the upper rim does not drift, so its dark pixels sit in the same rows as the initial's
    img_0 = render.render_image(initial, "side", bounds=box, width=W, height=H)
    rows = lambda im: np.nonzero((im.sum(axis=2) < 150).sum(axis=1) > 40)[0]  # noqa: E731
    assert rows(img_0)[0] == rows(img_a)[0]


def test_run_dir_renders_and_timelapse(render, tmp_path):
    runs = []
    for k, drift in enumerate((2.0, 4.0)):
        run = tmp_path / f"run{k}"
        save(synthetic_cage(time_s=0.0), run / "snapshots" / "initial.vtu")
        save(synthetic_cage(drift=drift / 2, time_s=5.0), step_snapshot_path(run, 50))
        save(synthetic_cage(drift=drift, time_s=10.0), run / "snapshots" / "final.vtu")
        (run / "summary.json").write_text(json.dumps({"current_velocity_m_s": [0.5, 0, 0]}))
        runs.append(run)

    paths = render.render_run(runs[0], views=("side", "top"), width=W, height=H)
    assert [p.name for p in paths] == ["final_side.png", "final_top.png"]
    assert all(p.parent == runs[0] / "renders" for p in paths)
    side = load_png(paths[0])
    assert blue_mask(side).sum() > 100 and red_mask(side).sum() > 20

    (cmp_path,) = render.render_run(runs[0], views=("side",), which="compare", width=W,
                                    height=H)
    cmp_img = load_png(cmp_path)
    assert blue_mask(cmp_img).sum() > 100 and orange_mask(cmp_img).sum() > 100

    ov = render.render_overlay(runs, tmp_path / "overlay.png", "side", width=W, height=H)
    ov_img = load_png(ov)
    assert blue_mask(ov_img).sum() > 100 and orange_mask(ov_img).sum() > 100

    gif = render.render_timelapse(runs[1], tmp_path / "t.gif", "side", width=W, height=H,
                                  supersample=1)
    with Image.open(gif) as im:
        assert im.n_frames == 3
        assert im.size == (W, H)


def test_zero_current_has_no_arrow(render):
    img = render.render_image(synthetic_cage(), "side", current_dir=(0, 0, 0), width=W,
                              height=H)
    assert green_mask(img).sum() == 0
    assert blue_mask(img).sum() > 100


# --------------------------------------------------------------------------------------
# Set-up
# --------------------------------------------------------------------------------------


def test_unavailable_renderer_raises_with_packages():
    """Without a Vulkan driver the renderer raises (Open3D itself would abort the process)."""
    code = (
        "from taichi_cage.output.render import RendererUnavailable, check_renderer\n"
        "try:\n"
        "    check_renderer()\n"
        "except RendererUnavailable as exc:\n"
        "    print('UNAVAILABLE', exc)\n"
        "else:\n"
        "    print('STARTED')\n"
    )
    env = dict(os.environ, VK_ICD_FILENAMES="/nonexistent/icd.json",
               VK_DRIVER_FILES="/nonexistent/icd.json")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = proc.stdout.strip().splitlines()[-1]
    assert line.startswith("UNAVAILABLE"), proc.stdout
    assert "mesa-vulkan-drivers" in line and "libvulkan1" in line and "apt-get" in line


def test_open3d_import_failure_raises_with_packages():
    """The ImportError of a missing system library becomes a one-line RendererUnavailable."""
    code = (
        "import importlib.abc, sys\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'open3d':\n"
        "            raise ImportError('libusb-1.0.so.0: cannot open shared object file: '\n"
        "                              'No such file or directory')\n"
        "sys.meta_path.insert(0, Block())\n"
        "from taichi_cage.output.render import RendererUnavailable, check_renderer\n"
        "try:\n"
        "    check_renderer()\n"
        "except RendererUnavailable as exc:\n"
        "    print('UNAVAILABLE', exc)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("UNAVAILABLE"), proc.stdout
    assert "libusb-1.0.so.0" in lines[0] and "libusb-1.0-0" in lines[0]
    assert "apt-get install" in lines[0]


def test_bootstrap_installs_render_packages():
    from taichi_cage.output.render import DEBIAN_PACKAGES

    text = (ROOT / "scripts" / "bootstrap.sh").read_text()
    for pkg in DEBIAN_PACKAGES:
        assert f"    {pkg} " in text or f"    {pkg}\n" in text, pkg


def test_sweep_grid_rows_and_columns_share_one_camera(render, tmp_path):
    """002 Fig. 8 layout: rows by speed, columns by sinker; every cell framed by the same
    camera, so the faster row's cage sits further downstream in its cell; a run that did not
    converge leaves its cell blank."""
    sweep = tmp_path / "sweep"
    drift = {"0.2": 1.0, "0.6": 6.0}
    for speed, d in drift.items():
        for sinker in ("0", "78.5"):
            run = sweep / "egg_net" / f"speed_m_s={speed},sinker_weight_N={sinker}"
            save(synthetic_cage(), run / "snapshots" / "initial.vtu")
            save(synthetic_cage(drift=d), run / "snapshots" / "final.vtu")
            converged = (speed, sinker) != ("0.6", "78.5")  # this one did not converge
            (run / "summary.json").write_text(json.dumps({"current_velocity_m_s": [0.5, 0, 0],
                                                          "converged": converged}))
    cw, ch = 240, 160
    out = render.render_sweep_grid(sweep, tmp_path / "grid.png", cell_width=cw, cell_height=ch,
                                   supersample=1)
    with Image.open(out) as im:
        img = np.asarray(im.convert("RGB"))
    left, top = img.shape[1] - 2 * cw, img.shape[0] - 2 * ch
    assert left > 0 and top > 0  # room for the labels

    def cell(i, j):
        return img[top + i * ch: top + (i + 1) * ch, left + j * cw: left + (j + 1) * cw]

    assert np.array_equal(cell(0, 0), cell(0, 1))  # same shape, same camera
    assert blue_mask(cell(1, 1)).sum() == 0  # the unconverged run
    x_slow = centroid(blue_mask(cell(0, 0)))[0]
    x_fast = centroid(blue_mask(cell(1, 0)))[0]
    assert x_fast > x_slow + 5  # pixels downstream (+x to the right in the side view)


# --------------------------------------------------------------------------------------
# Renders for a report: framing, title/scale/legend, rims as tubes, waves, seabed, --out
# --------------------------------------------------------------------------------------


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
        r, g, b = _rgb(img)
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
        r, g, b = _rgb(im)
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
    r, g, b = _rgb(img)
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
