"""One run: scene → model → Taichi system → solver → result files.

Output contract (see docs/outputs.md): ``summary.json``, ``timeseries.csv``,
``snapshots/initial.vtu``, ``snapshots/step_*.vtu``, ``snapshots/final.vtu`` and, with
rendering on, ``renders/*.png``. Every file is written under a temporary name and renamed, so
a crash never leaves a half-written result.
"""

from __future__ import annotations

import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from .builders import build_structure
from .components import Component
from .output.files import check_dirs, make_dirs, remove_file, writes_below
from .output.metrics import collar_motions, collar_warnings, metrics, transient_results
from .output.result import Result, result_columns  # noqa: F401  (result_columns re-exported)
from .output.run_files import strict_json, write_csv, write_json, write_state  # noqa: F401
from .scene import Scene
from .scene.options import physics_options
from .solvers.extremes import largest_tension, node_elevation
from .solvers.registry import is_transient, make_solver, solver_kind


class RunFailed(RuntimeError):
    """The run stopped (diverged, or an unstable time step); message is one line."""



#: a run's own outputs in its folder: what ``run --overwrite`` and a sweep's rerun remove
#: first (and nothing else), so no old file sits beside a new result
RUN_OUTPUTS = ("summary.json", "timeseries.csv", "snapshots", "renders", "plots",
               "without_egg_net")


def clear_run_outputs(out: str | Path) -> list[str]:
    """Remove the :data:`RUN_OUTPUTS` in the folder ``out`` (one that is a link is removed,
    never followed; the folder itself is the caller's to check: a sweep's worker refuses a
    link there first); returns the names removed. Raises OSError where one cannot be
    removed."""
    import os
    import shutil
    import stat

    try:
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except FileNotFoundError:
        return []
    removed = []
    try:  # by name in the folder opened once: the same folder throughout
        for name in RUN_OUTPUTS:
            try:
                mode = os.lstat(name, dir_fd=fd).st_mode
            except FileNotFoundError:
                continue
            if stat.S_ISDIR(mode):
                shutil.rmtree(name, dir_fd=fd)
            else:
                os.unlink(name, dir_fd=fd)
            removed.append(name)
    finally:
        os.close(fd)
    return removed


@writes_below(lambda a: a["out_dir"])  # no link below out_dir is followed (output/files.py)
def run_scene(scene: Scene, out_dir: str | Path, *, render: bool | None = None,
              quiet: bool = False, arch: str = "cpu", threads: int | None = None,
              scene_path: str | None = None, stop_requested=None) -> Result:
    """Run ``scene`` and write its results (and, with ``render``, its renders) into
    ``out_dir``; returns its :class:`~taichi_cage.output.result.Result`. ``stop_requested``:
    a callable asked at every solver check; True interrupts the run as Ctrl-C does (the
    state is kept).

    Raises :class:`~taichi_cage.scene.SceneError` before anything is compiled or written for
    a time step above the explicit solvers' stability limit, and :class:`RunFailed` (after
    writing the last good state and a summary with ``converged: false`` or, for a transient,
    ``completed: false``) when the run diverges or is interrupted; its ``result`` is the
    result of the state reached.
    """
    out = Path(out_dir)
    render = render if render is not None else scene.output.render
    if render:
        check_dirs(out / "renders")  # a planted link refused before the run, not after it
    result = simulate(scene, out_dir, quiet=quiet, arch=arch, threads=threads,
                      scene_path=scene_path, stop_requested=stop_requested)
    if result.failure:
        raise failed(result)
    if render:
        from .output.render import render_run

        result["renders"] = [str(p) for p in render_run(out)]
        write_json(out / "summary.json", result.summary)
    return result


def failed(result: Result) -> RunFailed:
    """The :class:`RunFailed` of a result that failed, carrying it as ``result``."""
    exc = RunFailed(result.failure)
    exc.result = result
    return exc


