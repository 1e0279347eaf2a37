"""Mooring lines, anchors, fairleads, bridles, buoys, clump weights and a floating body
(numpy only; the ``moorings:`` scene section): the line types' material catalogue and the
builder. What a state says of the lines is :mod:`taichi_cage.output.mooring_results`.

A line is ``segments`` equal massless springs between lumped masses (000 §2.1, as
:func:`taichi_cage.builders.primitives.chain`; the lumped-mass line model of MoorDyn, Hall &
Goupee 2015, and of AQWA's cable dynamics used by 004): mass, displaced volume and added mass
``C_a ρ V`` of each segment half to each end, cross-flow drag on the nominal diameter with
``C_n`` and ``C_t``, tension only, optionally the quadratic term of 001's line law
``T = EA ε + EA₂ ε²``. Anchors are fixed nodes (on the seabed ``water.depth_m`` unless given a
height); the seabed contact of the nodes lying on it is the kernel's (MoorDyn's penalty).

Start shape: a line whose anchor lies on the seabed below its top starts on the elastic
catenary with touchdown (:func:`~taichi_cage.physics.catenary.line_with_touchdown`, buoys,
clumps and the quadratic term ignored), so the steady solver starts close to balance; any
other line (anchor above the seabed or above the top, a line too short to reach) starts on
the sagging parabola or the straight chord of :func:`~taichi_cage.builders.primitives.chain`.

Floating body (``moorings.body``): one node with the body's mass, displaced volume, sphere
drag ``C_d A`` and added mass. With ``waterplane_area_m2`` the buoyancy moves to a float node at
the still-water surface above the body, joined to it by a rigid link: the float is a node whose
wetted fraction is that of a circle (the kernel's floating-tube wetting, 001 eqs. 19-26) of
radius ``r = 4V / (π A_wp)`` and volume ``2V``, so at rest it is half wet (buoyancy ρ g V) and
its buoyancy changes by ``ρ g A_wp`` per metre of heave, the hydrostatic heave stiffness of a
surface-piercing hull (the link stretches by ``RIGID_LINK_STRETCH_M`` under the whole
buoyancy, so the body follows the float's heave within that fraction of the load's share of
it). ``steady_load_N``: a constant mean load (wind thrust, mean drift) on the body node,
ramped up with the current (``ModelBuilder.add_external_force``).
"""

from __future__ import annotations

import math

import numpy as np

from ..components import Component
from ..physics.catenary import catenary_profile, line_with_touchdown
from ..scene.errors import SceneError
from ..scene.mooring_schema import line_name
from ..scene.schema import Attachment, LineType, Scene
from .cage import twine_effective_ea
from .model import ModelBuilder

#: studless chain per nominal diameter d [m]: mass in air 19.9 d² t/m and axial stiffness
#: 0.854e8 d² kN (OrcaFlex line-type wizard, after Vicinay / Ramnäs catalogue data)
CHAIN_MASS_PER_D2_KG_M3 = 19.9e3
CHAIN_EA_PER_D2_N_M2 = 0.854e11
STEEL_DENSITY = 7850.0  # kg/m³
#: DNV-OS-E301 Ch.2 Sec.2 (studless chain, on the nominal diameter): C_D normal 2.4,
#: longitudinal 1.15; added mass C_a 1.0 (also 004 Table 4)
CHAIN_CN, CHAIN_CT, CHAIN_CA = 2.4, 1.15, 1.0
#: ropes: docs/physics.md §5.6 (C_n 1.2, C_t 0.1), circular cylinder potential-flow added mass 1
ROPE_CN, ROPE_CT, ROPE_CA = 1.2, 0.1, 1.0
ROPE_DENSITY, ROPE_MODULUS = 940.0, 1.22e9  # PE, as the cage's ropes (schema.Rope)
#: 001 eq. 27: model mooring line T = 343.83 ε² + 79.14 ε N, Ø 1.2 mm (001 Table 1)
MODEL_LINE_EA, MODEL_LINE_EA2, MODEL_LINE_DIAMETER = 79.14, 343.83, 0.0012
NYLON_DENSITY = 1140.0  # kg/m³ (Morton & Hearle, Physical Properties of Textile Fibres)
CLUMP_DENSITY = STEEL_DENSITY
SPHERE_CA = 0.5  # potential flow
#: see the module doc: the rigid link's stretch under the buoyancy
RIGID_LINK_STRETCH_M = 0.01

