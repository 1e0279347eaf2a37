"""Builder of a cylindrical gravity cage (002 Table 1 and Fig. 1; 000 §2.1).

Layout (z up, z = 0 the water surface, cage axis on z):

* side net: ``meshes_deep + 1`` rings × ``meshes_around`` columns of grouped virtual knots on the
  cylinder of ``diameter_m``; ring 0 (z = 0) is laced to the fixed upper rim;
* bottom net: ``bottom_meshes_radial - 1`` concentric rings plus a centre node, sharing the
  side net's lowest ring; the bottom sinkers hang at the centre (002: 2 × 245.3 N);
* side ropes along ``count`` equally spaced columns, from the upper rim down to the lower edge;
* lacing from every knot of the net's lower edge to the lower rim below it;
* the lower rim: a steel tube on its own circle, as a lattice of cuboids with edge and diagonal
  springs (000 §2.1.1, 002 Fig. 4), carrying its weight in water;
* the upper rim's tubes as fixed drawing-only rings (002 holds the rim fixed), or, with
  ``cage.upper_rim.free``, a floating collar: HDPE pipes as lattice beams on the surface,
  joined by brackets, the net's top ring laced to the inner pipe (:func:`_build_collar`).

Mesh grouping (000 §2.1.1): the side net is hung square, real bar ``l``. A virtual horizontal bar
of length ``Lh`` in a band of height ``Lv`` stands for ``n_p = Lv / l`` real twines in parallel:
stiffness ``n_p EA_eff / Lh``, projected width ``n_p d``, twine mass ``n_p ρ A`` per metre. The
boundary rows and rings carry half a band. The totals (twine length, mass, weight in water,
projected area) equal the real net's; effective area and modulus are 60 % each (000).
"""

from __future__ import annotations

import math

import numpy as np

from ..components import Component
from ..model import Model
from ..scene.schema import Scene, Twine
from .counts import bracket_count, side_rope_count
from .model import ModelBuilder

#: 000 §2.1: effective area and effective modulus of netting and rope are each 60 % of nominal
EFFECTIVE_FRACTION = 0.6


def twine_effective_ea(diameter_m: float, youngs_modulus_pa: float) -> float:
    area = math.pi * diameter_m**2 / 4
    return (EFFECTIVE_FRACTION * youngs_modulus_pa) * (EFFECTIVE_FRACTION * area)


def fouling_per_twine_metre(twine: Twine, water_density: float = 1025.0,
                            gravity: float = 9.81) -> tuple[float, float]:
    """(mass, displaced volume) of the twine's fouling per metre of real twine: square-hung
    netting has 2/l metres of twine per m² (two bars of length l per l² mesh), so a growth of
    m kg/m² is m l / 2 per metre; its volume (m g − W) / (ρ g) per m², W its weight in water
    (None: neutrally buoyant, W = 0)."""
    f = twine.fouling
    if f.mass_kg_m2 <= 0 and not f.weight_in_water_N_m2:
        return 0.0, 0.0
    w = f.weight_in_water_N_m2 or 0.0
    per_m = twine.mesh_bar_m / 2
    return (f.mass_kg_m2 * per_m,
            max(f.mass_kg_m2 * gravity - w, 0.0) / (water_density * gravity) * per_m)


def net_line_props(twine: Twine, n_parallel, water_density: float = 1025.0,
                    gravity: float = 9.81):
    """Per-virtual-bar properties for ``n_parallel`` real twines side by side: the clean
    twine's stiffness; its mass and volume plus its fouling's; drag on the fouled diameter
    (:attr:`~taichi_cage.scene.schema.Twine.fouled_diameter_m`, the Reynolds number's too)."""
    area = math.pi * twine.diameter_m**2 / 4
    n_parallel = np.asarray(n_parallel, dtype=float)
    foul_mass, foul_volume = fouling_per_twine_metre(twine, water_density, gravity)
    d_drag = twine.fouled_diameter_m
    return dict(
        axial_stiffness_N=n_parallel * twine_effective_ea(twine.diameter_m,
                                                          twine.youngs_modulus_Pa),
        linear_mass_kg_m=n_parallel * (twine.density_kg_m3 * area + foul_mass),
        linear_volume_m3_m=n_parallel * (area + foul_volume),
        drag_width_m=n_parallel * d_drag,
        twine_diameter_m=d_drag,
        tension_only=True,
        reynolds_cd=True,
    )