@writes_below(lambda a: a["out_dir"])
def simulate(scene: Scene, out_dir: str | Path | None = None, *, quiet: bool = False,
             arch: str = "cpu", threads: int | None = None,
             scene_path: str | None = None, stop_requested=None) -> Result:
    """Run ``scene``; with ``out_dir`` its files are written there as the run goes (the
    intermediate snapshots included), without it nothing is written. Returns a
    :class:`~taichi_cage.output.result.Result` whether the run finished or failed
    (``result.failure``); raises
    :class:`~taichi_cage.scene.SceneError` before anything is compiled for a time step above
    the explicit solvers' stability limit."""
    from .checks.limits import check_size, time_step_line, time_step_problem, with_time_step
    from .output.initial_shape import continued_options, initial_positions
    from .physics import runtime
    from .physics.forces.springs import spring_tensions
    from .scene import SceneError

    t_wall = time.perf_counter()
    options = physics_options(scene)  # input errors before anything is built or compiled
    check_size(scene, scene_path or "scene")  # from the keys, before anything is allocated
    model = build_structure(scene)
    problem = time_step_problem(model, scene)  # the explicit solvers' limit, before compiling
    if problem:
        raise SceneError(problem)
    start = model.position_m if scene.solver.initial_shape is None else \
        initial_positions(scene.solver.initial_shape, model)  # refused before compiling
    step_line = time_step_line(model, scene)  # for the header: the step and its limit
    scene = with_time_step(model, scene)  # solver.dt_s: auto as the step it stands for
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:  # a link in the way is refused here, before anything compiles
        make_dirs(out / "snapshots")
    n_threads = threads or scene.solver.threads or runtime.default_threads(model.n_nodes)
    runtime.init(arch=arch, threads=n_threads)

    from .physics.system import make_simulation

    system = make_simulation(model, options)
    volume_initial = system.volume_m3()
    if scene.solver.initial_perturbation > 0:
        rng = np.random.default_rng(scene.solver.perturbation_seed)
        system.set_state(start * (1.0 + scene.solver.initial_perturbation
                                  * rng.standard_normal(model.position_m.shape)))
    elif start is not model.position_m:
        system.set_state(start)
    if out is not None:
        write_state(model, model.position_m, out / "snapshots" / "initial.vtu", 0.0)

    solver = make_solver(scene.solver if scene.solver.initial_shape is None else
                         continued_options(scene.solver, scene.solver.initial_shape))
    n_snap = scene.output.snapshots if out is not None else 0

    written: list[tuple[int, Path]] = []
    steady = not is_transient(scene.solver)

    def hook(step, time_s, x):
        if not steady and len(written) >= n_snap:
            return
        path = out / "snapshots" / f"step_{step:08d}.vtu"
        v = None if steady else system.velocities()
        write_state(model, x, path, time_s, v, spring_tensions(model, x, v, system.slack))
        written.append((step, path))
        if steady and len(written) > n_snap:
            # a steady solve's length is not known in advance: keep every other snapshot and
            # double the spacing, so that n_snap/2 to n_snap of them span the whole run
            spacing = int(monitor.snapshot_every) * 2
            for k, p in written:
                if k % spacing:
                    remove_file(p)
            written[:] = [(k, p) for k, p in written if k % spacing == 0]
            monitor.respace_snapshots(spacing, step)

    monitor = make_monitor(system, scene, snapshot_hook=hook if n_snap else None, quiet=quiet,
                           stop_requested=stop_requested)
    monitor.snapshot_every = _snapshot_spacing(scene, n_snap)
    if not quiet:
        print(f"{scene.name}: {model.n_nodes} nodes, {model.n_springs} springs, "
              f"solver {solver.name}, current {scene.current.speed_m_s:g} m/s, "
              f"{n_threads} thread(s); {step_line}",
              flush=True)
    result, failure, interrupted = _solve(solver, system, monitor)
    x = system.positions()
    v = system.velocities()
    wall = time.perf_counter() - t_wall
    summary = _summary(scene, model, system, monitor, result, x, volume_initial, wall,
                       n_threads, scene_path, failure)
    if interrupted:
        summary.update(diverged=False, interrupted=True)
    for w in summary.get("warnings", []):
        print(f"warning: {w}", file=sys.stderr, flush=True)
    rows = timeseries_rows(monitor.rows, steady, bool(model.volume_rings.size))
    tensions = spring_tensions(model, x, None if steady else v, system.slack)
    result = Result(scene, model, summary, rows, x, v, tensions, failure, interrupted)
    if out is not None:  # the initial snapshot is there since the start
        result.write(out, initial=False)
    if not quiet and not failure:
        _report(summary, steady, out, wall)
    return result


