"""Builder of a farm (``farm:``, numpy only): the grid's frame ropes and buoys, the anchor
lines, and every cage at its cell's centre, its collar tied to the cell's corners by
bridles, all in one :class:`ModelBuilder`, so the solvers and the ray-traced shielding see
the whole farm (layout: :mod:`taichi_cage.scene.farm_schema`).

* the grid's nodes are free nodes at ``frame_depth_m``; the frame ropes, downlines, bridles
  and anchor lines are the moorings' lumped-mass lines
  (:func:`~taichi_cage.builders.mooring.add_line`, their start shapes
  :func:`~taichi_cage.builders.mooring.line_shape`, their material
  :func:`~taichi_cage.builders.mooring.line_properties`);
* a buoy is a node at the surface above its grid node, the downline between them of length
  ``frame_depth_m``: mass and displaced volume from its net buoyancy and size, sphere drag and
  added mass, its buoyancy by its wetted circular segment (``set_wetting_radius``);
* each cage is :func:`~taichi_cage.builders.cage.build_cage`'s, built about the origin and
  moved to its cell's centre; its node sets are renamed ``farm.<cage>.<set>``;
* the anchor lines join ``Model.info["moorings"]`` in the moorings' own record, so their
  fairlead and anchor tensions, utilisation and uplift are the moorings' outputs
  (:mod:`taichi_cage.output.mooring_results`); the rest of the farm (cages' nodes and
  rings, buoys, bridles, frame ropes, grid nodes) is in ``Model.info["farm"]``.
"""

from __future__ import annotations

import math

import numpy as np

from ..components import Component
from ..scene.errors import SceneError
from ..scene.farm_schema import (
    anchor_line_length,
    anchor_line_name,
    anchor_xyz,
    cage_name,
    cell_centre_xy,
    corner_of,
    grid_node_xy,
    occupied_cells,
)
from ..scene.schema import Scene
from .cage import build_cage
from .model import ModelBuilder
from .mooring import (
    add_line,
    check_span,
    line_properties,
    line_shape,
    minimum_breaking_load_N,
)

#: potential-flow added mass of a sphere
SPHERE_CA = 0.5


def _props(scene: Scene, type_name: str) -> dict:
    lt = scene.moorings.line_types[type_name]
    props = line_properties(lt, scene.water.density_kg_m3, scene.water.gravity_m_s2)
    props["mbl_N"] = minimum_breaking_load_N(lt, props)
    return props


def _line(b: ModelBuilder, start: int, end: int, length: float, segments: int, props: dict,
          bed_z: float | None) -> tuple[np.ndarray, np.ndarray]:
    pos = line_shape(b.positions()[start], b.positions()[end], segments, length, props, bed_z)
    return add_line(b, start, end, pos, length, props)


def _grid(b: ModelBuilder, scene: Scene) -> tuple[np.ndarray, list[dict]]:
    """Grid nodes (rows + 1, columns + 1) and the frame ropes between neighbours."""
    g = scene.farm.grid
    xy = [grid_node_xy(g, i, j) for i in range(g.rows + 1) for j in range(g.columns + 1)]
    pos = [(x, y, -g.frame_depth_m) for x, y in xy]
    nodes = b.add_nodes(pos, Component.MOORING).reshape(g.rows + 1, g.columns + 1)
    ropes = []
    if g.frame_line_type is None:
        return nodes, ropes
    props = _props(scene, g.frame_line_type)
    pairs = [((i, j), (i, j + 1)) for i in range(g.rows + 1) for j in range(g.columns)]
    pairs += [((i, j), (i + 1, j)) for i in range(g.rows) for j in range(g.columns + 1)]
    for a, c in pairs:
        _, springs = _line(b, int(nodes[a]), int(nodes[c]), g.cell_size_m, g.frame_segments,
                           props, None)
        name = f"frame_{a[0]}_{a[1]}_{c[0]}_{c[1]}"
        ropes.append(dict(name=name, springs=springs.astype(int).tolist(),
                          mbl_N=props["mbl_N"]))
    return nodes, ropes


