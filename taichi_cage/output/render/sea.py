"""The sea around a render's structure: the still-water plane or line, the wave surface at
a snapshot's time and the seabed (a line in the side view, a grid of lines elsewhere)."""

from __future__ import annotations

import numpy as np

from .camera import Frame
from .geometry import line_set, mesh

RGB = tuple[float, float, float]

def water_plane(frame: Frame):
    c = 0.5 * (frame.lo + frame.hi)
    r = 8.0 * frame.size
    verts = np.array([[c[0] - r, c[1] - r, 0], [c[0] + r, c[1] - r, 0],
                      [c[0] + r, c[1] + r, 0], [c[0] - r, c[1] + r, 0]], dtype=np.float64)
    # counter-clockwise seen from above: faces +z (the views with a plane look from above)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    return mesh(verts, tris)


def waterline(frame: Frame):
    """Line along z = 0 across the whole frame, behind the structure (side view)."""
    c = frame.centre.copy()
    c[2] = 0.0
    back = c + frame.forward * (0.6 * frame.size)
    r = frame.right * (frame.half_w * 1.5)
    return line_set(np.array([back - r, back + r]), np.array([[0, 1]]))


SEABED_COLOR: RGB = (0.55, 0.40, 0.20)
SURFACE_RGBA = (0.30, 0.55, 0.95, 0.30)


def seabed(frame: Frame, z: float):
    """The seabed at height ``z``: a line across the frame (side view), else a grid of lines
    over the frame's box, a round number of metres apart (about ten across), so that the
    depth reads in the iso view and the anchors stand on it."""
    if frame.view == "side":
        c = frame.centre.copy()
        c[2] = z
        back = c + frame.forward * (0.6 * frame.size)
        r = frame.right * (frame.half_w * 1.5)
        return line_set(np.array([back - r, back + r]), np.array([[0, 1]]))
    from .annotate import nice_length

    ext = frame.hi[:2] - frame.lo[:2]
    step = nice_length(max(float(ext.max()), 1e-3) / 10.0)
    lo = np.floor((frame.lo[:2] - 0.1 * ext) / step) * step
    hi = np.ceil((frame.hi[:2] + 0.1 * ext) / step) * step
    xs = np.arange(lo[0], hi[0] + 0.5 * step, step)
    ys = np.arange(lo[1], hi[1] + 0.5 * step, step)
    pts = [[x, y, z] for x in xs for y in (ys[0], ys[-1])]
    pts += [[x, y, z] for y in ys for x in (xs[0], xs[-1])]
    n = len(pts) // 2
    return line_set(np.array(pts), np.arange(2 * n).reshape(n, 2))


def wave_surface(frame: Frame, eta, n: int = 240):
    """The water surface z = η(x, y): a polyline across the frame through its centre (side
    view) or a grid of ``n``/4 × ``n``/4 cells over the frame (iso, top)."""
    c = 0.5 * (frame.lo + frame.hi)
    if frame.view == "side":
        back = frame.centre + frame.forward * (0.6 * frame.size)
        s = np.linspace(-1.5 * frame.half_w, 1.5 * frame.half_w, n)
        pts = back[None, :] + s[:, None] * frame.right[None, :]
        pts[:, 2] = eta(pts[:, 0], pts[:, 1])
        return line_set(pts, np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)), True
    m = n // 4
    r = 3.0 * frame.size  # past the image's corners in the iso view
    xs = np.linspace(c[0] - r, c[0] + r, m + 1)
    ys = np.linspace(c[1] - r, c[1] + r, m + 1)
    gx, gy = np.meshgrid(xs, ys)
    verts = np.stack([gx, gy, eta(gx, gy)], axis=-1).reshape(-1, 3)
    k = np.arange(m * (m + 1)).reshape(m, m + 1)[:, :-1].ravel()
    tris = np.concatenate([np.stack([k, k + 1, k + m + 2], 1), np.stack([k, k + m + 2, k + m + 1],
                                                                          1)])
    return mesh(verts, tris), False
