"""The fixed orthographic camera of a render and the frame it fits.

Views (for a current along +x; other currents rotate the views about z)
    ``side``: camera on the -y side looking along +y, z up, current to the right;
    ``iso``: isometric view from upstream, the -y side and above;
    ``top``: looking down, current to the right.
    All views are orthographic, so lengths on one image compare directly.

Fixed camera
    The camera depends only on the view, the current direction, the image size and the
    bounding box passed as ``bounds`` (by default the first snapshot drawn; the run renders use
    the run's initial snapshot), never on the snapshot being drawn. Frames of different time
    steps, and of runs of the same scene, therefore line up pixel for pixel. The frame holds
    the box, the current arrow and the box shifted downstream by half its horizontal size
    (room for a net trailing in a strong current), plus a margin. Default bounds
    leave out mooring nodes when there are others, so long mooring lines do not shrink the
    cage to a few pixels (they are still drawn, and clipped by the frame).

Line widths
    Open3D 0.20's line shader scales the material's width with the orthographic frustum
    height, so widths in pixels are converted by :meth:`Frame.line_width`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from taichi_cage.components import Component
from taichi_cage.output.snapshots import Snapshot

from .backend import import_open3d

VIEWS = ("side", "iso", "top")


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _current_axes(current_dir) -> tuple[np.ndarray, bool]:
    """Horizontal unit vector of the current (+x when it has none) and whether it is nonzero."""
    c = np.zeros(3) if current_dir is None else np.asarray(current_dir, dtype=np.float64)
    d = np.array([c[0], c[1], 0.0])
    if np.linalg.norm(d) < 1e-12:
        return np.array([1.0, 0.0, 0.0]), bool(np.linalg.norm(c) > 1e-12)
    return unit(d), True


def _view_basis(view: str, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forward, up) for a view, with d the horizontal current direction."""
    z = np.array([0.0, 0.0, 1.0])
    s = np.cross(z, d)  # across the current; +y for a +x current
    if view == "side":
        return s, z
    if view == "top":
        return -z, s
    if view == "iso":
        eye = unit(-d - s + z)  # upstream, -y side, above (classic isometric elevation)
        return -eye, z
    raise ValueError(f"unknown view {view!r}; expected one of {VIEWS}")


def as_bounds(bounds) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(bounds, Snapshot):
        return default_bounds([bounds])
    arr = np.asarray(bounds, dtype=np.float64)
    if arr.shape != (2, 3):
        raise ValueError(f"bounds must be (lo, hi) with 3 coordinates each, got shape {arr.shape}")
    lo, hi = np.minimum(arr[0], arr[1]), np.maximum(arr[0], arr[1])
    return lo, hi


def default_bounds(snapshots: Sequence[Snapshot]) -> tuple[np.ndarray, np.ndarray]:
    snap = snapshots[0]
    pts = snap.points
    keep = snap.node_component != int(Component.MOORING)
    if keep.any():
        pts = pts[keep]
    if len(pts) == 0:
        raise ValueError("cannot frame an empty snapshot; pass bounds")
    return pts.min(axis=0), pts.max(axis=0)


def scene_bounds(snapshot: Snapshot, include_mooring: bool = False) -> np.ndarray:
    """Bounding box (2, 3) used to frame a scene; pass it as ``bounds`` to line frames up."""
    if include_mooring:
        lo, hi = snapshot.bounds()
    else:
        lo, hi = default_bounds([snapshot])
    return np.stack([lo, hi])