#: minimum breaking load of studless chain, MBL = c d² (44 − 0.08 d) kN with d the nominal
#: diameter in mm: offshore mooring chain grades after DNV-OS-E302 Ch.2 Sec.2 (the same
#: formula and factors in IACS UR W22), ships' chain cable grades 2 and 3 after ISO 1704
#: (IACS UR W18 grades U2, U3)
CHAIN_GRADE_FACTOR_KN = {"R3": 0.0223, "R3S": 0.0249, "R4": 0.0274, "R4S": 0.0304,
                         "R5": 0.0320, "2": 0.0137, "3": 0.0196}
#: a line type with no MBL (ropes unless given): strain at which a synthetic fibre rope is
#: taken to break, for the start-geometry check only. Polyamide, polyester and polyolefin
#: ropes break at about 15-30 % elongation (McKenna, Hearle & O'Hear, Handbook of Fibre Rope
#: Technology, 2004); 20 % is a middle value
ROPE_BREAKING_STRAIN = 0.20
#: end-to-end distances below this are a zero-length line (fairlead on its anchor)
ZERO_CHORD_M = 1e-3


def chain_mbl_N(diameter_m: float, grade: str = "R3") -> float:
    """Studless chain MBL [N] of the nominal diameter [m] and grade (see
    :data:`CHAIN_GRADE_FACTOR_KN`)."""
    d = diameter_m * 1000.0
    return CHAIN_GRADE_FACTOR_KN[grade] * d * d * (44.0 - 0.08 * d) * 1000.0


def minimum_breaking_load_N(lt: LineType, props: dict) -> float | None:
    """The line type's MBL: the scene's, a studless chain's grade formula, else None."""
    if lt.minimum_breaking_load_N is not None:
        return float(lt.minimum_breaking_load_N)
    if lt.preset == "studless_chain":
        return chain_mbl_N(props["diameter_m"], lt.grade)
    return None


def breaking_strain(props: dict) -> float:
    """Strain at which the line's law T = EA ε + EA₂ ε² reaches its MBL (the fibre-rope
    breaking strain without an MBL)."""
    mbl = props.get("mbl_N")
    if mbl is None:
        return ROPE_BREAKING_STRAIN
    ea, ea2 = props["ea_N"], props["ea2_N"]
    if ea2 > 0:
        return (-ea + math.sqrt(ea * ea + 4.0 * ea2 * mbl)) / (2.0 * ea2)
    return mbl / ea


def _line_tension(props: dict, strain: float) -> float:
    return props["ea_N"] * strain + props["ea2_N"] * strain * strain


def check_span(key: str, length: float, chord: float, props: dict,
               warnings: list[str]) -> None:
    """Refuse a zero-length line, or one whose unstretched length would have to stretch past
    its breaking strain to reach its ends; note (in ``warnings``) one that starts taut."""
    if chord < ZERO_CHORD_M:
        raise SceneError(f"{key}: the line's ends coincide (end-to-end distance {chord:.3g} m): "
                         "a zero-length line; move the fairlead or the anchor")
    if chord <= length:
        return
    strain = chord / length - 1.0
    limit = breaking_strain(props)
    tension = _line_tension(props, strain)
    mbl = props.get("mbl_N")
    of_mbl = f", {tension / mbl:.3g} × its MBL {mbl:.4g} N" if mbl else ""
    if strain > limit:
        raise SceneError(
            f"{key}.length_m: {length:g} m does not reach its ends {chord:.4g} m apart without "
            f"a strain of {100 * strain:.3g} % (tension about {tension:.4g} N{of_mbl}); the "
            f"material breaks at {100 * limit:.3g} %: allowed length_m >= "
            f"{chord / (1.0 + limit):.4g} m")
    warnings.append(f"{key}.length_m: taut from the start: {length:g} m between ends "
                    f"{chord:.4g} m apart (strain {100 * strain:.3g} %, tension about "
                    f"{tension:.4g} N{of_mbl})")


