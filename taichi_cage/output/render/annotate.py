"""What makes a render a figure: a title, a scale bar in metres and a legend of the colours
(drawn with Pillow on the rendered image; the projection is orthographic, so one scale holds
everywhere in the image plane)."""

from __future__ import annotations

import math

import numpy as np

from taichi_cage.components import Component

from .camera import Frame

#: legend names of the components, in the order they are listed
NAMES = {
    Component.CAGE_NET: "cage net",
    Component.BOTTOM_NET: "bottom net",
    Component.EGG_NET: "egg collection net",
    Component.ROPE: "ropes",
    Component.UPPER_RIM: "upper rim / collar",
    Component.LOWER_RIM: "lower rim",
    Component.SINKER: "sinkers",
    Component.BUOY: "buoys",
    Component.MOORING: "mooring lines",
}


def nice_length(target_m: float) -> float:
    """The 1, 2 or 5 × 10^k metres nearest below ``target_m``."""
    e = math.floor(math.log10(target_m))
    for f in (5, 2, 1):
        if f * 10**e <= target_m:
            return f * 10**e
    return 10**e


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


def _wrap(d, text: str, font, width: float) -> list[str]:
    """``text`` broken at its commas into lines no wider than ``width`` (where it can be)."""
    lines: list[str] = []
    for part in text.split(", "):
        if lines and d.textlength(lines[-1] + ", " + part, font=font) <= width:
            lines[-1] += ", " + part
        else:
            if lines:
                lines[-1] += ","
            lines.append(part)
    return lines


def _depth_axis(d, frame: Frame, z_top: float, z_bottom: float, fs: int, font) -> None:
    """A vertical axis on the left of the image from ``z_top`` down to ``z_bottom`` with
    ticks labelled by depth below the still water (m) every round number of metres. A
    vertical line stays vertical in every view but ``top`` (the camera's right is level)."""
    x_img = 0.03 * frame.width
    base = frame.centre + frame.right * ((x_img - 0.5 * frame.width) * frame.m_per_px)
    pts = np.array([[base[0], base[1], z] for z in (z_top, z_bottom)])
    (x, y0), (_, y1) = frame.project(pts)
    if y1 - y0 < 3 * fs:
        return
    d.line([x, y0, x, y1], fill=(0, 0, 0), width=2)
    depth = z_top - z_bottom
    # ticks a round number of metres apart, at least two text lines apart on the image
    px_per_m = (y1 - y0) / depth
    step = nice_length(depth / 4.0)
    while step * px_per_m < 1.6 * fs:
        step = nice_length(2.5 * step)
    for k in range(int(depth / step + 1e-9) + 1):
        z = z_top - k * step
        (_, y), = frame.project([[base[0], base[1], z]])
        d.line([x, y, x + fs // 2, y], fill=(0, 0, 0), width=2)
        d.text((x + fs // 2 + 3, y), f"{abs(z):g} m", fill=(0, 0, 0), font=font, anchor="lm")
    d.text((x, y0 - 3), "depth", fill=(0, 0, 0), font=font, anchor="lb")


def _legend_row(img: np.ndarray, x0: int, x1: int, height: int, *rows: int) -> int:
    """Of the candidate top rows, the one where a legend box hides the fewest drawn pixels
    (those unlike the background, the image border's median colour): in a moorings frame
    an anchor or a line may sit in the top-right corner. The first wins a tie."""
    border = np.concatenate([img[0], img[-1], img[:, 0], img[:, -1]]).astype(int)
    bg = np.median(border, axis=0)
    ink = np.abs(img.astype(int) - bg).sum(axis=2) > 60
    counts = [ink[max(r, 0): r + height, max(x0, 0): x1].sum() for r in rows]
    return rows[int(np.argmin(counts))]


def annotate(img: np.ndarray, frame: Frame, title: str | None,
             legend: list[tuple[str, tuple[float, float, float]]],
             depth_axis: tuple[float, float] | None = None) -> np.ndarray:
    """``img`` with ``title`` at the top (broken into lines to fit), a scale bar (a round
    number of metres, about a fifth of the width) at the bottom left, ``legend`` (name,
    colour) at the top right and, with ``depth_axis`` (top and bottom heights z, m), a depth
    axis on the left."""
    from PIL import Image, ImageDraw

    h, w = img.shape[:2]
    im = Image.fromarray(img)
    d = ImageDraw.Draw(im)
    fs = max(11, h // 40)
    font = _font(fs)
    title_lines = _wrap(d, title, font, 0.9 * w) if title else []
    for k, line in enumerate(title_lines):
        d.text((w // 2, fs // 2 + 2 + k * (fs + 2)), line, fill=(0, 0, 0), font=font,
               anchor="mt")
    if depth_axis is not None:
        _depth_axis(d, frame, depth_axis[0], depth_axis[1], fs, font)
    # scale bar
    length = nice_length(0.2 * w * frame.m_per_px)
    px = length / frame.m_per_px
    x0, y0 = int(0.04 * w), int(h - 2.2 * fs)
    d.rectangle([x0, y0, x0 + px, y0 + max(3, fs // 4)], fill=(0, 0, 0))
    for x in (x0, x0 + px):
        d.line([x, y0 - fs // 3, x, y0 + fs // 3], fill=(0, 0, 0), width=2)
    label = f"{length:g} m"
    d.text((x0 + px / 2, y0 - fs // 3 - 2), label, fill=(0, 0, 0), font=font, anchor="mb")
    # legend
    if legend:
        pad, sw = fs // 2, fs
        width = max(d.textlength(name, font=font) for name, _ in legend) + sw + 3 * pad
        x1 = w - pad
        xl = x1 - width
        bh = len(legend) * (fs + pad) + pad
        top = max(int(2.0 * fs), fs // 2 + 2 + len(title_lines) * (fs + 2) + pad)
        yl = _legend_row(img, int(xl), int(x1), bh, top, h - pad - bh)
        d.rectangle([xl, yl, x1, yl + bh], fill=(255, 255, 255), outline=(160, 160, 160))
        for k, (name, rgb) in enumerate(legend):
            y = yl + pad + k * (fs + pad)
            col = tuple(int(round(255 * c)) for c in rgb)
            d.rectangle([xl + pad, y + fs // 4, xl + pad + sw, y + 3 * fs // 4], fill=col)
            d.text((xl + 2 * pad + sw, y + fs // 2), name, fill=(0, 0, 0), font=font,
                   anchor="lm")
    return np.asarray(im)


def legend_for(snapshots, palettes, extra=()) -> list[tuple[str, tuple[float, float, float]]]:
    """(name, colour) of every component drawn in the first snapshot (palette 0): its
    springs' and the point bodies drawn as spheres (sinkers, buoys); then ``extra`` (the
    current, the water, the seabed)."""
    snap = snapshots[0]
    nodes = set(np.unique(snap.node_component).tolist())
    present = set(np.unique(snap.spring_component).tolist()) | (
        nodes & {int(Component.SINKER), int(Component.BUOY)})
    out = []
    seen = set()
    for comp, name in NAMES.items():
        if int(comp) in present and name not in seen:
            if comp == Component.BOTTOM_NET and int(Component.CAGE_NET) in present:
                continue  # same colour as the cage net: "net" covers both
            out.append((name if comp != Component.CAGE_NET else "net", palettes[0][comp]))
            seen.add(name)
    return out + list(extra)
