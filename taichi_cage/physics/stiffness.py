"""Each node's stiffness bound and the explicit stability limit (numpy only, no Taichi).

Σ EA/l0 over a node's springs, plus what contact and the seabed add, sets the largest stable
explicit time step (Gershgorin's bound, docs/physics.md §13.1) and the relaxation's fictitious
masses. ``validate`` (before anything compiles) and the simulation use the same functions.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Model
from .options import PhysicsOptions

#: ratio of RK4's to symplectic Euler's stability limit for an undamped oscillator (2√2 / 2)
RK4_STABILITY_RATIO = math.sqrt(2.0)

#: ``stiffness: auto``: penalty stiffness as a fraction of the contacting node's Σ EA/l
CONTACT_AUTO_FRACTION = 0.25


def spring_node_stiffness(model: Model) -> np.ndarray:
    """Σ EA/l0 over each node's springs [N/m]."""
    k = model.axial_stiffness_N / model.rest_length_m
    stiff = np.zeros(model.n_nodes)
    np.add.at(stiff, model.springs[:, 0], k)
    np.add.at(stiff, model.springs[:, 1], k)
    return stiff


def seabed_contact_area(model: Model) -> np.ndarray:
    """The seabed contact area a node stands for: diameter × length of the bars it carries
    (half of each), as in MoorDyn (docs/physics.md §10.1)."""
    area = np.zeros(model.n_nodes)
    if model.n_springs:
        share = 0.5 * model.drag_width_m * model.rest_length_m
        np.add.at(area, model.springs[:, 0], share)
        np.add.at(area, model.springs[:, 1], share)
    return area


def contact_node_stiffness(model: Model, options: PhysicsOptions) -> np.ndarray | None:
    """Per-node penalty stiffness of the contact (None without contact)."""
    c = options.contact
    if c is None or not np.any(model.contact_side != 0):
        return None
    if c.stiffness == "auto":
        return CONTACT_AUTO_FRACTION * spring_node_stiffness(model)
    return np.full(model.n_nodes, float(c.stiffness))


def node_stiffness(model: Model, options: PhysicsOptions) -> np.ndarray:
    """Each node's stiffness bound: its springs' Σ EA/l0, plus up to twice its contact
    stiffness (on the node and on a panel's vertices) and the seabed's k × area."""
    stiff = spring_node_stiffness(model)
    k_contact = contact_node_stiffness(model, options)
    if k_contact is not None:
        stiff = stiff + 2.0 * k_contact * (model.contact_side != 0)
    if options.seabed is not None:
        stiff = stiff + options.seabed.stiffness_Pa_m * seabed_contact_area(model)
    return stiff


def stable_time_step(model, options: PhysicsOptions) -> float:
    """Largest explicit step (symplectic Euler) by Gershgorin: ω² ≤ 2 K_i / m_i, so
    dt ≤ min_i sqrt(2 m_i / K_i) with K_i the node's stiffness bound (:func:`node_stiffness`)
    and m_i its mass plus added mass; for a chain of equal segments that is sqrt(m/k). Line
    dampers (dt Σc / m < 1) and seabed friction (a damper μN / v_reg with N up to the node's
    weight: dt μ g / v_reg < 2) add their own limits."""
    m = model.mass_kg + model.added_mass_kg
    stiff = node_stiffness(model, options)
    free = ~model.fixed & (stiff > 0)
    if not np.any(free):
        return math.inf
    dt = float(np.min(np.sqrt(2 * m[free] / stiff[free])))
    if model.n_springs and np.any(model.axial_damping_Ns != 0):
        c = model.axial_damping_Ns / model.rest_length_m
        csum = np.zeros(model.n_nodes)
        np.add.at(csum, model.springs[:, 0], c)
        np.add.at(csum, model.springs[:, 1], c)
        damped = free & (csum > 0)
        if np.any(damped):
            dt = min(dt, float(np.min(m[damped] / csum[damped])))
    bed = options.seabed
    if bed is not None and bed.friction_coefficient > 0:
        dt = min(dt, 2.0 * bed.friction_velocity_m_s
                 / (bed.friction_coefficient * options.gravity))
    return dt
