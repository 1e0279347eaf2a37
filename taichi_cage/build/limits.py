"""Limits a scene is checked against before a run (numpy only, no Taichi).

* :func:`size_problem`: estimated nodes, memory, steps and snapshot output from the scene's
  keys alone, against ``scene.limits``, before anything is built or allocated;
* :func:`stable_dt`: the largest stable explicit time step of a built model, the Gershgorin
  bound of ``CageSystem.stable_dt`` computed from the :class:`~taichi_cage.build.model.Model`
  (so ``validate`` refuses the ``solver.dt_s`` that ``run`` would refuse, without compiling).
"""

from __future__ import annotations

import math

import numpy as np

#: host memory per node of the model arrays and the system's fields (positions, velocities,
#: RK4 stages, forces, springs and their adjacency; ~2.5 springs a node): an upper estimate
BYTES_PER_NODE = 3000
#: snapshot file bytes per node (binary VTU: points, displacement, spring and panel cells;
#: the 002 cage's snapshots take about 35)
SNAPSHOT_BYTES_PER_NODE = 64
#: ``CageSystem``'s contact penalty for ``contact.stiffness: auto``: this fraction of the
#: node's own Σ EA/l (physics/system.py CONTACT_AUTO_FRACTION)
CONTACT_AUTO_FRACTION = 0.25
#: RK4's stability interval on the imaginary axis over symplectic Euler's (solvers/explicit.py)
RK4_STABILITY_RATIO = math.sqrt(2.0)


def estimated_nodes(scene) -> int:
    """Node count of the scene's structure, from its mesh counts (exact for the cage parts
    the builders make: side net, bottom net, lower rim lattice, collar lattice, egg net;
    mooring lines by their segments)."""
    return _cage_nodes(scene) + _mooring_nodes(scene)


def _size_keys(scene) -> str:
    """The keys that set the node count: the cage's mesh counts or the lines' segments."""
    if _mooring_nodes(scene) > _cage_nodes(scene):
        return "moorings.lines.*.segments"
    return "cage.meshes_around/meshes_deep/bottom_meshes_radial"


def _cage_nodes(scene) -> int:
    c = scene.cage
    n = 0
    if c.enabled:
        ma = c.meshes_around
        n += ma * (c.meshes_deep + 1)
        if c.bottom_net:
            n += ma * c.bottom_meshes_radial + 1
        if c.lower_rim.enabled:
            n += 6 * ma
        if c.upper_rim.free:
            n += 4 * ma * len(c.upper_rim.tubes)
        if scene.egg_net.enabled:
            n += ma * (scene.egg_net.meshes_deep + 1)
    return n


def _mooring_nodes(scene) -> int:
    n = 0
    m = scene.moorings
    for line in m.lines:
        n += line.segments + 1
        if line.bridle is not None:
            n += len(line.bridle.legs) * line.bridle.leg_segments
    if m.body is not None:
        n += 2
    return n


def estimated_steps(scene) -> float:
    """Time steps (transient, plus the steady start's iterations) or iterations (steady)."""
    s = scene.solver
    if s.kind == "steady":
        return float(s.max_iterations)
    steps = s.t_end_s / s.dt_s
    if s.start_from == "steady":
        steps += s.max_iterations
    return steps


def size_problem(scene) -> str | None:
    """One line naming the key when an estimate exceeds ``scene.limits``, else None."""
    lim = scene.limits
    nodes = estimated_nodes(scene)
    if nodes > lim.max_nodes:
        return (f"{_size_keys(scene)}: about {nodes:,} nodes, above limits.max_nodes = "
                f"{lim.max_nodes:,} (raise it to run this on purpose)")
    memory = nodes * BYTES_PER_NODE / 1e9
    if memory > lim.max_memory_GB:
        return (f"{_size_keys(scene)}: about {memory:.3g} GB of memory for {nodes:,} nodes, "
                f"above limits.max_memory_GB = {lim.max_memory_GB:g} (raise it to run this "
                "on purpose)")
    steps = estimated_steps(scene)
    if steps > lim.max_steps:
        key = "solver.max_iterations" if scene.solver.kind == "steady" else \
            "solver.t_end_s/solver.dt_s"
        return (f"{key}: {steps:.3g} steps, above limits.max_steps = {lim.max_steps:.3g} "
                "(raise it to run this on purpose)")
    out = (scene.output.snapshots + 2) * nodes * SNAPSHOT_BYTES_PER_NODE / 1e9
    if out > lim.max_output_GB:
        return (f"output.snapshots: {scene.output.snapshots + 2:,} snapshots of {nodes:,} nodes "
                f"are about {out:.3g} GB, above limits.max_output_GB = {lim.max_output_GB:g} "
                "(raise it to write them on purpose)")
    return None


def node_stiffness(model, scene) -> np.ndarray:
    """Σ EA/l0 of every node's springs, plus the contact penalty and the seabed stiffness
    × contact area, as ``CageSystem`` builds its relaxation masses."""
    n = model.n_nodes
    stiff = np.zeros(n)
    if model.n_springs:
        k = model.axial_stiffness_N / model.rest_length_m
        np.add.at(stiff, model.springs[:, 0], k)
        np.add.at(stiff, model.springs[:, 1], k)
    if scene.egg_net.enabled and np.any(model.contact_side != 0):
        k = scene.contact.stiffness
        if k == "auto":
            k_nodes = CONTACT_AUTO_FRACTION * stiff
        elif k == "hertz002":
            from ..run import contact_settings

            k_nodes = np.full(n, float(contact_settings(scene, model)["stiffness"]))
        else:
            k_nodes = np.full(n, float(k))
        stiff = stiff + 2.0 * k_nodes * (model.contact_side != 0)
    if scene.water.depth_m is not None and model.n_springs:
        area = np.zeros(n)
        share = 0.5 * model.drag_width_m * model.rest_length_m
        np.add.at(area, model.springs[:, 0], share)
        np.add.at(area, model.springs[:, 1], share)
        stiff = stiff + scene.water.seabed.stiffness_Pa_m * area
    return stiff


def stable_dt(model, scene) -> float:
    """Largest stable symplectic-Euler step (Gershgorin: dt ≤ min_i sqrt(2 m_i / K_i), K_i
    from :func:`node_stiffness`, m_i mass + added mass), limited by the line dampers
    (dt Σc / m < 1) and the seabed friction (dt μ g / v_reg < 2), as ``CageSystem.stable_dt``."""
    m = model.mass_kg + model.added_mass_kg
    stiff = node_stiffness(model, scene)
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
    bed = scene.water.seabed
    if scene.water.depth_m is not None and bed.friction_coefficient > 0:
        dt = min(dt, 2.0 * bed.friction_velocity_m_s
                 / (bed.friction_coefficient * scene.water.gravity_m_s2))
    return dt


def max_dt(model, scene) -> float:
    """The explicit solver's limit: :func:`stable_dt` × RK4's stability ratio for ``rk4``."""
    ratio = RK4_STABILITY_RATIO if scene.solver.kind == "rk4" else 1.0
    return ratio * stable_dt(model, scene)


def time_step_problem(model, scene) -> str | None:
    """The one line ``run`` would fail with for an unstable ``solver.dt_s``, or None."""
    if scene.solver.kind == "steady":
        return None
    limit = max_dt(model, scene)
    dt = scene.solver.dt_s
    if dt > limit:
        return (f"solver.dt_s: {dt:g} s is above the stability limit {limit:.3g} s of the "
                f"stiffest spring for {scene.solver.kind}; use solver.dt_s <= {limit:.3g}")
    return None
