"""Simulations for tests that exercise the physics directly (no scene file)."""

from __future__ import annotations

import numpy as np

from taichi_cage.builders.primitives import net_panel
from taichi_cage.physics.options import ContactOptions, PhysicsOptions, SeabedOptions
from taichi_cage.physics.system import make_simulation
from taichi_cage.scene.schema import Twine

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


def net_in_current():
    """A net panel 2 cm below the surface (its top row in the wetting band), knots as spheres,
    Choo & Casarella C_n, edges held, in an oblique current; nodes jiggled so that some bars
    are slack (the regularised tension-only law) and every bar is oblique to the flow."""
    model = net_panel(3.0, 2.0, 6, 4, Twine(knot_diameter_m=0.012), centre=(0.0, 0.0, -1.02),
                      fixed="edges", reynolds_cd=True)
    sim = simulation(model, 1e-3)
    sim.set_current([0.4, 0.15, 0.0])
    x = model.position_m + np.random.default_rng(3).normal(0, 0.03, model.position_m.shape)
    return sim, np.where(model.fixed[:, None], model.position_m, x)

