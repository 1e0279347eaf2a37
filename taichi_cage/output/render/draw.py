"""Drawing snapshots: colours, line widths, Open3D geometry, images and PNG files.

What is drawn
    * springs as lines, coloured by component after the usual figures of cage papers:
      cage net and bottom net blue, egg collection net red, collar black, lower rim purple,
      ropes teal (rims and ropes drawn thicker), mooring lines grey; sinker nodes as small
      dark grey spheres, buoy and float nodes as orange-yellow spheres of the buoy's diameter
      (never smaller than a sinker's, so they stay visible; a sinker's without a diameter);
    * the still-water surface z = 0 (or the wave surface) as a faint translucent sea behind
      the structure, which keeps its colours (in the ``side`` view, where the plane is seen
      edge-on, as a light-blue waterline instead); the seabed as a brown line (side) or grid;
    * the current direction as a green arrow on the upstream side, pointing along the current
      (omitted for a zero current). Triangle cells of a snapshot are not drawn.
    The camera (views, fixed framing) is in :mod:`.camera`.

Overlays
    When several snapshots are drawn on one image, snapshot k uses palette k (cycled):
    0 = the paper colours above; 1 = nets orange, egg net magenta, rims/ropes/sinkers mid
    grey, buoys dark grey, mooring light grey; 2 = nets purple, egg net brown,
    rims/ropes/sinkers dark grey, buoys near black.
    So with two runs the first is blue/red/black and the second orange/magenta/grey.

Determinism
    Post-processing (tone mapping, temporal anti-aliasing) is switched off, so rendering the
    same snapshot twice gives identical pixels; edges are anti-aliased by supersampling
    (render at ``supersample`` times the size, then a box filter down).

Open3D 0.20 on lavapipe: what this module works around
    * geometry is passed as tensor geometry (``open3d.t.geometry``); legacy meshes made some
      frames spin for seconds to minutes in a shader;
    * the line shader's width scales with the orthographic frustum height, so widths are
      converted (:meth:`.camera.Frame.line_width`);
    * the unlit material's unlit colour is halved on tensor meshes without vertex colours,
      so meshes get white vertex colours; with post-processing off, material colours are
      linearised but not re-encoded, so they are sRGB-encoded first (:func:`_srgb_encode`);
    * Open3D's unlit transparent material crashes on Vulkan; the water plane uses the lit
      transparent one under a fixed, uniform ambient light.
    Colours and widths were checked on Open3D 0.20.0 with Mesa 22.3 (Debian 12).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from taichi_cage.components import Component
from taichi_cage.output.files import write_with
from taichi_cage.output.snapshots import Snapshot

from . import sea
from .backend import get_renderer, import_open3d
from .camera import VIEWS, Frame, as_bounds, default_bounds, unit
from .geometry import line_set, mesh, spheres
from .sea import SEABED_COLOR

RGB = tuple[float, float, float]

_BLACK: RGB = (0.0, 0.0, 0.0)
#: Palette per overlay layer: component -> sRGB colour in [0, 1]. SINKER and BUOY colour the
#: spheres (a buoy's link to its body, where it has one, is drawn as a line of BUOY's colour).
PALETTES: tuple[dict[Component, RGB], ...] = (
    {
        Component.CAGE_NET: (0.10, 0.30, 0.85),
        Component.BOTTOM_NET: (0.10, 0.30, 0.85),
        Component.EGG_NET: (0.85, 0.10, 0.10),
        # one colour per part, so that each has its own legend swatch
        Component.ROPE: (0.00, 0.55, 0.55),
        Component.LOWER_RIM: (0.60, 0.10, 0.60),
        Component.UPPER_RIM: _BLACK,
        Component.SINKER: (0.25, 0.25, 0.25),
        Component.MOORING: (0.55, 0.55, 0.55),
        Component.BUOY: (1.00, 0.70, 0.00),  # orange-yellow: the colour buoys are painted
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
        Component.BUOY: (0.30, 0.30, 0.30),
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
        Component.BUOY: (0.12, 0.12, 0.12),
    },
)
#: Line width relative to the net lines.
_WIDTH_FACTOR = {
    Component.ROPE: 2.0,
    Component.LOWER_RIM: 2.5,
    Component.UPPER_RIM: 2.5,
    Component.MOORING: 1.5,
}
ARROW_COLOR: RGB = (0.10, 0.60, 0.20)
WATERLINE_COLOR: RGB = (0.45, 0.65, 0.90)
_BACKGROUND: RGB = (1.0, 1.0, 1.0)
# Translucent water plane: lit, transparent material (Open3D's unlit transparent material
# crashes on the Vulkan backend). Intensity tuned so that white seen through it becomes
# about (228, 238, 248): a faint blue.
_WATER_RGBA = (0.40, 0.70, 1.00, 0.15)
_WATER_LIGHT_INTENSITY = 200_000.0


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
    rendering = import_open3d().visualization.rendering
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


def _rotation_z_to(d: np.ndarray) -> np.ndarray:
    z = np.array([0.0, 0.0, 1.0])
    d = unit(d)
    v = np.cross(z, d)
    c = float(z @ d)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


def _arrow(frame: Frame):
    length = frame.arrow_len
    arrow = import_open3d().geometry.TriangleMesh.create_arrow(
        cylinder_radius=0.035 * length,
        cone_radius=0.09 * length,
        cylinder_height=0.72 * length,
        cone_height=0.28 * length,
        resolution=24,
    )
    v = np.asarray(arrow.vertices) @ _rotation_z_to(frame.d).T + frame.arrow_tail
    return mesh(v, np.asarray(arrow.triangles))


def _tube(centres: np.ndarray, radius: float, sides: int = 12):
    """A closed tube of ``radius`` around the closed polyline ``centres`` (a rim's centre
    line): a ring of ``sides`` vertices per station in the plane normal to the line."""
    n = len(centres)
    t = np.roll(centres, -1, axis=0) - np.roll(centres, 1, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    ref = np.where(np.abs(t[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]),
                   np.array([[1.0, 0.0, 0.0]]))
    a = np.cross(t, ref)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = np.cross(t, a)
    phi = 2 * np.pi * np.arange(sides) / sides
    ring = (np.cos(phi)[None, :, None] * a[:, None, :] + np.sin(phi)[None, :, None]
            * b[:, None, :])
    verts = (centres[:, None, :] + radius * ring).reshape(-1, 3)
    i = np.arange(n)[:, None]
    j = np.arange(sides)[None, :]
    v00 = i * sides + j
    v01 = i * sides + (j + 1) % sides
    v10 = ((i + 1) % n) * sides + j
    v11 = ((i + 1) % n) * sides + (j + 1) % sides
    tris = np.concatenate([np.stack([v00, v10, v11], -1).reshape(-1, 3),
                           np.stack([v00, v11, v01], -1).reshape(-1, 3)])
    return mesh(verts, tris)


def lattice_centre_line(snap: Snapshot, component: Component = Component.LOWER_RIM):
    """Centre line (stations × 3) of a rim built as a cuboid lattice: its nodes are four
    corners per station, added corner by corner (``builders.cage._lattice_ring``), so the
    station centres are the means of the four blocks. None if the component is not such a
    lattice."""
    nodes = np.flatnonzero(np.asarray(snap.node_component) == int(component))
    if len(nodes) < 12 or len(nodes) % 4 or np.any(np.diff(nodes) != 1):
        return None
    return snap.points[nodes].reshape(4, -1, 3).mean(axis=0)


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


def _add_snapshot(scene, snap: Snapshot, k: int, palette, frame: Frame, base_px: float,
                  sinker_r: float, tubes: Mapping | None = None,
                  buoy_diameter_m: float | None = None):
    comps = np.asarray(snap.spring_component)
    tubes = tubes or {}
    for comp, diameter in tubes.items():  # rims drawn as tubes of their real diameter
        line = lattice_centre_line(snap, Component(comp))
        if line is None:
            continue
        radius = max(0.5 * diameter, 1.0 * frame.m_per_px)  # at least 2 px across
        scene.add_geometry(f"s{k}_tube{int(comp)}", _tube(line, radius),
                           _material("defaultUnlit", palette.get(int(comp), _BLACK)))
    for comp in np.unique(comps):
        comp = int(comp)
        if comp in tubes and lattice_centre_line(snap, Component(comp)) is not None:
            continue
        rgb = palette.get(comp, _BLACK)
        lines = snap.springs[comps == comp]
        try:
            factor = _WIDTH_FACTOR.get(Component(comp), 1.0)
        except ValueError:
            factor = 1.0
        scene.add_geometry(
            f"s{k}_c{comp}",
            line_set(snap.points, lines),
            _material("unlitLine", rgb, line_width=frame.line_width(max(1.0, base_px * factor))),
        )
    for comp, centres, radius in sphere_parts(snap, sinker_r, buoy_diameter_m):
        rgb = palette.get(int(comp), (0.15, 0.15, 0.15))
        scene.add_geometry(f"s{k}_{comp.name.lower()}s", spheres(centres, radius),
                           _material("defaultUnlit", rgb))


#: the components whose nodes are drawn as spheres (point bodies), in drawing order
SPHERE_COMPONENTS = (Component.SINKER, Component.BUOY)


def sphere_parts(snap: Snapshot, sinker_r: float, buoy_diameter_m: float | None = None
                 ) -> list[tuple[Component, np.ndarray, float]]:
    """(component, centres, radius) of every group of nodes drawn as spheres: sinkers of
    radius ``sinker_r``; buoys of their own radius ``buoy_diameter_m / 2`` where it is known,
    never smaller than ``sinker_r`` (a 1 m buoy in a 200 m farm would be under a pixel),
    else ``sinker_r``."""
    nodes = np.asarray(snap.node_component)
    out = []
    for comp in SPHERE_COMPONENTS:
        centres = snap.points[nodes == int(comp)]
        if not len(centres):
            continue
        radius = sinker_r
        if comp == Component.BUOY and buoy_diameter_m:
            radius = max(0.5 * float(buoy_diameter_m), sinker_r)
        out.append((comp, centres, radius))
    return out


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
    tubes: Mapping | None = None,
    seabed_z: float | None = None,
    surface=None,
    trail: bool = True,
    buoy_diameter_m: float | None = None,
) -> np.ndarray:
    """Render snapshots superimposed; returns the image as a (height, width, 3) uint8 array.

    ``view``: ``side`` | ``iso`` | ``top``. ``bounds``: (lo, hi) box [m] (array (2, 3), or a
    Snapshot whose box is used) that fixes the camera; default: the first snapshot's box
    without mooring nodes. ``current_dir``: current vector (only its direction matters; a
    zero vector draws no arrow and orients the views as for +x). ``colors_override``: a
    mapping ``Component | int | name -> (r, g, b)`` applied to every layer, or a sequence of
    such mappings (or None), one per snapshot. ``line_width``: net line width in output
    pixels (default ``max(1, width / 640)``; ropes/rims/moorings are drawn thicker).
    ``supersample``: render this many times larger and filter down (anti-aliasing).
    ``tubes``: component → tube diameter in m, a lattice rim drawn as a tube of that diameter
    instead of its truss. ``seabed_z``: draw the seabed at that height. ``surface``: a
    function η(x, y) of the water surface, drawn instead of the still-water level.
    ``trail``: False, the frame keeps no room downstream of ``bounds`` (see
    :class:`.camera.Frame`). ``buoy_diameter_m``: the buoys' diameter, their spheres' size
    (:func:`sphere_parts`; default: a sinker's).
    """
    if isinstance(snapshots, Snapshot):
        snapshots = [snapshots]
    snapshots = list(snapshots)
    if not snapshots:
        raise ValueError("no snapshots to render")
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; expected one of {VIEWS}")
    width, height, ss = int(width), int(height), max(1, int(supersample))
    lo, hi = default_bounds(snapshots) if bounds is None else as_bounds(bounds)

    renderer = get_renderer(width * ss, height * ss)
    scene = renderer.scene
    scene.clear_geometry()
    scene.set_background([*_BACKGROUND, 1.0])
    scene.show_axes(False)
    scene.view.set_post_processing(False)
    scene.scene.enable_sun_light(False)
    scene.scene.set_indirect_light_intensity(_WATER_LIGHT_INTENSITY)

    frame = Frame(lo, hi, view, current_dir, width, height, trail=trail)
    frame.apply(renderer)

    # widths in pixels of the supersampled image
    base_px = (line_width if line_width is not None else max(1.0, width / 640.0)) * ss
    sinker_r = max(0.006 * frame.size, 3.0 * frame.m_per_px)
    for k, snap in enumerate(snapshots):
        palette = _resolve_palette(k, colors_override)
        _add_snapshot(scene, snap, k, palette, frame, base_px, sinker_r, tubes,
                      buoy_diameter_m)

    if show_current and frame.has_current:
        scene.add_geometry("current_arrow", _arrow(frame), _material("defaultUnlit", ARROW_COLOR))
    if seabed_z is not None:
        scene.add_geometry("seabed", sea.seabed(frame, seabed_z), _material(
            "unlitLine", SEABED_COLOR,
            line_width=frame.line_width((2.0 if view == "side" else 1.0) * base_px)))
    backdrop = _add_water(scene, frame, view, base_px, surface) if show_water else None
    img = _render_rgb(renderer)
    scene.clear_geometry()
    if backdrop is not None:
        img = _under_backdrop(renderer, img, backdrop)
    if ss > 1:
        from PIL import Image

        img = np.asarray(
            Image.fromarray(img).resize((width, height), Image.Resampling.BOX), dtype=np.uint8
        )
    return img


def _add_water(scene, frame, view: str, base_px: float, surface):
    """The water surface: a line in the side view (the wave profile or the still-water
    level); seen from above, the (geometry, rgba) of the translucent sea to draw behind the
    structure (:func:`_under_backdrop`), else None."""
    if surface is not None:
        geom, is_line = sea.wave_surface(frame, surface)
        if not is_line:
            return geom, sea.SURFACE_RGBA
        scene.add_geometry("surface", geom, _material(
            "unlitLine", WATERLINE_COLOR, line_width=frame.line_width(1.5 * base_px)))
        return None
    if view != "side":
        return sea.water_plane(frame), _WATER_RGBA
    scene.add_geometry("waterline", sea.waterline(frame), _material(
        "unlitLine", WATERLINE_COLOR, line_width=frame.line_width(base_px)))
    return None


def _under_backdrop(renderer, img: np.ndarray, backdrop) -> np.ndarray:
    """``img`` with the sea ``backdrop`` rendered alone where the structure left the
    background: the lit translucent sea (under the strong ambient light its transparent
    material needs) blended over the lines bleaches them, the more so for the waves' denser
    surface (a net 4 m down lost its red)."""
    scene = renderer.scene
    geom, rgba = backdrop
    scene.add_geometry("water", geom, _material("defaultLitTransparency", rgba[:3],
                                                alpha=rgba[3]))
    water = _render_rgb(renderer)
    scene.clear_geometry()
    empty = np.all(img == np.round(255 * np.asarray(_BACKGROUND)).astype(np.uint8), axis=2)
    return np.where(empty[..., None], water, img)


def _render_rgb(renderer) -> np.ndarray:
    img = np.array(renderer.render_to_image(), dtype=np.uint8, copy=True)
    return img[:, :, :3] if img.ndim == 3 and img.shape[2] == 4 else img


def save_png(img: np.ndarray, out_png: str | os.PathLike) -> Path:
    from PIL import Image

    out = Path(out_png)
    write_with(out, lambda tmp: Image.fromarray(img).save(tmp, format="PNG"))
    return out


def render_snapshots(snapshots: Sequence[Snapshot] | Snapshot, out_png: str | os.PathLike,
                     *args, **kwargs) -> Path:
    """Render one or more snapshots superimposed to a PNG; returns its path. Arguments after
    ``out_png`` as for :func:`render_image`."""
    return save_png(render_image(snapshots, *args, **kwargs), out_png)