def _solve(solver, system, monitor):
    """(result, failure, interrupted) of ``solver.run``: a diverged or unstable run and an
    interrupt are a failure that keeps the state reached, not an exception."""
    from .solvers import Diverged, UnstableTimeStep

    try:
        return solver.run(system, monitor), None, False
    except (Diverged, UnstableTimeStep) as exc:
        return None, str(exc), False
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM (cli): keep what was computed
        last = monitor.rows[-1] if monitor.rows else {"step": 0, "time_s": 0.0}
        return None, (f"interrupted after step {last['step']} (t = {last['time_s']:g} s); "
                      "the time series and the state at the interrupt are kept"), True


def _report(summary: dict, steady: bool, out, wall: float) -> None:
    """The run's closing line: converged or completed, volume ratio, drag, tension, wall."""
    state = ("completed" if summary.get("completed") else "NOT completed") if not steady \
        else ("converged" if summary.get("converged") else "NOT converged")
    volume = (f"volume ratio {summary['volume_ratio']:.4f}, "
              if summary.get("volume_ratio") is not None else "")
    where = f" -> {out}" if out is not None else ""
    print(f"{state}: {volume}drag {summary['drag_N'][0]:.1f} N, "
          f"max tension {summary['max_tension_N']:.1f} N, wall {wall:.1f} s{where}",
          flush=True)


def timeseries_rows(rows: list[dict], steady: bool, has_volume: bool = True) -> list[dict]:
    """The time series as written: a steady run's rows are indexed by ``iteration`` (its
    ``step``; the relaxation has no time), a transient's by ``step`` and ``time_s``; no
    ``volume_m3`` column without a cage."""
    drop = ({"step", "time_s"} if steady else {"residual_N"}) \
        | (set() if has_volume else {"volume_m3"})
    return [({"iteration": r["step"]} if steady else {})
            | {k: v for k, v in r.items() if k not in drop} for r in rows]


def make_monitor(system, scene, **kwargs):
    """The solvers' :class:`~taichi_cage.solvers.base.Monitor`, with what the scene adds to
    every time-series row: the collar's motions (:func:`collar_motions`) with a free collar;
    the fairlead, anchor and bridle-leg tension of every mooring line and the floating body's
    position with moorings."""
    from .solvers import Monitor

    model = system.model
    collar = "collar.centreline" in model.node_sets
    moorings = model.info.get("moorings") is not None
    if not (collar or moorings):
        return Monitor(system, scene, **kwargs)
    from .output.mooring_results import anchor_uplifts, body_columns, end_tensions

    class _SceneMonitor(Monitor):
        def sample(self, step, time_s, residual, ke):
            row = super().sample(step, time_s, residual, ke)
            x = self.system.positions()
            if collar:
                row.update(collar_motions(model, x, self.scene, node_elevation(self.system)))
            if moorings:
                row.update(end_tensions(model, x, self.system.slack))
                row.update(anchor_uplifts(model, x, self.system.slack))
                row.update(body_columns(model, x))
            return row

    return _SceneMonitor(system, scene, **kwargs)


