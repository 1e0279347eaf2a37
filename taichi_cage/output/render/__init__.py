"""Off-screen renders of snapshots with Open3D (``OffscreenRenderer``), no display, no GPU.

The parts, one home each:
    :mod:`.backend`: renderer bring-up (the headless environment, the Vulkan probe, the
    Open3D import, the cached renderer, :class:`RendererUnavailable`);
    :mod:`.camera`: the views and the fixed camera (framing, line-width conversion);
    :mod:`.draw`: colours, Open3D geometry, images and PNG files of snapshots;
    :mod:`.runs`: run folders (a run's renders, overlays of runs, time-lapse GIFs, sweep grids).

The names below are the public interface: ``from taichi_cage.output.render import X``.
"""

from __future__ import annotations

from .backend import DEBIAN_PACKAGES, RendererUnavailable, check_renderer
from .camera import VIEWS, scene_bounds
from .draw import PALETTES, render_image, render_snapshots
from .runs import render_overlay, render_run, render_sweep_grid, render_timelapse

__all__ = [
    "DEBIAN_PACKAGES",
    "PALETTES",
    "VIEWS",
    "RendererUnavailable",
    "check_renderer",
    "render_image",
    "render_overlay",
    "render_run",
    "render_snapshots",
    "render_sweep_grid",
    "render_timelapse",
    "scene_bounds",
]
