"""Newton statics' balances (solvers/newton.py, docs/solvers.md): a steady state that does
not depend on round-off (model cage, moored cage, egg-net cage), agreement with the
relaxation, a restarted pseudo-time path, the stop relative to each node's load, the worst
node of a run stopped short, the initial perturbation key, and the contact secant reaching
the same balance."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from taichi_cage.builders import build_structure
from taichi_cage.physics.system import make_simulation
from taichi_cage.scene import load_scene
from taichi_cage.scene.options import physics_options
from taichi_cage.solvers import Monitor, make_solver

ROOT = Path(__file__).resolve().parents[1]
MODEL_CAGE = ROOT / "scenes" / "model_cage.yaml"
MEDITERRANEAN = ROOT / "scenes" / "mediterranean_tuna_50m.yaml"
EGG_SCENE = ROOT / "scenes" / "tuna_cage_egg_net.yaml"
#: a coarse egg-net cage (both nets, contact, shielding, no sinkers, 0.2 m/s): about half a
#: minute a Newton solve
COARSE_EGG_NET = ["cage.meshes_around=24", "cage.meshes_deep=6", "cage.bottom_meshes_radial=4",
                  "egg_net.meshes_deep=3", "egg_net.column_offset=0", "current.speed_m_s=0.2",
                  "solver.kind=steady", "solver.pseudo_dt_growth=1.3", "output.snapshots=0"]


def _steady(scene, x0=None):
    model = build_structure(scene)
    if x0 is not None:
        model = dataclasses.replace(model, position_m=x0)
    sim = make_simulation(model, physics_options(scene))
    result = make_solver(scene.solver).run(sim, Monitor(sim, scene, quiet=True))
    assert result.converged, result.message
    return model, sim, result


@pytest.mark.parametrize("scene_file,sets", [
    # the 16 × 6 × 6 model cage at 0.3 m/s: the relaxation stalled on it on one CPU
    (MODEL_CAGE, ["cage.meshes_around=16", "cage.meshes_deep=6", "cage.bottom_meshes_radial=6",
                  "current.speed_m_s=0.3"]),
    # the moored 50 m cage on a coarse grid, at rest: eight lines, seabed, floating collar
    (MEDITERRANEAN, ["cage.meshes_around=16", "cage.meshes_deep=3",
                     "cage.bottom_meshes_radial=3", "cage.lower_edge_sinkers.count=16",
                     "cage.lower_edge_sinkers.weight_in_water_N=801.75", "waves.kind=none",
                     "current.speed_m_s=0", "solver.kind=steady"]),
], ids=["model cage in current", "moored cage"])
def test_steady_state_does_not_depend_on_round_off(scene_file, sets):
    """Every initial position perturbed by a random 1e-9 relative: the same steady state,
    positions within 1 mm and volume within 0.01 pp (as on another CPU, whose last bits
    differ)."""
    scene = load_scene(scene_file, sets + ["output.snapshots=0"])
    model, sim, _ = _steady(scene)
    x0 = model.position_m * (1 + 1e-9 * np.random.default_rng(11).standard_normal(
        model.position_m.shape))
    _, sim2, _ = _steady(scene, x0)
    assert np.abs(sim.positions() - sim2.positions()).max() < 1e-3
    if model.volume_rings.size:
        v0 = make_simulation(model, physics_options(scene)).volume_m3()
        assert abs(sim.volume_m3() - sim2.volume_m3()) / v0 < 1e-4


#: the round-off checks' tolerances, a tenth of those docs/validation.md compares published
#: results with (volume ratios within 0.5 pp, egg-net depths within 0.1 m)
VOLUME_PP, DEPTH_M = 0.05, 0.01


def _perturbed_egg_net_balances(sets, starts):
    """(scene, model, undeformed volume, unperturbed simulation, perturbed simulations) of
    the coarse egg-net cage with ``sets``. Each start is (seed, nodes): every initial
    position of ``nodes`` ("all" or "free", the fixed rim left as built) perturbed by a
    random 1e-9 relative, as another CPU's last bits would."""
    scene = load_scene(EGG_SCENE, COARSE_EGG_NET + sets)
    model, sim, _ = _steady(scene)
    others = []
    for seed, nodes in starts:
        x0 = model.position_m.copy()
        which = ~model.fixed.astype(bool) if nodes == "free" else np.ones(len(x0), bool)
        x0[which] *= 1 + 1e-9 * np.random.default_rng(seed).standard_normal(x0[which].shape)
        others.append(_steady(scene, x0)[1])
    v0 = make_simulation(model, physics_options(scene)).volume_m3()
    return scene, model, v0, sim, others


