"""Bring-up of the Open3D off-screen renderer: environment, start-up checks, the cached renderer.

Headless set-up
    Open3D >= 0.20 renders through Filament's Vulkan backend when it finds a software
    Vulkan device: Mesa's lavapipe (``mesa-vulkan-drivers``) on llvmpipe. This module sets
    ``EGL_PLATFORM=surfaceless`` (Mesa's display-less EGL platform, used by Open3D's EGL
    path) when it is imported, before Open3D is, when neither that variable nor a display
    (``DISPLAY``/``WAYLAND_DISPLAY``) is set. No other variable is needed; to force the CPU
    driver on a machine with a GPU set ``VK_ICD_FILENAMES`` to Mesa's ``lvp_icd.*.json``.
    Before Open3D is asked for a renderer, the Vulkan loader is probed through ctypes: without
    a Vulkan device Open3D 0.20 aborts the process, whereas this module raises
    :class:`RendererUnavailable` naming the Debian packages to install. A failing
    ``import open3d`` (a missing system library) raises it too, with the package that has the
    library when it is known. Filament's start-up chatter on the C-level stdout/stderr is
    captured and logged at debug level.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import re
import sys
import tempfile

if not os.environ.get("EGL_PLATFORM") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ["EGL_PLATFORM"] = "surfaceless"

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


# The imported open3d module and the process-wide renderer (one size at a time).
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


def import_open3d():
    """The open3d module, imported on first use (after the environment above is set);
    raises :class:`RendererUnavailable` when the import fails."""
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
        get_renderer(64, 48)


def get_renderer(width: int, height: int):
    """The process-wide OffscreenRenderer for this size (re-created when the size changes)."""
    global _renderer, _renderer_size, _vulkan_checked
    if _renderer is not None and _renderer_size == (width, height):
        return _renderer
    if not _vulkan_checked and _open3d_version() >= (0, 20):
        reason = _probe_vulkan()
        if reason is not None:
            raise _unavailable(reason)
        _vulkan_checked = True
    o3d = import_open3d()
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