def line_properties(lt: LineType, rho_w: float, g: float) -> dict:
    """Per-metre properties of a line type, its preset filling the unset keys."""
    d = lt.diameter_m
    if lt.preset == "studless_chain":
        density = lt.density_kg_m3 or STEEL_DENSITY
        mass = lt.mass_kg_m or CHAIN_MASS_PER_D2_KG_M3 * d * d
        ea = lt.axial_stiffness_N or CHAIN_EA_PER_D2_N_M2 * d * d
        cn, ct, ca = CHAIN_CN, CHAIN_CT, CHAIN_CA
    elif lt.preset == "rope":
        density = lt.density_kg_m3 or ROPE_DENSITY
        mass = lt.mass_kg_m or density * math.pi * d * d / 4
        ea = lt.axial_stiffness_N or twine_effective_ea(d, ROPE_MODULUS)
        cn, ct, ca = ROPE_CN, ROPE_CT, ROPE_CA
    else:  # model_nylon_line
        d = d or MODEL_LINE_DIAMETER
        density = lt.density_kg_m3 or NYLON_DENSITY
        mass = lt.mass_kg_m or density * math.pi * d * d / 4
        ea = lt.axial_stiffness_N or MODEL_LINE_EA
        cn, ct, ca = ROPE_CN, ROPE_CT, ROPE_CA
    if lt.submerged_mass_kg_m is not None:  # mass in water given (004 Table 4)
        mass = lt.submerged_mass_kg_m / (1.0 - rho_w / density)
    ea2 = lt.quadratic_stiffness_N
    if ea2 is None:
        ea2 = MODEL_LINE_EA2 if lt.preset == "model_nylon_line" else 0.0
    volume = mass / density
    return dict(
        diameter_m=d, mass_kg_m=mass, volume_m3_m=volume, ea_N=ea, ea2_N=ea2,
        normal_cd=lt.normal_cd if lt.normal_cd is not None else cn,
        tangential_cd=lt.tangential_cd if lt.tangential_cd is not None else ct,
        added_mass_coefficient=(lt.added_mass_coefficient
                                if lt.added_mass_coefficient is not None else ca),
        weight_N_m=(mass - rho_w * volume) * g,
        damping_ratio=lt.internal_damping_ratio,
    )


def _centre(scene: Scene) -> np.ndarray:
    m = scene.moorings
    if m.centre_m is not None:
        return np.array(m.centre_m, float)
    if m.body is not None:
        return np.array(m.body.position_m[:2], float)
    return np.zeros(2)


def anchor_position(scene: Scene, k: int) -> np.ndarray:
    a = scene.moorings.lines[k].anchor
    bed = -scene.water.depth_m if scene.water.depth_m is not None else None
    if a.position_m is not None:
        p = list(a.position_m)
        return np.array(p if len(p) == 3 else p + [bed], float)
    c = _centre(scene)
    th = math.radians(a.angle_deg)
    return np.array([c[0] + a.radius_m * math.cos(th), c[1] + a.radius_m * math.sin(th), bed])


def _attachment_node(b: ModelBuilder, att: Attachment, key: str, body_node) -> int:
    """The node a line's top (or a bridle leg) is fastened to."""
    if att.body:
        return int(body_node)
    if att.position_m is not None:
        return int(b.add_nodes([att.position_m], Component.MOORING, fixed=True)[0])
    nodes = b.node_sets.get(att.node_set)
    if nodes is None or len(nodes) == 0:
        have = ", ".join(sorted(b.node_sets)) or "none"
        raise SceneError(f"{key}.node_set: no node set {att.node_set!r} in this structure "
                         f"(have: {have})")
    p = b.positions()[nodes]
    c = p[:, :2].mean(axis=0)
    ang = np.degrees(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]))
    diff = np.abs((ang - att.angle_deg + 180.0) % 360.0 - 180.0)
    return int(nodes[int(np.argmin(diff))])


