"""The published comparisons of docs/validation.md, rerun and asserted.

Two tiers:

- ``@pytest.mark.validation`` (``make validate``, i.e. ``pytest -m validation``): the
  validation page's result tables at their stated resolution — the 002 cage's volume ratio
  at 0.2–0.6 m/s, representative egg-net depths, 001's mooring force and pitch, 000's
  wave/current tension ratio and 004's line-length study. Every expected number is read from
  docs/validation.md itself, so the tables and the code cannot drift apart silently: a
  change that moves a result fails here until the page's table is regenerated.
- unmarked: coarse, fast versions of the same claims in the default suite (002 cage at
  0.4 m/s, 001 case 12, 000's ratio over 80 s, and 004 in full: it takes seconds; the
  egg-net one is in tests/test_egg_net_contact.py).

Tolerances. Against the papers: the page's own stated claims ("within 6 percentage points
of eq. 21", "every 002 depth within 0.5 m", "inside 001's range ... within ±20 %", "within
30 % of 000's 2.8"). Against the page's own tables (reproduction): the steady runs stop at
a residual of 1 N and a volume change of 1e-5 per 500 iterations, and round-off on another
CPU decides where in that band they stop; the page's own sensitivity study puts the model's
resolution effect at ≤ 0.6 pp of volume ratio (48 → 72 meshes around), so a reproduced
volume ratio must be within 0.5 pp, an egg-net depth within 0.1 m (a fifth of the page's
0.5 m claim), a transient's peak tension within 5 %.
"""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from taichi_cage.run import run_scene
from taichi_cage.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
# the page whose tables and claims this file reruns
PAGE = (ROOT / "docs" / "validation.md").read_text()
SCENES = ROOT / "scenes"

VOLUME_PP = 0.5  # reproduction of a tabled volume ratio (pp)
DEPTH_M = 0.1  # reproduction of a tabled egg-net depth (m)
PEAK_REL = 0.05  # reproduction of a tabled transient peak tension (relative)


# ------------------------------------------------------------ the page's tables
def _num(cell: str) -> float:
    """First number in a table cell ('−49.9 %', '2373.5 kN', '**2.32**')."""
    m = re.search(r"[-−]?\d+(?:\.\d+)?", cell.replace("**", ""))
    assert m, f"no number in the validation page's cell {cell!r}"
    return float(m.group().replace("−", "-"))


def page_table(after: str) -> list[list[str]]:
    """Body rows (cells as strings) of the first markdown table after the line containing
    ``after``."""
    lines = PAGE.splitlines()
    start = next((i for i, line in enumerate(lines) if after in line), None)
    assert start is not None, f"docs/validation.md has no line containing {after!r}"
    rows, seen = [], False
    # the line named may be the table's header row itself
    for line in lines[start if lines[start].startswith("|") else start + 1:]:
        if line.startswith("|"):
            seen = True
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                rows.append(cells)
        elif seen:
            break
    assert len(rows) > 1, f"no table after {after!r}"
    return rows[1:]  # without the header


def cage_002_table() -> dict[float, tuple[float, float]]:
    """speed → (002 eq. 21 %, the page's taichi_cage %)."""
    rows = page_table("### 002 tuna cage, volume ratio vs current speed")
    return {_num(r[0]): (_num(r[1]), _num(r[2])) for r in rows}


def egg_table(heading: str) -> dict[tuple[float, float], dict]:
    rows = page_table(heading)
    return {(_num(r[0]), _num(r[1])): dict(up=_num(r[2]), down=_num(r[3]), ratio=_num(r[4]),
                                           converged=r[7] == "True") for r in rows}


def egg_paper_depths() -> dict[str, float]:
    """002's reported depths, from the header of the page's comparison table."""
    line = next(x for x in PAGE.splitlines() if x.startswith("| case | downstream 0.2"))
    found = re.findall(r"(\w+) (0\.\d) m/s, ([\d.]+) N \(002: ([\d.]+)\)", line)
    assert len(found) == 5, line
    return {f"{side} {speed} {w}": float(d) for side, speed, w, d in found}


