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


#: docs/validation.md's 002 tables and the sweep results they are written from
STUDY_TABLES = {
    "**As shipped: the egg net's wake not counted**": ("egg_net_2025.csv", "egg_net"),
    "**Sensitivity: the recovering wake**": ("egg_net_2025.csv", "egg_net_recovering_wake"),
    "**Sensitivity: Kim's factors chained (002 as written)**": ("egg_net_2025_chained.csv",
                                                                 "egg_net_chained"),
}


def _table_after(lines: list[str], title: str) -> list[list[str]]:
    """The body rows (cells) of the first Markdown table after the line ``title``."""
    i = lines.index(title) + 1
    while not lines[i].startswith("|"):
        i += 1
    i += 2  # header and separator
    body = []
    while i < len(lines) and lines[i].startswith("|"):
        body.append([c.strip() for c in lines[i].strip("|").split("|")])
        i += 1
    return body


def test_the_validation_tables_are_the_shipped_sweep_results(no_taichi):
    """Every row of the 002 tables in docs/validation.md is the shipped CSV's run, once and
    in order: depths, volume ratio, loss (against the cage-alone run), penetration,
    converged, steps and wall time as rounded in the table. Rerunning a sweep and not its
    tables (or the other way round) fails here."""
    import csv

    lines = (ROOT / "docs" / "validation.md").read_text().split("\n")
    results = ROOT / "benchmarks" / "results"
    shipped = list(csv.DictReader(open(results / "egg_net_2025.csv")))
    cage = {r["current.speed_m_s"]: float(r["volume_ratio"]) for r in shipped
            if r["group"] == "cage_only"}
    for title, (name, group) in STUDY_TABLES.items():
        runs = [r for r in csv.DictReader(open(results / name)) if r["group"] == group]
        table = _table_after(lines, title)
        assert len(table) == len(runs), (title, len(table), len(runs))
        for row, r in zip(table, runs, strict=True):
            ratio = float(r["volume_ratio"])
            want = [f"{float(r['current.speed_m_s']):g}",
                    f"{float(r['egg_net.sinker_weight_N']):g}",
                    f"{float(r['egg_net_bottom_depth_upstream_m']):.2f}",
                    f"{float(r['egg_net_bottom_depth_downstream_m']):.2f}",
                    f"{100 * ratio:.2f}",
                    f"{100 * (cage[r['current.speed_m_s']] - ratio):.2f}",
                    f"{1000 * float(r['max_penetration_m']):.1f}", r["converged"],
                    r["steps"], f"{float(r['wall_time_s']):.0f}"]
            assert row == want, (title, row, want)


#: the Markdown pages the project ships (the front door and docs/)
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
         ROOT / "benchmarks" / "README.md"]


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but ``-`` and ``_`` dropped,
    spaces as ``-``."""
    import re

    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    lines = page.read_text().split("\n")
    heads, fenced = [], False
    for line in lines:
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and line.startswith("#"):
            heads.append(_anchor(line.lstrip("#")))
    return set(heads)


def _links(page: Path):
    """(target, anchor) of every relative Markdown link and image outside code."""
    import re

    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target):
            continue  # https:, mailto:
        path, _, anchor = target.partition("#")
        yield path, anchor


def test_every_link_of_the_docs_resolves():
    """Every relative link and image of README.md, docs/ and benchmarks/README.md names a
    file the project ships, and its #anchor a heading of that file: moving a section
    breaks no link. Nothing links above the repository (no ../shared)."""
    bad = []
    for page in PAGES:
        for path, anchor in _links(page):
            target = (page.parent / path).resolve() if path else page
            if not target.is_relative_to(ROOT) or not target.exists():
                bad.append(f"{page.relative_to(ROOT)}: {path}")
            elif anchor and target.suffix == ".md" and anchor not in _anchors(target):
                bad.append(f"{page.relative_to(ROOT)}: {path}#{anchor}")
    assert not bad, bad


def test_readme_is_a_front_door():
    """README.md stays short (at most 350 lines) and keeps the map of the package, the
    verbs of the command line and the pointers to docs/ near its top."""
    text = (ROOT / "README.md").read_text()
    lines = text.split("\n")
    assert len(lines) <= 350, len(lines)
    heads = [line for line in lines if line.startswith("## ")]
    for head in ("## The two commands", "## Quick start", "## Python", "## The package",
                 "## The command line", "## Solvers", "## Documentation"):
        assert head in heads, head
    for page in sorted((ROOT / "docs").glob("*.md")):
        assert f"(docs/{page.name})" in text, page.name
