"""Parameter sweeps: a YAML naming a base scene and the values to vary.

    base: ../tuna_cage_egg_net.yaml        # relative to the sweep file
    groups:
      - name: egg_net
        vary:                               # every combination is one run
          current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
          egg_net.sinker_weight_N: [0.0, 19.6, 39.2, 58.9, 78.5]
      - name: cage_only
        set: {egg_net.enabled: false}       # fixed overrides of the group
        vary:
          current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]

Runs go to ``OUT/<group>/<key=value,...>/`` in worker processes (default one per core);
finished runs are skipped, so an interrupted sweep resumes. ``OUT/results.csv`` (one row per
run: group, parameters, converged, metrics, wall time; for transient runs also the maxima and
minima of :data:`STATISTIC_EXTREMES` and every mooring tension, :func:`statistic_columns`) is
rewritten, whole and atomically, as each run finishes.
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from pathlib import Path

import yaml

from .batch import Job, run_jobs
from .run import write_csv
from .scene import SceneError
from .scene.loader import read_scene_yaml

#: summary keys copied into results.csv (when present)
METRICS = [
    "converged", "steps", "wall_time_s", "volume_initial_m3", "volume_m3", "volume_ratio",
    "drag_x_N", "max_tension_N", "egg_net_bottom_depth_upstream_m",
    "egg_net_bottom_depth_downstream_m", "contacts", "max_penetration_m",
    "contact_thickness_m", "bottom_centre_depth_m", "error",
]


#: transient runs: maxima and minima of these ``summary["statistics"]`` series (after the
#: ramp-up) become columns ``max_<series>`` / ``min_<series>``; every mooring line's anchor and
#: fairlead tension series gets its ``max_`` column, and ``max_anchor_tension_N`` /
#: ``max_fairlead_tension_N`` are the largest over all lines
STATISTIC_EXTREMES = {
    "collar_pitch_deg": ("max", "min"), "collar_heave_m": ("max", "min"),
    "collar_surge_m": ("max", "min"), "volume_ratio": ("min",), "max_tension_N": ("max",),
}
TENSION_PREFIXES = ("anchor_tension_", "fairlead_tension_", "leg_tension_")


def statistic_columns(summary: dict) -> dict:
    """The sweep's columns from a transient run's ``statistics`` (empty for steady runs)."""
    stats = summary.get("statistics")
    if not isinstance(stats, dict):
        return {}
    out: dict = {}
    for key, kinds in STATISTIC_EXTREMES.items():
        if isinstance(stats.get(key), dict):
            for kind in kinds:
                out[f"{kind}_{key}"] = stats[key][kind]
    for end in ("anchor", "fairlead"):
        series = {k: v for k, v in stats.items()
                  if k.startswith(f"{end}_tension_") and isinstance(v, dict)}
        if series:
            out[f"max_{end}_tension_N"] = max(v["max"] for v in series.values())
    for key, v in stats.items():
        if key.startswith(TENSION_PREFIXES) and isinstance(v, dict):
            out[f"max_{key}"] = v["max"]
    return out


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def load_sweep(path: str | Path) -> tuple[Path, list[dict]]:
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: no such sweep file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        raise SceneError(f"{path}: not valid YAML") from None
    if not isinstance(data, dict) or "base" not in data or "groups" not in data:
        raise SceneError(f"{path}: a sweep needs 'base' (scene file) and 'groups' (list)")
    unknown = set(data) - {"base", "groups", "description"}
    if unknown:
        raise SceneError(f"{path}: {sorted(unknown)[0]}: unknown key (base, groups, description)")
    base = (path.parent / data["base"]).resolve()
    read_scene_yaml(base)  # fails early on a missing or broken base scene
    groups = data["groups"]
    if not isinstance(groups, list) or not groups:
        raise SceneError(f"{path}: groups: must be a non-empty list")
    for k, g in enumerate(groups):
        if not isinstance(g, dict) or "name" not in g:
            raise SceneError(f"{path}: groups.{k}: needs a 'name'")
        bad = set(g) - {"name", "set", "vary"}
        if bad:
            raise SceneError(f"{path}: groups.{k}.{sorted(bad)[0]}: unknown key (name, set, vary)")
        for key, values in (g.get("vary") or {}).items():
            if not isinstance(values, list) or not values:
                raise SceneError(f"{path}: groups.{k}.vary.{key}: must be a non-empty list")
    return base, groups


def expand(sweep_path: str | Path, out_dir: str | Path) -> list[Job]:
    base, groups = load_sweep(sweep_path)
    jobs = []
    for g in groups:
        fixed = [f"{k}={_yaml_value(v)}" for k, v in (g.get("set") or {}).items()]
        vary = g.get("vary") or {}
        keys = list(vary)
        for combo in itertools.product(*(vary[k] for k in keys)):
            params = dict(zip(keys, combo, strict=True))
            tag = ",".join(f"{k.split('.')[-1]}={_fmt(v)}" for k, v in params.items()) or "run"
            jobs.append(Job(str(base), str(Path(out_dir) / g["name"] / tag),
                            fixed + [f"{k}={_yaml_value(v)}" for k, v in params.items()]
                            + ["output.render=false"],
                            {"group": g["name"], **params}))
    return jobs


def _yaml_value(v) -> str:
    return yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()


def results_rows(jobs: list[Job], summaries: dict[int, dict]) -> list[dict]:
    param_keys: list[str] = []
    for j in jobs:
        for k in j.label:
            if k not in param_keys:
                param_keys.append(k)
    rows = []
    for k, job in enumerate(jobs):
        if k not in summaries:
            continue
        s = summaries[k]
        row = {p: job.label.get(p, "") for p in param_keys}
        for m in METRICS:
            if m == "drag_x_N":
                row[m] = (s.get("drag_N") or [math.nan])[0]
            else:
                row[m] = s.get(m, "")
        row.update(statistic_columns(s))
        rows.append(row)
    _add_volume_differences(rows)
    # rows of steady and transient runs (or of different moorings) have different statistic
    # columns: every row gets all of them, in first-seen order, empty where a run has none
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    return [{k: r.get(k, "") for k in keys} for r in rows]


def _add_volume_differences(rows: list[dict]) -> None:
    """volume_ratio_loss_pp: the cage-only run's volume ratio minus this run's, at the same
    current speed (002 Fig. 11b), when the sweep has a group without egg net."""
    ref = {r.get("current.speed_m_s"): r.get("volume_ratio") for r in rows
           if r.get("group") == "cage_only" and isinstance(r.get("volume_ratio"), float)}
    for r in rows:
        v0 = ref.get(r.get("current.speed_m_s"))
        v = r.get("volume_ratio")
        r["volume_ratio_loss_pp"] = (100 * (v0 - v) if isinstance(v, float) and v0 is not None
                                     and r.get("group") != "cage_only" else "")


def write_results(path: Path, rows: list[dict]) -> None:
    write_csv(path, rows, digits=8)


def run_sweep(sweep_path: str | Path, out_dir: str | Path, workers: int | None = None,
              quiet: bool = False, backend: str = "pool", keep: str = "snapshots",
              **ray_options) -> list[dict]:
    """Run a sweep on the local process pool (``backend="pool"``) or on Ray (``"ray"``,
    ``ray_options`` for :func:`taichi_cage.cluster.run_jobs_ray`: address, task_cpus,
    task_gpus, max_retries). Both give the same table."""
    out = Path(out_dir)
    jobs = expand(sweep_path, out)
    summaries: dict[int, dict] = {}
    index = {id(j): k for k, j in enumerate(jobs)}
    t0 = time.perf_counter()
    done = [0]

    def on_result(job: Job, summary: dict, skipped: bool) -> None:
        summaries[index[id(job)]] = summary
        done[0] += 1
        write_results(out / "results.csv", results_rows(jobs, summaries))
        if not quiet:
            n = len(jobs)
            bar = "#" * int(30 * done[0] / n)
            state = ("cached" if skipped else
                     ("ok" if summary.get("converged") else
                      f"NOT converged {summary.get('error', '')}".strip()))
            print(f"[{bar:<30}] {done[0]:>3}/{n} {job.label} {state} "
                  f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    if backend == "ray":
        from .cluster import run_jobs_ray

        run_jobs_ray(jobs, workers=workers, keep=keep, on_result=on_result, **ray_options)
    elif backend == "pool":
        run_jobs(jobs, workers, on_result, keep=keep)
    else:
        raise ValueError(f"unknown backend {backend!r} (pool or ray)")
    return results_rows(jobs, summaries)