def _shape(a, top, n, length, props, bed_z) -> np.ndarray:
    """Initial node positions anchor → top (see the module doc)."""
    chord = top - a
    span = float(np.hypot(chord[0], chord[1]))
    height = float(chord[2])
    t = np.linspace(0.0, 1.0, n + 1)
    w, ea = props["weight_N_m"], props["ea_N"]
    on_bed = bed_z is not None and abs(a[2] - bed_z) < 1e-6 * max(1.0, abs(bed_z))
    if on_bed and span > 0 and height > 0 and w > 0:
        try:
            ref = line_with_touchdown(length, w, ea, span, height)
        except (ValueError, RuntimeError, ZeroDivisionError):
            ref = None
        if ref is not None:
            xs, zs = catenary_profile(ref, length, w, ea, t * length)
            e = np.array([chord[0], chord[1], 0.0]) / span
            return a + xs[:, None] * e + zs[:, None] * np.array([0.0, 0.0, 1.0])
    pos = a + t[:, None] * chord
    c = float(np.linalg.norm(chord))
    if c > 0 and length > c:
        e = chord / c
        down = np.array([0.0, 0.0, -1.0]) - (-e[2]) * e
        if np.linalg.norm(down) > 1e-6:
            down /= np.linalg.norm(down)
            f = math.sqrt(3.0 * c * (length - c) / 8.0)
            pos = pos + (4.0 * f * t * (1.0 - t))[:, None] * down
        else:
            pos = _vertical_shape(a, top, t, length)
    if bed_z is not None:
        pos[1:-1, 2] = np.maximum(pos[1:-1, 2], bed_z)
    return pos


def _vertical_shape(a, top, t, length) -> np.ndarray:
    """A slack line with one end right above the other: the lower end's excess laid out
    horizontally (along +x) to a corner P, then straight to the upper end, the path of length
    ``length``: with s the corner's offset, s + sqrt(s² + h²) = L, s = (L² − h²) / 2L. A
    straight start would compress every (tension-only) segment."""
    lo, hi = (a, top) if a[2] <= top[2] else (top, a)
    h = float(np.linalg.norm(hi - lo))
    s = (length * length - h * h) / (2.0 * length)
    corner = lo + np.array([s, 0.0, 0.0])
    d = t * length  # arc length from ``lo``
    first = d <= s
    pts = np.where(first[:, None], lo + np.outer(np.minimum(d, s) / max(s, 1e-300),
                                                 corner - lo),
                   corner + np.outer((d - s) / max(length - s, 1e-300), hi - corner))
    return pts if lo is a else pts[::-1]


def _add_line(b: ModelBuilder, start: int, end: int, pos: np.ndarray, length: float,
              props: dict) -> tuple[np.ndarray, np.ndarray]:
    """Springs start → interior nodes → end; returns (node ids, spring ids), anchor first."""
    n = len(pos) - 1
    interior = b.add_nodes(pos[1:-1], Component.MOORING) if n > 1 else np.zeros(0, np.int64)
    nodes = np.concatenate([[start], interior, [end]]).astype(np.int64)
    ca = b.ca_line
    b.ca_line = props["added_mass_coefficient"]  # this line's own C_a for its lumped volume
    seg = length / n
    damping = props["damping_ratio"] * 2.0 * seg * math.sqrt(props["ea_N"] * props["mass_kg_m"])
    try:
        springs = b.add_springs(
            nodes[:-1], nodes[1:], component=Component.MOORING, axial_stiffness_N=props["ea_N"],
            tension_only=True, linear_mass_kg_m=props["mass_kg_m"],
            linear_volume_m3_m=props["volume_m3_m"], drag_width_m=props["diameter_m"],
            twine_diameter_m=props["diameter_m"], normal_cd=props["normal_cd"],
            tangential_cd=props["tangential_cd"], reynolds_cd=False,
            rest_length_m=seg, quadratic_stiffness_N=props["ea2_N"],
            axial_damping_Ns=damping)
    finally:
        b.ca_line = ca
    return nodes, springs