def _rope_props(diameter_m, density, modulus):
    area = math.pi * diameter_m**2 / 4
    return dict(
        axial_stiffness_N=twine_effective_ea(diameter_m, modulus),
        linear_mass_kg_m=density * area,
        linear_volume_m3_m=area,
        drag_width_m=diameter_m,
        twine_diameter_m=diameter_m,
        tension_only=True,
        reynolds_cd=True,
    )


def knots_per_virtual_knot(twine: Twine, area_m2) -> np.ndarray:
    """Real knots a virtual knot stands for: one knot per l² of square-hung netting."""
    return np.asarray(area_m2) / twine.mesh_bar_m**2


def cylinder_net(b: ModelBuilder, radius: float, height: float, na: int, nd: int, twine: Twine,
                 component: Component, hyd, angle_offset: float = 0.0,
                 top_fixed: bool = True, water=None) -> np.ndarray:
    """Square-hung cylindrical net from z = 0 down to −height, top ring fixed (laced to the
    upper rim; free with ``top_fixed=False``, for a floating collar), grouped into ``na`` ×
    ``nd`` virtual meshes, its columns turned by ``angle_offset`` of a column; returns node ids
    (nd+1, na).
    Adds the bars, knots (if any) and the panels (for shielding, contact and drawing)."""
    theta = 2 * math.pi * (np.arange(na) + angle_offset) / na
    z = -height * np.arange(nd + 1) / nd
    tt, zz = np.meshgrid(theta, z)  # (nd+1, na)
    pos = np.stack([radius * np.cos(tt), radius * np.sin(tt), zz], axis=-1).reshape(-1, 3)
    fixed = np.zeros((nd + 1, na), bool)
    fixed[0] = top_fixed  # laced to the upper rim, held fixed as in 002
    ids = b.add_nodes(pos, component, fixed=fixed.ravel()).reshape(nd + 1, na)
    Lh = 2 * radius * math.sin(math.pi / na)  # chord between columns
    Lv = height / nd
    drag = dict(normal_cd=hyd.normal_drag_coefficient,
                tangential_cd=hyd.tangential_drag_coefficient,
                reynolds_cd=hyd.twine_drag == "reynolds")
    # horizontal bars: ring k, columns j → j+1; band height Lv (half at the top and bottom rows)
    band = np.full(nd + 1, Lv)
    band[[0, -1]] = Lv / 2
    wg = (water.density_kg_m3, water.gravity_m_s2) if water is not None else (1025.0, 9.81)
    props = net_line_props(twine, np.repeat(band / twine.mesh_bar_m, na), *wg)
    props.update(drag)
    b.add_springs(ids.ravel(), np.roll(ids, -1, axis=1).ravel(), component=component, **props)
    # vertical bars: column j, ring k → k+1; band width Lh
    props = net_line_props(twine, Lh / twine.mesh_bar_m, *wg)
    props.update(drag)
    b.add_springs(ids[:-1, :].ravel(), ids[1:, :].ravel(), component=component, **props)
    # knots: one real knot per l² of netting, grouped onto the virtual knots
    if twine.knot_diameter_m > 0:
        node_area = np.outer(band, np.full(na, Lh)).ravel()
        n_knots = knots_per_virtual_knot(twine, node_area)
        vol_knot = math.pi * twine.knot_diameter_m**3 / 6
        b.add_point_mass(ids.ravel(), n_knots * vol_knot * twine.density_kg_m3,
                         n_knots * vol_knot,
                         cda_m2=hyd.knot_drag_coefficient * n_knots * math.pi
                         * twine.knot_diameter_m**2 / 4)
    b.add_triangles(quad_triangles([ids[k] for k in range(nd + 1)]), twine.fouled_solidity,
                    component)
    return ids


def quad_triangles(rings: list[np.ndarray]) -> np.ndarray:
    """Two triangles per quad between consecutive rings of nodes (a ring may be one repeated
    node: the quad then degenerates to one triangle). The diagonal alternates like a
    checkerboard, so with an even number of columns the panels are mirror-symmetric about the
    current axis (one fixed diagonal breaks the symmetry of contact and shielding). Wound so
    that −(b−a)×(c−a) points out of the cage."""
    tris = []
    for k in range(len(rings) - 1):
        upper, lower = rings[k], rings[k + 1]
        na = len(upper)
        for j in range(na):
            j1 = (j + 1) % na
            a, b_, c, d = upper[j], upper[j1], lower[j1], lower[j]
            pair = [(a, b_, c), (a, c, d)] if (k + j) % 2 == 0 else [(a, b_, d), (b_, c, d)]
            tris += [t for t in pair if len(set(t)) == 3]
    return np.array(tris, dtype=np.int64)


