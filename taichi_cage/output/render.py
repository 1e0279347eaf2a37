"""Off-screen renders of snapshots with Open3D (``OffscreenRenderer``), no display, no GPU.

What is drawn
    * springs as lines, coloured by component after the usual figures of cage papers:
      cage net and bottom net blue, egg collection net red, rims and ropes black (drawn
      thicker), mooring lines dark grey; sinker nodes as small dark spheres;
    * the still-water surface z = 0 as a faint translucent plane (in the ``side`` view, where
      the plane is seen edge-on, as a light-blue waterline instead);
    * the current direction as a green arrow on the upstream side, pointing along the current
      (omitted for a zero current). Triangle cells of a snapshot are not drawn.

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

Overlays
    When several snapshots are drawn on one image, snapshot k uses palette k (cycled):
    0 = the paper colours above; 1 = nets orange, egg net magenta, rims/ropes/sinkers mid
    grey, mooring light grey; 2 = nets purple, egg net brown, rims/ropes/sinkers dark grey.
    So with two runs the first is blue/red/black and the second orange/magenta/grey.

Determinism
    Post-processing (tone mapping, temporal anti-aliasing) is switched off, so rendering the
    same snapshot twice gives identical pixels; edges are anti-aliased by supersampling
    (render at ``supersample`` times the size, then a box filter down).

Headless set-up
    Open3D >= 0.20 renders through Filament's Vulkan backend when it finds a software
    Vulkan device: Mesa's lavapipe (``mesa-vulkan-drivers``) on llvmpipe. This module sets
    ``EGL_PLATFORM=surfaceless`` (Mesa's display-less EGL platform, used by Open3D's EGL
    path) before importing Open3D, when neither that variable nor a display
    (``DISPLAY``/``WAYLAND_DISPLAY``) is set. No other variable is needed; to force the CPU
    driver on a machine with a GPU set ``VK_ICD_FILENAMES`` to Mesa's ``lvp_icd.*.json``.
    Before Open3D is asked for a renderer, the Vulkan loader is probed through ctypes: without
    a Vulkan device Open3D 0.20 aborts the process, whereas this module raises
    :class:`RendererUnavailable` naming the Debian packages to install.

Open3D 0.20 on lavapipe: what this module works around
    * geometry is passed as tensor geometry (``open3d.t.geometry``); legacy meshes made some
      frames spin for seconds to minutes in a shader;
    * the line shader's width scales with the orthographic frustum height, so widths are
      converted (:meth:`_Frame.line_width`);
    * the unlit material's unlit colour is halved on tensor meshes without vertex colours,
      so meshes get white vertex colours; with post-processing off, material colours are
      linearised but not re-encoded, so they are sRGB-encoded first (:func:`_srgb_encode`);
    * Open3D's unlit transparent material crashes on Vulkan; the water plane uses the lit
      transparent one under a fixed, uniform ambient light.
    Colours and widths were checked on Open3D 0.20.0 with Mesa 22.3 (Debian 12).
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import logging
import os
import re
import sys
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from taichi_cage.components import Component
from taichi_cage.output.files import write_with
from taichi_cage.output.snapshots import (
    SNAPSHOT_DIR,
    Snapshot,
    list_snapshots,
    read_snapshot,
)

if not os.environ.get("EGL_PLATFORM") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ["EGL_PLATFORM"] = "surfaceless"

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
    "render_timelapse",
    "scene_bounds",
]

log = logging.getLogger(__name__)

#: Debian packages the off-screen renderer needs (kept in step with scripts/bootstrap.sh).
DEBIAN_PACKAGES = (
    "libvulkan1",
    "mesa-vulkan-drivers",
    "libegl1",
    "libegl-mesa0",
    "libgl1",
    "libgl1-mesa-dri",
    "libgbm1",
    "libusb-1.0-0",
    "libgomp1",
    "libx11-6",
)

VIEWS = ("side", "iso", "top")

RGB = tuple[float, float, float]

_BLACK: RGB = (0.0, 0.0, 0.0)
#: Palette per overlay layer: component -> sRGB colour in [0, 1]. SINKER colours the spheres.
PALETTES: tuple[dict[Component, RGB], ...] = (
    {
        Component.CAGE_NET: (0.10, 0.30, 0.85),
        Component.BOTTOM_NET: (0.10, 0.30, 0.85),
        Component.EGG_NET: (0.85, 0.10, 0.10),
        Component.ROPE: _BLACK,
        Component.LOWER_RIM: _BLACK,
        Component.UPPER_RIM: _BLACK,
        Component.SINKER: (0.15, 0.15, 0.15),
        Component.MOORING: (0.35, 0.35, 0.35),
    },
    {
        Component.CAGE_NET: (0.95, 0.55, 0.05),
        Component.BOTTOM_NET: (0.95, 0.55, 0.05),
        Component.EGG_NET: (0.85, 0.20, 0.75),
        Component.ROPE: (0.50, 0.50, 0.50),
        Component.LOWER_RIM: (0.50, 0.50, 0.50),
        Component.UPPER_RIM: (0.50, 0.50, 0.50),
        Component.SINKER: (0.50, 0.50, 0.50),
        Component.MOORING: (0.70, 0.70, 0.70),
    },
    {
        Component.CAGE_NET: (0.55, 0.25, 0.70),
        Component.BOTTOM_NET: (0.55, 0.25, 0.70),
        Component.EGG_NET: (0.60, 0.40, 0.10),
        Component.ROPE: (0.30, 0.30, 0.30),
        Component.LOWER_RIM: (0.30, 0.30, 0.30),
        Component.UPPER_RIM: (0.30, 0.30, 0.30),
        Component.SINKER: (0.30, 0.30, 0.30),
        Component.MOORING: (0.55, 0.55, 0.55),
    },
)
#: Line width relative to the net lines.
_WIDTH_FACTOR = {
    Component.ROPE: 2.0,
    Component.LOWER_RIM: 2.5,
    Component.UPPER_RIM: 2.5,
    Component.MOORING: 1.5,
}
_ARROW_COLOR: RGB = (0.10, 0.60, 0.20)
_WATERLINE_COLOR: RGB = (0.45, 0.65, 0.90)
_BACKGROUND: RGB = (1.0, 1.0, 1.0)
# Translucent water plane: lit, transparent material (Open3D's unlit transparent material
# crashes on the Vulkan backend). Intensity tuned so that white seen through it becomes
# about (228, 238, 248): a faint blue.
_WATER_RGBA = (0.40, 0.70, 1.00, 0.15)
_WATER_LIGHT_INTENSITY = 200_000.0

_SONAME_PACKAGE = {
    "libusb-1.0.so.0": "libusb-1.0-0",
    "libEGL.so.1": "libegl1",
    "libGL.so.1": "libgl1",
    "libGLX.so.0": "libglx0",
    "libGLdispatch.so.0": "libglvnd0",
    "libX11.so.6": "libx11-6",
    "libgomp.so.1": "libgomp1",
    "libvulkan.so.1": "libvulkan1",
    "libudev.so.1": "libudev1",
}


class RendererUnavailable(RuntimeError):
    """The Open3D off-screen renderer cannot start on this machine (message says why)."""


def _install_hint() -> str:
    return (
        "install the Debian packages with `apt-get install -y --no-install-recommends "
        + " ".join(DEBIAN_PACKAGES)
        + "` (or run scripts/bootstrap.sh)"
    )


def _unavailable(reason: str) -> RendererUnavailable:
    reason = " ".join(str(reason).split())  # one line
    return RendererUnavailable(
        f"Open3D off-screen renderer unavailable ({reason}); {_install_hint()}"
    )


# --------------------------------------------------------------------------------------
# Start-up checks and the cached renderer
# --------------------------------------------------------------------------------------

_o3d = None
_renderer = None
_renderer_size: tuple[int, int] | None = None
_vulkan_checked = False


def _open3d_version() -> tuple[int, ...]:
    from importlib import metadata

    try:
        text = metadata.version("open3d")
    except metadata.PackageNotFoundError:
        text = "0"
    return tuple(int(x) for x in re.findall(r"\d+", text)[:2])


class _VkInstanceCreateInfo(ctypes.Structure):
    _fields_ = [
        ("sType", ctypes.c_int),
        ("pNext", ctypes.c_void_p),
        ("flags", ctypes.c_uint32),
        ("pApplicationInfo", ctypes.c_void_p),
        ("enabledLayerCount", ctypes.c_uint32),
        ("ppEnabledLayerNames", ctypes.c_void_p),
        ("enabledExtensionCount", ctypes.c_uint32),
        ("ppEnabledExtensionNames", ctypes.c_void_p),
    ]


def _probe_vulkan() -> str | None:
    """None when the Vulkan loader finds at least one device, else the reason."""
    try:
        vk = ctypes.CDLL("libvulkan.so.1")
    except OSError as exc:
        return f"libvulkan.so.1 not loadable: {exc}"
    vk.vkCreateInstance.restype = ctypes.c_int
    vk.vkCreateInstance.argtypes = [
        ctypes.POINTER(_VkInstanceCreateInfo),
        ctypes.c_void_p,
        ctypes.POINTER(ctypes.c_void_p),
    ]
    vk.vkEnumeratePhysicalDevices.restype = ctypes.c_int
    vk.vkEnumeratePhysicalDevices.argtypes = [
        ctypes.c_void_p,
        ctypes.POINTER(ctypes.c_uint32),
        ctypes.c_void_p,
    ]
    vk.vkDestroyInstance.restype = None
    vk.vkDestroyInstance.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    info = _VkInstanceCreateInfo(sType=1)  # VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO
    instance = ctypes.c_void_p()
    res = vk.vkCreateInstance(ctypes.byref(info), None, ctypes.byref(instance))
    if res != 0:
        return f"vkCreateInstance failed with VkResult {res}: no Vulkan driver (lavapipe) found"
    try:
        count = ctypes.c_uint32(0)
        res = vk.vkEnumeratePhysicalDevices(instance, ctypes.byref(count), None)
        if res != 0 or count.value == 0:
            return "no Vulkan device found (lavapipe missing)"
    finally:
        vk.vkDestroyInstance(instance, None)
    return None


@contextlib.contextmanager
def _captured_fds():
    """Send C-level stdout/stderr to a temporary file (Filament prints start-up chatter)."""
    with tempfile.TemporaryFile(mode="w+b") as sink:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        saved = []
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                except OSError:
                    continue
                os.dup2(sink.fileno(), fd)
            holder: dict[str, str] = {}
            try:
                yield holder
            finally:
                for fd, copy in saved:
                    os.dup2(copy, fd)
                    os.close(copy)
                saved.clear()
                sink.seek(0)
                holder["text"] = sink.read().decode("utf-8", "replace")
        finally:
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)


def _import_open3d():
    global _o3d
    if _o3d is not None:
        return _o3d
    try:
        import open3d as o3d  # deferred: slow import, environment must be set first
        from open3d.visualization import rendering  # noqa: F401
    except (ImportError, OSError) as exc:
        text = str(exc)
        m = re.search(r"(lib[\w.+-]+\.so(?:\.\d+)*)", text)
        pkg = _SONAME_PACKAGE.get(m.group(1)) if m else None
        hint = f"; Debian package {pkg}" if pkg else ""
        raise _unavailable(f"import open3d failed: {text}{hint}") from exc
    except Exception as exc:  # pragma: no cover - defensive
        raise _unavailable(f"import open3d failed: {exc}") from exc
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    _o3d = o3d
    return o3d


def check_renderer() -> None:
    """Raise :class:`RendererUnavailable` unless an off-screen renderer can be created."""
    if _renderer is None:
        _get_renderer(64, 48)


def _get_renderer(width: int, height: int):
    """The process-wide OffscreenRenderer for this size (re-created when the size changes)."""
    global _renderer, _renderer_size, _vulkan_checked
    if _renderer is not None and _renderer_size == (width, height):
        return _renderer
    if not _vulkan_checked and _open3d_version() >= (0, 20):
        reason = _probe_vulkan()
        if reason is not None:
            raise _unavailable(reason)
        _vulkan_checked = True
    o3d = _import_open3d()
    if _renderer is not None:
        _renderer = None
        _renderer_size = None
    with _captured_fds() as out:
        try:
            renderer = o3d.visualization.rendering.OffscreenRenderer(width, height)
        except Exception as exc:
            err: Exception | None = exc
        else:
            err = None
    log.debug("Open3D renderer start-up output:\n%s", out.get("text", ""))
    if err is not None:
        raise _unavailable(f"OffscreenRenderer failed: {err}") from err
    _renderer, _renderer_size = renderer, (width, height)
    return renderer


# --------------------------------------------------------------------------------------
# Camera
# --------------------------------------------------------------------------------------


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _current_axes(current_dir) -> tuple[np.ndarray, bool]:
    """Horizontal unit vector of the current (+x when it has none) and whether it is nonzero."""
    c = np.zeros(3) if current_dir is None else np.asarray(current_dir, dtype=np.float64)
    d = np.array([c[0], c[1], 0.0])
    if np.linalg.norm(d) < 1e-12:
        return np.array([1.0, 0.0, 0.0]), bool(np.linalg.norm(c) > 1e-12)
    return _unit(d), True


def _view_basis(view: str, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forward, up) for a view, with d the horizontal current direction."""
    z = np.array([0.0, 0.0, 1.0])
    s = np.cross(z, d)  # across the current; +y for a +x current
    if view == "side":
        return s, z
    if view == "top":
        return -z, s
    if view == "iso":
        eye = _unit(-d - s + z)  # upstream, -y side, above (classic isometric elevation)
        return -eye, z
    raise ValueError(f"unknown view {view!r}; expected one of {VIEWS}")


