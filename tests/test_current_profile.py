"""Current profiles with depth (current.profile): the load on a vertical panel is the
profile's integral over its height, a steady cage under a profile lies between the uniform
cases at its top and bottom speeds, the waves' Doppler shift takes the profile's weighted
current, and bad tables are refused naming the key."""

import math

import numpy as np
import pytest

from taichi_cage.builders.primitives import net_panel
from taichi_cage.physics.options import CurrentProfile, PhysicsOptions
from taichi_cage.physics.system import make_simulation
from taichi_cage.scene import SceneError
from taichi_cage.scene.options import effective_current, physics_options
from taichi_cage.scene.schema import Twine

RHO, CN = 1025.0, 1.2
TWINE = Twine()
DEPTH, TOP, BOTTOM, WIDTH, ROWS = 10.0, -0.5, -9.5, 2.0, 36


def panel_drag(profile: CurrentProfile, u0) -> np.ndarray:
    """Fluid load on a fixed vertical panel (normal +x, 0.5 to 9.5 m deep) at rest."""
    model = net_panel(WIDTH, TOP - BOTTOM, 4, ROWS, TWINE, normal=(1.0, 0.0, 0.0),
                      centre=(0.0, 0.0, 0.5 * (TOP + BOTTOM)), fixed=True, normal_cd=CN,
                      tangential_cd=0.1, reynolds_cd=False)
    s = make_simulation(model, PhysicsOptions(water_density=RHO, current_profile=profile))
    s.set_current(u0)
    s.evaluate_forces(1.0, 0)
    return s.hydro.to_numpy().sum(axis=0)


def drag_integral(u2_integral: float) -> float:
    """½ ρ C_n (projected twine area per metre of height) ∫ U² dz: every bar is normal to x."""
    r = TWINE.diameter_m / TWINE.mesh_bar_m
    return 0.5 * RHO * CN * 2 * r * WIDTH * u2_integral


def test_panel_drag_is_the_integral_of_the_power_law():
    """DNV-RP-C205's power law U0 ((d+z)/d)^(1/7): ∫ U² dz in closed form over the panel, and
    the uniform case at the surface speed is larger by the ratio of the integrals."""
    u0, a = 0.8, 1 / 7
    prof = CurrentProfile(kind="power_law", exponent=a, depth_m=DEPTH)
    fx = panel_drag(prof, [u0, 0.0, 0.0])

    def prim(z):
        return u0**2 * DEPTH / (2 * a + 1) * ((DEPTH + z) / DEPTH) ** (2 * a + 1)

    exact = drag_integral(prim(TOP) - prim(BOTTOM))
    assert fx[0] == pytest.approx(exact, rel=2e-3)
    uniform = panel_drag(CurrentProfile(), [u0, 0.0, 0.0])[0]
    assert uniform == pytest.approx(drag_integral(u0**2 * (TOP - BOTTOM)), rel=1e-9)
    assert fx[0] < 0.93 * uniform  # the profile is not the surface speed everywhere


def test_panel_drag_is_the_integral_of_a_table_with_turning_direction():
    """An ADCP-like table, speed falling 1.0 → 0.2 m/s and direction turning 0 → 90°
    between 2 and 8 m: the x and y loads are the integrals of the interpolated components
    (the normal bars see |U| U)."""
    pts = [(2.0, 1.0, 0.0), (8.0, 0.2, 90.0)]
    prof = CurrentProfile(kind="table", table_depth_m=(2.0, 8.0), table_speed_m_s=(1.0, 0.2),
                          table_angle_rad=(0.0, math.pi / 2))
    f = panel_drag(prof, [0.0, 0.0, 0.0])
    z = np.linspace(BOTTOM, TOP, 200001)
    h = -z
    t = np.clip((h - pts[0][0]) / (pts[1][0] - pts[0][0]), 0, 1)
    speed = 1.0 + t * (0.2 - 1.0)
    ang = t * math.pi / 2
    ux, uy = speed * np.cos(ang), speed * np.sin(ang)
    # every bar is vertical or horizontal-along-y: the vertical bars take |U| U (both
    # components normal); the y bars only the x component, |u_x| u_x, and a tangential part
    r = TWINE.diameter_m / TWINE.mesh_bar_m
    k = 0.5 * RHO * r * WIDTH
    fx = k * (np.trapezoid(CN * speed * ux, z) + np.trapezoid(CN * np.abs(ux) * ux, z))
    fy = k * (np.trapezoid(CN * speed * uy, z) + np.trapezoid(0.1 * np.abs(uy) * uy, z))
    assert f[0] == pytest.approx(fx, rel=3e-3)
    assert f[1] == pytest.approx(fy, rel=3e-3)