def build_cage(scene: Scene, b: ModelBuilder | None = None) -> Model | ModelBuilder:
    """Build the cage of ``scene``; returns a Model (or extends the given builder)."""
    own = b is None
    hyd = scene.hydrodynamics
    if own:
        b = ModelBuilder(scene.water.density_kg_m3, hyd.added_mass_coefficient)
    c = scene.cage
    R, H = c.diameter_m / 2, c.depth_m
    na, nd, nb = c.meshes_around, c.meshes_deep, c.bottom_meshes_radial
    net = c.net
    ct = hyd.tangential_drag_coefficient
    cn = hyd.normal_drag_coefficient
    use_re = hyd.twine_drag == "reynolds"
    sn = net.fouled_solidity  # the shielding's: fouling closes the meshes

    # ---------------------------------------------------------- side net
    theta = 2 * math.pi * np.arange(na) / na
    free_collar = c.upper_rim.free
    side = cylinder_net(b, R, H, na, nd, net, Component.CAGE_NET, hyd, top_fixed=not free_collar,
                        water=scene.water)
    Lh = 2 * R * math.sin(math.pi / na)  # chord between columns
    Lv = H / nd
    rings = [side[k] for k in range(nd + 1)]
    b.node_sets["cage_net.top_ring"] = side[0].copy()
    b.node_sets["cage_net.lower_edge"] = side[-1].copy()
    b.node_sets["cage_net.all"] = side.ravel().copy()

    # -------------------------------------------------------- bottom net
    if c.bottom_net:
        rings += _build_bottom_net(b, scene, side, theta)
    b.volume_rings = np.stack(rings).astype(np.int64)
    es = c.lower_edge_sinkers
    if es.count > 0 and es.weight_in_water_N > 0:
        _add_sinker_load(b, side[-1], es.count * es.weight_in_water_N, es, scene)

    # -------------------------------------------------------- side ropes
    station_cols = np.zeros(0, dtype=np.int64)
    n_ropes = side_rope_count(scene)  # at most na: refused above it (checks/limits.py)
    if n_ropes > 0:
        station_cols = np.unique(np.round(np.arange(n_ropes) * na
                                          / n_ropes).astype(np.int64) % na)
        r = c.side_ropes
        props = _rope_props(r.diameter_m, r.density_kg_m3, r.youngs_modulus_Pa)
        props.update(normal_cd=cn, tangential_cd=ct, reynolds_cd=use_re)
        b.add_springs(side[:-1, station_cols].ravel(), side[1:, station_cols].ravel(),
                      component=Component.ROPE, **props)
        b.node_sets["side_ropes.stations"] = side[-1, station_cols].copy()

    # --------------------------------------------------------- lower rim
    lr = c.lower_rim
    if lr.enabled:
        rim = _build_lower_rim(b, scene, R)
        # lacing: each lower-edge knot to the two upper corners of the rim station below it
        r = c.lacing_ropes
        props = _rope_props(r.diameter_m, r.density_kg_m3, r.youngs_modulus_Pa)
        props.update(normal_cd=cn, tangential_cd=ct, reynolds_cd=use_re)
        for corner in ("upper_inner", "upper_outer"):
            b.add_springs(side[-1], rim[corner], component=Component.ROPE, **props)
        b.node_sets["lower_rim.all"] = rim["all"]

    # --------------------------------------------------------- upper rim
    if free_collar:
        r = c.lacing_ropes
        lacing = _rope_props(r.diameter_m, r.density_kg_m3, r.youngs_modulus_Pa)
        lacing.update(normal_cd=cn, tangential_cd=ct, reynolds_cd=use_re)
        _build_collar(b, scene, theta, side[0], lacing)
    for t, tube in enumerate([] if free_collar else c.upper_rim.tubes):
        rr = tube.circle_diameter_m / 2
        ring = b.add_nodes(np.stack([rr * np.cos(theta), rr * np.sin(theta), np.zeros(na)], -1),
                           Component.UPPER_RIM, fixed=True)
        b.add_springs(ring, np.roll(ring, -1), component=Component.UPPER_RIM,
                      axial_stiffness_N=1.0, tension_only=False)
        b.node_sets[f"upper_rim.tube{t}"] = ring

    b.info.update(
        cage_radius_m=R, cage_depth_m=H, meshes_around=na, meshes_deep=nd,
        bottom_meshes_radial=nb, net_solidity=sn,
        virtual_mesh_m=(Lh, Lv),
    )
    return b.finish() if own else b


