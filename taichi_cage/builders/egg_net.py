"""Egg collection net (002 §2, Table 1): a fine PET net wrapped around the top of the cage,
outside the cage net, hung from the upper rim, with sinkers along its lower edge.

Built with the cage net's own mesh-grouping rules (:func:`cylinder_net`), on the cage's columns
(so egg-net and cage-net columns face each other across the gap; ``egg_net.column_offset``
turns them by a fraction of a column), and tagged for contact: egg
net nodes must stay *outside* the cage net's panels, cage net nodes *inside* the egg net's.
"""

from __future__ import annotations

import math

from ..components import Component
from ..scene.schema import Scene
from .cage import cylinder_net
from .model import ModelBuilder

#: contact sides: which side of the other net's panels (outward normal positive) a node keeps
OUTSIDE, INSIDE = 1.0, -1.0


def build_egg_net(scene: Scene, b: ModelBuilder) -> None:
    e = scene.egg_net
    c = scene.cage
    hyd = scene.hydrodynamics
    na = c.meshes_around
    ids = cylinder_net(b, e.diameter_m / 2, e.height_m, na, e.meshes_deep, e.net,
                       Component.EGG_NET, hyd, angle_offset=e.column_offset, water=scene.water)
    b.node_sets["egg_net.all"] = ids.ravel().copy()
    b.node_sets["egg_net.lower_edge"] = ids[-1].copy()
    # sinkers every sinker_spacing_m along the lower edge, shared equally by its knots
    if e.sinker_weight_N > 0:
        n_sinkers = math.pi * e.diameter_m / e.sinker_spacing_m
        total = n_sinkers * e.sinker_weight_N
        rho_w, g = scene.water.density_kg_m3, scene.water.gravity_m_s2
        w_node = total / na
        mass = w_node / (g * (1 - rho_w / e.sinker_density_kg_m3))
        vol = mass / e.sinker_density_kg_m3
        cda = hyd.knot_drag_coefficient * (n_sinkers / na) * math.pi * e.sinker_diameter_m**2 / 4
        b.add_point_mass(ids[-1], mass, vol, cda_m2=cda)
        b.node_sets["egg_net.sinkers"] = ids[-1].copy()
    # contact tags: the egg net keeps outside the cage net, the cage net inside the egg net
    b.set_contact_side(ids.ravel(), OUTSIDE)
    b.set_contact_side(b.node_sets["cage_net.all"], INSIDE)
    b.info["egg_net_columns"] = na
    b.info["egg_net_gap_m"] = (e.diameter_m - c.diameter_m) / 2
