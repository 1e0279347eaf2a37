"""Scene → physics: the one place that turns a validated :class:`Scene` into the typed options
of a simulation (:class:`taichi_cage.physics.options.PhysicsOptions`) and its sea state.

Numpy only (nothing here compiles a kernel), so the loader can run these conversions to
report input errors before anything is built.
"""

from __future__ import annotations

import dataclasses
import math

from ..physics.options import ContactOptions, PhysicsOptions, SeabedOptions, ShieldingOptions
from .errors import SceneError
from .schema import Scene


def sea_for(scene: Scene):
    """The scene's waves as a :class:`~taichi_cage.physics.waves.Sea`, or None. The Doppler
    shift uses the current's component along the waves' direction."""
    from ..physics.waves import jonswap_sea, regular_wave

    w = scene.waves
    if w.kind == "none":
        return None
    direction = scene.current.direction_deg if w.direction_deg is None else w.direction_deg
    along = scene.current.speed_m_s * math.cos(math.radians(direction
                                                            - scene.current.direction_deg))
    depth, g = scene.water.depth_m, scene.water.gravity_m_s2
    try:
        if w.kind == "regular":
            sea = regular_wave(w.height_m, w.period_s, depth, along, direction, g=g)
        else:
            sea = jonswap_sea(w.significant_height_m, w.peak_period_s, depth, gamma=w.gamma,
                              n_components=w.components, f_min_hz=w.min_frequency_hz,
                              f_max_hz=w.max_frequency_hz, seed=w.seed, current_m_s=along,
                              direction_deg=direction, g=g)
    except ValueError as exc:
        key = "waves.period_s" if w.kind == "regular" else "waves.peak_period_s"
        raise SceneError(f"{key}: {exc}") from None
    return dataclasses.replace(sea, stretching=w.stretching)


def seabed_options(scene: Scene) -> SeabedOptions | None:
    if scene.water.depth_m is None:
        return None
    b = scene.water.seabed
    return SeabedOptions(depth_m=scene.water.depth_m, stiffness_Pa_m=b.stiffness_Pa_m,
                         damping_Pa_s_m=b.damping_Pa_s_m,
                         friction_coefficient=b.friction_coefficient,
                         friction_velocity_m_s=b.friction_velocity_m_s)


def contact_options(scene: Scene) -> ContactOptions | None:
    """Contact between the nets, or None when the scene has no egg net. ``hertz002``: 002
    eqs. 12-13 from the two twines (docs/physics.md §11.2)."""
    if not scene.egg_net.enabled:
        return None
    from ..physics.forces.contact import hertz_alpha

    c = scene.contact
    stiffness = c.stiffness
    if stiffness == "hertz002":
        cage, egg = scene.cage.net, scene.egg_net.net
        stiffness = hertz_alpha(cage.diameter_m / 2, cage.youngs_modulus_Pa, c.poisson_ratio,
                                egg.diameter_m / 2, egg.youngs_modulus_Pa, c.poisson_ratio)
    mesh = scene.egg_net.height_m / scene.egg_net.meshes_deep
    return ContactOptions(thickness_m=c.thickness_m, depth_m=c.search_depth_meshes * mesh,
                          stiffness=stiffness, rebuild_interval=c.rebuild_interval,
                          two_way=c.two_way)


def shielding_options(scene: Scene) -> ShieldingOptions:
    h = scene.hydrodynamics
    return ShieldingOptions(kind=h.shielding, factor=h.shielding_factor,
                            egg_net_shields=h.egg_net_shields)


def physics_options(scene: Scene, sea=None) -> PhysicsOptions:
    """Everything a simulation of ``scene`` needs besides its model. ``sea``: the scene's
    waves if already made (:func:`sea_for`), else made here."""
    w = scene.water
    return PhysicsOptions(
        water_density=w.density_kg_m3, viscosity=w.kinematic_viscosity_m2_s,
        gravity=w.gravity_m_s2, slack_stiffness_fraction=scene.solver.slack_stiffness_fraction,
        current_speed_m_s=scene.current.speed_m_s,
        current_direction_deg=scene.current.direction_deg,
        contact=contact_options(scene), seabed=seabed_options(scene),
        sea=sea if sea is not None else sea_for(scene), shielding=shielding_options(scene))