def _build_bottom_net(b: ModelBuilder, scene: Scene, side: np.ndarray,
                      theta: np.ndarray) -> list[np.ndarray]:
    """The bottom panel: node rings inside the side net's lower edge, circumferential and radial
    bars (hung with ``cage.bottom_net_slack``), knots, panels, bottom sinkers; returns the rings."""
    c, hyd = scene.cage, scene.hydrodynamics
    R, H = c.diameter_m / 2, c.depth_m
    na, nb = c.meshes_around, c.bottom_meshes_radial
    net = c.net
    cn, ct = hyd.normal_drag_coefficient, hyd.tangential_drag_coefficient
    use_re = hyd.twine_drag == "reynolds"
    wg = (scene.water.density_kg_m3, scene.water.gravity_m_s2)
    sn = net.fouled_solidity
    radii = R * (1 - np.arange(1, nb) / nb)  # inner rings (outer ring = side lower edge)
    bt, br = np.meshgrid(theta, radii)
    bpos = np.stack([br * np.cos(bt), br * np.sin(bt), np.full_like(br, -H)], -1)
    bottom = b.add_nodes(bpos.reshape(-1, 3), Component.BOTTOM_NET).reshape(nb - 1, na)
    centre = b.add_nodes([[0.0, 0.0, -H]], Component.BOTTOM_NET)[0]
    all_r = np.concatenate([[R], radii, [0.0]])  # ring radii from the rim to the centre
    ring_nodes = [side[-1]] + [bottom[k] for k in range(nb - 1)]
    dr = R / nb
    # circumferential bars on ring r (r > 0): band of radial width dr (half at the rim ring)
    for k, nodes in enumerate(ring_nodes):
        width = dr / 2 if k == 0 else dr
        props = net_line_props(net, width / net.mesh_bar_m, *wg)
        props.update(normal_cd=cn, tangential_cd=ct, reynolds_cd=use_re)
        b.add_springs(nodes, np.roll(nodes, -1), component=Component.BOTTOM_NET, **props)
    # radial bars between consecutive rings and into the centre; band = arc at mid-radius
    for k in range(nb):
        inner = ring_nodes[k + 1] if k + 1 < nb else np.full(na, centre)
        r_mid = 0.5 * (all_r[k] + all_r[k + 1])
        arc = 2 * math.pi * r_mid / na
        props = net_line_props(net, arc / net.mesh_bar_m, *wg)
        props.update(normal_cd=cn, tangential_cd=ct, reynolds_cd=use_re)
        flat = np.linalg.norm(b.positions()[inner] - b.positions()[ring_nodes[k]], axis=1)
        b.add_springs(ring_nodes[k], inner, component=Component.BOTTOM_NET,
                      rest_length_m=flat * (1 + c.bottom_net_slack), **props)
    if net.knot_diameter_m > 0:
        # annulus areas around each inner ring node and the centre
        area = [math.pi * ((r + dr / 2) ** 2 - (r - dr / 2) ** 2) / na for r in radii]
        n_knots = knots_per_virtual_knot(net, np.repeat(area, na))
        vol_knot = math.pi * net.knot_diameter_m**3 / 6
        b.add_point_mass(bottom.ravel(), n_knots * vol_knot * net.density_kg_m3,
                         n_knots * vol_knot,
                         cda_m2=hyd.knot_drag_coefficient * n_knots * math.pi
                         * net.knot_diameter_m**2 / 4)
    tris = quad_triangles(ring_nodes + [np.full(na, centre)])
    b.add_triangles(tris, sn, Component.BOTTOM_NET)
    b.node_sets["bottom_net.centre"] = np.array([centre])
    # bottom sinkers at the centre (002: two 245.3 N weights)
    s = c.bottom_sinkers
    if s.count > 0 and s.weight_in_water_N > 0:
        _add_sinker_load(b, np.array([centre]), s.count * s.weight_in_water_N, s, scene)
    return [bottom[k] for k in range(nb - 1)] + [np.full(na, centre)]