def _as_bounds(bounds) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(bounds, Snapshot):
        return _default_bounds([bounds])
    arr = np.asarray(bounds, dtype=np.float64)
    if arr.shape != (2, 3):
        raise ValueError(f"bounds must be (lo, hi) with 3 coordinates each, got shape {arr.shape}")
    lo, hi = np.minimum(arr[0], arr[1]), np.maximum(arr[0], arr[1])
    return lo, hi


def _default_bounds(snapshots: Sequence[Snapshot]) -> tuple[np.ndarray, np.ndarray]:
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
        lo, hi = _default_bounds([snapshot])
    return np.stack([lo, hi])


class _Frame:
    """Fixed camera and decorations derived from the bounds, view, current and image size."""

    def __init__(self, lo, hi, view, current_dir, width, height):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.d, self.has_current = _current_axes(current_dir)
        self.forward, up = _view_basis(view, self.d)
        self.view = view
        ext = self.hi - self.lo
        self.size = float(max(np.linalg.norm(ext), 1e-6))
        horiz = float(max(ext[0], ext[1], 1e-6))

        # Current arrow, upstream of the box, in the water near the surface.
        centre = 0.5 * (self.lo + self.hi)
        half_along = 0.5 * (abs(self.d[0]) * ext[0] + abs(self.d[1]) * ext[1])
        self.arrow_len = 0.3 * horiz
        z_arrow = self.hi[2] - 0.25 * ext[2] if ext[2] > 0 else centre[2]
        self.arrow_tail = centre - self.d * (half_along + 0.2 * horiz + self.arrow_len)
        self.arrow_tail[2] = z_arrow

        # Extent to fit: the box, the box moved downstream by half its horizontal size (a net
        # in a strong current trails that far behind its collar), and the arrow; padded.
        corners = [
            np.array([x, y, z])
            for x in (self.lo[0], self.hi[0])
            for y in (self.lo[1], self.hi[1])
            for z in (self.lo[2], self.hi[2])
        ]
        pts = corners + [c + self.d * (0.5 * horiz) for c in corners]
        if self.has_current:
            r_arrow = 0.05 * self.arrow_len
            for end in (self.arrow_tail, self.arrow_tail + self.d * self.arrow_len):
                pts += [end + np.array([0.0, 0.0, r_arrow]), end - np.array([0.0, 0.0, r_arrow])]
        pts = np.array(pts)

        self.right = _unit(np.cross(self.forward, up))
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

    def line_width(self, px: float) -> float:
        """Material line width that draws ``px`` pixels wide with this camera.

        Open3D's line shader (0.20) scales ``line_width`` by the inverse of the orthographic
        frustum height in world units (pixels = line_width / (top - bottom)); multiplying by
        that height gives widths in pixels whatever the size of the scene.
        """
        return float(px) * 2.0 * self.half_h

    def apply(self, renderer):
        cam = renderer.scene.camera
        proj = _o3d.visualization.rendering.Camera.Projection.Ortho
        cam.set_projection(
            proj, -self.half_w, self.half_w, -self.half_h, self.half_h, self.near, self.far
        )
        cam.look_at(
            self.centre.astype(np.float32),
            self.eye.astype(np.float32),
            self.up.astype(np.float32),
        )


