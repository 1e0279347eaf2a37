"""Simulations for tests that exercise the physics directly (no scene file)."""

from __future__ import annotations

from taichi_cage.physics.options import ContactOptions, PhysicsOptions, SeabedOptions
from taichi_cage.physics.system import make_simulation

#: sea water at 15 °C (docs/physics.md §1.2)
RHO, NU, G = 1025.0, 1.19e-6, 9.81


def simulation(model, slack: float = 0.0, *, contact: dict | ContactOptions | None = None,
               seabed: dict | SeabedOptions | None = None, sea=None, rho: float = RHO,
               nu: float = NU, g: float = G):
    """``make_simulation`` with sea-water defaults; ``contact`` and ``seabed`` may be given as
    dicts of the options' fields."""
    if isinstance(contact, dict):
        contact = ContactOptions(**contact)
    if isinstance(seabed, dict):
        seabed = SeabedOptions(**seabed)
    return make_simulation(model, PhysicsOptions(
        water_density=rho, viscosity=nu, gravity=g, slack_stiffness_fraction=slack,
        contact=contact, seabed=seabed, sea=sea))