COARSE = ["cage.meshes_around=12", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3",
          "water.depth_m=30"]


def test_cage_under_a_profile_lies_between_the_uniform_cases(make_scene):
    """The steady coarse 002 cage in a 1/7 power law (0.5 m/s at the surface, 30 m water)
    deforms less than in 0.5 m/s everywhere and more than in the profile's speed at the
    lower rim everywhere: volume ratio and drag between the two uniform cases."""
    from taichi_cage.run import simulate

    u0 = 0.5
    u_bottom = u0 * ((30.0 - 15.05) / 30.0) ** (1 / 7)

    def run(*sets):
        s = simulate(make_scene(*COARSE, *sets), quiet=True).summary
        assert s["converged"]
        return s["volume_ratio"], s["drag_N"][0]

    v_prof, d_prof = run(f"current.speed_m_s={u0}", "current.profile.kind=power_law")
    v_top, d_top = run(f"current.speed_m_s={u0}")
    v_bot, d_bot = run(f"current.speed_m_s={u_bottom}")
    # well inside: not at either end (a profile that reached only some loads would sit at
    # the surface case)
    assert 0.2 < (v_prof - v_top) / (v_bot - v_top) < 0.9
    assert 0.2 < (d_top - d_prof) / (d_top - d_bot) < 0.9


def test_doppler_shift_takes_the_weighted_current(no_taichi, make_scene):
    """Kirby & Chen's effective current: the uniform current itself for a uniform profile
    and, for the 1/7 law, close to the surface speed for a short wave and to the depth mean
    for a long one."""
    base = ["water.depth_m=30", "current.speed_m_s=0.5"]
    uniform = make_scene(*base)
    assert effective_current(uniform, 0.0, 2 * math.pi / 5) == pytest.approx(0.5, rel=1e-9)
    prof = make_scene(*base, "current.profile.kind=power_law")
    short = effective_current(prof, 0.0, 2 * math.pi / 2.0)
    long = effective_current(prof, 0.0, 2 * math.pi / 60.0)
    assert 0.49 < short < 0.5
    assert long == pytest.approx(0.5 * 7 / 8, rel=0.03)  # depth mean of the 1/7 law
    # along the waves only: waves across the current see none of it
    assert abs(effective_current(prof, 90.0, 2 * math.pi / 8)) < 1e-12


@pytest.mark.parametrize("sets, message", [
    (["current.profile.kind=power_law", "current.speed_m_s=0.5"],
     r"current\.profile\.kind: the power_law profile .* needs water\.depth_m"),
    (["current.profile.kind=table", "current.profile.points=[[0, 0.5], [5, 0.3], [3, 0.2]]"],
     r"current\.profile\.points\.2: depths must increase"),
    (["current.profile.kind=table", "current.profile.points=[[0, 0.5]]",
      "current.speed_m_s=0.4"], r"current\.speed_m_s: must be 0 .* table"),
    (["current.profile.kind=table", "current.profile.points=[[0, 6.5]]"],
     r"current\.profile\.points\.0: speed must be 0 to 5"),
    (["current.profile.kind=table", "water.depth_m=20",
      "current.profile.points=[[0, 0.5], [25, 0.1]]"],
     r"current\.profile\.points\.1: depth 25 m is below the seabed"),
    (["current.profile.wind_speed_m_s=0.2"], r"current\.profile\.wind_speed_m_s: .*power_law"),
])
def test_bad_profiles_are_refused_naming_the_key(no_taichi, make_scene, sets, message):
    with pytest.raises(SceneError, match=message):
        make_scene(*sets)


def test_table_reference_speed_and_direction(no_taichi, make_scene):
    """A table's reference: its largest speed, the mean direction over the cage's depth for
    the shielding rays."""
    scene = make_scene("current.profile.kind=table",
                       "current.profile.points=[[0, 0.6, 90], [20, 0.2, 90]]")
    opt = physics_options(scene)
    assert opt.current_speed_m_s == 0.6 and opt.shielding.direction_deg == pytest.approx(90)
    assert np.allclose(opt.current_profile.velocity(np.array([-10.0]), opt.current_m_s),
                       [[0.0, 0.4, 0.0]], atol=1e-12)
