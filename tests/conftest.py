"""Shared test set-up: one Taichi runtime for the whole session, and scene factories."""

from __future__ import annotations

import copy

import pytest

from taichi_cage.physics import runtime
from taichi_cage.scene import apply_overrides, scene_from_dict


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    """Initialise Taichi once, single-threaded (bit-reproducible sums, no thread-pool wake-up
    cost on small models). ``runtime.init`` is a no-op when called again with the same
    settings, so code under test that calls it with ``threads=1`` keeps these fields valid;
    a call with other settings would re-initialise and invalidate every field made so far,
    so tests must not do that."""
    runtime.init(threads=1)
    yield runtime.current()


def _merge(base: dict, extra: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


@pytest.fixture
def make_scene():
    """Factory for validated scenes: defaults plus overrides.

    ``make_scene("current.speed_m_s=0.3", solver={"kind": "rk4", "dt_s": 1e-3})``: positional
    arguments are ``--set``-style ``dotted.key=value`` strings, keyword arguments whole
    top-level sections (merged key by key into any nested mapping already given).
    """

    def factory(*sets: str, **sections) -> object:
        data = _merge({}, sections)
        data = apply_overrides(data, list(sets))
        return scene_from_dict(data)

    return factory


@pytest.fixture
def mirror_error():
    """Largest distance between a deformed shape and its mirror image about the current axis
    (y → −y), pairing each node with the node at its mirrored initial position (which must
    exist: the model is built symmetric)."""
    import numpy as np

    def error(x0, x):
        flip = np.array([1.0, -1.0, 1.0])
        d = np.linalg.norm((x0 * flip)[:, None, :] - x0[None, :, :], axis=2)
        partner = d.argmin(axis=1)
        assert np.all(d[np.arange(len(x0)), partner] < 1e-9), "model is not mirror-symmetric"
        return float(np.abs(x[partner] * flip - x).max())

    return error


@pytest.fixture
def no_taichi(monkeypatch):
    """Make reaching Taichi (runtime set-up, system fields, the run itself) an error."""
    import taichi_cage.physics.runtime as runtime_mod
    import taichi_cage.physics.system as system_mod
    import taichi_cage.run as run_mod

    def forbidden(*args, **kwargs):
        raise AssertionError("bad input reached the Taichi run")

    monkeypatch.setattr(run_mod, "run_scene", forbidden)
    monkeypatch.setattr(runtime_mod, "init", forbidden)
    monkeypatch.setattr(system_mod, "make_simulation", forbidden)


@pytest.fixture(scope="module")
def render():
    """The render package, once its off-screen renderer has started (the render tests'
    modules share it; the renderer itself is process-wide, so a later module's check is
    free)."""
    from taichi_cage.output import render as module

    module.check_renderer()  # raises RendererUnavailable (with the apt-get line) if it cannot
    return module


@pytest.fixture
def figures(monkeypatch):
    """The figures plot functions make, by name, instead of files."""
    made = {}

    def keep(fig, out_dir, name):
        made[name] = fig
        return [out_dir / f"{name}.png"]

    from taichi_cage.output import plots

    monkeypatch.setattr(plots, "_save", keep)
    return made