def _add_sinker_load(b: ModelBuilder, nodes, total_weight_in_water_N, s, scene):
    """Hang point sinkers of the given total weight in water on ``nodes`` (equal shares)."""
    rho_w, g = scene.water.density_kg_m3, scene.water.gravity_m_s2
    w_each = total_weight_in_water_N / len(nodes)
    mass = w_each / (g * (1 - rho_w / s.density_kg_m3))
    vol = mass / s.density_kg_m3
    n_bodies = total_weight_in_water_N / max(s.weight_in_water_N, 1e-300) / len(nodes)
    cda = s.drag_coefficient * n_bodies * math.pi * s.diameter_m**2 / 4
    b.add_point_mass(nodes, mass, vol, cda_m2=cda)


def _lattice_ring(b: ModelBuilder, radius: float, zc: float, theta: np.ndarray, a: float,
                  ea_edge: float, component: Component, edge_drag: dict | None = None,
                  cd: tuple[float, float] = (1.2, 0.1)) -> tuple[np.ndarray, float]:
    """A tube along the circle of ``radius`` at height ``zc`` as cuboids (000 §2.1.1, 002
    Fig. 4): four corner nodes per station (angles ``theta``) on a square of side ``a`` in the
    station's radial-vertical plane; four longitudinal edge springs of stiffness ``ea_edge``
    per segment (carrying ``edge_drag``, if given), the station's square and its diagonals, and
    both diagonals of each long face.

    Edge springs carry the tube's bending stiffness: four edges at (±a/2, ±a/2) give
    I = EA_e a² / E about either axis of the section, so EA_e = E I / a². Station and diagonal
    springs only keep the section's shape: they get the same stiffness k as an edge spring of
    the segment (not the same EA), so a small section does not dictate the time step. All
    lattice springs take compression. Returns the corners (4, na): upper-inner, upper-outer,
    lower-outer, lower-inner; and k.
    """
    na = len(theta)
    seg_len = 2 * radius * math.sin(math.pi / na)
    offsets = [(-a / 2, a / 2), (a / 2, a / 2), (a / 2, -a / 2), (-a / 2, -a / 2)]  # (dr, dz)
    corners = []
    for dr, dz in offsets:
        rr = radius + dr
        corners.append(b.add_nodes(np.stack([rr * np.cos(theta), rr * np.sin(theta),
                                             np.full(na, zc + dz)], -1), component))
    cor = np.stack(corners)
    k_edge = ea_edge / seg_len
    nxt = np.roll(cor, -1, axis=1)
    common = dict(component=component, tension_only=False, reynolds_cd=False,
                  normal_cd=cd[0], tangential_cd=cd[1])
    b.add_springs(cor.ravel(), nxt.ravel(), axial_stiffness_N=ea_edge, **(edge_drag or {}),
                  **common)
    pos = b.positions()
    # station squares and their diagonals
    pairs = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)]
    si = np.concatenate([cor[p] for p, _ in pairs])
    sj = np.concatenate([cor[q] for _, q in pairs])
    length = np.linalg.norm(pos[sj] - pos[si], axis=1)
    b.add_springs(si, sj, axial_stiffness_N=k_edge * length, **common)
    # both diagonals of each long face
    faces = [(0, 1), (1, 2), (2, 3), (3, 0)]
    di = np.concatenate([cor[p] for p, q in faces] + [cor[q] for p, q in faces])
    dj = np.concatenate([nxt[q] for p, q in faces] + [nxt[p] for p, q in faces])
    length = np.linalg.norm(pos[dj] - pos[di], axis=1)
    b.add_springs(di, dj, axial_stiffness_N=k_edge * length, **common)
    return cor, k_edge