def _buoys(b: ModelBuilder, scene: Scene, grid: np.ndarray) -> list[dict]:
    """A surface buoy on a downline above every grid node (see the module doc)."""
    f = scene.farm
    spec = f.buoys
    if spec is None:
        return []
    rho, g = scene.water.density_kg_m3, scene.water.gravity_m_s2
    props = _props(scene, spec.line_type or f.grid.frame_line_type)
    volume = math.pi * spec.diameter_m**3 / 6
    mass = rho * volume - spec.net_buoyancy_N / g
    out = []
    for (i, j), node in np.ndenumerate(grid):
        x, y, _ = b.positions()[node]
        buoy = int(b.add_nodes([(x, y, 0.0)], Component.BUOY)[0])
        b.add_point_mass(buoy, mass, volume, added_mass_coefficient=SPHERE_CA,
                         cda_m2=spec.drag_coefficient * math.pi * spec.diameter_m**2 / 4)
        b.set_wetting_radius([buoy], spec.diameter_m / 2)
        # the downline is a rope of a line type (EA, MBL) like the frame ropes and anchor
        # lines, so its springs are MOORING (``add_line``): they count in the lines' largest
        # tension (``max_tension_by_component_N.mooring``); each downline's own pull is the
        # farm's ``downline_tension_N``
        _, springs = _line(b, int(node), buoy, f.grid.frame_depth_m, spec.line_segments, props,
                           None)
        name = f"buoy_{i}_{j}"
        b.node_sets[f"farm.{name}"] = np.array([buoy])
        out.append(dict(name=name, node=buoy, radius_m=spec.diameter_m / 2,
                        downline=springs.astype(int).tolist()))
    return out


def _cage(b: ModelBuilder, scene: Scene, r: int, c: int, cell) -> dict:
    """The template cage (with the cell's net, if it has one) at the cell's centre."""
    cell_scene = scene
    if cell is not None and cell.net is not None:
        cell_scene = scene.model_copy(update={
            "cage": scene.cage.model_copy(update={"net": cell.net})})
    first = b.n_nodes
    build_cage(cell_scene, b)
    cx, cy = cell_centre_xy(scene.farm.grid, r, c)
    b.translate_nodes(first, (cx, cy, 0.0))
    name = cage_name(r, c)
    for key in [k for k in b.node_sets if not k.startswith("farm.")]:  # this cage's sets
        b.node_sets[f"farm.{name}.{key}"] = b.node_sets.pop(key)
    rings = b.volume_rings
    b.volume_rings = None
    return dict(name=name, cell=[r, c], centre_m=[cx, cy], first=first, last=b.n_nodes,
                rings=rings.tolist(), depth_m=cell_scene.cage.depth_m)


def _bridles(b: ModelBuilder, scene: Scene, grid: np.ndarray, cage: dict,
             warnings: list[str]) -> list[dict]:
    """One leg per ``farm.bridles.angles_deg`` from the collar node nearest in angle to the
    cell corner nearest in direction."""
    br = scene.farm.bridles
    props = _props(scene, br.line_type)
    r, c = cage["cell"]
    key = f"farm.{cage['name']}.{br.node_set}"
    ring = b.node_sets.get(key)
    if ring is None:
        have = ", ".join(sorted(k.split(".", 2)[2] for k in b.node_sets
                                if k.startswith(f"farm.{cage['name']}.")))
        raise SceneError(f"farm.bridles.node_set: the cage has no node set {br.node_set!r} "
                         f"(have: {have})")
    p = b.positions()[ring]
    ang = np.degrees(np.arctan2(p[:, 1] - cage["centre_m"][1], p[:, 0] - cage["centre_m"][0]))
    out = []
    for k, angle in enumerate(br.angles_deg):
        diff = np.abs((ang - angle + 180.0) % 360.0 - 180.0)
        collar = int(ring[int(np.argmin(diff))])
        di, dj = corner_of(angle)
        corner = int(grid[r + di, c + dj])
        chord = float(np.linalg.norm(b.positions()[corner] - b.positions()[collar]))
        check_span(f"farm.bridles.angles_deg.{k}", br.length_m, chord, props, warnings)
        _, springs = _line(b, corner, collar, br.length_m, br.segments, props, None)
        out.append(dict(name=f"{cage['name']}_bridle{k}", cage=cage["name"], angle_deg=angle,
                        corner=[r + di, c + dj], springs=springs.astype(int).tolist(),
                        mbl_N=props["mbl_N"]))
    return out


