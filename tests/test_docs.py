"""The generated scene reference is up to date, and lists every key the schema has."""

from pathlib import Path

from taichi_cage.scene import reference
from taichi_cage.scene.schema import Scene

ROOT = Path(__file__).resolve().parents[1]


def test_scene_reference_is_up_to_date(no_taichi):
    """docs/scene_reference.md is what ``python -m taichi_cage.scene.reference`` writes:
    regenerate it after changing the schema."""
    doc = (ROOT / "docs" / "scene_reference.md").read_text()
    assert doc == reference.render(), (
        "docs/scene_reference.md is out of date: run "
        "'python -m taichi_cage.scene.reference > docs/scene_reference.md'")


def test_scene_reference_has_every_leaf_key(no_taichi):
    """Every key of a resolved default scene appears with its default."""
    text = reference.render()

    def leaves(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict) and v and k not in ("line_types",):
                yield from leaves(v, f"{prefix}{k}.")
            elif not isinstance(v, list):
                yield f"{prefix}{k}", v

    for key, _ in leaves(Scene().model_dump(mode="json")):
        assert f"| `{key}` |" in text or f"## `{key}" in text, key
    assert "| `current.profile.exponent` | number | `0.142857` | > 0, ≤ 1 |" in text
    assert "| `moorings.lines.<i>.length_m` | number | required |" in text


def test_scene_reference_keeps_the_notes_of_every_schema_module(no_taichi):
    """The keys' notes come from the ``#:`` comments of each module that defines scene
    models (the structure's, the moorings' and the run's), not of schema.py alone."""
    text = reference.render()
    for key, words in {"cage.meshes_around": "virtual meshes around",
                       "moorings.safety_factor": "a run warns when",
                       "solver.spectral_radius": "spectral radius"}.items():
        row = next(line for line in text.splitlines() if line.startswith(f"| `{key}` |"))
        note = row.strip().strip("|").split("|")[-1].strip()
        assert words in note, row
