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
    #: penetration over which the damping sets in (docs/physics.md §10.1)
    damping_onset_m: float = 1.0e-3
    friction_coefficient: float = 0.0
    friction_velocity_m_s: float = 0.01


@dataclass(frozen=True)
class ShieldingOptions:
    """How the flow is slowed behind net layers (002 eq. 10; docs/physics.md §6)."""
    kind: str = "none"  # kim2009 | constant | none
    factor: float = 0.85  # velocity factor per layer for ``constant``
    egg_net_shields: bool = True
    wake: str = "chained"  # chained | recovering (physics/shielding.py)
    #: direction of the rays (the current's with a profile of one direction); None: the
    #: current's direction
    direction_deg: float | None = None


@dataclass(frozen=True)
class CurrentProfile:
    """How the current varies with depth (docs/physics.md §7.6). ``uniform``: the current's
    velocity everywhere. ``power_law`` (DNV-RP-C205 §4.1.4): the tidal part
    U_tide(z) = U_tide(0) ((d + z)/d)^α, α = ``exponent`` (1/7), d the water depth, plus a
    wind-driven part falling linearly from ``wind_m_s`` at the surface to 0 at ``wind_depth_m``
    (d₀, 50 m), U_wind(z) = U_wind(0) (d₀ + z)/d₀. ``table``: (depth, speed, direction)
    points, speed and direction interpolated linearly in depth (the direction along the
    shorter arc: ``angle_rad`` is unwrapped), held at the end values above the first and
    below the last point. Above the still-water level (in waves) the surface value holds."""

    kind: str = "uniform"  # uniform | power_law | table
    exponent: float = 1 / 7
    depth_m: float = 0.0  # water depth for the power law
    wind_m_s: tuple = (0.0, 0.0, 0.0)
    wind_depth_m: float = 50.0
    table_depth_m: tuple = ()
    table_speed_m_s: tuple = ()
    table_angle_rad: tuple = ()

    def velocity(self, z, surface_m_s) -> np.ndarray:
        """The current's velocity (…, 3) at heights ``z`` (negative below the surface);
        ``surface_m_s`` is the tidal part's surface velocity (``uniform``, ``power_law``)."""
        z = np.minimum(np.asarray(z, float), 0.0)
        u0 = np.asarray(surface_m_s, float)
        if self.kind == "uniform":
            return np.broadcast_to(u0, z.shape + (3,)).copy()
        if self.kind == "power_law":
            d = self.depth_m
            f = np.clip((d + z) / d, 0.0, 1.0) ** self.exponent
            w = np.clip((self.wind_depth_m + z) / self.wind_depth_m, 0.0, 1.0)
            return f[..., None] * u0 + w[..., None] * np.asarray(self.wind_m_s, float)
        depth = np.asarray(self.table_depth_m, float)
        speed = np.interp(-z, depth, np.asarray(self.table_speed_m_s, float))
        angle = np.interp(-z, depth, np.asarray(self.table_angle_rad, float))
        return np.stack([speed * np.cos(angle), speed * np.sin(angle), 0.0 * speed], axis=-1)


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
    #: the current's variation with depth; with a profile ``current_speed_m_s`` and
    #: ``current_direction_deg`` are the tidal part's surface value (``power_law``) or, for a
    #: ``table``, its largest speed and the direction the shielding rays follow
    current_profile: CurrentProfile = field(default_factory=CurrentProfile)

    @property
    def current_direction(self) -> np.ndarray:
        """Horizontal unit vector the current flows towards."""
        d = self.current_direction_deg * math.pi / 180
        return np.array([math.cos(d), math.sin(d), 0.0])

    @property
    def current_m_s(self) -> np.ndarray:
        """The current's velocity vector."""
        return self.current_speed_m_s * self.current_direction
