"""The explicit schemes' choice between the serial batch and one launch a step, made by timing
both at start-up (``runtime.faster_mode``, docs/solvers.md, Speed of the explicit step): it
picks the faster mode, and the trial leaves no trace in the run (state, running extremes)."""

import time
import types

import numpy as np
import pytest

from taichi_cage.builders.primitives import chain
from taichi_cage.physics import runtime
from taichi_cage.physics.system import make_simulation
from taichi_cage.solvers.explicit import RK4, SymplecticEuler


def test_faster_mode_picks_the_faster_run():
    """Two runs whose steps cost 1 and 4 ms (a 4× margin over timer and scheduling noise):
    the faster is chosen whichever comes first, and each is timed on batches of steps."""
    calls = {"fast": [], "slow": []}

    def run(name, step_s):
        def go(k):
            calls[name].append(k)
            time.sleep(k * step_s)
        return go

    for order in (("fast", "slow"), ("slow", "fast")):
        costs = {"fast": 1e-3, "slow": 4e-3}
        assert runtime.faster_mode({n: run(n, costs[n]) for n in order}) == "fast"
    assert max(calls["fast"]) >= runtime.MODE_TRIAL_S / 1e-3 / 2


class _Tracker:
    """Counts the states folded into the running extremes."""

    def __init__(self):
        self.calls = 0

    def track(self, x, v, t, ramp):
        self.calls += 1


@pytest.mark.parametrize("scheme", [SymplecticEuler, RK4])
def test_mode_trial_leaves_the_state_and_extremes(scheme):
    """The trial steps the model from its present state in both modes and puts the state back
    bit for bit; none of its steps reaches the running extremes (they run before time 0)."""
    model = chain([0.0, 0.0, -20.0], [10.0, 0.0, -20.0], 40, 12.0, 1e5, 1.5, 7e-4,
                  drag_width_m=0.03)
    sim = make_simulation(model)
    rng = np.random.default_rng(1)
    x0 = model.position_m + rng.normal(0.0, 0.01, model.position_m.shape)
    sim.set_state(x0, rng.normal(0.0, 0.1, x0.shape))
    x, v = sim.positions(), sim.velocities()
    cfg = types.SimpleNamespace(dt_s=0.2 * sim.stable_dt(), ramp_s=1.0)
    s = scheme(cfg)
    s.tracker, s.track_from_s = _Tracker(), 0.0  # extremes from time 0
    s.integ = s.integrator(sim, None, s.track_from_s)
    s.integ.tracker = s.tracker  # the parallel path's host-side fold, counted
    assert isinstance(s._serial_is_faster(sim), bool)
    assert np.array_equal(sim.positions(), x) and np.array_equal(sim.velocities(), v)
    assert s.tracker.calls == 0


def _line_in_waves():
    """A 30-segment rope from a held end on a 12 m seabed up to a free end in the surface band,
    with internal damping and a nonlinear line law, in a regular wave on a current: every
    component a line's node can carry (seabed, waves, damping, quadratic law, wetting)."""
    from sim_helpers import simulation

    from taichi_cage.physics.waves import regular_wave

    model = chain([0.0, 0.0, -12.0], [14.0, 0.0, -0.02], 30, 20.0, 2e5, 1.5, 7e-4,
                  drag_width_m=0.03, fix_ends=(True, False))
    model.axial_damping_Ns[:] = 50.0
    model.quadratic_stiffness_N[:] = 1e5
    sim = simulation(model, 1e-3, seabed={"depth_m": 12.0, "stiffness_Pa_m": 3e6,
                                          "damping_Pa_s_m": 1e4},
                     sea=regular_wave(0.6, 5.0, 12.0))
    sim.set_current([0.3, 0.1, 0.0])
    return sim


