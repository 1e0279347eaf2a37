"""Small structures for physics checks: a point body, a line between two points, a net panel.

Numpy only, built with :class:`ModelBuilder` like the cage, so they exercise the same lumping
rules (000 §2.1: mass points at knots and junctions, massless springs between them; mass,
displaced volume and added mass of a line element lumped half to each end) and the same
mesh grouping (000 §2.1.1) as :func:`taichi_cage.builders.cage.build_cage`.
"""

from __future__ import annotations

import math

import numpy as np

from ..components import Component
from ..model import Model
from ..scene.schema import Twine
from .cage import knots_per_virtual_knot, net_line_props
from .model import ModelBuilder

#: sea water (docs/physics.md §1.2)
WATER_DENSITY = 1025.0


def point_body(position, mass_kg: float, volume_m3: float, cda_m2: float = 0.0,
               added_mass_coefficient: float = 0.5, *,
               water_density_kg_m3: float = WATER_DENSITY,
               component: Component = Component.SINKER) -> Model:
    """One free mass point: a sinker or a knot on its own.

    Loads (docs/physics.md §4-5, 000 eqs. 7-12): weight ``m g`` everywhere, buoyancy
    ``ρ V g`` and sphere drag ``½ ρ (C_d A) |V| V`` below the still-water surface (z ≤ 0);
    added mass ``C_a ρ V`` (sphere in potential flow: C_a = 0.5, i.e. inertia coefficient
    C_m = 1.5).
    In still water it sinks at the terminal speed ``w = sqrt(2 (m - ρV) g / (ρ C_d A))``.
    """
    b = ModelBuilder(water_density_kg_m3, 1.0)
    node = b.add_nodes([position], component)
    b.add_point_mass(node, mass_kg, volume_m3, added_mass_coefficient=added_mass_coefficient,
                     cda_m2=cda_m2)
    b.node_sets["body"] = node.copy()
    return b.finish()


