"""MoorDyn-C, the mooring-line code, on the benchmark chains: the input file, explicit Euler at
every chain size and RK4 at one, timed through its Python wrapper with its set-up chatter on
the C-level stdout muted. MoorDyn is optional: without it this part reads "unavailable".
"""

import math
import os
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.bench_common import (
    CHAIN,
    RHO,
    G,
    _dist_version,
    chain_dt,
    measure,
    optional_import,
    throughput,
)

MOORDYN_INPUT = """--------------------- MoorDyn Input File ------------------------------------
taichi_cage benchmark: hanging chain, both ends fixed
---------------------- LINE TYPES ----------------------------------------------------------
TypeName   Diam    Mass/m     EA     BA/-zeta    EI   Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)    (N-s/-)     (N-m^2)  (-)    (-)    (-)     (-)
rope  {d:.9g}  {mu:.9g}  {ea:.9g}  0.0  0.0  {cd:.9g}  {ca:.9g}  {cdax:.9g}  {ca:.9g}
---------------------- POINTS --------------------------------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)   (word/ID) (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1     Fixed   {xa:.9g}  0  {z:.9g}  0  0  0  0
2     Fixed   {xb:.9g}  0  {z:.9g}  0  0  0  0
---------------------- LINES ---------------------------------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (ID)     (ID)      (m)       (-)      (-)
1     rope       1        2        {L:.9g}   {nseg}       -
---------------------- OPTIONS -------------------------------------------------------------
0             writeLog
{dt:.17g}     dtM
{scheme}      tScheme
{g:.9g}       g
{rho:.9g}     rho
{depth:.9g}   WtrDpth
1             disableOutput
1             disableOutTime
---------------------- OUTPUTS -------------------------------------------------------------
------------------------- need this line ---------------------------------------------------
"""


def moordyn_runs(cfg: dict) -> dict:
    """MoorDyn-C on the benchmark chains: explicit Euler (one derivative a step, like symplectic
    Euler) at every chain size and RK4 at one; the same chain, time step and loads."""
    moordyn = optional_import("moordyn")
    if moordyn is None:
        return {"status": "unavailable"}
    c = CHAIN
    res = {"status": "ok", "threads": 1, "precision": "f64", "chain": [],
           "version": _dist_version("moordyn"),
           "notes": "MoorDyn-C is single-threaded; Init_NoIC (no initial-condition solve); no "
                    "internal damping, bending, seabed contact (water depth 10x the chain's), "
                    "waves or current; CdAx = C_t / pi (MoorDyn's tangential drag is on the "
                    "surface area pi d l, ours on d l); isotropic added mass (Ca = CaAx)."}
    sizes = list(cfg["chain_nodes"])
    with tempfile.TemporaryDirectory() as tmp:
        for scheme in ("Euler", "RK4"):
            for nn in sizes if scheme == "Euler" else [cfg["rk4_chain_nodes"]]:
                dt = chain_dt(nn)
                path = Path(tmp) / f"chain_{scheme}_{nn}.txt"
                path.write_text(MOORDYN_INPUT.format(
                    d=c["diameter_m"], mu=c["mass_kg_m"], ea=c["ea_N"], cd=c["normal_cd"],
                    ca=c["added_mass_coefficient"], cdax=c["tangential_cd"] / math.pi,
                    xa=-0.5 * c["span_m"], xb=0.5 * c["span_m"], z=-c["depth_m"],
                    L=c["length_m"], nseg=nn - 1, dt=dt, scheme=scheme, g=G, rho=RHO,
                    depth=10 * c["length_m"]))
                old = _mute_stdout()
                try:
                    t0 = time.perf_counter()
                    sysm = moordyn.Create(str(path))
                    moordyn.Init_NoIC(sysm, [], [])
                    setup_s = time.perf_counter() - t0
                    clock = {"t": 0.0}

                    def run(k, sysm=sysm, clock=clock, dt=dt):
                        moordyn.Step(sysm, [], [], clock["t"], k * dt)
                        clock["t"] += k * dt

                    st = measure(run, cfg["repeats"], cfg["target_s"], warm=2)
                    line = moordyn.GetLine(sysm, 1)
                    z_mid = float(moordyn.GetLineNodePos(line, (nn - 1) // 2)[2])
                    moordyn.Close(sysm)
                finally:
                    _restore_stdout(old)
                st.update(throughput(st, nn, nn - 1))
                res["chain"].append({"scheme": scheme, "n_nodes": nn, "n_segments": nn - 1,
                                     "dt_s": dt, "setup_s": setup_s, "mid_node_z_m": z_mid,
                                     "sim_time_s": clock["t"], **st})
    return res


def _mute_stdout():
    """MoorDyn-C prints its set-up on the C-level stdout: send it to /dev/null meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)
    return saved


def _restore_stdout(saved):
    sys.stdout.flush()
    os.dup2(saved, 1)
    os.close(saved)