def table_001() -> dict[int, dict]:
    rows = page_table("### Results against 001")
    out = {}
    for r in rows:
        p8 = [_num(v) for v in r[5].split("/")]
        out[int(r[0])] = dict(h=_num(r[1]) / 100, t=_num(r[2]), f8=_num(r[3]), f12=_num(r[4]),
                              pitch8=p8)
    return out


def test_validation_page_tables_parse():
    """The parsers find every table the validation suite reads (cheap; default suite)."""
    cage = cage_002_table()
    assert sorted(cage) == [0.2, 0.3, 0.4, 0.5, 0.6]
    assert cage[0.4] == (80.1, 79.9)
    assert len(egg_table(EGG_HEADING)) == 25
    assert len(egg_table("**Sensitivity: the recovering wake**")) == 15
    assert len(egg_table("**Sensitivity: Kim's factors chained (002 as written)**")) == 25
    assert egg_paper_depths()["upstream 0.2 0"] == 1.61
    t = table_001()
    assert len(t) == 12 and t[12]["h"] == 0.35 and t[12]["t"] == 2.0
    assert len(page_table("### 004 line length")) == 3
    rows = page_table("| quantity (after the 20 s ramp-up)")
    assert rows[0][0].startswith("peak upstream-line") and _num(rows[0][2]) == 121.8
    assert any(r[0].startswith("ratio waves / current, peak / peak") for r in rows)


# ----------------------------------------------------------------- 002 cage
#: 002 eq. 21 claim on the page: "At 0.3–0.6 m/s the model is within 6 percentage points"
EQ21_PP = 6.0


def _cage(tmp_path, speed, *sets):
    scene = load_scene(SCENES / "tuna_cage.yaml",
                       [f"current.speed_m_s={speed}", "output.snapshots=0",
                        "output.render=false", *sets])
    s = run_scene(scene, tmp_path / f"v{speed}", quiet=True, threads=1)
    assert s["converged"], s["message"]
    return s


@pytest.mark.validation
@pytest.mark.parametrize("speed", [0.2, 0.3, 0.4, 0.5, 0.6])
def test_002_cage_volume_ratio_table(tmp_path, speed):
    """The page's table '002 tuna cage, volume ratio vs current speed' at the default resolution
    (2305 nodes): our column within 0.5 pp, and 002 eq. 21 within 6 pp at 0.3–0.6 m/s."""
    eq21, ours = cage_002_table()[speed]
    got = 100.0 * _cage(tmp_path, speed)["volume_ratio"]
    assert got == pytest.approx(ours, abs=VOLUME_PP), (speed, got, ours)
    if speed >= 0.3:
        assert abs(got - eq21) <= EQ21_PP, (speed, got, eq21)


def test_002_cage_coarse_volume_ratio_near_eq21(tmp_path):
    """Fast version: the page's 'mesh_coarse' variant (48 × 10 × 8 virtual meshes) at
    0.4 m/s, within 6 pp of 002 eq. 21 and within 0.6 pp of the full-resolution value on the page
    (the page's own coarse-vs-default difference at 0.6 m/s)."""
    eq21, ours = cage_002_table()[0.4]
    s = _cage(tmp_path, 0.4, "cage.meshes_around=48", "cage.meshes_deep=10",
              "cage.bottom_meshes_radial=8")
    got = 100.0 * s["volume_ratio"]
    assert abs(got - eq21) <= EQ21_PP, got
    assert got == pytest.approx(ours, abs=0.6 + VOLUME_PP), got


#: the page (sensitivity study): "Mesh refinement converges (48 → 72 → 96 virtual meshes
#: around: 51.9 → 52.5 → 52.7 % at 0.6 m/s)"
MESHES = {"mesh_coarse": (48, 10, 8), "baseline": (72, 14, 11), "mesh_fine": (96, 20, 15)}


