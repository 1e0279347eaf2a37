"""Typed physical options of a simulation: what the force components need besides the model.

Plain dataclasses with no dependency on the scene schema: :func:`taichi_cage.scene.options.
physics_options` makes them from a scene, tests and benchmarks may make them directly. A
simulation is created only by :func:`taichi_cage.physics.system.make_simulation` from a built
``Model`` and these options.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: sea water at 15 °C (docs/physics.md §1.2)
SEA_WATER_DENSITY = 1025.0
SEA_WATER_VISCOSITY = 1.19e-6
GRAVITY = 9.81


@dataclass(frozen=True)
class ContactOptions:
    """Penalty contact between the tagged nets (docs/physics.md §11)."""
    thickness_m: float
    depth_m: float  # how far behind a panel a node is still pushed back (side memory)
    stiffness: float | str  # N/m per contact, or "auto" (a fraction of the node's Σ EA/l)
    rebuild_interval: int = 1
    two_way: bool = True


@dataclass(frozen=True)
class SeabedOptions:
    """Flat seabed at z = −depth (MoorDyn's penalty model, Hall 2015; docs/physics.md §10)."""
    depth_m: float
    stiffness_Pa_m: float
    damping_Pa_s_m: float
    friction_coefficient: float = 0.0
    friction_velocity_m_s: float = 0.01


@dataclass(frozen=True)
class ShieldingOptions:
    """How the flow is slowed behind net layers (002 eq. 10; docs/physics.md §6)."""
    kind: str = "none"  # kim2009 | constant | none
    factor: float = 0.85  # velocity factor per layer for ``constant``
    egg_net_shields: bool = True


@dataclass(frozen=True)
class PhysicsOptions:
    water_density: float = SEA_WATER_DENSITY
    viscosity: float = SEA_WATER_VISCOSITY
    gravity: float = GRAVITY
    #: fraction of EA a slack tension-only bar keeps (a regularisation, docs/physics.md §2.2)
    slack_stiffness_fraction: float = 0.0
    current_speed_m_s: float = 0.0
    current_direction_deg: float = 0.0  # towards +x at 0°, +y at 90°
    contact: ContactOptions | None = None
    seabed: SeabedOptions | None = None
    sea: object | None = None  # a taichi_cage.physics.waves.Sea, or None
    shielding: ShieldingOptions = field(default_factory=ShieldingOptions)

    @property
    def current_direction(self) -> np.ndarray:
        """Horizontal unit vector the current flows towards."""
        d = self.current_direction_deg * math.pi / 180
        return np.array([math.cos(d), math.sin(d), 0.0])

    @property
    def current_m_s(self) -> np.ndarray:
        """The current's velocity vector."""
        return self.current_speed_m_s * self.current_direction
