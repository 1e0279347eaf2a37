"""Component ids shared by builders, physics, metrics and renders.

Every node and spring carries one of these ids, so a single solver object holds the whole
structure (one set of Taichi fields, one compile) while outputs can still tell parts apart.
"""

from enum import IntEnum


class Component(IntEnum):
    CAGE_NET = 0  # cylindrical side net of the cage
    BOTTOM_NET = 1  # bottom panel of the cage net
    ROPE = 2  # vertical side ropes and lacing ropes
    LOWER_RIM = 3  # steel bottom ring (cuboid lattice)
    UPPER_RIM = 4  # floating collar / upper rim tubes
    SINKER = 5  # point weights
    EGG_NET = 6  # egg collection net (issue: egg net)
    MOORING = 7  # mooring lines
    # Appended, not inserted: ids are stored in snapshots (``component`` point and cell data)
    # and read back by value, so a file written before a new id existed keeps its meaning.
    BUOY = 8  # surface buoys and floats (net buoyancy: a farm's grid buoys, a body's float)


#: Components that are netting (have a solidity, shield the flow, take part in contact).
NET_COMPONENTS = (Component.CAGE_NET, Component.BOTTOM_NET, Component.EGG_NET)
