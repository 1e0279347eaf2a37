"""taichi_cage: mass-spring simulation of aquaculture fish cages in currents and waves."""

__version__ = "0.1.0"