@pytest.mark.validation
def test_002_cage_mesh_refinement(tmp_path):
    """The page's refinement claim at 0.6 m/s: 48 → 72 moves the volume ratio by at most
    the page's 0.6 pp, 72 → 96 by less than that (converging), each step by no more than
    the page's study reports plus the reproduction tolerance."""
    got = {}
    for name, (na, nd, nb) in MESHES.items():
        s = _cage(tmp_path / name, 0.6, f"cage.meshes_around={na}", f"cage.meshes_deep={nd}",
                  f"cage.bottom_meshes_radial={nb}")
        got[name] = 100.0 * s["volume_ratio"]
    d1 = abs(got["baseline"] - got["mesh_coarse"])
    d2 = abs(got["mesh_fine"] - got["baseline"])
    assert d1 <= 0.6 + 0.05, got  # the page: 51.9 → 52.5
    assert d2 < d1, got  # and 52.5 → 52.7


# ----------------------------------------------------------------- 002 egg net
#: the page's claims for the shipped egg-net scene (docs/validation.md, egg collection net):
#: each 002 depth within these of 002's (the egg-net wake issue's tolerances)
EGG_CASES = {  # (speed, sinker) → [(002 depth's key, tolerance m)]
    (0.2, 0.0): [("downstream 0.2 0", 0.5), ("upstream 0.2 0", 0.5)],
    (0.6, 19.6): [("downstream 0.6 19.6", 0.5)],
    (0.6, 0.0): [("downstream 0.6 0", 0.5)],
    (0.6, 78.5): [("downstream 0.6 78.5", 0.4)],
}
EGG_HEADING = "**As shipped: the egg net's wake not counted**"


def _egg_run(tmp_path, speed, sinker, extra=()):
    sets = [f"current.speed_m_s={speed}", f"egg_net.sinker_weight_N={sinker}",
            "output.snapshots=0", "output.render=false", *extra]
    scene = load_scene(SCENES / "tuna_cage_egg_net.yaml", sets)
    s = run_scene(scene, tmp_path / "egg", quiet=True, threads=1)
    assert s["converged"], s["message"]
    assert not s["contact_overflow"]
    # the page: "The largest penetration is below the 20 mm contact thickness in every run"
    assert s["max_penetration_m"] < s["contact_thickness_m"]
    return s


@pytest.mark.validation
@pytest.mark.parametrize("case", list(EGG_CASES), ids=lambda c: f"{c[0]}-{c[1]}")
def test_002_egg_net_depths(tmp_path, case):
    """Representative rows of the page's shipped egg-net table (default resolution,
    Newton): depths within 0.1 m and volume ratio within 0.5 pp of the page's row, and
    within the page's claimed distance of 002's depths."""
    speed, sinker = case
    row = egg_table(EGG_HEADING)[(speed, sinker)]
    assert row["converged"]
    s = _egg_run(tmp_path, speed, sinker)
    up, down = s["egg_net_bottom_depth_upstream_m"], s["egg_net_bottom_depth_downstream_m"]
    assert up == pytest.approx(row["up"], abs=DEPTH_M)
    assert down == pytest.approx(row["down"], abs=DEPTH_M)
    assert 100 * s["volume_ratio"] == pytest.approx(row["ratio"], abs=VOLUME_PP)
    paper = egg_paper_depths()
    for key, tolerance in EGG_CASES[case]:
        got = up if key.startswith("upstream") else down
        assert abs(got - paper[key]) <= tolerance, (key, got, paper[key])


# ----------------------------------------------------------------- 001
#: 001's range of the maximum mooring force (physics.md, validation.md: "about 1.5–3.5 N") and the
#: page's claim at 12 cm/s ("within ±20 % of 001's range everywhere")
F001 = (1.5, 3.5)
PITCH_001_DEG = 16.0  # "pitch up to about 16°"