# --------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------


def _srgb_encode(c: Iterable[float]) -> list[float]:
    """Material colour that comes out as sRGB ``c`` with post-processing off.

    Open3D treats material colours as sRGB and converts them to linear; without the
    post-processing pass the linear value is written to the image as is. Encoding first
    cancels that, so palette values are the pixel values.
    """
    out = []
    for x in c:
        x = min(max(float(x), 0.0), 1.0)
        out.append(12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055)
    return out


def _material(shader: str, rgb: RGB, alpha: float = 1.0, line_width: float | None = None):
    rendering = _o3d.visualization.rendering
    m = rendering.MaterialRecord()
    m.shader = shader
    if shader == "defaultLitTransparency":
        m.base_color = [*rgb, alpha]
        m.base_roughness = 1.0
        m.base_reflectance = 0.0
        m.base_metallic = 0.0
    else:
        m.base_color = [*_srgb_encode(rgb), alpha]
    if line_width is not None:
        m.line_width = float(line_width)
    return m


# Geometry is handed to Open3D as tensor geometry (open3d.t.geometry). With the legacy
# geometry classes, a frame on the lavapipe Vulkan backend sometimes ran for seconds to
# minutes of CPU in a shader (Open3D 0.20, Mesa 22.3); the tensor path has not shown that.