def _anchor_lines(b: ModelBuilder, scene: Scene, grid: np.ndarray,
                  warnings: list[str]) -> list[dict]:
    """The anchor lines, in the moorings' record (:func:`builders.mooring.build_moorings`)."""
    f = scene.farm
    bed = -scene.water.depth_m
    info = []
    for k, line in enumerate(f.anchor_lines):
        key = f"farm.anchor_lines.{k}"
        name = anchor_line_name(k, line.name)
        props = _props(scene, line.line_type)
        length = anchor_line_length(line, scene.water.depth_m)
        anchor = int(b.add_nodes([anchor_xyz(f.grid, line, bed)], Component.MOORING,
                                 fixed=True)[0])
        top = int(grid[tuple(line.node)])
        check_span(key, length, float(np.linalg.norm(b.positions()[top]
                                                     - b.positions()[anchor])), props, warnings)
        nodes, springs = _line(b, anchor, top, length, line.segments, props, bed)
        b.node_sets[f"farm.{name}.all"] = nodes.copy()
        b.node_sets[f"farm.{name}.anchor"] = np.array([anchor])
        b.node_sets[f"farm.{name}.fairlead"] = np.array([top])
        seg = length / line.segments
        info.append(dict(name=name, anchor=anchor, anchor_next=int(nodes[1]),
                         anchor_spring=int(springs[0]), top=top, top_below=int(nodes[-2]),
                         top_spring=int(springs[-1]),
                         half_weight_N=0.5 * props["weight_N_m"] * seg,
                         anchor_on_seabed=abs(b.positions()[anchor][2] - bed) < 1e-6,
                         legs=[], length_m=length, weight_N_m=props["weight_N_m"],
                         ea_N=props["ea_N"], mbl_N=props["mbl_N"],
                         springs=springs.astype(int).tolist(), grid_node=list(line.node)))
    return info


def build_farm(scene: Scene, b: ModelBuilder) -> None:
    """Add the whole farm of ``scene.farm`` to ``b`` (see the module doc)."""
    f = scene.farm
    warnings = b.info.setdefault("warnings", [])
    for type_name in sorted(scene.moorings.line_types):
        lt = scene.moorings.line_types[type_name]
        if _props(scene, type_name)["mbl_N"] is None:
            warnings.append(f"moorings.line_types.{type_name}.minimum_breaking_load_N: not "
                            f"given for this {lt.preset}: the utilisation of its lines is not "
                            "reported")
    cages = [_cage(b, scene, r, c, cell) for (r, c), cell in occupied_cells(f).items()]
    grid, frame = _grid(b, scene)
    b.node_sets["farm.grid"] = grid.ravel().copy()
    buoys = _buoys(b, scene, grid)
    bridles = [leg for cage in cages for leg in _bridles(b, scene, grid, cage, warnings)]
    b.info["moorings"] = _anchor_lines(b, scene, grid, warnings)
    b.info["farm"] = dict(cages=cages, grid_nodes=grid.tolist(), frame=frame, buoys=buoys,
                          bridles=bridles, wakes=f.wakes)
    if not f.wakes:  # the shielding's rays cross only the nets of a node's own cage
        group = np.full(b.n_nodes, -1, np.int64)
        for k, cage in enumerate(cages):
            group[cage["first"]:cage["last"]] = k
        b.info["shielding_groups"] = group
