"""Netting keys of a scene: the twine (mesh bar, knots, material) and its fouling, for the
cage net and the egg collection net (re-exported by :mod:`taichi_cage.scene.schema`)."""

from __future__ import annotations

from pydantic import Field, field_validator, model_validator

from .strict import Strict


class Fouling(Strict):
    """Marine growth on the netting (docs/physics.md §5.7). Default: none, a clean net (002's
    nets). Drag and shielding see a thicker twine: ``added_diameter_m`` added to its
    diameter, or ``solidity_increase`` added to its solidity Sn (the twine diameter then
    follows from Sn = 2d/l − (d/l)²) — the parameterisation of fouling as a solidity
    increase of Gansel et al. (2015, *PLoS ONE* 10(7):e0131051, hydroids) and Gansel et al.
    (2017, OMAE2017-62030, blue mussel and kelp), so that the clean-net laws (Choo &
    Casarella, Kim's shielding) apply to the fouled net. Design practice doubles or triples
    net drag for fouling (Swift et al. 2006, *Aquacult. Eng.* 35:292-299: towed fouled
    panels; Bi et al. 2018, *Ocean Eng.* 161:195-204: hydroid-fouled nets): as a guide, a
    drag factor F on a net of solidity Sn is roughly a solidity Sn·F. ``mass_kg_m2``: the
    growth's mass per m² of netting (inertia, and weight in air); ``weight_in_water_N_m2``
    its weight in water per m² (None: neutrally buoyant, soft growth that is mostly water;
    give it for shells). The growth displaces (m g − W) / (ρ g) per m² (buoyancy, Morison
    inertia and added mass). The twine's stiffness stays the clean twine's."""

    added_diameter_m: float = Field(0.0, ge=0, lt=0.1)
    solidity_increase: float = Field(0.0, ge=0, lt=1)
    mass_kg_m2: float = Field(0.0, ge=0, lt=1000)
    weight_in_water_N_m2: float | None = Field(None, ge=0, lt=1e4)

    @model_validator(mode="after")
    def _one_thickening(self):
        if self.added_diameter_m > 0 and self.solidity_increase > 0:
            raise ValueError("give added_diameter_m or solidity_increase, not both")
        return self


class Twine(Strict):
    """Netting twine. Defaults: 002 Table 1 cage net (PE, Ø4 mm, bar 35.35 mm, SG 0.94)."""

    material: str = "PE"
    diameter_m: float = Field(0.004, gt=0, lt=0.1)
    #: bar length (knot to knot), longer than diameter_m
    mesh_bar_m: float = Field(0.03535, gt=0, lt=2.0)
    density_kg_m3: float = Field(940.0, gt=0, lt=20000)
    #: nominal modulus; PE default 1.22 GPa is 001 eq. 8's PE law (EA = C1 d², C1 = 345.37e6)
    #: divided by 000's 60 %x60 % effective area/modulus rule, inside HDPE's 0.8-1.5 GPa
    youngs_modulus_Pa: float = Field(1.22e9, gt=0, lt=1e12)
    #: knot (sphere) diameter, less than mesh_bar_m; 0 = knotless netting, no knot drag (the
    #: 002 table gives none)
    knot_diameter_m: float = Field(0.0, ge=0, lt=0.2)

    #: marine growth on the twines (none by default)
    fouling: Fouling = Field(default_factory=Fouling)

    @field_validator("mesh_bar_m")
    @classmethod
    def _bar_longer_than_twine(cls, v, info):
        """A bar no longer than the twine is thick leaves no opening: the clean net is
        closed (solidity 2d/l - (d/l)² reaches 1 at d = l)."""
        d = info.data.get("diameter_m")
        if d is not None and v <= d:
            raise ValueError(f"must be longer than the twine's diameter_m = {d:g} m (a "
                             "bar no longer than the twine leaves no mesh opening)")
        return v

    @field_validator("knot_diameter_m")
    @classmethod
    def _knot_smaller_than_bar(cls, v, info):
        """Knot centres are one bar apart: knots of a bar's diameter touch their neighbours
        (no twine between them, the knots' volume pi k³/6 per l² of netting a solid layer
        half a bar thick), so a knot must be smaller than the bar."""
        bar = info.data.get("mesh_bar_m")
        if bar is not None and v >= bar:
            raise ValueError(f"must be less than the mesh bar mesh_bar_m = {bar:g} m: "
                             "neighbouring knots, one bar apart, would overlap")
        return v

    @property
    def solidity(self) -> float:
        """Square-mesh solidity Sn = 2d/l - (d/l)² (004 eq. 1) of the clean net."""
        r = self.diameter_m / self.mesh_bar_m
        return 2 * r - r * r

    @property
    def fouled_diameter_m(self) -> float:
        """The twine diameter the water sees: clean plus ``fouling.added_diameter_m``, or the
        diameter whose solidity is the clean one plus ``fouling.solidity_increase``
        (d/l = 1 − sqrt(1 − Sn), the inverse of 004 eq. 1)."""
        f = self.fouling
        if f.solidity_increase > 0:
            return self.mesh_bar_m * (1.0 - (1.0 - min(self.solidity + f.solidity_increase,
                                                      1.0)) ** 0.5)
        return self.diameter_m + f.added_diameter_m

    @property
    def fouled_solidity(self) -> float:
        """Solidity of the fouled net (004 eq. 1 with :attr:`fouled_diameter_m`): the
        shielding's Sn."""
        r = self.fouled_diameter_m / self.mesh_bar_m
        return 2 * r - r * r


class EggNetTwine(Twine):
    """Egg collection net fabric, 002 Table 1: PET (SG 1.47), twine 353 µm, mesh bar 818 µm.
    (Its own class so that overriding one key keeps the others' PET defaults.)"""

    material: str = "PET"
    diameter_m: float = Field(353e-6, gt=0, lt=0.1)
    mesh_bar_m: float = Field(818e-6, gt=0, lt=2.0)
    density_kg_m3: float = Field(1470.0, gt=0, lt=20000)
    #: polyester textile yarn, ~10 GPa (Morton & Hearle, Physical Properties of Textile
    #: Fibres); the egg net's shape is set by drag and sinkers, not by its stretch
    youngs_modulus_Pa: float = Field(1.0e10, gt=0, lt=1e12)
