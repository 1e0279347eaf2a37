"""Penalty contact between two nets (002 §2.2), found by a spatial hash.

Node against panel, both ways: every tagged node of one net is kept on its own side of the
other net's panels (``Model.contact_side``: +1 outside = along the panels' outward normal, −1
inside). For a node at signed distance ``d`` on its side of a panel (``d < thickness``, not
deeper than ``depth`` on the wrong side, its projection inside the triangle) the penalty
force ``k (thickness − d)`` pushes it back along the normal, and the panel's three nodes get
the opposite force split by the barycentric weights of the projection (Newton's third law).
The side memory is what stops tunnelling: a node that crossed a panel between two steps is
still within ``depth`` of it and is pushed back to its own side.

* :mod:`.law` — the smooth switches and the penalty's onset;
* :mod:`.spatial_hash` — the broad phase: panels' boxes binned by counting sort into a hashed
  grid, rebuilt every ``rebuild_interval`` evaluations;
* :mod:`.pairs` — the narrow phase on the candidates at every force evaluation, gathered per
  node (its own pairs and, through a panel → pairs list, the reactions of the panels it is a
  vertex of), so sums are bit-reproducible;
* :mod:`.pair_tangent` — the pairs' stiffness for Newton's tangent and step prediction;
* :mod:`.contact_set` — :class:`ContactSet`, which holds the fields all of them use.

The contact stiffness of Hertz's law is :mod:`taichi_cage.physics.forces.hertz` (no Taichi).
"""

from .contact_set import ContactSet
from .law import (
    BLEND_ROUNDING,
    DEPTH_FADE,
    EDGE_BLEND,
    ONSET,
    QUALITY_SCALE,
    SLIVER_QUALITY,
    onset_array,
)
from .spatial_hash import MAX_CANDIDATES

__all__ = ["BLEND_ROUNDING", "DEPTH_FADE", "EDGE_BLEND", "MAX_CANDIDATES", "ONSET",
           "QUALITY_SCALE", "SLIVER_QUALITY", "ContactSet", "onset_array"]
