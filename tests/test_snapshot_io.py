"""Snapshot IO on synthetic snapshots (no physics): an exact round trip of points, springs,
triangles, components, time and point data, written atomically; snapshots without triangles
and the run folder's listing in step order; bad input rejected before anything is written."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import save, synthetic_cage

from taichi_cage.components import Component
from taichi_cage.output.snapshots import (
    list_snapshots,
    read_snapshot,
    step_snapshot_path,
    write_snapshot,
)


def test_snapshot_roundtrip_exact(tmp_path):
    snap = synthetic_cage(drift=1.234567, time_s=12.345678901234567)
    rng = np.random.default_rng(3)
    snap.points = snap.points + rng.normal(scale=1e-3, size=snap.points.shape)
    n = snap.n_nodes
    tri = np.array([[0, 1, 7], [1, 2, 8]], dtype=np.int64)
    tri_comp = np.array([Component.CAGE_NET, Component.EGG_NET], dtype=np.int32)
    disp = rng.normal(size=(n, 3))
    tension = rng.random(n).astype(np.float32)
    path = write_snapshot(
        tmp_path / "snapshots" / "final.vtu",
        snap.points,
        snap.springs,
        snap.spring_component,
        snap.node_component,
        tri,
        tri_comp,
        time_s=snap.time_s,
        point_data={"displacement": disp, "tension": tension},
    )
    # written atomically: nothing but the file is left in the directory
    assert sorted(p.name for p in path.parent.iterdir()) == ["final.vtu"]

    back = read_snapshot(path)
    assert back.time_s == snap.time_s
    np.testing.assert_array_equal(back.points, snap.points)
    np.testing.assert_array_equal(back.springs, snap.springs)
    np.testing.assert_array_equal(back.spring_component, snap.spring_component)
    np.testing.assert_array_equal(back.node_component, snap.node_component)
    np.testing.assert_array_equal(back.triangles, tri)
    np.testing.assert_array_equal(back.triangle_component, tri_comp)
    assert set(back.point_data) == {"displacement", "tension"}
    np.testing.assert_array_equal(back.point_data["displacement"], disp)
    np.testing.assert_array_equal(back.point_data["tension"], tension)


def test_snapshot_without_triangles_and_listing(tmp_path):
    run = tmp_path / "run"
    snap = synthetic_cage()
    save(snap, run / "snapshots" / "initial.vtu")
    save(snap, step_snapshot_path(run, 20))
    save(snap, step_snapshot_path(run, 3, digits=6))
    save(snap, run / "snapshots" / "final.vtu")
    names = [p.name for p in list_snapshots(run)]
    assert names == ["initial.vtu", "step_000003.vtu", "step_00000020.vtu", "final.vtu"]
    back = read_snapshot(run / "snapshots" / "initial.vtu")
    assert back.triangles is None and back.triangle_component is None
    assert back.time_s == 0.0


def test_snapshot_rejects_bad_input(tmp_path):
    snap = synthetic_cage()
    with pytest.raises(ValueError, match="out of range"):
        write_snapshot(tmp_path / "x.vtu", snap.points, [[0, snap.n_nodes]], [0],
                       snap.node_component)
    with pytest.raises(ValueError, match="reserved"):
        write_snapshot(tmp_path / "x.vtu", snap.points, snap.springs, snap.spring_component,
                       snap.node_component, point_data={"component": snap.node_component})
    assert not list(tmp_path.iterdir())