def test_egg_net_steady_state_does_not_depend_on_round_off():
    """The same 1e-9 perturbation on a coarse egg-net cage (both nets, contact, shielding,
    0.2 m/s) with the study's lightest sinkers, 19.6 N (002 §2.4), which hold the egg net's
    lower edge down. The symmetric balance reached from the unperturbed start is not the
    only one: most starts perturbed on every node come back to it (to 1e-7 m), but of four
    perturbed on the free nodes alone three reached states where the egg net folds 2-10 cm
    to one side (the cage net up to 3 cm), as a start from another CPU's round-off may. So
    the fold is not asserted; what the study reads is: the volume within 0.05 pp (the
    folded states: 0.005-0.013 pp) and the egg net's lower-edge depths within 1 cm (0.9-2.5
    mm), every start reaching the strict stop. Seed 7 on the free nodes folds."""
    from taichi_cage.output.metrics import metrics

    scene, model, v0, sim, others = _perturbed_egg_net_balances(
        ["egg_net.sinker_weight_N=19.6"], ((5, "all"), (7, "free")))

    def depths(s):
        m = metrics(model, s.positions(), scene)
        return np.array([m[f"egg_net_bottom_depth_{k}_m"]
                         for k in ("upstream", "downstream", "min")])

    for sim2 in others:
        assert abs(sim.volume_m3() - sim2.volume_m3()) / v0 < VOLUME_PP / 100
        assert np.abs(depths(sim) - depths(sim2)).max() < DEPTH_M


def test_an_unweighted_egg_net_keeps_its_volume_under_round_off():
    """Without sinkers the light PET net is held only by its drag and the cage net it lies
    on, and its nodes rest against the creases of the faceted cage net on one side or the
    other: this coarse case has several balances (of eight perturbed starts, two reached
    states 17 cm away from the unperturbed one at one or the other of two mirror egg-net
    nodes beside a cage-net vertex; under another round-off of the assembly 2 cm and 16 cm,
    the cage net up to 7 cm away), so no position is asserted. Every start still reaches
    the strict stop, and the volume, the study's result, agrees within 0.05 pp (measured:
    0.0023 pp for a 16 cm state)."""
    _, _, v0, sim, others = _perturbed_egg_net_balances([], ((5, "all"),))
    for sim2 in others:
        assert abs(sim.volume_m3() - sim2.volume_m3()) / v0 < VOLUME_PP / 100


def test_newton_and_relaxation_find_the_same_balance():
    """The coarse model cage at 0.3 m/s: Newton's balance (strict relative stop) and the
    relaxation's (1 N, well inside the net's loads) agree within 0.1 pp of volume and 1 cm
    of position, the relaxation's loose stop being the difference."""
    sets = ["cage.meshes_around=12", "cage.meshes_deep=4", "cage.bottom_meshes_radial=3",
            "current.speed_m_s=0.3", "output.snapshots=0"]
    _, newton, res = _steady(load_scene(MODEL_CAGE, sets))
    model, relax, _ = _steady(load_scene(MODEL_CAGE, sets + [
        "solver.kind=relaxation", "solver.volume_tol=1e-6", "solver.check_interval=200",
        "solver.shielding_interval=1000"]))
    v0 = make_simulation(model, physics_options(load_scene(MODEL_CAGE, sets))).volume_m3()
    assert abs(newton.volume_m3() - relax.volume_m3()) / v0 < 1e-3
    assert np.abs(newton.positions() - relax.positions()).max() < 0.01
    assert res.extra["max_relative_residual"] < 1e-6  # and it reports its own stop


def test_a_restarted_pseudo_time_path_reaches_the_same_balance(monkeypatch):
    """The restart of a path whose residual stops halving (``STALL_STEPS``; the egg-net cage
    at 0.5 m/s / 19.6 N with the recovering wake cycled at 6 N for 3200 steps, and balanced
    once restarted) sets v = 0 and Δτ back, and nothing else: with restarts forced every
    20 steps the coarse model cage at 0.3 m/s reaches the balance of the unrestarted path
    (positions within 1 mm, as for a perturbed start), and says how often it restarted."""
    import taichi_cage.solvers.newton as newton

    sets = ["cage.meshes_around=12", "cage.meshes_deep=4", "cage.bottom_meshes_radial=3",
            "current.speed_m_s=0.3", "output.snapshots=0"]
    _, plain, res = _steady(load_scene(MODEL_CAGE, sets))
    assert res.extra["restarts"] == 0
    monkeypatch.setattr(newton, "STALL_STEPS", 20)
    _, restarted, res2 = _steady(load_scene(MODEL_CAGE, sets))
    assert res2.extra["restarts"] > 0
    assert np.abs(plain.positions() - restarted.positions()).max() < 1e-3


def test_stop_is_relative_to_each_nodes_load():
    """With the default relative stop every node's residual is below 1e-6 of its own load
    (the PET-light nodes included), far below what an absolute 1 N stop allows."""
    scene = load_scene(MODEL_CAGE, ["cage.meshes_around=12", "cage.meshes_deep=4",
                                    "cage.bottom_meshes_radial=3", "current.speed_m_s=0.3"])
    model, sim, res = _steady(scene)
    sim.evaluate_forces(1.0, 0)
    f = np.linalg.norm(sim.force.to_numpy(), axis=1)[~model.fixed]
    own = scene.water.gravity_m_s2 * (model.mass_kg + scene.water.density_kg_m3
                                      * model.volume_m3)[~model.fixed]
    load = own + np.linalg.norm(sim.hydro.to_numpy(), axis=1)[~model.fixed]
    assert np.all(f < 1e-6 * load)
    assert res.extra["stop_criterion"] == "relative residual and increment"


