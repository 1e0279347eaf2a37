"""``taichi-cage`` command line: thin wrappers around the library.

Exit codes: 0 success; 2 unusable input, found before anything runs (one ``error:`` line
naming the scene key, file, folder or flag: a bad or impossible scene, a time step above the
stability limit, an output folder holding another run, a folder with nothing to render or
plot); 3 the run failed (diverged, interrupted: the last good state is kept); 4 the renderer
could not start. Warnings (an overloaded line, a lifted anchor, a submerged collar, a line
that starts taut) are ``warning:`` lines on stderr and in ``summary.json``.
``sweep`` stopped by Ctrl-C or SIGTERM: 128 + the signal's number (130 SIGINT, 143 SIGTERM),
after the running runs were stopped and ``results.csv`` written with every combination.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from .cli_checks import MAX_THREADS, flag_problem, gpu_problem


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene YAML file")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="dotted.key=value", help="override a scene value (repeatable)")


class UsageError(ValueError):
    """Unusable command-line input (a missing file, a wrong folder, a flag that does not
    apply): printed as one ``error:`` line, exit code 2."""


def _check_scene(scene, source: str):
    """Build ``scene``'s model and run every check ``run`` makes before compiling: the scene's
    own (in the loader), its sizes against ``scene.limits`` (named after ``source``), the
    geometry of its lines (in the builders) and the explicit time step limit. Returns
    (model, warnings)."""
    from .builders import build_structure
    from .checks.limits import check_size, time_step_problem
    from .scene import SceneError

    check_size(scene, source)  # from the keys alone, before anything is allocated
    model = build_structure(scene)
    problem = time_step_problem(model, scene)
    if problem:
        raise SceneError(problem)
    return model, list(model.info.get("warnings", []))


def _cmd_validate(args) -> int:
    from .checks.limits import time_step_line, with_time_step
    from .checks.resolved import resolved_scene
    from .scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    model, warnings = _check_scene(scene, str(args.scene))
    if args.resolved:
        import yaml

        print(yaml.safe_dump(resolved_scene(with_time_step(model, scene)), sort_keys=False,
                             default_flow_style=None, width=100), end="")
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    msg = (f"ok: {args.scene}: scene '{scene.name}', {model.n_nodes} nodes, "
           f"{model.n_springs} springs, {len(model.triangles)} net panels, solver "
           f"{scene.solver.kind}")
    from .solvers.registry import solver_kind

    if solver_kind(scene.solver.kind).transient:
        msg += f" ({time_step_line(model, scene)})"
    print(msg, file=sys.stderr if args.resolved else sys.stdout)
    return 0


def _prepare_out(out: Path, overwrite: bool) -> None:
    """Refuse an output folder that cannot take a run (a file, not writable, a sweep's
    folder) or holds another run (unless ``overwrite``: then that run's files are removed
    first, :data:`taichi_cage.run.RUN_OUTPUTS` and nothing else)."""
    import os

    from .run import RUN_OUTPUTS, clear_run_outputs

    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: is a file, not a folder")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise UsageError(f"--out {out}: {probe} is not writable")
    if not out.is_dir():
        return
    if (out / "results.csv").exists():  # --overwrite would mix a run into the sweep's files
        raise UsageError(f"--out {out}: is a sweep's folder (results.csv): give a folder of "
                         "its own")
    held = [name for name in RUN_OUTPUTS if os.path.lexists(out / name)]
    if held and not overwrite:
        raise UsageError(f"--out {out}: holds another run ({', '.join(held)}); give "
                         "--overwrite to replace it, or another folder")
    try:
        clear_run_outputs(out)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot clear {exc.filename} ({exc.strerror})") \
            from None


def _cmd_run(args) -> int:
    from .run import run_scene
    from .scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    if args.compare_without_egg_net and not scene.egg_net.enabled:
        raise UsageError("--compare-without-egg-net: the scene has no egg net "
                         "(egg_net.enabled is false)")
    if args.threads is not None and not 1 <= args.threads <= MAX_THREADS:
        raise UsageError(f"--threads {args.threads}: must be 1 to {MAX_THREADS}")
    _check_scene(scene, str(args.scene))  # every input error before --out is touched
    if args.arch == "gpu":
        problem = gpu_problem()
        if problem:
            raise UsageError(problem)
    out = Path(args.out)
    _prepare_out(out, args.overwrite)
    result = run_scene(scene, out, render=True if args.render else None,
                       quiet=args.quiet, arch=args.arch, threads=args.threads,
                       scene_path=str(args.scene))
    if args.compare_without_egg_net:
        from .output.files import output_root
        from .output.run_files import write_json

        bare = load_scene(args.scene, args.overrides + ["egg_net.enabled=false"])
        with output_root(out):  # OUT stays the root: a link at OUT/without_egg_net is refused
            ref = run_scene(bare, out / "without_egg_net", render=False,
                            quiet=args.quiet, arch=args.arch, threads=args.threads,
                            scene_path=str(args.scene))
        result["volume_ratio_without_egg_net"] = ref["volume_ratio"]
        result["volume_ratio_loss_pp"] = 100 * (ref["volume_ratio"] - result["volume_ratio"])
        write_json(out / "summary.json", result.summary)
        if not args.quiet:
            print(f"volume ratio {result['volume_ratio']:.4f} with the egg net, "
                  f"{ref['volume_ratio']:.4f} without: loss "
                  f"{result['volume_ratio_loss_pp']:.2f} percentage points")
    return 0


def _cmd_sweep(args) -> int:
    from .sweep import SweepInterrupted, run_sweep
    from .sweep_table import WORST_CASES, worst_case_line

    problem = flag_problem(args)  # before any run, worker or Ray starts
    if problem:
        raise UsageError(problem)
    ray_options = {}
    if args.backend == "ray":
        from .cluster import RayUnavailable, import_ray

        try:
            import_ray()
        except RayUnavailable as exc:
            raise UsageError(f"--backend ray: {exc}") from None
        ray_options = dict(address=args.address, task_cpus=args.task_cpus,
                           task_gpus=args.task_gpus)
    elif args.address:
        raise UsageError("--address needs --backend ray")
    try:
        rows = run_sweep(args.sweep, args.out, workers=args.workers, quiet=args.quiet,
                         backend=args.backend, keep=args.keep, confirm=args.yes,
                         max_retries=args.max_retries, overrides=args.overrides,
                         chain=args.chain, **ray_options)
    except SweepInterrupted as exc:
        print(f"interrupted: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:  # before the first run started (checking the sweep)
        print("interrupted: no run was started", file=sys.stderr)
        return 130
    # a steady run that did not converge, or any run that failed (a transient says
    # ``completed`` and has no ``converged``)
    bad = [r for r in rows if r.get("converged") is False or r.get("completed") is False
           or r.get("error")]
    print(f"{len(rows)} runs, {len(rows) - len(bad)} converged or completed -> "
          f"{Path(args.out) / 'results.csv'}")
    worst = worst_case_line(rows, Path(args.out) / WORST_CASES)
    if worst:
        print(worst)
    return 0 if not bad else 3


def _cmd_plot(args) -> int:
    from .output.plots import PlotInputError, plot_results, plot_run, read_results

    if (args.x is None) != (args.y is None):
        raise UsageError("--x and --y go together: the column across and the column up")
    todo = []
    for given in args.sweeps:
        path = Path(given)
        if path.is_dir() and not (path / "results.csv").is_file() and \
                (path / "summary.json").is_file():
            if not (path / "timeseries.csv").is_file():
                raise UsageError(f"{path}: a run folder without timeseries.csv")
            if args.x is not None or args.hue is not None:
                raise UsageError(f"{path}: a single run; --x, --y and --hue are for a "
                                 "sweep's results.csv")
            todo.append(("run", path))
            continue
        csv_path = path / "results.csv" if path.is_dir() else path
        if not csv_path.is_file():
            raise UsageError(f"{csv_path}: no results.csv (run taichi-cage sweep first) and "
                             "no summary.json (a run folder: taichi-cage run)")
        try:
            read_results(csv_path)
        except PlotInputError as exc:
            raise UsageError(str(exc)) from None
        todo.append(("sweep", csv_path))
    for kind, path in todo:
        try:
            written = (plot_run(path, args.out) if kind == "run" else
                       plot_results(path, args.out, x=args.x, y=args.y, hue=args.hue))
        except PlotInputError as exc:
            raise UsageError(str(exc)) from None
        for p in written:
            print(p)
    return 0


def _cmd_report(args) -> int:
    from .output.design_check import STANDARDS
    from .output.report import write_report

    folder = Path(args.run_or_sweep)
    if not folder.is_dir():
        raise UsageError(f"{folder}: no such run or sweep folder")
    if args.standard not in STANDARDS:
        raise UsageError(f"--standard {args.standard}: one of {', '.join(STANDARDS)}")
    if not 0 < args.storm_h <= 100:
        raise UsageError(f"--storm-h {args.storm_h:g}: a storm of more than 0 and at most "
                         "100 hours")
    for p in write_report(folder, Path(args.out) if args.out else folder / "report",
                          args.standard, args.storm_h):
        print(p)
    return 0


def _cmd_bench(args) -> int:
    import subprocess

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "bench.py"
    if not script.is_file():
        raise SystemExit(f"error: {script}: the benchmark runs from a source checkout")
    return subprocess.call([sys.executable, str(script), *args.bench_args])


def _snapshot_or_error(run: Path, which: str) -> None:
    """A one-line error when ``run`` has no ``snapshots/<which>.vtu`` to render."""
    snap = run / "snapshots" / f"{which}.vtu"
    if not run.is_dir():
        raise UsageError(f"{run}: no such run folder")
    if snap.is_file():
        return
    hint = ""
    if (run / "snapshots" / "last_good.vtu").is_file():
        hint = (" (the run stopped early: its last good state is snapshots/last_good.vtu, "
                "--which last_good)")
    elif not (run / "summary.json").is_file():
        hint = " (not a run folder: taichi-cage run writes one)"
    raise UsageError(f"{run}: no snapshots/{which}.vtu to render{hint}")


def _grid_or_error(sweep: Path, group: str, rows: str, cols: str) -> None:
    """A one-line error when ``sweep`` has no ``group`` of runs named by ``rows``/``cols``
    (the grid is the egg-net study's; run folders are named ``key=value,key=value``)."""
    group_dir = sweep / group
    if not group_dir.is_dir():
        raise UsageError(f"--grid {sweep}: no group folder {group!r} (--group; the grid "
                         "is made for the egg-net study's sweep)")
    for run in group_dir.iterdir():
        tags = dict(part.partition("=")[::2] for part in run.name.split(",") if "=" in part)
        if rows in tags and cols in tags and (run / "snapshots" / "final.vtu").is_file():
            try:
                float(tags[rows]), float(tags[cols])
            except ValueError:
                continue
            return
    raise UsageError(f"--grid {sweep}: no finished runs in {group!r} named by {rows} and "
                     f"{cols} (--rows, --cols)")


def _cmd_render(args) -> int:
    views = args.view or ["side", "iso"]
    runs = [Path(r) for r in args.runs]
    if args.grid:
        for run in runs:
            _grid_or_error(run, args.group, args.rows, args.cols)
    elif args.overlay:
        if len(runs) < 2:
            raise UsageError("--overlay needs two or more run folders")
        for run in runs:
            _snapshot_or_error(run, "final")
    else:
        for run in runs:
            _snapshot_or_error(run, "final" if args.which == "compare" else args.which)
            if args.which == "compare":
                _snapshot_or_error(run, "initial")
    from .output import render as r

    out_root = Path(args.out) if args.out else None
    if out_root is not None and out_root.exists() and not out_root.is_dir():
        raise UsageError(f"--out {out_root}: is a file, not a folder")

    def where(run: Path) -> Path:
        """The folder a run's images go to: RUN/renders, --out, or --out/<run> for several."""
        if out_root is None:
            return run / "renders"
        return out_root if len(runs) == 1 else out_root / run.name

    if args.grid:
        for run in runs:
            for view in views:
                out = where(run) / f"grid_{args.group}_{view}.png"
                r.render_sweep_grid(run, out, group=args.group, row_key=args.rows,
                                    col_key=args.cols, view=view)
                print(out)
        return 0
    if args.overlay:
        for view in views:
            out = (out_root or runs[0] / "renders") / f"overlay_{view}.png"
            r.render_overlay(runs, out, view)
            print(out)
        return 0
    for run in runs:
        for p in r.render_run(run, views=tuple(views), which=args.which, out_dir=where(run),
                              frame=args.frame):
            print(p)
        if args.timelapse:
            out = where(run) / f"timelapse_{views[0]}.gif"
            r.render_timelapse(run, out, views[0])
            print(out)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="taichi-cage",
                                description="Mass-spring simulation of fish cages in currents.")
    from . import __version__

    p.add_argument("--version", action="version", version=f"taichi-cage {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser("validate", help="run every check of a scene (and build its model) "
                                        "without running it")
    _scene_args(v)
    v.add_argument("--resolved", action="store_true",
                   help="print the fully resolved scene (every key with its default) as YAML")
    v.set_defaults(func=_cmd_validate)

    r = sub.add_parser("run", help="run a scene to its result files")
    _scene_args(r)
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the run already in --out (its files are removed first)")
    r.add_argument("--render", action="store_true", help="render the final shape (PNG)")
    r.add_argument("--quiet", action="store_true", help="no progress lines")
    r.add_argument("--compare-without-egg-net", action="store_true",
                   help="also run the scene without its egg net (into OUT/without_egg_net) and "
                        "report the volume-ratio difference")
    r.add_argument("--arch", choices=["cpu", "gpu"], default="cpu")
    r.add_argument("--threads", type=int, default=None,
                   help="CPU threads (default: 1 below 50k nodes, else all cores)")
    r.set_defaults(func=_cmd_run)

    w = sub.add_parser("sweep", help="run every combination of a sweep file in parallel")
    w.add_argument("sweep", help="sweep YAML (base scene + values to vary)")
    w.add_argument("--out", required=True, help="output folder (results.csv, one folder a run)")
    w.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="dotted.key=value",
                   help="override a scene value in every run (repeatable; not a key the sweep "
                        "sets or varies), e.g. solver.kind=implicit")
    w.add_argument("--chain", default=None, metavar="dotted.key",
                   help="continuation: in every group varying this key, each run starts from "
                        "the balance of the run before it along the key's listed values")
    w.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: cores; with a Ray address: ignored)")
    w.add_argument("--backend", choices=["pool", "ray"], default="pool",
                   help="local process pool (default) or Ray tasks (pip install "
                        "'taichi-cage[cluster]')")
    w.add_argument("--address", default=None,
                   help="Ray cluster to join (auto, HOST:6379, ray://HEAD:10001); default: "
                        "start a local Ray")
    w.add_argument("--keep", choices=["snapshots", "summaries"], default="snapshots",
                   help="keep each run's snapshots and renders, or only summary.json and "
                        "timeseries.csv")
    w.add_argument("--task-cpus", type=float, default=1.0, help="Ray: CPUs per run (1)")
    w.add_argument("--task-gpus", type=float, default=0.0,
                   help="Ray: GPUs per run (0; > 0 runs on Taichi's GPU backend)")
    w.add_argument("--max-retries", type=int, default=2,
                   help="retries of a run whose worker process died (2)")
    w.add_argument("--yes", action="store_true",
                   help="run a sweep above the size bound (1000 runs or 1e12 node-steps)")
    w.add_argument("--quiet", action="store_true")
    w.set_defaults(func=_cmd_sweep)

    pl = sub.add_parser("plot", help="figures (PNG, SVG) of a run or of a sweep's results.csv")
    pl.add_argument("sweeps", nargs="+", metavar="RUN_OR_SWEEP",
                    help="run folders (history, line tensions, collar motions) or sweep "
                         "folders (or results.csv files)")
    pl.add_argument("--out", default=None,
                    help="folder for the figures (default: RUN_OR_SWEEP/plots)")
    pl.add_argument("--x", default=None, metavar="KEY",
                    help="sweep: the column across, e.g. cage.lower_rim.weight_in_water_N")
    pl.add_argument("--y", default=None, metavar="COLUMN",
                    help="sweep: the column up, e.g. volume_ratio, max_anchor_tension_N")
    pl.add_argument("--hue", default=None, metavar="KEY",
                    help="sweep: one line per value of this column")
    pl.set_defaults(func=_cmd_plot)

    rp = sub.add_parser("report", help="design check of a run's or a sweep's mooring lines "
                        "against a standard (Markdown, CSV, a figure)")
    rp.add_argument("run_or_sweep", metavar="RUN_OR_SWEEP", help="a run or a sweep folder")
    rp.add_argument("--standard", default="api-rp-2sk",
                    help="api-rp-2sk (default), dnv-os-e301-cc1 or dnv-os-e301-cc2")
    rp.add_argument("--storm-h", type=float, default=3.0,
                    help="storm duration of a sea state's most probable maximum (3 h)")
    rp.add_argument("--out", default=None, help="folder (default: RUN_OR_SWEEP/report)")
    rp.set_defaults(func=_cmd_report)

    bn = sub.add_parser("bench", help="kernel throughput benchmark (benchmarks/bench.py)",
                        add_help=False)
    bn.add_argument("bench_args", nargs=argparse.REMAINDER,
                    help="arguments for benchmarks/bench.py, e.g. --out FILE --quick")
    bn.set_defaults(func=_cmd_bench)

    d = sub.add_parser("render", help="render snapshots of finished runs (PNG, GIF)")
    d.add_argument("runs", nargs="+", help="run folders (sweep folders with --grid)")
    d.add_argument("--view", action="append", choices=["side", "iso", "top"])
    d.add_argument("--which", default="final",
                   choices=["final", "initial", "last_good", "compare"])
    d.add_argument("--out", default=None,
                   help="folder for the images (default RUN/renders; with several runs, "
                        "one subfolder each)")
    d.add_argument("--frame", default=None,
                   choices=["moorings", "cage", "deformed", "initial"],
                   help="camera: every anchor and the seabed (moorings, the default with "
                        "mooring lines), the deformed cage without its lines (cage = "
                        "deformed, the default otherwise) or the undeformed structure's box "
                        "only (initial: runs of one scene line up)")
    d.add_argument("--overlay", action="store_true", help="superimpose the runs' final shapes")
    d.add_argument("--timelapse", action="store_true", help="animated GIF of the snapshots")
    d.add_argument("--grid", action="store_true",
                   help="the folders are sweeps: one grid image of a group's final shapes "
                        "(002 Fig. 8)")
    d.add_argument("--group", default="egg_net", help="--grid: the sweep group (egg_net)")
    d.add_argument("--rows", default="speed_m_s", help="--grid: key of the rows (speed_m_s)")
    d.add_argument("--cols", default="sinker_weight_N",
                   help="--grid: key of the columns (sinker_weight_N)")
    d.set_defaults(func=_cmd_render)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"]:  # everything after 'bench' belongs to benchmarks/bench.py
        return _cmd_bench(argparse.Namespace(bench_args=argv[1:]))
    args = build_parser().parse_args(argv)
    from .output.run_folder import RunFileError
    from .scene import SceneError

    def _terminate(signum, frame):  # a run stops as on Ctrl-C: its files are still written
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)

    try:
        return args.func(args)
    except (SceneError, UsageError, RunFileError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - turn known failures into one-line messages
        from .run import RunFailed

        if isinstance(exc, RunFailed):
            print(f"error: {exc}", file=sys.stderr)
            return 3
        try:
            from .output.render import RendererUnavailable
        except Exception:  # noqa: BLE001
            RendererUnavailable = ()  # noqa: N806
        if RendererUnavailable and isinstance(exc, RendererUnavailable):
            print(f"error: {exc}", file=sys.stderr)
            return 4
        raise


if __name__ == "__main__":
    sys.exit(main())