def _snapshot_spacing(scene: Scene, n_snap: int) -> float:
    if n_snap <= 0:
        return math.inf
    return solver_kind(scene.solver.kind).snapshot_spacing(scene.solver, n_snap)


def _summary(scene, model, system, monitor, result, x, volume_initial, wall, threads,
             scene_path, failure) -> dict:
    """The run's ``summary.json``: only the fields that apply to this scene and solver
    (no volume without a cage, no rim load without a fixed rim, no residual for a transient;
    a steady run says ``converged``, a transient ``completed``: reached ``t_end_s``)."""
    from .output.farm_results import farm_outputs
    from .output.initial_shape import start_record
    from .output.mooring_results import mooring_summary, strength_warnings
    from .physics import runtime
    from .physics.forces.springs import spring_tensions

    last = monitor.rows[-1] if monitor.rows else {}
    volume = float(system.volume_m3())
    transient = is_transient(scene.solver)
    if transient:
        system.flow.flow_time[None] = float(result.sim_time_s) if result else 0.0
    system.evaluate_forces(1.0, 1 if transient else 0)
    force, hydro = system.loads()
    hydro = hydro.sum(axis=0)
    tensions = spring_tensions(model, x, system.velocities() if transient else None,
                               system.slack)
    fixed = model.fixed
    has_volume = bool(model.volume_rings.size)
    summary = {"scene": scene.name, "scene_file": scene_path, "solver": scene.solver.kind}
    if transient:
        summary["completed"] = bool(result is not None and result.converged)
    else:
        summary["converged"] = bool(result.converged) if result else False
    summary.update({
        "diverged": failure is not None,
        "message": failure if failure else result.message,
        "sim_time_s": float(result.sim_time_s) if result else float(monitor.last_good_time),
        "wall_time_s": wall,
        "steps": int(result.steps) if result else int(monitor.last_good_step),
        "n_nodes": model.n_nodes,
        "n_springs": model.n_springs,
        "current_speed_m_s": scene.current.speed_m_s,
        "current_velocity_m_s": list(system.flow.current[None].to_numpy()),
    })
    if scene.solver.initial_shape is not None:  # a continuation, not the path from rest
        summary["initial_shape"] = start_record(scene.solver.initial_shape)
    if has_volume:
        summary.update({"volume_initial_m3": volume_initial, "volume_m3": volume,
                        "volume_ratio": volume / volume_initial if volume_initial else None})
    summary["drag_N"] = [float(c) for c in hydro]
    rim = fixed & (model.node_component != int(Component.MOORING))  # not the anchors
    if scene.cage.enabled and not scene.cage.upper_rim.free and np.any(rim):
        summary["rim_load_N"] = [float(c) for c in force[rim].sum(axis=0)]
    summary["max_tension_N"] = float(tensions.max()) if len(tensions) else 0.0
    if not transient:
        summary["residual_N"] = float(last.get("residual_N", math.nan))
    summary.update({
        "max_tension_by_component_N": {
            Component(c).name.lower(): float(tensions[model.spring_component == c].max())
            for c in np.unique(model.spring_component)
        },
        **metrics(model, x, scene, node_elevation(system)),
        **system.contact_stats(),
        "machine": {"node": platform.node(), "cpu": platform.processor() or platform.machine(),
                    "threads": threads, "precision": runtime.current().get("precision"),
                    "arch": runtime.current().get("arch")},
    })
    if result:
        summary.update({f"solver_{k}": v for k, v in result.extra.items()})
    if transient:
        summary.update(transient_results(monitor.rows, scene.solver.ramp_s,
                                         volume_initial if has_volume else None,
                                         monitor.extremes))
    warnings = list(model.info.get("warnings", [])) + (result.warnings if result else [])
    if model.info.get("moorings") is not None:
        moor = mooring_summary(model, x, monitor.rows, system.slack,
                               scene.solver.ramp_s if transient else None,
                               statistics=transient or scene.output.steady_statistics,
                               extremes=monitor.extremes)
        summary["moorings"] = moor
        warnings += strength_warnings(moor["strength"], scene.moorings.safety_factor)
        for name, lift in (moor.get("anchor_uplift_N") or {}).items():
            if lift > 0:
                warnings.append(f"line {name}: the anchor is lifted ({lift:.4g} N upward"
                                f"{' at its largest' if transient else ''}): a drag anchor "
                                "takes no vertical load; lengthen the line or add weight")
    board = summary.get("collar_freeboard_min_m")
    if transient and isinstance(summary.get("statistics", {}).get("collar_freeboard_min_m"),
                                dict):
        board = summary["statistics"]["collar_freeboard_min_m"]["min"]
    warnings += collar_warnings(board)
    summary["max_tension_N"] = largest_tension(summary)
    summary["warnings"] = warnings
    farm_outputs(summary, scene, model, system, x)
    summary["drawing"] = drawing_info(scene, model.info)
    return summary