def _build_lower_rim(b: ModelBuilder, scene: Scene, net_radius: float) -> dict:
    """Steel tube as cuboids (:func:`_lattice_ring`) of side ``a`` (``lattice_size_m``).

    The edge springs give the tube's EI as a solid round bar of diameter D (times the bending
    factor f): EA_e = f E π D⁴ / (64 a²). The lattice's axial stiffness 4 EA_e is below the
    tube's E A, which only matters for hoop strains far below any that change the cage's
    shape. The rim's weight in water is shared equally by its nodes; its mass follows from the
    steel density. The longitudinal edges carry the drag of the tube (projected width D shared
    by four edges).
    """
    c = scene.cage
    lr = c.lower_rim
    na = c.meshes_around
    Rr = (lr.circle_diameter_m or c.diameter_m) / 2
    D = lr.tube_diameter_m
    seg_len = 2 * Rr * math.sin(math.pi / na)
    a = lr.lattice_size_m or seg_len / 2
    # upper face one tube diameter (or ``hang_length_m``) below the net's lower edge
    zc = -c.depth_m - 0.5 * a - (lr.hang_length_m if lr.hang_length_m is not None else D)
    th = 2 * math.pi * np.arange(na) / na
    ea_edge = lr.bending_stiffness_factor * lr.youngs_modulus_Pa * math.pi * D**4 / (64 * a * a)
    cor, _ = _lattice_ring(b, Rr, zc, th, a, ea_edge, Component.LOWER_RIM,
                           edge_drag=dict(drag_width_m=D / 4, twine_diameter_m=D),
                           cd=(lr.drag_coefficient, 0.0))
    # weight in water and mass
    rho_w, g = scene.water.density_kg_m3, scene.water.gravity_m_s2
    mass_total = lr.weight_in_water_N / (g * (1 - rho_w / lr.density_kg_m3))
    vol_total = mass_total / lr.density_kg_m3
    n = cor.size
    b.add_point_mass(cor.ravel(), mass_total / n, vol_total / n, added_mass_coefficient=1.0)
    return {"all": cor.ravel().copy(), "upper_inner": cor[0].copy(), "upper_outer": cor[1].copy()}


