"""Net fouling (cage.net.fouling, egg_net.net.fouling): drag and the shielding's solidity
follow the fouled twine diameter, the growth's mass and weight in water are added per m² of
netting, the twine's stiffness stays the clean one's, and impossible fouling is refused."""

import math

import numpy as np
import pytest

from taichi_cage.builders.primitives import net_panel
from taichi_cage.physics.options import PhysicsOptions
from taichi_cage.physics.shielding import kim2009_factor
from taichi_cage.physics.system import make_simulation
from taichi_cage.scene import SceneError
from taichi_cage.scene.schema import Twine

RHO, G, W, H = 1025.0, 9.81, 3.0, 2.0


def panel(twine):
    return net_panel(W, H, 6, 4, twine, normal=(1.0, 0.0, 0.0), centre=(0.0, 0.0, -5.0),
                     fixed=True, normal_cd=1.2, tangential_cd=0.1, reynolds_cd=False,
                     water_density_kg_m3=RHO)


def drag_x(model, u=0.5) -> float:
    s = make_simulation(model, PhysicsOptions(water_density=RHO))
    s.set_current([u, 0.0, 0.0])
    s.evaluate_forces(1.0, 0)
    return float(s.hydro.to_numpy().sum(axis=0)[0])


def test_drag_and_solidity_scale_with_the_fouled_diameter():
    """With a constant C_n the panel's drag is proportional to the twine diameter the water
    sees: 4 mm of growth on a 4 mm twine doubles it; a solidity increase gives the diameter
    whose solidity is Sn + ΔSn (004 eq. 1) and the shielding takes that solidity."""
    clean = Twine()
    thick = Twine(fouling={"added_diameter_m": 0.004})
    f0, f1 = drag_x(panel(clean)), drag_x(panel(thick))
    assert f1 / f0 == pytest.approx(2.0, rel=1e-12)
    m1 = panel(thick)
    r = 0.008 / clean.mesh_bar_m
    assert np.all(m1.triangle_solidity == pytest.approx(2 * r - r * r, rel=1e-12))
    dsn = 0.2
    more = Twine(fouling={"solidity_increase": dsn})
    m2 = panel(more)
    assert np.all(m2.triangle_solidity == pytest.approx(clean.solidity + dsn, rel=1e-12))
    assert drag_x(m2) / f0 == pytest.approx(more.fouled_diameter_m / clean.diameter_m,
                                            rel=1e-12)
    # Kim's factor behind the fouled layer is lower: the wake of a denser net
    assert kim2009_factor(clean.solidity + dsn) < kim2009_factor(clean.solidity) - 0.2
    # the stiffness is the clean twine's (the growth carries no load)
    assert np.array_equal(m2.axial_stiffness_N, panel(clean).axial_stiffness_N)


def test_growth_mass_and_weight_per_square_metre(no_taichi):
    """A growth of 2 kg/m² weighing 5 N/m² in water adds 2 W H kg and 5 W H N of weight in
    water to the panel; without a weight in water it is neutrally buoyant."""
    def totals(twine):
        m = panel(twine)
        return m.mass_kg.sum(), (m.mass_kg * G - RHO * G * m.volume_m3).sum()

    mass0, wet0 = totals(Twine())
    mass1, wet1 = totals(Twine(fouling={"mass_kg_m2": 2.0, "weight_in_water_N_m2": 5.0}))
    assert mass1 - mass0 == pytest.approx(2.0 * W * H, rel=1e-12)
    assert wet1 - wet0 == pytest.approx(5.0 * W * H, rel=1e-10)
    mass2, wet2 = totals(Twine(fouling={"mass_kg_m2": 2.0}))
    assert mass2 - mass0 == pytest.approx(2.0 * W * H, rel=1e-12)
    assert wet2 - wet0 == pytest.approx(0.0, abs=1e-9)


def test_fouled_cage_in_a_scene(no_taichi, make_scene):
    """The scene keys reach the cage's and the egg net's netting: projected twine area
    scales with the fouled diameter, the egg net's too."""
    from taichi_cage.builders import build_structure
    from taichi_cage.components import Component

    coarse = ["cage.meshes_around=12", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3",
              "egg_net.enabled=true", "egg_net.meshes_deep=3"]

    def area(model, comp):
        sel = model.spring_component == int(comp)
        return float((model.drag_width_m[sel] * model.rest_length_m[sel]).sum())

    clean = build_structure(make_scene(*coarse))
    fouled = build_structure(make_scene(*coarse, "cage.net.fouling.added_diameter_m=0.002",
                                        "egg_net.net.fouling.solidity_increase=0.1"))
    assert area(fouled, Component.CAGE_NET) / area(clean, Component.CAGE_NET) == \
        pytest.approx(1.5, rel=1e-12)
    egg = make_scene(*coarse, "egg_net.net.fouling.solidity_increase=0.1").egg_net.net
    assert area(fouled, Component.EGG_NET) / area(clean, Component.EGG_NET) == \
        pytest.approx(egg.fouled_diameter_m / egg.diameter_m, rel=1e-12)
    assert math.isclose(egg.fouled_solidity, egg.solidity + 0.1, rel_tol=1e-12)


@pytest.mark.parametrize("sets, message", [
    (["cage.net.fouling.added_diameter_m=0.04"], r"cage\.net\.fouling\.added_diameter_m: "
                                                 r"the fouled net would be closed"),
    (["egg_net.net.fouling.solidity_increase=0.5"],
     r"egg_net\.net\.fouling\.solidity_increase: the fouled net would be closed"),
    (["cage.net.fouling.mass_kg_m2=1", "cage.net.fouling.weight_in_water_N_m2=20"],
     r"cage\.net\.fouling\.weight_in_water_N_m2: at most"),
    (["cage.net.fouling.added_diameter_m=0.001", "cage.net.fouling.solidity_increase=0.1"],
     r"cage\.net\.fouling: .*not both"),
])
def test_impossible_fouling_is_refused(no_taichi, make_scene, sets, message):
    with pytest.raises(SceneError, match=message):
        make_scene(*sets)