def _g20(tmp_path, case, speed, *sets):
    t = table_001()[case]
    scene = load_scene(SCENES / "gravity_cage_1to20_waves.yaml",
                       [f"waves.height_m={t['h']}", f"waves.period_s={t['t']}",
                        f"current.speed_m_s={speed}", "output.snapshots=0",
                        "output.render=false", *sets])
    s = run_scene(scene, tmp_path / f"g{case}_{speed}", quiet=True, threads=1)
    assert s["completed"], s["message"]
    st = s["statistics"]
    f = max(st["anchor_tension_up_left_N"]["max"], st["anchor_tension_up_right_N"]["max"])
    return t, f, st["collar_pitch_deg"]


@pytest.mark.validation
@pytest.mark.parametrize("case", [1, 12])
def test_001_mooring_force_and_pitch(tmp_path, case):
    """Cases 01 (H 20 cm, T 1.2 s: the smallest force) and 12 (H 35 cm, T 2.0 s: the largest)
    of the page's 001 table, at full resolution and 20 s: F_max inside 001's 1.5–3.5 N at
    8 cm/s and within ±20 % of it at 12 cm/s, the stronger current raising it by the
    page's 12–19 %, pitch within 16° and symmetric within 1°; and the page's numbers
    reproduced (F within 5 %, pitch within 0.5°)."""
    t, f8, pitch = _g20(tmp_path, case, 0.08)
    _, f12, _ = _g20(tmp_path, case, 0.12)
    assert f8 == pytest.approx(t["f8"], rel=PEAK_REL)
    assert f12 == pytest.approx(t["f12"], rel=PEAK_REL)
    assert F001[0] <= f8 <= F001[1], f8
    assert 0.8 * F001[0] <= f12 <= 1.2 * F001[1], f12
    assert 0.12 - 0.005 <= f12 / f8 - 1.0 <= 0.19 + 0.005, f12 / f8
    assert max(pitch["max"], -pitch["min"]) <= PITCH_001_DEG
    assert abs(pitch["max"] + pitch["min"]) <= 1.0
    assert pitch["max"] == pytest.approx(t["pitch8"][0], abs=0.5)
    assert pitch["min"] == pytest.approx(t["pitch8"][1], abs=0.5)


def test_001_coarse_mooring_force_and_pitch(tmp_path):
    """Fast version: case 12 (H 35 cm, T 2.0 s) on the 8 × 3 grid with 4-segment lines,
    dt 1e-4 s, 8 s (3 s ramp): the same claims as the full runs — F_max inside 001's range at
    8 cm/s and within ±20 % of it at 12 cm/s, raised 12–19 % by the stronger current, pitch
    within 16° and symmetric within 1°."""
    coarse = ["cage.meshes_around=8", "cage.meshes_deep=3",
              *(f"moorings.lines.{k}.segments=4" for k in range(4)),
              "solver.t_end_s=8", "solver.ramp_s=3", "solver.dt_s=1e-4"]
    _, f8, pitch = _g20(tmp_path, 12, 0.08, *coarse)
    _, f12, _ = _g20(tmp_path, 12, 0.12, *coarse)
    assert F001[0] <= f8 <= F001[1], f8
    assert 0.8 * F001[0] <= f12 <= 1.2 * F001[1], f12
    assert 0.12 - 0.005 <= f12 / f8 - 1.0 <= 0.19 + 0.005, f12 / f8
    assert max(pitch["max"], -pitch["min"]) <= PITCH_001_DEG
    assert abs(pitch["max"] + pitch["min"]) <= 1.0


# ----------------------------------------------------------------- 000
#: benchmarks/mediterranean_000.py's criterion: "our ratio within 30 % of 000's 2.8"
PAPER_000 = 2.8