def chain(p_start, p_end, n_segments: int, length_m: float, axial_stiffness_N: float,
          linear_mass_kg_m: float, linear_volume_m3_m: float, drag_width_m: float = 0.0,
          fix_ends=(True, True), *, water_density_kg_m3: float = WATER_DENSITY,
          added_mass_coefficient: float = 1.0, tension_only: bool = True,
          twine_diameter_m: float | None = None, normal_cd: float = 1.2,
          tangential_cd: float = 0.1, reynolds_cd: bool = False,
          component: Component = Component.ROPE) -> Model:
    """A line of ``n_segments`` equal springs of unstretched length ``length_m / n_segments``
    between ``p_start`` and ``p_end`` (a mooring line, a rope, a hanging chain).

    Each segment is a massless spring ``T = EA (|r|/l0 - 1)`` (tension-only by default); its
    mass ``μ l0``, displaced volume ``A l0`` and cylinder added mass ``C_a ρ A l0`` go half to
    each end (000 §2.1). Weight in water per unstretched metre: ``w = (μ - ρ A) g``.

    Initial shape: when the line is longer than the chord ``c`` its nodes start on a parabola
    that sags (away from +z, in the vertical plane through the chord) by the inextensible
    shallow-cable estimate ``f = sqrt(3 c (L - c) / 8)`` (from ``L ≈ c + 8 f² / (3 c)``), so a
    relaxation solver starts from a hanging shape rather than from slack springs; otherwise
    (or for a vertical chord) they lie on the straight chord.
    """
    if n_segments < 1:
        raise ValueError("chain: n_segments must be at least 1")
    if length_m <= 0:
        raise ValueError("chain: length_m must be positive")
    a = np.asarray(p_start, dtype=float).reshape(3)
    c = np.asarray(p_end, dtype=float).reshape(3)
    chord = c - a
    span = float(np.linalg.norm(chord))
    t = np.linspace(0.0, 1.0, n_segments + 1)
    pos = a + t[:, None] * chord
    if span > 0 and length_m > span:
        e = chord / span
        down = np.array([0.0, 0.0, -1.0])
        down = down - down.dot(e) * e
        if np.linalg.norm(down) > 1e-9:
            down /= np.linalg.norm(down)
            f = math.sqrt(3.0 * span * (length_m - span) / 8.0)
            pos = pos + (4.0 * f * t * (1.0 - t))[:, None] * down
    fixed = np.zeros(n_segments + 1, dtype=bool)
    fixed[0], fixed[-1] = bool(fix_ends[0]), bool(fix_ends[1])
    b = ModelBuilder(water_density_kg_m3, added_mass_coefficient)
    nodes = b.add_nodes(pos, component, fixed=fixed)
    dtw = drag_width_m if twine_diameter_m is None else twine_diameter_m
    b.add_springs(nodes[:-1], nodes[1:], component=component,
                  axial_stiffness_N=axial_stiffness_N, tension_only=tension_only,
                  linear_mass_kg_m=linear_mass_kg_m, linear_volume_m3_m=linear_volume_m3_m,
                  drag_width_m=drag_width_m, twine_diameter_m=dtw, normal_cd=normal_cd,
                  tangential_cd=tangential_cd, reynolds_cd=reynolds_cd,
                  rest_length_m=length_m / n_segments)
    b.node_sets["chain.all"] = nodes.copy()
    b.node_sets["chain.ends"] = nodes[[0, -1]].copy()
    b.node_sets["chain.middle"] = nodes[[n_segments // 2]].copy()
    b.info.update(length_m=length_m, n_segments=n_segments, span_m=span)
    return b.finish()


def panel_basis(normal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors (u, v, n) of a plane panel: ``u`` horizontal (``ẑ × n`` normalised; ``x̂``
    for a horizontal panel), ``v = n × u`` (up the panel for a vertical one)."""
    n = np.asarray(normal, dtype=float).reshape(3)
    n = n / np.linalg.norm(n)
    u = np.cross([0.0, 0.0, 1.0], n)
    if np.linalg.norm(u) < 1e-9:
        u = np.array([1.0, 0.0, 0.0]) - n[0] * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return u, v, n


def net_panel(width_m: float, height_m: float, n_u: int, n_v: int, twine: Twine,
              normal=(1.0, 0.0, 0.0), centre=(0.0, 0.0, -5.0), fixed: bool | str = True, *,
              water_density_kg_m3: float = WATER_DENSITY, added_mass_coefficient: float = 1.0,
              normal_cd: float = 1.2, tangential_cd: float = 0.1, reynolds_cd: bool = False,
              knot_drag_coefficient: float = 1.5,
              component: Component = Component.CAGE_NET) -> Model:
    """A plane, square-hung net panel of ``n_u × n_v`` virtual meshes (000 §2.1.1).

    Nodes: ``(n_v + 1) × (n_u + 1)`` virtual knots, row ``k`` (top first) and column ``j`` at
    ``centre + (j Lu - W/2) u + (H/2 - k Lv) v`` with ``Lu = W / n_u``, ``Lv = H / n_v`` and
    ``(u, v)`` from :func:`panel_basis`. Mesh grouping as on the cage's side net: a virtual bar
    along ``u`` stands for ``n_p = band / l`` real twines in parallel, ``band`` the height of
    its row band (``Lv``, half at the top and bottom rows), and likewise a bar along ``v`` for
    the width of its column band (``Lu``, half at the side columns: the panel, unlike the closed
    cylinder, has side edges). Per-bar stiffness, mass, volume and projected width come from
    the cage's :func:`~taichi_cage.builders.cage.net_line_props`.

    Totals equal the real net's: the projected twine area ``Σ drag_width × length`` is
    ``2 (d / l) W H`` exactly (each real l × l mesh has two bars of projected area ``d l``;
    the solidity ``Sn = 2d/l - (d/l)²`` of 004 eq. 1 removes the knot overlap that a bar
    model counts twice), and the twine mass is ``2 ρ (π d² / 4) W H / l``.

    ``fixed``: True (every node held: a rigid panel for drag checks), ``"edges"`` (the
    boundary held) or False.
    """
    if n_u < 1 or n_v < 1:
        raise ValueError("net_panel: n_u and n_v must be at least 1")
    if width_m <= 0 or height_m <= 0:
        raise ValueError("net_panel: width_m and height_m must be positive")
    u, v, n = panel_basis(normal)
    c0 = np.asarray(centre, dtype=float).reshape(3)
    Lu, Lv = width_m / n_u, height_m / n_v
    su = np.arange(n_u + 1) * Lu - width_m / 2
    sv = height_m / 2 - np.arange(n_v + 1) * Lv
    ss, tt = np.meshgrid(su, sv)  # (n_v+1, n_u+1)
    pos = c0 + ss[..., None] * u + tt[..., None] * v
    if fixed is True:
        fix = np.ones(ss.shape, bool)
    elif fixed is False:
        fix = np.zeros(ss.shape, bool)
    elif fixed == "edges":
        fix = np.zeros(ss.shape, bool)
        fix[[0, -1], :] = True
        fix[:, [0, -1]] = True
    else:
        raise ValueError(f"net_panel: fixed must be True, False or 'edges', not {fixed!r}")

    b = ModelBuilder(water_density_kg_m3, added_mass_coefficient)
    grid = b.add_nodes(pos.reshape(-1, 3), component, fixed=fix.ravel()).reshape(ss.shape)
    band_v = np.full(n_v + 1, Lv)
    band_v[[0, -1]] = Lv / 2
    band_u = np.full(n_u + 1, Lu)
    band_u[[0, -1]] = Lu / 2
    drag = dict(normal_cd=normal_cd, tangential_cd=tangential_cd, reynolds_cd=reynolds_cd)
    # bars along u: row k, columns j -> j+1
    props = net_line_props(twine, np.repeat(band_v / twine.mesh_bar_m, n_u),
                            water_density_kg_m3)
    props.update(drag)
    s_u = b.add_springs(grid[:, :-1].ravel(), grid[:, 1:].ravel(), component=component,
                        **props)
    # bars along v: column j, rows k -> k+1
    props = net_line_props(twine, np.tile(band_u / twine.mesh_bar_m, n_v),
                            water_density_kg_m3)
    props.update(drag)
    s_v = b.add_springs(grid[:-1, :].ravel(), grid[1:, :].ravel(), component=component,
                        **props)
    node_area = np.outer(band_v, band_u).ravel()
    if twine.knot_diameter_m > 0:
        n_knots = knots_per_virtual_knot(twine, node_area)
        vol_knot = math.pi * twine.knot_diameter_m**3 / 6
        b.add_point_mass(grid.ravel(), n_knots * vol_knot * twine.density_kg_m3,
                         n_knots * vol_knot,
                         cda_m2=knot_drag_coefficient * n_knots * math.pi
                         * twine.knot_diameter_m**2 / 4)
    quads = np.stack([grid[:-1, :-1], grid[:-1, 1:], grid[1:, 1:], grid[1:, :-1]],
                     axis=-1).reshape(-1, 4)
    b.add_triangles(np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]),
                    twine.fouled_solidity, component)
    edge = np.zeros(ss.shape, bool)
    edge[[0, -1], :] = True
    edge[:, [0, -1]] = True
    b.node_sets["panel.all"] = grid.ravel().copy()
    b.node_sets["panel.edges"] = grid[edge].copy()
    b.info.update(
        panel_size_m=(width_m, height_m), virtual_mesh_m=(Lu, Lv), meshes=(n_u, n_v),
        basis=(u, v, n), springs_u=s_u, springs_v=s_v,
        projected_twine_area_m2=2.0 * twine.fouled_diameter_m / twine.mesh_bar_m * width_m
        * height_m,
    )
    return b.finish()


__all__ = ["point_body", "chain", "net_panel", "panel_basis"]