def _line_set(points: np.ndarray, lines: np.ndarray):
    o3d = _o3d
    ls = o3d.t.geometry.LineSet()
    ls.point.positions = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
    ls.line.indices = o3d.core.Tensor(np.ascontiguousarray(lines, dtype=np.int32))
    return ls


def _mesh(vertices: np.ndarray, triangles: np.ndarray):
    """Triangle mesh with vertex normals; its colour comes from the material."""
    o3d = _o3d
    m = o3d.t.geometry.TriangleMesh()
    m.vertex.positions = o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32))
    m.triangle.indices = o3d.core.Tensor(np.ascontiguousarray(triangles, dtype=np.int32))
    m.compute_vertex_normals()
    # white vertex colours: without them the unlit material comes out at half brightness
    m.vertex.colors = o3d.core.Tensor(np.ones((len(vertices), 3), dtype=np.float32))
    return m


def _spheres(centres: np.ndarray, radius: float):
    tmpl = _o3d.geometry.TriangleMesh.create_sphere(radius=radius, resolution=8)
    v = np.asarray(tmpl.vertices)
    t = np.asarray(tmpl.triangles)
    k = len(centres)
    verts = (centres[:, None, :] + v[None, :, :]).reshape(-1, 3)
    tris = (t[None, :, :] + (np.arange(k) * len(v))[:, None, None]).reshape(-1, 3)
    return _mesh(verts, tris)