def test_a_run_stopped_short_says_which_node_holds_the_largest_residual():
    """A solve cut off after 8 steps reports where the balance is worst: the free node with
    the largest residual relative to its own load (the node the relative stop measures), its
    part of the structure and its position, in the result and its message; a converged run
    reports the same node data, below the stop."""
    from taichi_cage.components import Component

    sets = ["cage.meshes_around=12", "cage.meshes_deep=4", "cage.bottom_meshes_radial=3",
            "current.speed_m_s=0.3", "output.snapshots=0"]
    scene = load_scene(MODEL_CAGE, sets + ["solver.max_newton_steps=8"])
    model = build_structure(scene)
    sim = make_simulation(model, physics_options(scene))
    res = make_solver(scene.solver).run(sim, Monitor(sim, scene, quiet=True))
    assert not res.converged
    worst = res.extra["worst_node"]
    sim.evaluate_forces(1.0, 0)
    free = ~model.fixed
    resid = np.linalg.norm(sim.force.to_numpy(), axis=1)
    own = scene.water.gravity_m_s2 * (model.mass_kg + scene.water.density_kg_m3
                                      * model.volume_m3)
    rel = np.where(free, resid / (own + np.linalg.norm(sim.hydro.to_numpy(), axis=1)), -1.0)
    node = int(rel.argmax())
    assert worst["node"] == node
    assert worst["relative_residual"] == pytest.approx(rel[node], rel=1e-9)
    assert worst["relative_residual"] == pytest.approx(res.extra["max_relative_residual"],
                                                       rel=1e-9)
    assert worst["residual_N"] == pytest.approx(resid[node], rel=1e-9)
    assert worst["component"] == Component(int(model.node_component[node])).name.lower()
    assert np.allclose(worst["position_m"], sim.positions()[node], rtol=0, atol=1e-12)
    assert f"at node {node} ({worst['component']})" in res.message
    _, _, done = _steady(load_scene(MODEL_CAGE, sets))
    assert done.extra["worst_node"]["relative_residual"] < 1e-6
    assert "at node" not in done.message


def test_initial_perturbation_key_perturbs_the_start(tmp_path):
    """``solver.initial_perturbation`` (docs/validation.md's round-off study) starts the run
    from the positions times (1 + p × a seeded normal): after one Newton step a 1e-3 perturbation
    still shows as centimetres against the unperturbed run, and the same seed gives the same
    bits again."""
    from taichi_cage.output.snapshots import read_snapshot
    from taichi_cage.run import run_scene

    sets = ["cage.meshes_around=12", "cage.meshes_deep=4", "cage.bottom_meshes_radial=3",
            "current.speed_m_s=0.3", "solver.max_newton_steps=1", "output.snapshots=0"]
    shapes = {}
    for name, extra in {"plain": [], "a": ["solver.initial_perturbation=1e-3"],
                        "b": ["solver.initial_perturbation=1e-3"]}.items():
        run_scene(load_scene(MODEL_CAGE, sets + extra), tmp_path / name, quiet=True, threads=1)
        shapes[name] = read_snapshot(tmp_path / name / "snapshots" / "final.vtu").points
    moved = np.abs(shapes["a"] - shapes["plain"]).max()
    size = np.abs(shapes["plain"]).max()
    assert 0.3e-3 * size < moved < 10e-3 * size, (moved, size)
    assert np.array_equal(shapes["a"], shapes["b"])


def test_the_contact_secant_reaches_the_same_balance():
    """``solver.contact_secant`` changes Newton's steps, not the balance: the coarse egg-net
    cage of the round-off test (19.6 N sinkers, 0.2 m/s, where the balance is unique)
    reaches the same state with it as without (positions within 1 mm, volume within
    0.01 pp); the option off never retries a step. Whether a coarse case retries at all is
    the path's: 0.4 m/s with the same sinkers retried 14 steps under one round-off of the
    assembly and none under another, so that is not asserted; the secant's own law is
    (``test_the_contact_secant_sees_the_force_at_a_trials_end``)."""
    sets = COARSE_EGG_NET + ["egg_net.sinker_weight_N=19.6"]
    model, plain, res = _steady(load_scene(EGG_SCENE, sets))
    assert res.extra["contact_secant_retries"] == 0
    _, secant, res2 = _steady(load_scene(EGG_SCENE, sets + ["solver.contact_secant=true"]))
    assert np.abs(plain.positions() - secant.positions()).max() < 1e-3
    v0 = make_simulation(model, physics_options(load_scene(EGG_SCENE, sets))).volume_m3()
    assert abs(plain.volume_m3() - secant.volume_m3()) / v0 < 1e-4