def _add_body(b: ModelBuilder, scene: Scene) -> int | None:
    body = scene.moorings.body
    if body is None:
        return None
    rho, g = scene.water.density_kg_m3, scene.water.gravity_m_s2
    p = np.array(body.position_m, float)
    node = int(b.add_nodes([p], Component.SINKER, fixed=body.fixed)[0])
    b.node_sets["moorings.body"] = np.array([node])
    if body.waterplane_area_m2 is None:
        b.add_point_mass(node, body.mass_kg, body.volume_m3,
                         added_mass_coefficient=body.added_mass_coefficient, cda_m2=body.cda_m2)
    else:
        b.add_point_mass(node, body.mass_kg, 0.0, cda_m2=body.cda_m2)
        float_node = int(b.add_nodes([[p[0], p[1], 0.0]], Component.BUOY,
                                     fixed=body.fixed)[0])
        radius = 4.0 * body.volume_m3 / (math.pi * body.waterplane_area_m2)
        # volume 2V, half wet at rest; added mass C_a ρ V while half wet
        b.add_point_mass(float_node, 0.0, 2.0 * body.volume_m3,
                         added_mass_coefficient=body.added_mass_coefficient)
        b.set_wetting_radius([float_node], radius)
        link = -float(p[2])  # body below the surface (loader's cross-check)
        ea = rho * g * body.volume_m3 * link / RIGID_LINK_STRETCH_M
        # pre-stretched by the buoyancy it carries at rest, so the body starts in place. The
        # link is part of the hull, not a line (no line type, no MBL): it carries the float's
        # whole buoyancy, which as MOORING would stand for the lines' largest tension in
        # ``max_tension_by_component_N`` and the extremes; as BUOY it is reported on its own
        b.add_springs([node], [float_node], component=Component.BUOY, axial_stiffness_N=ea,
                      tension_only=False,
                      rest_length_m=link / (1.0 + rho * g * body.volume_m3 / ea))
        b.node_sets["moorings.float"] = np.array([float_node])
        b.info["float_radius_m"] = radius
    if body.steady_load_N is not None:
        b.add_external_force([node], body.steady_load_N)
    return node