def _rotation_z_to(d: np.ndarray) -> np.ndarray:
    z = np.array([0.0, 0.0, 1.0])
    d = _unit(d)
    v = np.cross(z, d)
    c = float(z @ d)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


def _arrow(frame: _Frame):
    length = frame.arrow_len
    arrow = _o3d.geometry.TriangleMesh.create_arrow(
        cylinder_radius=0.035 * length,
        cone_radius=0.09 * length,
        cylinder_height=0.72 * length,
        cone_height=0.28 * length,
        resolution=24,
    )
    v = np.asarray(arrow.vertices) @ _rotation_z_to(frame.d).T + frame.arrow_tail
    return _mesh(v, np.asarray(arrow.triangles))


def _water(frame: _Frame):
    c = 0.5 * (frame.lo + frame.hi)
    r = 8.0 * frame.size
    verts = np.array([[c[0] - r, c[1] - r, 0], [c[0] + r, c[1] - r, 0],
                      [c[0] + r, c[1] + r, 0], [c[0] - r, c[1] + r, 0]], dtype=np.float64)
    # counter-clockwise seen from above: faces +z (the views with a plane look from above)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    return _mesh(verts, tris)


def _waterline(frame: _Frame):
    """Line along z = 0 across the whole frame, behind the structure (side view)."""
    c = frame.centre.copy()
    c[2] = 0.0
    back = c + frame.forward * (0.6 * frame.size)
    r = frame.right * (frame.half_w * 1.5)
    return _line_set(np.array([back - r, back + r]), np.array([[0, 1]]))


