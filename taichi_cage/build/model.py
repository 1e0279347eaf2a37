"""The flat, numpy-only description of a structure that the solvers run.

Builders append components to a :class:`ModelBuilder`; :meth:`ModelBuilder.finish` returns a
frozen :class:`Model`. Nothing here imports Taichi, so builders are unit-tested on arrays.

Line elements (twines, ropes, tubes) are massless springs whose mass, displaced volume and
added mass are lumped half to each end node (000 §2.1: mass points at knots and junctions,
massless springs between them). Hydrodynamic loads on a line element use the cross-flow
principle (001 eqs. 9-16) with its projected width ``drag_width_m`` (for a grouped virtual bar,
the number of real twines it stands for × the twine diameter, 000 §2.1.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..components import Component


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


class ModelBuilder:
    """Accumulates nodes, springs and panels from several components."""

    def __init__(self, water_density_kg_m3: float, added_mass_coefficient: float):
        self.rho_w = water_density_kg_m3
        self.ca_line = added_mass_coefficient
        self._pos: list[np.ndarray] = []
        self._mass: list[np.ndarray] = []
        self._vol: list[np.ndarray] = []
        self._amass: list[np.ndarray] = []
        self._cda: list[np.ndarray] = []
        self._fixed: list[np.ndarray] = []
        self._ncomp: list[np.ndarray] = []
        self._n = 0
        self._spr: dict[str, list[np.ndarray]] = {
            k: [] for k in ("ij", "l0", "ea", "ea2", "ba", "tonly", "width", "dtw", "cn", "ct",
                            "re", "comp")
        }
        self._tri: list[np.ndarray] = []
        self._tri_sn: list[np.ndarray] = []
        self._tri_comp: list[np.ndarray] = []
        self.node_sets: dict[str, np.ndarray] = {}
        self.volume_rings: np.ndarray | None = None
        self.info: dict = {}
        # lumped line-element properties, resolved in finish()
        self._lumped: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._extra_cda: list[tuple[np.ndarray, np.ndarray]] = []
        self._contact: list[tuple[np.ndarray, float]] = []
        self._wet_radius: list[tuple[np.ndarray, float]] = []
        self._external: list[tuple[np.ndarray, np.ndarray]] = []

    # ---------------------------------------------------------------- nodes
    def add_nodes(self, positions, component: Component, fixed=False) -> np.ndarray:
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        n = len(positions)
        idx = np.arange(self._n, self._n + n)
        self._pos.append(positions)
        zeros = np.zeros(n)
        self._mass.append(zeros.copy())
        self._vol.append(zeros.copy())
        self._amass.append(zeros.copy())
        self._cda.append(zeros.copy())
        self._fixed.append(np.broadcast_to(np.asarray(fixed, bool), (n,)).copy())
        self._ncomp.append(np.full(n, int(component)))
        self._n += n
        return idx

    def add_point_mass(self, nodes, mass_kg, volume_m3, added_mass_coefficient=0.5, cda_m2=0.0):
        """Point bodies (sinkers, knots): mass, displaced volume, sphere added mass
        (potential-flow C_a = 0.5) and sphere drag C_d × A."""
        nodes = np.atleast_1d(nodes)
        self._lumped.append((
            nodes,
            np.broadcast_to(np.asarray(mass_kg, float), nodes.shape).copy(),
            np.broadcast_to(np.asarray(volume_m3, float), nodes.shape).copy(),
            np.broadcast_to(np.asarray(volume_m3, float) * added_mass_coefficient * self.rho_w,
                            nodes.shape).copy(),
        ))
        self._extra_cda.append((nodes, np.broadcast_to(np.asarray(cda_m2, float),
                                                       nodes.shape).copy()))

    # -------------------------------------------------------------- springs
    def add_springs(
        self,
        i,
        j,
        *,
        component: Component,
        axial_stiffness_N,
        tension_only: bool,
        linear_mass_kg_m=0.0,
        linear_volume_m3_m=0.0,
        drag_width_m=0.0,
        twine_diameter_m=0.0,
        normal_cd=1.2,
        tangential_cd=0.1,
        reynolds_cd=False,
        rest_length_m=None,
        quadratic_stiffness_N=0.0,
        axial_damping_Ns=0.0,
    ) -> np.ndarray:
        """Add springs i–j; their mass (linear density × rest length) and displaced volume are
        lumped half to each end, with cylinder added mass C_a × ρ × volume."""
        i = np.atleast_1d(np.asarray(i, dtype=np.int64))
        j = np.atleast_1d(np.asarray(j, dtype=np.int64))
        n = len(i)
        if rest_length_m is None:
            pos = self.positions()
            rest_length_m = np.linalg.norm(pos[j] - pos[i], axis=1)
        rest = np.broadcast_to(np.asarray(rest_length_m, float), (n,)).copy()
        if np.any(rest <= 0):
            raise ValueError(f"{component.name}: zero-length spring")

        def b(v, dtype=float):
            return np.broadcast_to(np.asarray(v, dtype), (n,)).copy()

        first = sum(len(a) for a in self._spr["l0"])
        self._spr["ij"].append(np.stack([i, j], axis=1))
        self._spr["l0"].append(rest)
        self._spr["ea"].append(b(axial_stiffness_N))
        self._spr["ea2"].append(b(quadratic_stiffness_N))
        self._spr["ba"].append(b(axial_damping_Ns))
        self._spr["tonly"].append(b(tension_only, bool))
        self._spr["width"].append(b(drag_width_m))
        self._spr["dtw"].append(b(twine_diameter_m))
        self._spr["cn"].append(b(normal_cd))
        self._spr["ct"].append(b(tangential_cd))
        self._spr["re"].append(b(reynolds_cd, bool))
        self._spr["comp"].append(np.full(n, int(component)))
        m_half = 0.5 * b(linear_mass_kg_m) * rest
        v_half = 0.5 * b(linear_volume_m3_m) * rest
        for ends in (i, j):
            self._lumped.append((ends, m_half, v_half, self.ca_line * self.rho_w * v_half))
        return np.arange(first, first + n)

    def add_triangles(self, tris, solidity: float, component: Component):
        tris = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
        self._tri.append(tris)
        self._tri_sn.append(np.full(len(tris), float(solidity)))
        self._tri_comp.append(np.full(len(tris), int(component)))

    def set_contact_side(self, nodes, side: float) -> None:
        """Tag nodes for net-to-net contact with the side of the other net they keep."""
        self._contact.append((np.asarray(nodes, np.int64), float(side)))

    def set_wetting_radius(self, nodes, radius_m: float) -> None:
        """Nodes that stand for a floating tube of this radius (their wetted fraction is the
        tube's submerged circular segment)."""
        self._wet_radius.append((np.asarray(nodes, np.int64), float(radius_m)))

    def add_external_force(self, nodes, force_N) -> None:
        """A constant load on nodes (N each, a 3-vector), e.g. the mean wind thrust or wave
        drift on a moored body; the kernels ramp it up with the current."""
        nodes = np.atleast_1d(np.asarray(nodes, np.int64))
        self._external.append((nodes, np.broadcast_to(np.asarray(force_N, float),
                                                      (len(nodes), 3)).copy()))

    def positions(self) -> np.ndarray:
        return np.concatenate(self._pos) if self._pos else np.zeros((0, 3))

    # --------------------------------------------------------------- finish
    def finish(self) -> Model:
        n = self._n
        mass = np.concatenate(self._mass)
        vol = np.concatenate(self._vol)
        amass = np.concatenate(self._amass)
        cda = np.concatenate(self._cda)
        for nodes, m, v, am in self._lumped:
            np.add.at(mass, nodes, m)
            np.add.at(vol, nodes, v)
            np.add.at(amass, nodes, am)
        for nodes, c in self._extra_cda:
            np.add.at(cda, nodes, c)
        s = {k: (np.concatenate(v) if v else None) for k, v in self._spr.items()}
        if s["ij"] is None:
            s = {
                "ij": np.zeros((0, 2), np.int64),
                **{k: np.zeros(0) for k in ("l0", "ea", "ea2", "ba", "width", "dtw", "cn",
                                            "ct")},
                "tonly": np.zeros(0, bool), "re": np.zeros(0, bool), "comp": np.zeros(0, int),
            }
        free = ~np.concatenate(self._fixed)
        if np.any((mass + amass)[free] <= 0):
            bad = int(np.flatnonzero((mass + amass <= 0) & free)[0])
            raise ValueError(f"node {bad} is free but has no mass")
        tris = np.concatenate(self._tri) if self._tri else np.zeros((0, 3), np.int64)
        contact_side = np.zeros(n)
        for nodes, side in self._contact:
            contact_side[nodes] = side
        wet_radius = np.zeros(n)
        for nodes, r in self._wet_radius:
            wet_radius[nodes] = r
        external = np.zeros((n, 3))
        for nodes, f in self._external:
            np.add.at(external, nodes, f)
        return Model(
            position_m=np.concatenate(self._pos),
            mass_kg=mass,
            volume_m3=vol,
            added_mass_kg=amass,
            sphere_cda_m2=cda,
            fixed=np.concatenate(self._fixed),
            node_component=np.concatenate(self._ncomp),
            springs=s["ij"],
            rest_length_m=s["l0"],
            axial_stiffness_N=s["ea"],
            tension_only=s["tonly"],
            drag_width_m=s["width"],
            twine_diameter_m=s["dtw"],
            normal_cd=s["cn"],
            tangential_cd=s["ct"],
            reynolds_cd=s["re"],
            spring_component=s["comp"],
            triangles=tris,
            triangle_solidity=np.concatenate(self._tri_sn) if self._tri_sn else np.zeros(0),
            triangle_component=(np.concatenate(self._tri_comp) if self._tri_comp
                                else np.zeros(0, int)),
            volume_rings=(self.volume_rings if self.volume_rings is not None
                          else np.zeros((0, 0), np.int64)),
            contact_side=contact_side,
            wetting_radius_m=wet_radius,
            quadratic_stiffness_N=s["ea2"],
            axial_damping_Ns=s["ba"],
            external_force_N=external,
            node_sets=dict(self.node_sets),
            info=dict(self.info, n_nodes=n),
        )
