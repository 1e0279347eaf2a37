"""``taichi-cage`` command line: thin wrappers around the library.

Exit codes: 0 success; 2 bad input (one line naming the key); 3 the run failed (diverged,
unstable time step: the last good state is kept); 4 the renderer could not start; ``sweep``
stopped by Ctrl-C or SIGTERM: 128 + the signal's number (130 SIGINT, 143 SIGTERM), after the
running runs were stopped and ``results.csv`` written with every combination.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene YAML file")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="dotted.key=value", help="override a scene value (repeatable)")


def _cmd_validate(args) -> int:
    from .build import build_structure
    from .scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    model = build_structure(scene)
    print(f"ok: {args.scene}: scene '{scene.name}', {model.n_nodes} nodes, "
          f"{model.n_springs} springs, {len(model.triangles)} net panels, solver "
          f"{scene.solver.kind}")
    return 0


def _cmd_run(args) -> int:
    from .run import run_scene
    from .scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    if args.compare_without_egg_net and not scene.egg_net.enabled:
        raise SystemExit("error: --compare-without-egg-net: the scene has no egg net "
                         "(egg_net.enabled is false)")
    summary = run_scene(scene, args.out, render=True if args.render else None,
                        quiet=args.quiet, arch=args.arch, threads=args.threads,
                        scene_path=str(args.scene))
    if args.compare_without_egg_net:
        from .run import write_json

        bare = load_scene(args.scene, args.overrides + ["egg_net.enabled=false"])
        ref = run_scene(bare, Path(args.out) / "without_egg_net", render=False,
                        quiet=args.quiet, arch=args.arch, threads=args.threads,
                        scene_path=str(args.scene))
        summary["volume_ratio_without_egg_net"] = ref["volume_ratio"]
        summary["volume_ratio_loss_pp"] = 100 * (ref["volume_ratio"] - summary["volume_ratio"])
        write_json(Path(args.out) / "summary.json", summary)
        if not args.quiet:
            print(f"volume ratio {summary['volume_ratio']:.4f} with the egg net, "
                  f"{ref['volume_ratio']:.4f} without: loss "
                  f"{summary['volume_ratio_loss_pp']:.2f} percentage points")
    return 0


def _cmd_sweep(args) -> int:
    from .sweep import SweepInterrupted, run_sweep

    ray_options = {}
    if args.backend == "ray":
        from .cluster import RayUnavailable, _import_ray

        try:
            _import_ray()
        except RayUnavailable as exc:
            raise SystemExit(f"error: --backend ray: {exc}") from None
        ray_options = dict(address=args.address, task_cpus=args.task_cpus,
                           task_gpus=args.task_gpus)
    elif args.address:
        raise SystemExit("error: --address needs --backend ray")
    try:
        rows = run_sweep(args.sweep, args.out, workers=args.workers, quiet=args.quiet,
                         backend=args.backend, keep=args.keep, confirm=args.yes,
                         max_retries=args.max_retries, **ray_options)
    except SweepInterrupted as exc:
        print(f"interrupted: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:  # before the first run started (checking the sweep)
        print("interrupted: no run was started", file=sys.stderr)
        return 130
    bad = [r for r in rows if r.get("converged") is not True]
    print(f"{len(rows)} runs, {len(rows) - len(bad)} converged -> {Path(args.out) / 'results.csv'}")
    return 0 if not bad else 3


def _cmd_plot(args) -> int:
    from .output.plots import plot_results

    for run in args.sweeps:
        path = Path(run)
        csv_path = path / "results.csv" if path.is_dir() else path
        if not csv_path.is_file():
            raise SystemExit(f"error: {csv_path}: no results.csv (run taichi-cage sweep first)")
        for p in plot_results(csv_path, args.out):
            print(p)
    return 0


def _cmd_bench(args) -> int:
    import subprocess

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "bench.py"
    if not script.is_file():
        raise SystemExit(f"error: {script}: the benchmark runs from a source checkout")
    return subprocess.call([sys.executable, str(script), *args.bench_args])


def _cmd_render(args) -> int:
    from .output import render as r

    views = args.view or ["side", "iso"]
    if args.grid:
        for run in args.runs:
            for view in views:
                out = Path(run) / "renders" / f"grid_{args.group}_{view}.png"
                r.render_sweep_grid(run, out, group=args.group, row_key=args.rows,
                                    col_key=args.cols, view=view)
                print(out)
        return 0
    if args.overlay:
        if len(args.runs) < 2:
            raise SystemExit("error: --overlay needs two or more run folders")
        for view in views:
            out = Path(args.runs[0]) / "renders" / f"overlay_{view}.png"
            r.render_overlay(args.runs, out, view)
            print(out)
        return 0
    for run in args.runs:
        for p in r.render_run(run, views=tuple(views), which=args.which):
            print(p)
        if args.timelapse:
            out = Path(run) / "renders" / f"timelapse_{views[0]}.gif"
            r.render_timelapse(run, out, views[0])
            print(out)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="taichi-cage",
                                description="Mass-spring simulation of fish cages in currents.")
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser("validate", help="check a scene (and build its model) without running")
    _scene_args(v)
    v.set_defaults(func=_cmd_validate)

    r = sub.add_parser("run", help="run a scene to its result files")
    _scene_args(r)
    r.add_argument("--out", required=True, help="output folder")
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

    pl = sub.add_parser("plot", help="figures (PNG, SVG) from a sweep's results.csv")
    pl.add_argument("sweeps", nargs="+", help="sweep output folders (or results.csv files)")
    pl.add_argument("--out", default=None, help="folder for the figures (default: SWEEP/plots)")
    pl.set_defaults(func=_cmd_plot)

    bn = sub.add_parser("bench", help="kernel throughput benchmark (benchmarks/bench.py)",
                        add_help=False)
    bn.add_argument("bench_args", nargs=argparse.REMAINDER,
                    help="arguments for benchmarks/bench.py, e.g. --out FILE --quick")
    bn.set_defaults(func=_cmd_bench)

    d = sub.add_parser("render", help="render snapshots of finished runs (PNG, GIF)")
    d.add_argument("runs", nargs="+", help="run folders (sweep folders with --grid)")
    d.add_argument("--view", action="append", choices=["side", "iso", "top"])
    d.add_argument("--which", default="final", choices=["final", "initial"])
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
    from .scene import SceneError

    def _terminate(signum, frame):  # a run stops as on Ctrl-C: its files are still written
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)

    try:
        return args.func(args)
    except SceneError as exc:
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