def _hanging_chain():
    """A chain hung between two held ends in still water (the throughput benchmark's)."""
    model = chain([-40.0, 0.0, -50.0], [40.0, 0.0, -50.0], 999, 100.0, 1e5, 1.5, 7.07e-4,
                  drag_width_m=0.03)
    return make_simulation(model)


@pytest.mark.parametrize("make", [_line_in_waves, _hanging_chain])
def test_line_step_is_the_general_step_bit_for_bit(make):
    """A line model's step (one loop over blocks of nodes, springs gathered without the CSR)
    gives the general step's positions, velocities and kinetic energy to the last bit, one
    launch a step and in the serial batch (which ping-pongs, and copies home after an odd
    number of steps), from a jiggled, moving state."""
    from taichi_cage.solvers.explicit import SymplecticEulerIntegrator

    sim = make()
    assert sim.fields.is_line
    rng = np.random.default_rng(2)
    x0 = sim.model.position_m + rng.normal(0.0, 0.02, sim.model.position_m.shape)
    x0[sim.model.fixed] = sim.model.position_m[sim.model.fixed]
    v0 = rng.normal(0.0, 0.2, x0.shape)
    dt = 0.2 * sim.stable_dt()
    out = {}
    for line_path in (False, True):
        integ = SymplecticEulerIntegrator(sim, line_path=line_path)
        assert integ.line == line_path
        for serial in (False, True):
            sim.set_state(x0, v0)
            integ.advance(7, dt=dt, t0=0.0, ramp_s=0.1, serial=serial, first=3)
            out[line_path, serial] = (sim.positions(), sim.velocities(),
                                      integ.sum_kinetic_energy())
    x_gen, v_gen, ke_gen = out[False, False]
    assert np.abs(x_gen - x0).max() > 1e-4  # it moved
    for key, (x, v, ke) in out.items():
        assert np.array_equal(x, x_gen) and np.array_equal(v, v_gen) and ke == ke_gen, key


def test_serial_batch_is_one_launch_a_step_bit_for_bit():
    """On a net (the general step: CSR gather, Choo & Casarella C_n, the wetting band, slack
    bars) the serial batch, which ping-pongs between the state and the scratch state, gives
    one launch a step's bits, over an odd number of steps."""
    from sim_helpers import net_in_current

    from taichi_cage.solvers.explicit import SymplecticEulerIntegrator

    sim, x0 = net_in_current()
    v0 = np.random.default_rng(4).normal(0.0, 0.1, x0.shape)
    integ = SymplecticEulerIntegrator(sim)
    assert not integ.line
    out = []
    for serial in (False, True):
        sim.set_state(x0, v0)
        integ.advance(9, dt=0.2 * sim.stable_dt(), t0=0.0, ramp_s=0.0, serial=serial)
        out.append((sim.positions(), sim.velocities(), integ.sum_kinetic_energy()))
    assert np.abs(out[0][0] - x0).max() > 0.0
    assert np.array_equal(out[1][0], out[0][0]) and np.array_equal(out[1][1], out[0][1])
    assert out[1][2] == out[0][2]


def test_line_blocks_fill_every_thread():
    """The line step's blocks come in whole chunks of the CPU backend's parallel loop for
    each thread (a loop of fewer blocks than a chunk would run on one thread), and a long
    line's blocks are not so small that re-evaluating each block's first spring costs much."""
    from taichi_cage.solvers.explicit import CPU_CHUNK, LINE_BLOCK_MIN_NODES, line_block_nodes

    assert line_block_nodes(100_000, 1) == LINE_BLOCK_MIN_NODES
    for n, threads in ((10_000, 2), (100_000, 2), (1_000_000, 2), (100_000, 4)):
        per_block = line_block_nodes(n, threads)
        blocks = -(-n // per_block)
        assert blocks > CPU_CHUNK * (threads - 1)  # at least one chunk for every thread
        if n >= CPU_CHUNK * threads * LINE_BLOCK_MIN_NODES:
            assert per_block >= LINE_BLOCK_MIN_NODES
