"""``solver`` is one model per kind: each kind's keys and defaults, a key of another kind
refused with one line, a kind switched by an override, the registry every other module asks
about a kind, and no branch on the kind outside solvers/ and the scene schema."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import taichi_cage
from taichi_cage.cli import main
from taichi_cage.scene import SceneError, load_scene, scene_from_dict
from taichi_cage.scene.run_schema import KINDS, OPTIONS
from taichi_cage.solvers.registry import REGISTRY, solver_kind

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "taichi_cage"

#: the flat ``Solver`` schema's defaults before the options were split by kind (literals
#: from its code), and the module constants that became advanced keys
FLAT_DEFAULTS = dict(
    dt_s="auto", spectral_radius=0.0, step_rtol=1e-3, t_end_s=60.0, ramp_s=5.0,
    start_from="rest", residual_tol_N=1.0, volume_tol=1e-5, max_iterations=200000,
    check_interval=500, shielding_interval=2000, relax_drag_velocity_scale=100.0,
    stop="relative", residual_rtol=1e-6, displacement_tol_m=1e-6, max_newton_steps=2000,
    pseudo_dt_initial_s=0.05, pseudo_dt_growth=1.6, pseudo_dt_max_s=1000.0,
    shielding_refreshes=3, contact_secant=False, slack_stiffness_fraction=1e-5,
    initial_perturbation=0.0, perturbation_seed=0, max_speed_m_s=50.0, threads=None)
ADVANCED = dict(pseudo_dt_min_s=1e-8,  # solvers.newton.PSEUDO_DT_MIN
                max_step_iterations=12, max_step_cuts=64)  # implicit.MAX_ITERATIONS, MAX_CUTS
#: keys added or changed since: switched evolution relaxation's largest growth, the
#: shielding's fixed point iterated to a tolerance (shielding_refreshes became its bound, 50
#: since the refreshes step by Aitken's Δ²), and every kind's start from another run's shape
#: (none: from rest)
SINCE = dict(pseudo_dt_growth_max=10.0, shielding_tol=1e-4, shielding_refreshes=50,
             initial_shape=None)
#: which kinds read each key (the flat schema's comments and the solvers' code)
READ_BY = {
    "steady": {"stop", "residual_rtol", "displacement_tol_m", "residual_tol_N",
               "max_newton_steps", "pseudo_dt_initial_s", "pseudo_dt_growth",
               "pseudo_dt_max_s", "pseudo_dt_min_s", "shielding_refreshes", "contact_secant",
               "pseudo_dt_growth_max", "shielding_tol"},
    "relaxation": {"residual_tol_N", "volume_tol", "max_iterations", "check_interval",
                   "shielding_interval", "relax_drag_velocity_scale"},
    "rk4": {"dt_s", "t_end_s", "ramp_s", "start_from", "check_interval",
            "shielding_interval", "max_speed_m_s"},
}
READ_BY["symplectic_euler"] = READ_BY["rk4"]
READ_BY["implicit"] = READ_BY["rk4"] | {"spectral_radius", "step_rtol", "max_step_iterations",
                                        "max_step_cuts"}
EVERY_KIND = {"kind", "slack_stiffness_fraction", "initial_perturbation",
              "perturbation_seed", "threads", "initial_shape"}


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_has_its_own_keys_with_the_defaults_they_had(kind):
    """A kind's options are the keys its solver reads, each defaulting to the flat schema's
    value (the implicit step without waves: 0.01 s, as Scene._implicit_dt gave it)."""
    options = scene_from_dict({"solver": {"kind": kind}}).solver
    values = options.model_dump()
    assert set(values) == READ_BY[kind] | EVERY_KIND
    expected = FLAT_DEFAULTS | ADVANCED | SINCE | {"kind": kind}
    if kind == "implicit":
        expected["dt_s"] = 0.01
    assert values == {k: expected[k] for k in values}


def test_no_key_of_the_flat_schema_is_lost():
    keys = set().union(*(m.model_fields for m in OPTIONS.values()))
    assert keys == set(FLAT_DEFAULTS) | set(ADVANCED) | set(SINCE) | {"kind"}


def _refused(capsys, tmp_path, text, *args):
    path = tmp_path / "s.yaml"
    path.write_text("name: small\ncage: {meshes_around: 8, meshes_deep: 3, "
                    "bottom_meshes_radial: 3}\n" + text)
    code = main(["validate", str(path), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("text, args, words", [
    ("solver: {kind: relaxation, spectral_radius: 0.5}\n", (),
     "solver.spectral_radius: a key of solver.kind implicit, not relaxation"),
    # a scene written for the flat schema: relaxation keys under the steady solver
    ("solver: {kind: steady, volume_tol: 1.0e-6}\n", (),
     "solver.volume_tol: a key of solver.kind relaxation, not steady"),
    ("solver: {check_interval: 200}\n", (),
     "solver.check_interval: a key of solver.kind relaxation or rk4 or symplectic_euler or "
     "implicit, not steady"),
    ("solver: {kind: rk4}\n", ("--set", "solver.pseudo_dt_growth=1.3"),
     "solver.pseudo_dt_growth: a key of solver.kind steady, not rk4"),
    ("solver: {kind: implicit, relax_drag_velocity_scale: 10}\n", (),
     "solver.relax_drag_velocity_scale: a key of solver.kind relaxation, not implicit"),
])
def test_a_key_of_another_kind_is_refused_with_one_line(capsys, tmp_path, text, args, words):
    line = _refused(capsys, tmp_path, text, *args)
    assert line.startswith("error: ") and line.endswith(words), line


def test_a_misspelt_solver_key_and_an_unknown_kind_keep_their_lines(capsys, tmp_path):
    assert _refused(capsys, tmp_path, "solver: {kind: rk4, dt: 1.0e-4}\n").endswith(
        "solver.dt: unknown key (did you mean 'dt_s'? every key: docs/scene_reference.md)")
    line = _refused(capsys, tmp_path, "solver: {kind: euler}\n")
    assert line.endswith("solver.kind: Input should be 'steady', 'relaxation', 'rk4', "
                         "'symplectic_euler' or 'implicit' (got 'euler')"), line
    # a range error names the key without the union's tag
    assert "solver.dt_s: Input should be greater than 0" in _refused(
        capsys, tmp_path, "solver: {kind: rk4, dt_s: -1}\n")


def test_a_kind_set_by_an_override_leaves_the_scenes_other_keys_out(tmp_path):
    """``--set solver.kind`` switches the solver: the file's keys that the new kind has are
    kept, the others left out; a key the override itself gives is checked as ever."""
    path = tmp_path / "s.yaml"
    path.write_text("solver: {kind: steady, residual_tol_N: 1.0e-4, pseudo_dt_growth: 1.3}\n")
    relax = load_scene(path, ["solver.kind=relaxation"]).solver
    assert relax.kind == "relaxation" and relax.residual_tol_N == 1e-4
    assert "pseudo_dt_growth" not in relax.model_dump()
    with pytest.raises(SceneError, match="solver.pseudo_dt_growth: a key of solver.kind "
                                         "steady, not relaxation"):
        load_scene(path, ["solver.kind=relaxation", "solver.pseudo_dt_growth=1.2"])
    # the same kind again is no switch: the file's keys are checked against it
    path.write_text("solver: {kind: steady, volume_tol: 1.0e-6}\n")
    with pytest.raises(SceneError, match="solver.volume_tol"):
        load_scene(path, ["solver.kind=steady"])
    # the Python API's values switch the same way (a dumped scene holds every steady key)
    rk4 = taichi_cage.with_values(load_scene(ROOT / "scenes" / "model_cage.yaml"),
                                  {"solver.kind": "rk4", "solver.dt_s": 1e-4}).solver
    assert rk4.kind == "rk4" and rk4.dt_s == 1e-4 and rk4.check_interval == 500


def test_every_kind_has_a_registry_entry():
    assert tuple(REGISTRY) == KINDS
    assert [k for k in KINDS if solver_kind(k).transient] == ["rk4", "symplectic_euler",
                                                             "implicit"]
    assert [k for k in KINDS if solver_kind(k).step_limited] == ["rk4", "symplectic_euler"]
    assert solver_kind("rk4").max_dt(1.0) == pytest.approx(2.0 ** 0.5)
    assert solver_kind("implicit").max_dt(1.0) is None
    steps = {k: solver_kind(k).estimated_steps(scene_from_dict({"solver": {"kind": k}}).solver)
             for k in KINDS}
    # dt_s: auto is known once the model is built (its steps counted then, see
    # checks.limits.time_step_problem); a number counts before
    assert steps == {"steady": 2000, "relaxation": 200000, "rk4": 0.0,
                     "symplectic_euler": 0.0, "implicit": 60 / 0.01}
    for k in ("rk4", "symplectic_euler"):
        given = scene_from_dict({"solver": {"kind": k, "dt_s": 5e-5}}).solver
        assert solver_kind(k).estimated_steps(given) == pytest.approx(60 / 5e-5)


#: a branch on the solver kind: a comparison with, or a membership test of, the kind or a
#: kind's name
_NAME = r"[\"'](steady|relaxation|rk4|symplectic_euler|implicit)[\"']"
BRANCH = re.compile(rf"solver\.kind\s*(==|!=|\bin\b|\bnot in\b)|TRANSIENT_KINDS"
                    rf"|kind\s*(==|!=)\s*{_NAME}|{_NAME}\s*[:,)\]]")


def test_no_branch_on_the_solver_kind_outside_solvers_and_the_schema():
    """What other code asks about a kind goes to solvers/registry.py."""
    found = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith(("solvers/", "scene/")):
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if BRANCH.search(code):
                found.append(f"{rel}:{n}: {line.strip()}")
    assert not found, "\n".join(found)
