"""The flat, numpy-only description of a structure: what the builders fill and the physics
reads.

:class:`~taichi_cage.builders.model.ModelBuilder` assembles one from a scene's components and
freezes it; :mod:`taichi_cage.physics` uploads it to fields. It sits below both, so neither
imports the other for it, and nothing here imports Taichi.

Line elements (twines, ropes, tubes) are massless springs whose mass, displaced volume and
added mass are lumped half to each end node (000 §2.1: mass points at knots and junctions,
massless springs between them). Hydrodynamic loads on a line element use the cross-flow
principle (001 eqs. 9-16) with its projected width ``drag_width_m`` (for a grouped virtual bar,
the number of real twines it stands for × the twine diameter, 000 §2.1.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Model:
    # --- nodes (N) ---
    position_m: np.ndarray  # (N, 3) initial positions
    mass_kg: np.ndarray  # (N,) structural mass in air
    volume_m3: np.ndarray  # (N,) displaced volume when submerged (buoyancy)
    added_mass_kg: np.ndarray  # (N,) hydrodynamic added mass when submerged
    sphere_cda_m2: np.ndarray  # (N,) drag coefficient × projected area of knots/sinkers (spheres)
    fixed: np.ndarray  # (N,) bool: held at its initial position
    node_component: np.ndarray  # (N,) Component id
    # --- springs (S) ---
    springs: np.ndarray  # (S, 2) node indices
    rest_length_m: np.ndarray  # (S,)
    axial_stiffness_N: np.ndarray  # (S,) effective EA (force per unit strain)
    tension_only: np.ndarray  # (S,) bool: netting and ropes go slack; tubes take compression
    drag_width_m: np.ndarray  # (S,) projected width per unit length (0 = no drag)
    twine_diameter_m: np.ndarray  # (S,) diameter for the Reynolds number of the cross flow
    normal_cd: np.ndarray  # (S,) constant normal drag coefficient (used unless reynolds_cd)
    tangential_cd: np.ndarray  # (S,)
    reynolds_cd: np.ndarray  # (S,) bool: normal C_d from Choo & Casarella (001 eq. 15)
    spring_component: np.ndarray  # (S,)
    # --- panels (T): net triangles for shielding, contact and drawing ---
    triangles: np.ndarray  # (T, 3)
    triangle_solidity: np.ndarray  # (T,) solidity Sn of the netting the triangle belongs to
    triangle_component: np.ndarray  # (T,)
    # --- volume: rings × slices node indices, top ring first, closing at the bottom centre ---
    volume_rings: np.ndarray  # (M, K) int
    #: (N,) +1/−1: side of the other net's panels (outward normal positive) a node must keep in
    #: net-to-net contact; 0 = takes no part in contact
    contact_side: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (N,) radius of the floating tube a node stands for (its wetted fraction is that of the
    #: circle's submerged segment, 001 eqs. 19-26); 0 = a small body (a 5 cm surface band)
    wetting_radius_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (S,) quadratic term of a nonlinear line law, T = EA ε + EA₂ ε² for ε > 0 (001's model
    #: mooring line: T = 343.83 ε² + 79.14 ε N); 0 = linear
    quadratic_stiffness_N: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (S,) internal (structural) damping of a line segment: the tension gains c ε̇ with ε̇ the
    #: strain rate, c in N·s (MoorDyn's BA, Hall 2015); 0 = none. Transients only.
    axial_damping_Ns: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (N, 3) constant external load on a node (a mean wind or drift load on a floating body),
    #: ramped up with the current
    external_force_N: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if len(self.quadratic_stiffness_N) != len(self.springs):  # built without the term
            object.__setattr__(self, "quadratic_stiffness_N", np.zeros(len(self.springs)))
        if len(self.axial_damping_Ns) != len(self.springs):
            object.__setattr__(self, "axial_damping_Ns", np.zeros(len(self.springs)))
        if len(self.external_force_N) != len(self.position_m):
            object.__setattr__(self, "external_force_N", np.zeros((len(self.position_m), 3)))

    @property
    def n_nodes(self) -> int:
        return len(self.position_m)

    @property
    def n_springs(self) -> int:
        return len(self.springs)

    def adjacency(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Node → spring CSR: (offsets (N+1,), spring ids, other-end node ids), sorted, so that
        force gathers visit springs in a fixed order (bit-reproducible sums)."""
        n = self.n_nodes
        ends = np.concatenate([self.springs[:, 0], self.springs[:, 1]])
        other = np.concatenate([self.springs[:, 1], self.springs[:, 0]])
        sid = np.concatenate([np.arange(self.n_springs)] * 2)
        order = np.lexsort((sid, ends))
        counts = np.bincount(ends, minlength=n)
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=offsets[1:])
        return offsets, sid[order], other[order]

    def total_mass_kg(self) -> float:
        return float(self.mass_kg.sum())

    def weight_in_water_N(self, water_density: float, g: float) -> float:
        """Net downward force in still water with everything submerged."""
        return float((self.mass_kg - water_density * self.volume_m3).sum() * g)