@pytest.mark.validation
def test_000_wave_current_tension_ratio(tmp_path):
    """benchmarks/mediterranean_000.py at its stated resolution (2209 nodes, 300 s, two runs):
    the peak upstream-line tension ratio waves/current within 30 % of 000's 2.8, and the
    page's 2.32 and 52.5 kN / 121.8 kN reproduced within 5 %."""
    rows = page_table("| quantity (after the 20 s ramp-up)")
    peak = next(r for r in rows if r[0].startswith("peak upstream-line"))
    ratio_row = next(r for r in rows if r[0].startswith("ratio waves / current, peak / peak"))
    bench = _load("mediterranean_000")
    out = tmp_path / "m000.json"
    assert bench.main(["--out", str(tmp_path / "runs"), "--results", str(out)]) == 0
    res = json.loads(out.read_text())
    c = res["cases"]["current"]["upstream_fairlead_N"]["max_"]
    w = res["cases"]["waves"]["upstream_fairlead_N"]["max_"]
    assert abs(w / c / PAPER_000 - 1.0) <= 0.30, w / c
    assert w / c == pytest.approx(_num(ratio_row[2]), rel=PEAK_REL)
    assert c / 1e3 == pytest.approx(_num(peak[1]), rel=PEAK_REL)
    assert w / 1e3 == pytest.approx(_num(peak[2]), rel=PEAK_REL)


def test_000_coarse_wave_current_tension_ratio(tmp_path):
    """Fast version: the 16-column grid of tests/test_mediterranean.py (289 nodes), 80 s
    (20 s ramp): the waves raise the upstream line's peak tension by a ratio within 30 % of
    000's 2.8 (2.2 here, 2.32 at full resolution and 300 s)."""
    coarse = ["cage.meshes_around=16", "cage.meshes_deep=3", "cage.bottom_meshes_radial=3",
              "cage.lower_edge_sinkers.count=16",
              "cage.lower_edge_sinkers.weight_in_water_N=801.75", "output.snapshots=0",
              "solver.t_end_s=80"]
    peak = {}
    for name, sets in {"current": ["waves.kind=none"],
                       "waves": ["waves.kind=regular", "waves.height_m=6",
                                 "waves.period_s=10"]}.items():
        scene = load_scene(SCENES / "mediterranean_tuna_50m.yaml", coarse + sets)
        s = run_scene(scene, tmp_path / name, quiet=True, threads=1)
        assert s["completed"], s["message"]
        peak[name] = s["moorings"]["lines"]["m180"]["fairlead_tension_max_N"]
    assert abs(peak["waves"] / peak["current"] / PAPER_000 - 1.0) <= 0.30, peak


# ----------------------------------------------------------------- 004
#: 004 §5.4: change of the upwind fairlead tension's mean with +5 % and +10 % line length
PAPER_004_MEAN = {924.0: -47.7, 968.0: -54.2}


def _load(name):
    spec = importlib.util.spec_from_file_location(f"_bench_{name}",
                                                  ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _study_004(tmp_path):
    bench = _load("mooring_004_length")
    assert bench.main(["--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "mooring_004_length.json").read_text())["rows"]
    return {r["length_m"]: r for r in rows}


def _check_004(rows, readme_pp):
    """Assert the study's rows against 004 and the page's table."""
    table = {_num(r[0]): r for r in page_table("### 004 line length")}
    for length, mean in PAPER_004_MEAN.items():
        r = rows[length]
        # the mean-offset effect 004 reports, within ±20 % of its mean change
        assert abs(r["change_pct"] / mean - 1.0) <= 0.20, (length, r["change_pct"])
        # the lumped-mass line balances on the elastic catenary at its offset (the page: within
        # 2.3 kN of ~1.0–1.2 MN)
        assert r["upwind_fairlead_tension_N"] == pytest.approx(
            r["catenary_upwind_fairlead_tension_N"], rel=3e-3)
        assert r["change_pct"] == pytest.approx(_num(table[length][4]), abs=readme_pp)
    assert rows[880.0]["surge_m"] == pytest.approx(2.7, abs=0.05)


def test_004_line_length_study(tmp_path):
    """The page's 004 table at its stated resolution (40 segments; ~10 s, so in the default
    suite as well): −49.9 % and −57.5 % reproduced within 0.5 pp, within ±20 % of 004's mean
    change, each line on the elastic catenary within 0.3 %."""
    _check_004(_study_004(tmp_path), readme_pp=0.5)