class Frame:
    """Fixed camera and decorations derived from the bounds, view, current and image size."""

    def __init__(self, lo, hi, view, current_dir, width, height, *, trail: bool = True):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.width, self.height = int(width), int(height)
        self.d, self.has_current = _current_axes(current_dir)
        self.forward, up = _view_basis(view, self.d)
        self.view = view
        ext = self.hi - self.lo
        self.size = float(max(np.linalg.norm(ext), 1e-6))
        horiz = float(max(ext[0], ext[1], 1e-6))

        # Current arrow, upstream of the box, in the water near the surface.
        centre = 0.5 * (self.lo + self.hi)
        half_along = 0.5 * (abs(self.d[0]) * ext[0] + abs(self.d[1]) * ext[1])
        # a shorter arrow, closer, in a box as wide as the moorings (hundreds of metres)
        self.arrow_len = (0.3 if trail else 0.1) * horiz
        z_arrow = self.hi[2] - 0.25 * ext[2] if ext[2] > 0 else centre[2]
        if not trail:
            z_arrow = min(self.hi[2], 0.0) - 0.05 * ext[2]
        self.arrow_tail = centre - self.d * (half_along + (0.2 if trail else 0.04) * horiz
                                             + self.arrow_len)
        self.arrow_tail[2] = z_arrow

        # Extent to fit: the box, the box moved downstream by half its horizontal size (a net
        # in a strong current trails that far behind its collar), and the arrow; padded.
        corners = [
            np.array([x, y, z])
            for x in (self.lo[0], self.hi[0])
            for y in (self.lo[1], self.hi[1])
            for z in (self.lo[2], self.hi[2])
        ]
        # (``trail`` False: a box that already holds the lines' anchors needs no such room)
        pts = corners + ([c + self.d * (0.5 * horiz) for c in corners] if trail else [])
        if self.has_current:
            r_arrow = 0.05 * self.arrow_len
            for end in (self.arrow_tail, self.arrow_tail + self.d * self.arrow_len):
                pts += [end + np.array([0.0, 0.0, r_arrow]), end - np.array([0.0, 0.0, r_arrow])]
        pts = np.array(pts)

        self.right = unit(np.cross(self.forward, up))
        self.up = np.cross(self.right, self.forward)
        rel = pts - centre
        xs, ys = rel @ self.right, rel @ self.up
        cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
        self.centre = centre + cx * self.right + cy * self.up
        pad = 0.08 * self.size  # room for the deformed shape
        half_w = 0.5 * (xs.max() - xs.min()) + pad
        half_h = 0.5 * (ys.max() - ys.min()) + pad
        aspect = width / height
        if half_w / half_h < aspect:
            half_w = half_h * aspect
        else:
            half_h = half_w / aspect
        self.half_w, self.half_h = half_w, half_h
        self.distance = 20.0 * self.size
        self.near = self.distance - 12.0 * self.size
        self.far = self.distance + 12.0 * self.size
        self.eye = self.centre - self.forward * self.distance
        # metres per output pixel, for sizes of decorations
        self.m_per_px = 2.0 * half_w / width

    def project(self, points) -> np.ndarray:
        """Pixel coordinates (n, 2), x right and y down from the top-left corner, of world
        points (n, 3) in an image of this frame's size."""
        rel = np.atleast_2d(np.asarray(points, float)) - self.centre
        px = 0.5 * self.width + (rel @ self.right) / self.m_per_px
        py = 0.5 * self.height - (rel @ self.up) / self.m_per_px
        return np.stack([px, py], axis=1)

    def line_width(self, px: float) -> float:
        """Material line width that draws ``px`` pixels wide with this camera.

        Open3D's line shader (0.20) scales ``line_width`` by the inverse of the orthographic
        frustum height in world units (pixels = line_width / (top - bottom)); multiplying by
        that height gives widths in pixels whatever the size of the scene.
        """
        return float(px) * 2.0 * self.half_h

    def apply(self, renderer):
        cam = renderer.scene.camera
        proj = import_open3d().visualization.rendering.Camera.Projection.Ortho
        cam.set_projection(
            proj, -self.half_w, self.half_w, -self.half_h, self.half_h, self.near, self.far
        )
        cam.look_at(
            self.centre.astype(np.float32),
            self.eye.astype(np.float32),
            self.up.astype(np.float32),
        )