def _resolve_palette(k: int, colors_override) -> dict[int, RGB]:
    pal = {int(c): rgb for c, rgb in PALETTES[k % len(PALETTES)].items()}
    if colors_override is None:
        return pal
    if isinstance(colors_override, Mapping):
        override = colors_override
    else:
        seq = list(colors_override)
        override = seq[k] if k < len(seq) and seq[k] is not None else {}
    for key, rgb in override.items():
        if isinstance(key, str):
            key = Component[key.upper()]
        rgb = tuple(float(x) for x in rgb)
        if len(rgb) != 3:
            raise ValueError(f"colour for {key!r} must be RGB, got {rgb}")
        pal[int(key)] = rgb
    return pal


def _add_snapshot(scene, snap: Snapshot, k: int, palette, frame: _Frame, base_px: float,
                  sinker_r: float):
    comps = np.asarray(snap.spring_component)
    for comp in np.unique(comps):
        comp = int(comp)
        rgb = palette.get(comp, _BLACK)
        lines = snap.springs[comps == comp]
        try:
            factor = _WIDTH_FACTOR.get(Component(comp), 1.0)
        except ValueError:
            factor = 1.0
        scene.add_geometry(
            f"s{k}_c{comp}",
            _line_set(snap.points, lines),
            _material("unlitLine", rgb, line_width=frame.line_width(max(1.0, base_px * factor))),
        )
    sinkers = snap.points[snap.node_component == int(Component.SINKER)]
    if len(sinkers):
        rgb = palette.get(int(Component.SINKER), (0.15, 0.15, 0.15))
        scene.add_geometry(
            f"s{k}_sinkers", _spheres(sinkers, sinker_r), _material("defaultUnlit", rgb)
        )


