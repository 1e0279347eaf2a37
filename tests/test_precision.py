"""The kernels in f32 (``runtime.init(precision="f32")``, for the throughput benchmark) compute
the same forces as in f64 to f32 round-off. Each precision needs its own Taichi runtime, so each
runs in a subprocess."""

import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
import sys
import numpy as np
from taichi_cage.builders.primitives import net_panel
from taichi_cage.scene.schema import Twine
from taichi_cage.physics import runtime
precision, out = sys.argv[1], sys.argv[2]
runtime.init("cpu", threads=1, precision=precision)
from taichi_cage.physics.options import PhysicsOptions
from taichi_cage.physics.system import make_simulation
model = net_panel(4.0, 3.0, 12, 9, Twine(knot_diameter_m=0.012), reynolds_cd=True)
s = make_simulation(model, PhysicsOptions(slack_stiffness_fraction=1e-4))
rng = np.random.default_rng(1)
s.set_state(model.position_m + rng.normal(0, 0.01, model.position_m.shape),
            rng.normal(0, 0.2, model.position_m.shape))
s.set_current([0.5, 0.1, 0.0])
s.evaluate_forces(1.0, 1)
np.save(out, np.stack([s.force.to_numpy().astype(np.float64),
                       s.hydro.to_numpy().astype(np.float64)]))
print(s.x.dtype)
"""


def _forces(precision: str, tmp_path) -> tuple[np.ndarray, str]:
    out = tmp_path / f"{precision}.npy"
    res = subprocess.run([sys.executable, "-c", SCRIPT, precision, str(out)], cwd=ROOT,
                         capture_output=True, text=True, timeout=300, check=True)
    return np.load(out), res.stdout.strip().splitlines()[-1]


def test_f32_forces_match_f64_to_single_precision(tmp_path):
    f64, t64 = _forces("f64", tmp_path)
    f32, t32 = _forces("f32", tmp_path)
    assert t64 == "f64" and t32 == "f32"  # the fields really are in the asked precision
    for k, name in enumerate(("total", "hydrodynamic")):
        scale = np.abs(f64[k]).max()
        err = np.abs(f32[k] - f64[k]).max() / scale
        # f32 positions 5 m deep carry ~3e-7 m of round-off, ~1e-6 of a 0.33 m bar's
        # strain against strains ~3e-2 from the 1 cm perturbation: ~1e-5 of the largest
        # force (measured 1.7e-5 total, 3e-7 hydrodynamic)
        assert err < 2e-4, (name, err)
        assert err > 0  # and the f32 run did not just reuse f64 arithmetic
