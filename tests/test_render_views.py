"""Off-screen renders of synthetic snapshots (no physics): the side, iso and top views'
colours and layout, the overlay's two palettes, colour overrides, identical renders of the
same snapshot, a camera fixed by the bounds, a run folder's renders and time-lapse, the
sweep grid's shared camera; and the renderer's set-up (a one-line error naming the packages
when it cannot start, and the bootstrap installing them).

The render tests need the Open3D off-screen renderer (CPU rendering through Mesa). When it
cannot start they fail with the RendererUnavailable message, which names the Debian packages
to install (scripts/bootstrap.sh installs them); they are not skipped (the ``render``
fixture is in conftest.py).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image
from render_helpers import (
    H,
    W,
    blue_mask,
    centroid,
    green_mask,
    load_png,
    orange_mask,
    red_mask,
    save,
    synthetic_cage,
)

from taichi_cage.components import Component
from taichi_cage.output.snapshots import step_snapshot_path

ROOT = Path(__file__).resolve().parents[1]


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