def render_image(
    snapshots: Sequence[Snapshot] | Snapshot,
    view: str = "side",
    bounds=None,
    current_dir=(1.0, 0.0, 0.0),
    width: int = 1280,
    height: int = 720,
    colors_override=None,
    *,
    supersample: int = 2,
    line_width: float | None = None,
    show_water: bool = True,
    show_current: bool = True,
) -> np.ndarray:
    """Render snapshots superimposed; returns the image as a (height, width, 3) uint8 array.

    Arguments as for :func:`render_snapshots`.
    """
    if isinstance(snapshots, Snapshot):
        snapshots = [snapshots]
    snapshots = list(snapshots)
    if not snapshots:
        raise ValueError("no snapshots to render")
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; expected one of {VIEWS}")
    width, height, ss = int(width), int(height), max(1, int(supersample))
    lo, hi = _default_bounds(snapshots) if bounds is None else _as_bounds(bounds)

    renderer = _get_renderer(width * ss, height * ss)
    scene = renderer.scene
    scene.clear_geometry()
    scene.set_background([*_BACKGROUND, 1.0])
    scene.show_axes(False)
    scene.view.set_post_processing(False)
    scene.scene.enable_sun_light(False)
    scene.scene.set_indirect_light_intensity(_WATER_LIGHT_INTENSITY)

    frame = _Frame(lo, hi, view, current_dir, width, height)
    frame.apply(renderer)

    # widths in pixels of the supersampled image
    base_px = (line_width if line_width is not None else max(1.0, width / 640.0)) * ss
    sinker_r = max(0.006 * frame.size, 3.0 * frame.m_per_px)
    for k, snap in enumerate(snapshots):
        palette = _resolve_palette(k, colors_override)
        _add_snapshot(scene, snap, k, palette, frame, base_px, sinker_r)

    if show_current and frame.has_current:
        scene.add_geometry("current_arrow", _arrow(frame), _material("defaultUnlit", _ARROW_COLOR))
    if show_water:
        if view == "side":
            scene.add_geometry(
                "waterline",
                _waterline(frame),
                _material("unlitLine", _WATERLINE_COLOR, line_width=frame.line_width(base_px)),
            )
        else:
            rgba = _WATER_RGBA
            scene.add_geometry(
                "water",
                _water(frame),
                _material("defaultLitTransparency", rgba[:3], alpha=rgba[3]),
            )

    img = np.array(renderer.render_to_image(), dtype=np.uint8, copy=True)
    scene.clear_geometry()
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, :3]
    if ss > 1:
        from PIL import Image

        img = np.asarray(
            Image.fromarray(img).resize((width, height), Image.Resampling.BOX), dtype=np.uint8
        )
    return img


def _save_png(img: np.ndarray, out_png: str | os.PathLike) -> Path:
    from PIL import Image

    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_with(out, lambda tmp: Image.fromarray(img).save(tmp, format="PNG"))
    return out


def render_snapshots(
    snapshots: Sequence[Snapshot] | Snapshot,
    out_png: str | os.PathLike,
    view: str = "side",
    bounds=None,
    current_dir=(1.0, 0.0, 0.0),
    width: int = 1280,
    height: int = 720,
    colors_override=None,
    *,
    supersample: int = 2,
    line_width: float | None = None,
    show_water: bool = True,
    show_current: bool = True,
) -> Path:
    """Render one or more snapshots superimposed to a PNG; returns its path.

    ``view``: ``side`` | ``iso`` | ``top``. ``bounds``: (lo, hi) box [m] (array (2, 3), or a
    Snapshot whose box is used) that fixes the camera; default: the first snapshot's box
    without mooring nodes. ``current_dir``: current vector (only its direction matters; a
    zero vector draws no arrow and orients the views as for +x). ``colors_override``: a
    mapping ``Component | int | name -> (r, g, b)`` applied to every layer, or a sequence of
    such mappings (or None), one per snapshot. ``line_width``: net line width in output
    pixels (default ``max(1, width / 800)``; ropes/rims/moorings are drawn thicker).
    ``supersample``: render this many times larger and filter down (anti-aliasing).
    """
    img = render_image(
        snapshots,
        view=view,
        bounds=bounds,
        current_dir=current_dir,
        width=width,
        height=height,
        colors_override=colors_override,
        supersample=supersample,
        line_width=line_width,
        show_water=show_water,
        show_current=show_current,
    )
    return _save_png(img, out_png)