def drawing_info(scene: Scene, model_info: dict | None = None) -> dict:
    """What a render needs beyond the snapshot (``summary.json`` ``drawing``): the rims' tube
    diameters and the buoys' (a farm's buoys, else a floating body's float, from the built
    model's ``model_info``), the seabed's depth, the sinkers, fouling, sea state and current
    profile for the title, the lines' required safety factor and the ramp for the plots, and
    the waves' components (the surface at a snapshot's time)."""
    from .scene.options import sea_for

    c = scene.cage
    out: dict = {"current_profile": scene.current.profile.kind,
                 "water_depth_m": scene.water.depth_m}
    if c.enabled and c.lower_rim.enabled:
        out["lower_rim_tube_diameter_m"] = c.lower_rim.tube_diameter_m
        out["lower_rim_weight_N"] = c.lower_rim.weight_in_water_N
    if scene.farm is not None and scene.farm.buoys is not None:
        out["buoy_diameter_m"] = scene.farm.buoys.diameter_m
    elif (model_info or {}).get("float_radius_m"):
        out["buoy_diameter_m"] = 2.0 * model_info["float_radius_m"]
    if c.enabled and c.bottom_sinkers.count:
        out["bottom_sinkers"] = [c.bottom_sinkers.count, c.bottom_sinkers.weight_in_water_N]
    if c.enabled and c.lower_edge_sinkers.count:
        out["lower_edge_sinkers"] = [c.lower_edge_sinkers.count,
                                     c.lower_edge_sinkers.weight_in_water_N]
    f = c.net.fouling
    if c.enabled and (f.solidity_increase > 0 or f.added_diameter_m > 0):
        out["fouling"] = {"solidity_increase": f.solidity_increase,
                          "added_diameter_m": f.added_diameter_m}
    if scene.egg_net.enabled:
        out["egg_net_sinker_weight_N"] = scene.egg_net.sinker_weight_N
    if scene.moorings.lines:
        out["mooring_safety_factor"] = scene.moorings.safety_factor
    sea = sea_for(scene) if is_transient(scene.solver) else None
    if is_transient(scene.solver):
        out["ramp_s"] = scene.solver.ramp_s
    w = scene.waves
    if sea is not None and w.kind != "none":
        out["sea_state"] = ({"kind": "regular", "height_m": w.height_m, "period_s": w.period_s}
                            if w.kind == "regular" else
                            {"kind": w.kind, "significant_height_m": w.significant_height_m,
                             "peak_period_s": w.peak_period_s, "seed": w.seed})
    if sea is not None:
        out["waves"] = {"amplitude_m": sea.amplitude_m, "omega_rad_s": sea.omega_rad_s,
                        "k_rad_m": sea.k, "phase_rad": sea.phase_rad,
                        "direction_deg": sea.direction_deg}
    return out