def build_moorings(scene: Scene, b: ModelBuilder) -> None:
    """Add the body and every line of ``scene.moorings`` to ``b``; the line ends, springs and
    weights go into ``b.info["moorings"]`` for the tension outputs
    (:func:`taichi_cage.output.mooring_results.end_tensions`)."""
    m = scene.moorings
    rho, g = scene.water.density_kg_m3, scene.water.gravity_m_s2
    bed_z = -scene.water.depth_m if scene.water.depth_m is not None else None
    body_node = _add_body(b, scene)
    info = []
    warnings = b.info.setdefault("warnings", [])
    removed = []
    for k, line in enumerate(m.lines):
        key = f"moorings.lines.{k}"
        name = line_name(k, line.name)
        if not line.enabled:  # a damaged case: the line lost
            removed.append(name)
            continue
        lt = m.line_types[line.line_type]
        props = line_properties(lt, rho, g)
        props["mbl_N"] = minimum_breaking_load_N(lt, props)
        note = (f"moorings.line_types.{line.line_type}.minimum_breaking_load_N: not given "
                f"for this {lt.preset}: the utilisation of its lines is not reported")
        if props["mbl_N"] is None and note not in warnings:
            warnings.append(note)
        a = anchor_position(scene, k)
        anchor = int(b.add_nodes([a], Component.MOORING, fixed=True)[0])
        legs = []
        if line.bridle is not None:
            br = line.bridle
            targets = [_attachment_node(b, leg, f"{key}.bridle.legs.{j}", body_node)
                       for j, leg in enumerate(br.legs)]
            tp = b.positions()[targets]
            c = tp.mean(axis=0)
            toward = np.array([a[0] - c[0], a[1] - c[1], 0.0])
            toward /= max(np.linalg.norm(toward), 1e-12)
            r = float(np.mean(np.linalg.norm(tp - c, axis=1)))
            apex_pos = c + toward * math.sqrt(max(br.leg_length_m**2 - r * r, 0.0))
            top = int(b.add_nodes([apex_pos], Component.MOORING)[0])
            if br.line_type:
                leg_type = m.line_types[br.line_type]
                leg_props = line_properties(leg_type, rho, g)
                leg_props["mbl_N"] = minimum_breaking_load_N(leg_type, leg_props)
            else:
                leg_props = props
            for j, tgt in enumerate(targets):
                check_span(f"{key}.bridle.legs.{j}", br.leg_length_m * (1 + 1e-9),
                           float(np.linalg.norm(b.positions()[tgt] - apex_pos)), leg_props,
                           warnings)
                pos = _shape(apex_pos, b.positions()[tgt], br.leg_segments, br.leg_length_m,
                             leg_props, None)
                lnodes, lsprings = _add_line(b, top, tgt, pos, br.leg_length_m, leg_props)
                legs.append(dict(spring=int(lsprings[-1]), top=int(tgt),
                                 below=int(lnodes[-2]), springs=lsprings.astype(int).tolist(),
                                 mbl_N=leg_props["mbl_N"],
                                 half_weight_N=0.5 * leg_props["weight_N_m"]
                                 * br.leg_length_m / br.leg_segments))
        else:
            top = _attachment_node(b, line.fairlead, f"{key}.fairlead", body_node)
        check_span(key, line.length_m, float(np.linalg.norm(b.positions()[top] - a)), props,
                   warnings)
        pos = _shape(a, b.positions()[top], line.segments, line.length_m, props, bed_z)
        nodes, springs = _add_line(b, anchor, top, pos, line.length_m, props)
        seg = line.length_m / line.segments
        for pt in line.points:
            node = int(nodes[int(round(pt.distance_m / seg))])
            density = pt.density_kg_m3 or CLUMP_DENSITY
            vol = pt.net_force_N / (abs(rho - density) * g)
            radius = (3.0 * vol / (4.0 * math.pi)) ** (1.0 / 3.0)
            b.add_point_mass(node, density * vol, vol, added_mass_coefficient=SPHERE_CA,
                             cda_m2=pt.drag_coefficient * math.pi * radius * radius)
        b.node_sets[f"moorings.{name}.all"] = nodes.copy()
        b.node_sets[f"moorings.{name}.fairlead"] = np.array([top])
        b.node_sets[f"moorings.{name}.anchor"] = np.array([anchor])
        half = 0.5 * props["weight_N_m"] * seg
        info.append(dict(name=name, anchor=anchor, anchor_next=int(nodes[1]),
                         anchor_spring=int(springs[0]), top=int(top), top_below=int(nodes[-2]),
                         top_spring=int(springs[-1]), half_weight_N=half,
                         anchor_on_seabed=bed_z is not None and abs(a[2] - bed_z) < 1e-6,
                         legs=legs, length_m=line.length_m, weight_N_m=props["weight_N_m"],
                         ea_N=props["ea_N"], mbl_N=props["mbl_N"],
                         springs=springs.astype(int).tolist()))
    b.info["moorings"] = info
    b.info["removed_mooring_lines"] = removed


#: the line builders other components reuse (the farm's frame ropes, downlines, bridles and
#: anchor lines, :mod:`taichi_cage.builders.farm`)
line_shape = _shape
add_line = _add_line

__all__ = ["add_line", "anchor_position", "build_moorings", "chain_mbl_N", "line_properties",
           "line_shape"]