# --------------------------------------------------------------------------------------
# Run directories
# --------------------------------------------------------------------------------------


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


def render_run(
    run_dir: str | os.PathLike,
    views: Sequence[str] = ("side", "iso"),
    which: str = "final",
    width: int = 1280,
    height: int = 720,
    *,
    supersample: int = 2,
) -> list[Path]:
    """Render a run directory to ``run_dir/renders/<which>_<view>.png``; returns the paths.

    ``which``: ``final`` | ``initial`` | a snapshot stem such as ``step_000100`` |
    ``compare`` (final in the paper colours over initial in overlay palette 1: orange nets,
    grey rims). The camera comes from ``snapshots/initial.vtu`` (or the drawn snapshot when
    there is no initial one), the current direction from ``summary.json``.
    """
    run_dir = Path(run_dir)
    if which == "compare":
        snaps = [read_snapshot(_snapshot_file(run_dir, "final")),
                 read_snapshot(_snapshot_file(run_dir, "initial"))]
    else:
        snaps = [read_snapshot(_snapshot_file(run_dir, which))]
    bounds = _run_bounds(run_dir, snaps[0])
    current = _run_current_dir(run_dir)
    out = []
    for view in views:
        out.append(
            render_snapshots(
                snaps,
                run_dir / "renders" / f"{which}_{view}.png",
                view=view,
                bounds=bounds,
                current_dir=current,
                width=width,
                height=height,
                supersample=supersample,
            )
        )
    return out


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
    boxes = np.array([_run_bounds(r, s) for r, s in zip(run_dirs, snaps, strict=True)])
    bounds = np.stack([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])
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
    from PIL import Image, ImageDraw, ImageFont

    run_dir = Path(run_dir)
    items = _timelapse_snapshots(run_dir)
    if max_frames is not None and len(items) > max_frames > 1:
        idx = np.unique(np.round(np.linspace(0, len(items) - 1, max_frames)).astype(int))
        items = [items[i] for i in idx]
    bounds = _run_bounds(run_dir, items[0][1])
    current = _run_current_dir(run_dir)
    try:
        font = ImageFont.load_default(size=max(10, height // 24))
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    frames = []
    for text, s in items:
        img = render_image(
            s,
            view=view,
            bounds=bounds,
            current_dir=current,
            width=width,
            height=height,
            supersample=supersample,
        )
        im = Image.fromarray(img)
        if label:
            ImageDraw.Draw(im).text((8, 6), text, fill=(0, 0, 0), font=font)
        frames.append(im)
    durations = [int(frame_ms)] * len(frames)
    durations[-1] = 3 * int(frame_ms)

    out = Path(out_gif)
    out.parent.mkdir(parents=True, exist_ok=True)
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
            try:  # a run that did not converge is left out (its cell stays blank)
                if json.loads((run / "summary.json").read_text()).get("converged") is False:
                    continue
            except (OSError, json.JSONDecodeError):
                pass
            runs[(tag[row_key], tag[col_key])] = run
    if not runs:
        raise FileNotFoundError(f"no finished runs with {row_key} and {col_key} under "
                                f"{group_dir}")
    rows = sorted({r for r, _ in runs}, key=float)
    cols = sorted({c for _, c in runs}, key=float)
    return runs, rows, cols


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
    from PIL import Image, ImageDraw, ImageFont

    runs, rows, cols = _grid_runs(Path(sweep_dir) / group, row_key, col_key)
    snaps = {k: read_snapshot(_snapshot_file(r, "final")) for k, r in runs.items()}
    boxes = np.array([_run_bounds(runs[k], s) for k, s in snaps.items()])
    bounds = np.stack([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])
    current = _run_current_dir(next(iter(runs.values())))
    font_px = max(12, cell_height // 12)
    try:
        font = ImageFont.load_default(size=font_px)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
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
    return _save_png(np.asarray(grid), out_png)
