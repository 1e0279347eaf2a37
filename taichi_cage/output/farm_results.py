"""What a state says of a farm (``farm:``), from the record
:func:`taichi_cage.builders.farm.build_farm` leaves in ``Model.info["farm"]``: per cage its
volume ratio, drag, bottom depth and the flow at its centre (``summary.json`` ``cages``);
per buoy its wetted fraction, per bridle and frame rope its largest tension and utilisation,
per grid node its displacement (``farm``). The anchor lines' tensions are in the moorings'
outputs (``moorings.lines``, :mod:`.mooring_results`). With them, the final state's plan
geometry the farm's plan view draws (:mod:`.farm_plots`): each grid node's and bridle end's
position, each frame rope's grid nodes, each anchor line's nodes from anchor to fairlead
(``farm.anchor_lines``) and each cage's centre and radius in plan. Numpy only."""

from __future__ import annotations

import math

import numpy as np

from ..components import Component
from ..physics.forces.springs import spring_tensions
from ..physics.shielding import shielding_factors, shielding_gap
from .metrics import collar_warnings


def enclosed_volume(x: np.ndarray, rings: np.ndarray) -> float:
    """Volume inside the rings × slices of node ids (the volume kernel's prisms from the
    rings' centres, three signed tetrahedra each: :class:`taichi_cage.physics.volume.
    VolumeKernel`)."""
    p = x[rings]  # (M, K, 3)
    c = p.mean(axis=1)
    a1, a2 = p[:-1], np.roll(p[:-1], -1, axis=1)
    b1, b2 = p[1:], np.roll(p[1:], -1, axis=1)
    a0 = np.broadcast_to(c[:-1, None], a1.shape)
    b0 = np.broadcast_to(c[1:, None], a1.shape)

    def tet6(a, b, cc, d):
        return np.einsum("...i,...i", b - a, np.cross(cc - a, d - a))

    six = tet6(a0, a1, a2, b0) + tet6(a1, a2, b0, b1) + tet6(a2, b0, b1, b2)
    return float(-six.sum() / 6.0)


def _cage_nets(model, cage: dict) -> np.ndarray:
    nodes = np.arange(cage["first"], cage["last"])
    comp = model.node_component[nodes]
    return nodes[np.isin(comp, [int(Component.CAGE_NET), int(Component.BOTTOM_NET)])]


def centre_flow_factors(model, options, x: np.ndarray, cages: list[dict]) -> list[float]:
    """The shielding factor at each cage's centre (its net nodes' centroid): the rays the
    solvers cast (:func:`taichi_cage.physics.shielding.shielding_for`: Kim's factor per
    crossed layer, 002 eq. 10), against the current through the cage's own upstream net and,
    with ``farm.wakes``, every net upstream of it in the farm."""
    sh = options.shielding
    centres = np.array([x[_cage_nets(model, c)].mean(axis=0) for c in cages])
    pts = np.vstack([x, centres])
    direction = options.current_direction
    if sh.direction_deg is not None:
        d = math.radians(sh.direction_deg)
        direction = np.array([math.cos(d), math.sin(d), 0.0])
    groups = model.info.get("shielding_groups")
    out = []
    for k in range(len(cages)):
        tris, sol = model.triangles, model.triangle_solidity
        if groups is not None:
            own = groups[tris[:, 0]] == k
            tris, sol = tris[own], sol[own]
        f = shielding_factors(pts, tris, sol, direction, sh.kind, sh.factor,
                              min_gap=shielding_gap(model), wake=sh.wake)
        out.append(float(f[len(x) + k]))
    return out


#: the node sets drawn as a cage's outline in plan, the first a cage has
PLAN_OUTLINE = ("collar.outer", "cage_net.top_ring")


def cage_results(scene, model, x: np.ndarray, hydro: np.ndarray, options) -> dict:
    """Per cage: initial and final volume and their ratio, its fluid load [N] (every node of
    the cage, collar included), its bottom centre's depth, the flow factor at its centre, in
    a uniform current the flow speed there, and its outline in plan (:func:`plan_outline`)."""
    cages = model.info["farm"]["cages"]
    factors = centre_flow_factors(model, options, x, cages)
    uniform = scene.current.profile.kind == "uniform"
    out = {}
    for cage, factor in zip(cages, factors, strict=True):
        rings = np.asarray(cage["rings"], np.int64)
        v0, v = enclosed_volume(model.position_m, rings), enclosed_volume(x, rings)
        nodes = slice(cage["first"], cage["last"])
        entry = {"cell": cage["cell"], "volume_initial_m3": v0, "volume_m3": v,
                 "volume_ratio": v / v0, "drag_N": [float(c) for c in hydro[nodes].sum(0)],
                 "flow_factor_centre": factor}
        bottom = model.node_sets.get(f"farm.{cage['name']}.bottom_net.centre")
        if bottom is not None:
            entry["bottom_depth_m"] = float(-x[bottom, 2].mean())
        board = _freeboard(scene, model, x, cage["name"])
        if board is not None:
            entry["collar_freeboard_min_m"] = board
        if uniform:
            entry["flow_speed_centre_m_s"] = factor * scene.current.speed_m_s
        entry.update(plan_outline(model, x, cage))
        out[cage["name"]] = entry
    return out


