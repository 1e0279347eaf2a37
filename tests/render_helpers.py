"""Synthetic snapshots and pixel classes for the snapshot and render tests (no physics): a
cylinder of net lines with its rim, sinkers and an egg-net ring, written as a snapshot, and
the colour masks the renders are read with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from taichi_cage.components import Component
from taichi_cage.output.snapshots import Snapshot, write_snapshot

W, H = 320, 240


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


def rgb_channels(img: np.ndarray):
    a = img.astype(np.int32)
    return a[..., 0], a[..., 1], a[..., 2]


def blue_mask(img):  # cage/bottom net, paper colours
    r, g, b = rgb_channels(img)
    return (b - r > 70) & (b - g > 40)


def red_mask(img):  # egg net, paper colours
    r, g, b = rgb_channels(img)
    return (r - g > 70) & (r - b > 70) & (np.abs(g - b) < 40)


def orange_mask(img):  # cage net, overlay palette 1
    r, g, b = rgb_channels(img)
    return (r - b > 120) & (g - b > 50) & (r - g > 40)


def green_mask(img):  # current arrow
    r, g, b = rgb_channels(img)
    return (g - r > 60) & (g - b > 40)


def centroid(mask):
    ys, xs = np.nonzero(mask)
    assert len(xs), "no pixels in mask"
    return xs.mean(), ys.mean()


def load_png(path) -> np.ndarray:
    with Image.open(path) as im:
        assert im.size == (W, H)
        return np.asarray(im.convert("RGB"))
