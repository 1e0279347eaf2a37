"""Scene loading: overrides of nested defaults keep the defaults of their own section."""

from pathlib import Path

from taichi_cage.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]


def test_partial_override_keeps_section_defaults():
    """Overriding one key of a section the YAML leaves out must not reset its siblings to
    another section's defaults (the egg net's PET twine is not the cage's PE twine)."""
    s = load_scene(ROOT / "scenes" / "tuna_cage_egg_net.yaml",
                   ["egg_net.net.youngs_modulus_Pa=3e9", "cage.lower_edge_sinkers.diameter_m=0.1"])
    assert s.egg_net.net.diameter_m == 353e-6 and s.egg_net.net.mesh_bar_m == 818e-6
    assert s.egg_net.net.material == "PET" and s.egg_net.net.youngs_modulus_Pa == 3e9
    assert abs(s.egg_net.net.solidity - 0.6768) < 1e-4  # 002 Table 1
    assert s.cage.lower_edge_sinkers.count == 0
    assert s.cage.lower_edge_sinkers.weight_in_water_N == 0.0


def test_egg_net_is_off_unless_enabled():
    s = load_scene(ROOT / "scenes" / "tuna_cage.yaml", ["egg_net.sinker_weight_N=19.6"])
    assert s.egg_net.enabled is False
    s = load_scene(ROOT / "scenes" / "tuna_cage_egg_net.yaml")
    assert s.egg_net.enabled is True