def _freeboard(scene, model, x: np.ndarray, name: str) -> float | None:
    """The cage's lowest collar pipe top above the still-water surface (centre-line node z +
    pipe radius, as :func:`taichi_cage.output.metrics.collar_freeboard` for one cage)."""
    board = None
    for t, tube in enumerate(scene.cage.upper_rim.tubes):
        nodes = model.node_sets.get(f"farm.{name}.collar.tube{t}")
        if nodes is not None and len(nodes):
            b = float(x[nodes, 2].min()) + tube.tube_diameter_m / 2
            board = b if board is None else min(board, b)
    return board


def _segment_fraction(h: float, r: float) -> float:
    """Submerged fraction of a circle of radius r whose centre is h above the surface (the
    kernel's floating-tube law, 001 eqs. 19-26)."""
    q = min(1.0, max(-1.0, h / r))
    return (math.acos(q) - q * math.sqrt(1.0 - q * q)) / math.pi


def _strength(tensions: np.ndarray, springs: list[int], mbl) -> dict:
    t = float(tensions[springs].max())
    return {"max_tension_N": t, **({"utilisation": t / mbl} if mbl else {})}


def farm_results(model, x: np.ndarray, slack: float) -> tuple[dict, list[str]]:
    """(the ``farm`` summary: buoys, bridles, frame ropes, grid nodes, the anchor lines'
    nodes; warnings)."""
    info = model.info["farm"]
    tensions = spring_tensions(model, x, slack=slack)
    buoys, warnings = {}, []
    for b in info["buoys"]:
        z, r = float(x[b["node"], 2]), b["radius_m"]
        buoys[b["name"]] = {"centre_z_m": z, "submerged_fraction": _segment_fraction(z, r),
                            "downline_tension_N": float(tensions[b["downline"]].max())}
        if z + r < 0:
            warnings.append(f"farm buoy {b['name']}: under water (its top {-(z + r):.3g} m "
                            "below the surface): its reserve buoyancy is spent; a larger buoy "
                            "or a lighter load")
    grid = np.asarray(info["grid_nodes"], np.int64)
    disp = x[grid] - model.position_m[grid]
    nodes = {f"{i}_{j}": {"displacement_m": _xyz(disp[i, j]), "position_m": _xyz(x[node])}
             for (i, j), node in np.ndenumerate(grid)}
    bridles = {}
    for br in info["bridles"]:  # each leg's springs run from its grid corner to the collar
        ends = (model.springs[br["springs"][0], 0], model.springs[br["springs"][-1], 1])
        bridles[br["name"]] = {**_strength(tensions, br["springs"], br["mbl_N"]),
                               "ends_m": [_xyz(x[n]) for n in ends]}
    out = {"wakes": info["wakes"], "buoys": buoys, "grid_nodes": nodes, "bridles": bridles,
           "frame": {f["name"]: {**_strength(tensions, f["springs"], f["mbl_N"]),
                                 "grid_nodes": _ends_in_grid(model, grid, f["springs"])}
                     for f in info["frame"]},
           "anchor_lines": {ln["name"]: {"grid_node": list(ln["grid_node"]), "path_m": [
               _xyz(x[n]) for n in model.node_sets[f"farm.{ln['name']}.all"]]}
               for ln in model.info.get("moorings", [])}}
    return out, warnings


def _xyz(p) -> list[float]:
    return [float(c) for c in p]


def _ends_in_grid(model, grid: np.ndarray, springs: list[int]) -> list[list[int]]:
    """``[[i, j], [k, l]]``: the grid nodes a frame rope's springs start and end on."""
    where = {int(n): [i, j] for (i, j), n in np.ndenumerate(grid)}
    return [where[int(model.springs[springs[0], 0])], where[int(model.springs[springs[-1], 1])]]


def plan_outline(model, x: np.ndarray, cage: dict) -> dict:
    """A cage in plan: the horizontal centroid of its outline's nodes and their largest
    horizontal distance from it; the outline is its collar's outer pipe (``collar.outer``),
    else its net's top ring, else every node of the cage."""
    nodes = next((model.node_sets[f"farm.{cage['name']}.{key}"] for key in PLAN_OUTLINE
                  if f"farm.{cage['name']}.{key}" in model.node_sets),
                 np.arange(cage["first"], cage["last"]))
    p = x[nodes, :2]
    c = p.mean(axis=0)
    return {"plan_centre_m": _xyz(c),
            "plan_radius_m": float(np.linalg.norm(p - c, axis=1).max())}


def farm_outputs(summary: dict, scene, model, system, x: np.ndarray) -> None:
    """Add a farm's ``cages`` and ``farm`` to ``summary`` (its forces evaluated at ``x``) and
    its warnings to ``summary["warnings"]``; nothing without a farm."""
    if model.info.get("farm") is None:
        return
    from ..scene.options import physics_options

    hydro = system.loads()[1]
    summary["cages"] = cage_results(scene, model, x, hydro, physics_options(scene))
    summary["farm"], warnings = farm_results(model, x, system.slack)
    warnings += [f"cage {name}: {w}" for name, c in summary["cages"].items()
                 for w in collar_warnings(c.get("collar_freeboard_min_m"))]
    summary.setdefault("warnings", []).extend(warnings)


__all__ = ["cage_results", "centre_flow_factors", "enclosed_volume", "farm_outputs",
           "farm_results", "plan_outline"]
