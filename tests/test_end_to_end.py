"""End to end on real run output: ``run --render``, ``render`` and ``plot`` on what ``run`` and
``sweep`` wrote (not synthetic snapshots), exit code 4 when the renderer cannot start, and the
kernels' flow for JONSWAP seas and waves at an angle to the current."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from taichi_cage.cli import main as cli

ROOT = Path(__file__).resolve().parents[1]
MODEL_CAGE = ROOT / "scenes" / "model_cage.yaml"
COARSE = ["cage.meshes_around=12", "cage.meshes_deep=4", "cage.bottom_meshes_radial=3",
          "output.snapshots=0"]


def _sets(sets):
    return sum((["--set", s] for s in sets), [])


def _blue(path):
    """Pixels of the cage net's blue in a PNG render."""
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((b > 120) & (b > r + 40) & (b > g + 10)).sum())


@pytest.fixture(scope="module")
def renderer():
    from taichi_cage.output import render

    render.check_renderer()  # raises RendererUnavailable naming the packages
    return render


def test_run_render_then_render_and_overlay_real_runs(renderer, tmp_path):
    """``run --render`` writes the final side and iso views of the run's own snapshot; the
    ``render`` command then renders that run again (top view) and overlays two real runs at
    different speeds; the faster run's net is further downstream in the images."""
    runs = []
    for u in (0.1, 0.4):
        out = tmp_path / f"u{u}"
        assert cli(["run", str(MODEL_CAGE), "--out", str(out), "--render", "--quiet",
                    *_sets(COARSE + [f"current.speed_m_s={u}"])]) == 0
        for view in ("side", "iso"):
            png = out / "renders" / f"final_{view}.png"
            assert png.is_file() and _blue(png) > 200, view
        runs.append(out)
    assert cli(["render", str(runs[0]), "--view", "top"]) == 0
    assert _blue(runs[0] / "renders" / "final_top.png") > 200
    assert cli(["render", str(runs[0]), str(runs[1]), "--overlay", "--view", "side"]) == 0
    overlays = list(runs[0].glob("renders/overlay_side.png"))
    assert overlays and overlays[0].stat().st_size > 1000
    # the same camera for both runs: the 0.4 m/s net's blue lies downstream (+x, to the right
    # in the side view) of the 0.1 m/s one
    from PIL import Image

    def centre_x(path):
        img = np.asarray(Image.open(path).convert("RGB")).astype(int)
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        cols = np.nonzero((b > 120) & (b > r + 40) & (b > g + 10))[1]
        return cols.mean()

    assert centre_x(runs[1] / "renders" / "final_side.png") > \
        centre_x(runs[0] / "renders" / "final_side.png")


def test_render_failure_exits_4_naming_the_packages(tmp_path):
    """Without a Vulkan driver, ``run --render`` stops with exit code 4 and one line naming
    the Debian packages (the README's contract)."""
    env = dict(os.environ, VK_ICD_FILENAMES="/nonexistent/icd.json",
               VK_DRIVER_FILES="/nonexistent/icd.json",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-m", "taichi_cage.cli", "run", str(MODEL_CAGE),
                           "--out", str(tmp_path / "r"), "--render", "--quiet",
                           *_sets(COARSE)],
                          env=env, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 4, (proc.returncode, proc.stderr[-2000:])
    assert "mesa-vulkan-drivers" in proc.stderr and "libvulkan1" in proc.stderr


def test_sweep_then_plot_on_real_output(tmp_path):
    """A two-run sweep of the coarse model cage, then ``plot`` on its results.csv: the volume
    ratio figure is written, from rows that converged and fall with speed."""
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(json.dumps({
        "description": "two speeds", "base": str(MODEL_CAGE),
        "groups": [{"name": "cage_only",
                    "set": {"cage.meshes_around": 12, "cage.meshes_deep": 4,
                            "cage.bottom_meshes_radial": 3, "output.snapshots": 0},
                    "vary": {"current.speed_m_s": [0.1, 0.4]}}]}))
    out = tmp_path / "out"
    assert cli(["sweep", str(sweep), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and all(r["converged"] == "True" for r in rows)
    ratio = {float(r["current.speed_m_s"]): float(r["volume_ratio"]) for r in rows}
    assert ratio[0.4] < ratio[0.1]
    assert cli(["plot", str(out)]) == 0
    png = out / "plots" / "volume_ratio_vs_speed_m_s.png"  # not the 002 figure: another cage
    assert png.is_file() and png.stat().st_size > 1000


# ------------------------------------------------------------------ waves in the kernels
@pytest.mark.parametrize("waves, direction", [
    ({"kind": "regular", "height_m": 0.2, "period_s": 3.0}, 120.0),
    ({"kind": "jonswap", "significant_height_m": 0.3, "peak_period_s": 4.0, "components": 24,
      "seed": 5}, 30.0),
])
def test_kernel_flow_for_oblique_and_jonswap_seas(make_scene, waves, direction):
    """The scene's sea (``run.sea_for``: the current's component along the waves for the
    Doppler shift) in the kernels: at points over two wavelengths and three depths the
    kernel's velocity, acceleration and elevation equal the numpy kinematics, the horizontal
    velocity lies along the waves' direction, and the Doppler current is U cos(θ)."""
    from sim_helpers import simulation

    from taichi_cage.builders.primitives import point_body
    from taichi_cage.scene.options import physics_options, sea_for

    u = 0.3
    scene = make_scene(current={"speed_m_s": u, "direction_deg": 0.0},
                       water={"depth_m": 20.0}, waves={**waves, "direction_deg": direction},
                       solver={"kind": "rk4", "dt_s": 1e-3, "t_end_s": 1.0})
    sea = sea_for(scene)
    assert sea.current_m_s == pytest.approx(u * math.cos(math.radians(direction)), abs=1e-12)
    model = point_body([0.0, 0.0, -1.0], mass_kg=1.0, volume_m3=1e-3, cda_m2=0.0,
                       added_mass_coefficient=0.5)
    s = simulation(model, sea=sea)
    s.set_current(physics_options(scene).current_m_s)  # as the solvers do: it convects the
    # wave field
    e = np.array([math.cos(math.radians(direction)), math.sin(math.radians(direction))])
    lam = 2 * math.pi / sea.k.max()
    rng = np.random.default_rng(1)
    for z in (-0.5, -2.0, -6.0):
        for _ in range(4):
            xy = rng.uniform(-2 * lam, 2 * lam, 2)
            x = np.array([[xy[0], xy[1], z]])
            t = float(rng.uniform(0.0, 10.0))
            s.set_state(x)
            s.flow.flow_time[None] = t
            s.evaluate_forces(1.0, 0)
            # flow_u: the current (one node, no panels: unshielded) plus the waves
            uk = s.flow.flow_u.to_numpy()[0] - np.array([u, 0.0, 0.0])
            assert np.allclose(uk, sea.velocity(x[0], t), rtol=1e-9, atol=1e-12)
            assert np.allclose(s.flow.flow_a.to_numpy()[0], sea.acceleration(x[0], t),
                               rtol=1e-9, atol=1e-12)
            assert np.isclose(s.flow.eta.to_numpy()[0], sea.elevation(x[0], t), atol=1e-12)
            # the waves' horizontal velocity lies along their direction
            assert abs(uk[0] * e[1] - uk[1] * e[0]) <= 1e-9 * (1 + np.linalg.norm(uk))