def _build_collar(b: ModelBuilder, scene: Scene, theta: np.ndarray, net_top: np.ndarray,
                  lacing: dict) -> None:
    """Free floating collar: each tube of ``cage.upper_rim`` an HDPE pipe beam on the stations
    ``theta`` (the net's columns), the tubes joined by brackets, the net's top ring laced to the
    inner tube.

    Per tube (outer diameter D, wall t, inner diameter d = D − 2t, lattice side a ≥ D):
    * a :func:`_lattice_ring` centred on the still-water surface whose edges give the pipe's
      EI, EA_e = E π (D⁴ − d⁴) / (64 a²);
    * a centre-line node per station, tied to its station's corners by shape-keeping springs,
      and centre-line springs of the rest of the pipe's axial stiffness, E A_wall − 4 EA_e, so
      the beam's EA and EI are both the pipe's. The centre-line springs carry the pipe's drag
      (width D, 001 §2.3.1: C_Dn = 0.6, C_Dt = 0.1) and the centre nodes its displaced volume
      π D² / 4 per metre with added mass C_m ρ V (C_mn = C_mv = 0.2), all scaled by the
      submerged circular segment of the pipe (wetting radius D / 2, 001 eqs. 19-26): 000's
      corner points would each see their own height, but a pipe is buoyant by the segment
      below its axis, whatever lattice carries its stiffness;
    * the pipe's mass ρ_p π (D² − d²) / 4 per metre split between the corners (fraction
      φ = (R² + r²) / a², R, r its outer and inner radii) and the centre node (1 − φ), so the
      section's mass moment of inertia about the pipe axis is the pipe's, (m / 2)(R² + r²).
    Brackets (stanchions) join consecutive tubes, inner to outer, at every
    ``bracket_spacing_m`` of the inner tube (every station by default): centre to centre,
    corner to matching corner, and the two diagonals of the radial-vertical plane, as
    shape-keeping springs (the stiffness of the softer tube's station springs). The net's top
    ring is laced to the inner tube's centre nodes by lacing ropes (``cage.lacing_ropes``), or
    shares them when the inner tube's circle is the net's.
    """
    c = scene.cage
    rim = c.upper_rim
    na = len(theta)
    R = c.diameter_m / 2
    E, rho_p = rim.youngs_modulus_Pa, rim.density_kg_m3
    order = sorted(range(len(rim.tubes)), key=lambda t: rim.tubes[t].circle_diameter_m)
    tubes = []
    all_nodes = []
    mass_total = vol_total = 0.0
    for rank, t in enumerate(order):
        tube = rim.tubes[t]
        Rr = tube.circle_diameter_m / 2
        D = tube.tube_diameter_m
        d = D - 2 * tube.wall_m()
        a = rim.lattice_size_m or D
        seg_len = 2 * Rr * math.sin(math.pi / na)
        area_wall = math.pi * (D * D - d * d) / 4
        ea_edge = E * math.pi * (D**4 - d**4) / (64 * a * a)
        cor, k = _lattice_ring(b, Rr, 0.0, theta, a, ea_edge, Component.UPPER_RIM)
        if rank == 0 and abs(Rr - R) < 1e-6:
            centre = net_top.copy()  # the net's top ring is sewn onto the pipe
        else:
            centre = b.add_nodes(np.stack([Rr * np.cos(theta), Rr * np.sin(theta),
                                           np.zeros(na)], -1), Component.UPPER_RIM)
        pos = b.positions()
        si = np.concatenate([centre] * 4)
        sj = cor.ravel()
        spoke = np.linalg.norm(pos[sj] - pos[si], axis=1)
        b.add_springs(si, sj, component=Component.UPPER_RIM, tension_only=False,
                      axial_stiffness_N=k * spoke)
        b.add_springs(centre, np.roll(centre, -1), component=Component.UPPER_RIM,
                      tension_only=False, axial_stiffness_N=max(E * area_wall - 4 * ea_edge, 0.0),
                      drag_width_m=D, twine_diameter_m=D, normal_cd=rim.normal_drag_coefficient,
                      tangential_cd=rim.tangential_drag_coefficient, reynolds_cd=False)
        m_station = rho_p * area_wall * seg_len
        phi = ((D / 2) ** 2 + (d / 2) ** 2) / (a * a)
        v_station = math.pi * D * D / 4 * seg_len
        b.add_point_mass(cor.ravel(), phi * m_station / 4, 0.0, added_mass_coefficient=0.0)
        b.add_point_mass(centre, (1 - phi) * m_station, v_station,
                         added_mass_coefficient=rim.added_mass_coefficient)
        b.set_wetting_radius(centre, D / 2)
        mass_total += m_station * na
        vol_total += v_station * na
        nodes = np.concatenate([centre, cor.ravel()])
        all_nodes.append(nodes)
        b.node_sets[f"collar.tube{t}"] = centre.copy()
        b.node_sets[f"upper_rim.tube{t}"] = centre.copy()
        tubes.append(dict(centre=centre, cor=cor, k=k, radius=Rr))
    inner = tubes[0]
    stations = _add_brackets(b, scene, tubes)
    # lacing: each knot of the net's top ring to the inner tube at its station
    if not np.array_equal(inner["centre"], net_top):
        b.add_springs(net_top, inner["centre"], component=Component.ROPE, **lacing)
    b.node_sets["collar.all"] = np.concatenate(all_nodes)
    b.node_sets["collar.centreline"] = np.concatenate([t["centre"] for t in tubes])
    b.node_sets["collar.inner"] = tubes[0]["centre"].copy()
    b.node_sets["collar.outer"] = tubes[-1]["centre"].copy()  # by angle from +x, as theta
    b.node_sets["collar.brackets"] = tubes[0]["centre"][stations].copy()
    b.info.update(collar_mass_kg=mass_total, collar_displaced_volume_m3=vol_total,
                  collar_brackets=len(stations))


def _add_brackets(b: ModelBuilder, scene: Scene, tubes: list[dict]) -> np.ndarray:
    """Brackets between consecutive collar tubes (:func:`_build_collar`) at the inner tube's
    stations every ``bracket_spacing_m`` (every station by default); returns those stations."""
    na = len(tubes[0]["centre"])
    n_br = bracket_count(scene)  # refused above na by the scene's checks (checks/limits.py)
    if n_br is None:
        stations = np.arange(na)
    else:
        stations = np.unique(np.round(np.arange(n_br) * na / n_br).astype(np.int64) % na)
    for ti_, to in zip(tubes[:-1], tubes[1:], strict=True):
        k = min(ti_["k"], to["k"])
        pi_ = [ti_["centre"]] + [ti_["cor"][q] for q in range(4)] + [ti_["cor"][1],
                                                                   ti_["cor"][2]]
        po = [to["centre"]] + [to["cor"][q] for q in range(4)] + [to["cor"][3], to["cor"][0]]
        si = np.concatenate([p[stations] for p in pi_])
        sj = np.concatenate([p[stations] for p in po])
        pos = b.positions()
        length = np.linalg.norm(pos[sj] - pos[si], axis=1)
        b.add_springs(si, sj, component=Component.UPPER_RIM, tension_only=False,
                      axial_stiffness_N=k * length)
    return stations
