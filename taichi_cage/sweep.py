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

``taichi-cage sweep ... --set solver.kind=implicit`` gives every run one more override (a key
the sweep itself sets or varies is refused). Before the first run the whole sweep is checked:
group names (:data:`GROUP_NAME`), keys
(:data:`KEY`), every combination loaded as a scene (a typo in a key is one error, not one
failed run per combination), and a size estimate (runs × nodes × steps) printed; above
:data:`MAX_RUNS` runs or :data:`MAX_NODE_STEPS` node-steps the sweep needs ``confirm=True``
(``--yes``).

Runs go to ``OUT/<group>/<tag>/``: the tag is ``key=value,...`` (the last part of each varied
key, the full key where two varied keys share it) with every value written exactly (floats as
their shortest exact decimal) and percent-encoded outside ``[A-Za-z0-9._+-]``
(:func:`run_tag`), so distinct values give distinct folders (0.2000001 and 0.2000004); long
tags are cut and end in a hash. Every folder is resolved and refused unless inside ``OUT``;
two combinations with one folder (1 and 1.0), or with the same resolved scene, in a group are
refused (-0.0 is taken as 0.0 first). Each run's resolved scene is frozen when the sweep is
planned and handed to its worker as data: an edit to the base file during the sweep changes no
run. A run is reused on a resume only when its ``summary.json`` records the same hash of the
resolved scene and of the code, and a clean finish (:func:`taichi_cage.batch.reusable`);
anything else runs again, its folder's old outputs removed first.

A group's ``chain: KEY`` (one of its varied keys) runs along that key's values in the order
listed, each run started from its predecessor's balance (``solver.initial_shape``: its
folder's ``snapshots/final.vtu``), the other varied keys held: continuation along a loading
path (increasing current speed), opt-in because the run from rest is the physical path a
result is otherwise taken on. A run of a chain waits for its predecessor; a predecessor run
again makes every later run of its chain run again (its start changed).

``OUT/results.csv`` has one row per run (group, parameters, ``status``: ``ran``, ``reused``,
``failed``, ``interrupted`` or ``not started``; converged, metrics, wall time; for transient
runs also the maxima and minima of the series in
:data:`taichi_cage.sweep_table.STATISTIC_EXTREMES` and every mooring tension; the table's
columns and cells are :mod:`taichi_cage.sweep_table`'s). It is rewritten atomically at most every
``TABLE_INTERVAL_S`` seconds while runs finish, and when the sweep ends or is stopped
(then with a row for every combination). Text cells that a spreadsheet would read as a
formula are prefixed with ``'``. With it, for runs with mooring or anchor lines,
``OUT/worst_cases.csv``: per line the run where its tension is largest
(:func:`taichi_cage.sweep_table.worst_cases`).
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
import signal
import sys
import time
from pathlib import Path

from .batch import Interrupted, Job, run_jobs, scene_inputs
from .checks.limits import check_size
from .scene import SceneError, apply_overrides, scene_from_dict
from .scene.loader import read_scene_yaml
from .scene.yaml_input import load_file
from .sweep_cases import with_damaged_cases
from .sweep_table import STATUSES, ResultsTable, row_status, yaml_value

#: group names: letters, digits, ``_ . -``, starting with a letter or digit (so never ``..``
#: or an absolute path), at most 64 characters
GROUP_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
#: what the sweep (and plot, render --grid) write beside the group folders in ``OUT``
SWEEP_FILES = ("results.csv", "worst_cases.csv", "plots", "renders")
#: ``set`` and ``vary`` keys: dotted names (list indices are digits)
KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*")
#: characters kept as they are in a run folder's tag; every other byte is ``%XX``
TAG_SAFE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._+-")
#: longer tags are cut and end in ``~`` and 16 hex digits of their SHA-256
MAX_TAG = 120
#: sweeps larger than these need ``confirm=True`` (``taichi-cage sweep --yes``)
MAX_RUNS = 1000
MAX_NODE_STEPS = 1e12
#: Scene sections that do not change the model's node count (size estimate)
_NOT_STRUCTURE = {"name", "description", "water", "current", "waves", "contact",
                  "hydrodynamics", "solver", "output"}


class SweepInterrupted(Exception):
    """The sweep was stopped by SIGINT or SIGTERM; ``results.csv`` holds every combination
    (``counts``: rows by status)."""

    def __init__(self, signum: int, counts: dict[str, int], table: Path):
        self.signum, self.counts, self.table = signum, counts, table
        name = signal.Signals(signum).name
        done = ", ".join(f"{n} {k}" for k, n in counts.items() if n)
        super().__init__(f"stopped by {name}: {done}; table written to {table}; the same "
                         "command resumes (finished runs are reused)")



def _fold_zero(v):
    """``v`` with every -0.0 as 0.0 (in lists and mappings too): the same physics, so one
    folder and one run (``[0.0, -0.0]`` is a duplicate, refused)."""
    if isinstance(v, float) and v == 0.0:
        return 0.0
    if isinstance(v, list):
        return [_fold_zero(x) for x in v]
    if isinstance(v, dict):
        return {k: _fold_zero(x) for k, x in v.items()}
    return v


def _encode(text: str) -> str:
    return "".join(c if c in TAG_SAFE else "".join(f"%{b:02X}" for b in c.encode())
                   for c in text)


def _value_text(v) -> str:
    """A value's text in a run folder name: a finite float as its shortest exact decimal
    (``repr``) without a trailing ``.0`` (so 0.2000001 and 0.2000004 differ, 0.0 is ``0`` as
    in older sweeps), anything else its YAML text (a string ``'1'`` keeps its quotes)."""
    if isinstance(v, float) and math.isfinite(v):
        text = repr(v)
        return text[:-2] if text.endswith(".0") else text
    return yaml_value(v)


def run_tag(params: dict) -> str:
    """The run folder name of one combination: ``key=value`` joined by ``,``, each value's
    exact text (:func:`_value_text`) percent-encoded (``%`` itself included); keys are the last
    part of the dotted key unless two varied keys share it. Distinct values give distinct
    tags except for numbers equal in value (1 and 1.0: the same scene, refused as a
    duplicate)."""
    if not params:
        return "run"
    last = [k.split(".")[-1] for k in params]
    names = [short if last.count(short) == 1 else key for key, short in zip(params, last,
                                                                              strict=True)]
    tag = ",".join(f"{n}={_encode(_value_text(v))}" for n, v in zip(names, params.values(),
                                                                     strict=True))
    if len(tag) > MAX_TAG:
        tag = tag[:MAX_TAG - 17] + "~" + hashlib.sha256(tag.encode()).hexdigest()[:16]
    return tag


def _check_key(path: Path, where: str, key) -> None:
    if not isinstance(key, str) or not KEY.fullmatch(key):
        raise SceneError(f"{path}: {where}: {key!r} is not a dotted key (letters, digits, _)")


def load_sweep(path: str | Path) -> tuple[Path, list[dict]]:
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: no such sweep file")
    data = load_file(path, "sweep file")  # the scene files' YAML rules and limits
    if not isinstance(data, dict) or "base" not in data or "groups" not in data:
        raise SceneError(f"{path}: a sweep needs 'base' (scene file) and 'groups' (list)")
    unknown = set(data) - {"base", "groups", "description"}
    if unknown:
        raise SceneError(f"{path}: {sorted(unknown)[0]}: unknown key (base, groups, description)")
    if not isinstance(data["base"], str):
        raise SceneError(f"{path}: base: must be the path of a scene file")
    base = (path.parent / data["base"]).resolve()
    read_scene_yaml(base)  # fails early on a missing or broken base scene
    groups = data["groups"]
    if not isinstance(groups, list) or not groups:
        raise SceneError(f"{path}: groups: must be a non-empty list")
    if all(isinstance(g, dict) and "name" in g for g in groups):  # else refused below
        groups = with_damaged_cases(path, groups, read_scene_yaml(base))
    names: dict[str, int] = {}
    for k, g in enumerate(groups):
        if not isinstance(g, dict) or "name" not in g:
            raise SceneError(f"{path}: groups.{k}: needs a 'name'")
        bad = set(g) - {"name", "set", "vary", "chain", "remove_each_line"}
        if bad:
            raise SceneError(f"{path}: groups.{k}.{sorted(bad)[0]}: unknown key (name, set, "
                             "vary, chain, remove_each_line)")
        name = g["name"]
        if not isinstance(name, str) or not GROUP_NAME.fullmatch(name):
            raise SceneError(f"{path}: groups.{k}.name: {name!r}: use letters, digits, _ . - "
                             "(starting with a letter or digit, at most 64)")
        if name in SWEEP_FILES:
            raise SceneError(f"{path}: groups.{k}.name: {name!r} is the name of the sweep's "
                             f"own {name} in --out: use another (not {', '.join(SWEEP_FILES)})")
        if name in names:
            raise SceneError(f"{path}: groups.{k}.name: {name!r} is also groups.{names[name]}")
        names[name] = k
        for part in ("set", "vary"):
            if g.get(part) is not None and not isinstance(g[part], dict):
                raise SceneError(f"{path}: groups.{k}.{part}: must be a mapping of keys")
        for key in g.get("set") or {}:
            _check_key(path, f"groups.{k}.set", key)
        for key, values in (g.get("vary") or {}).items():
            _check_key(path, f"groups.{k}.vary", key)
            if not isinstance(values, list) or not values:
                raise SceneError(f"{path}: groups.{k}.vary.{key}: must be a non-empty list")
        if "chain" in g and g["chain"] not in (g.get("vary") or {}):
            raise SceneError(f"{path}: groups.{k}.chain: {g['chain']!r} is not one of the "
                             f"group's varied keys ({', '.join(g.get('vary') or {}) or 'none'})")
    return base, groups


def count_runs(groups: list[dict]) -> int:
    return sum(math.prod(len(v) for v in (g.get("vary") or {}).values()) for g in groups)


def _inside(root: Path, path: Path) -> bool:
    return path != root and path.is_relative_to(root)


def _steps(scene) -> int:
    from .checks.limits import estimated_steps

    return math.ceil(estimated_steps(scene))


def _sweep_overrides(sweep_path: Path, groups: list[dict], overrides) -> list[str]:
    """The ``dotted.key=value`` overrides given for every run of the sweep (``--set``),
    checked: a key the sweep itself sets or varies is refused (which one should win would be
    a guess)."""
    items = [str(o) for o in overrides or ()]
    for item in items:
        key = item.split("=", 1)[0].strip()
        if "=" not in item or not KEY.fullmatch(key):
            raise SceneError(f"--set {item!r}: expected dotted.key=value")
        for gi, g in enumerate(groups):
            for part in ("set", "vary"):
                if key in (g.get(part) or {}):
                    raise SceneError(f"--set {key}: {sweep_path}: groups.{gi}.{part} "
                                     f"({g['name']}) also gives it: remove one")
    return items


def _chains(sweep_path: Path, groups: list[dict], chain: str | None) -> list[str | None]:
    """Each group's chained key: its own ``chain``, else ``chain`` (``--chain``) where the
    group varies it; a ``--chain`` no group varies, or one against a group's own, is refused."""
    if chain is not None and not any(chain in (g.get("vary") or {}) for g in groups):
        raise SceneError(f"--chain {chain}: no group of {sweep_path} varies it")
    out = []
    for gi, g in enumerate(groups):
        own = g.get("chain")
        if own is not None and chain is not None and own != chain:
            raise SceneError(f"--chain {chain}: {sweep_path}: groups.{gi}.chain ({g['name']}) "
                             f"chains {own}: remove one")
        out.append(own or (chain if chain in (g.get("vary") or {}) else None))
    return out


def _plan(sweep_path: str | Path, out_dir: str | Path, confirm: bool = False,
          quiet: bool = True, overrides=(),
          chain: str | None = None) -> tuple[list[Job], list[tuple[str, int]], dict]:
    """Jobs of the sweep, every combination checked; also (structure key, steps) per job and
    one scene per structure key (for :func:`size_estimate`). ``overrides`` (``--set``) apply
    to every run, before the group's own."""
    sweep_path = Path(sweep_path)
    base, groups = load_sweep(sweep_path)
    everywhere = _sweep_overrides(sweep_path, groups, overrides)
    chains = _chains(sweep_path, groups, chain)
    n = count_runs(groups)
    if n > MAX_RUNS and not confirm:
        sizes = "; ".join(f"{g['name']}: " + " x ".join(str(len(v)) for v in
                                                        (g.get("vary") or {}).values())
                          for g in groups)
        raise SceneError(f"{sweep_path}: {n} runs ({sizes}), more than {MAX_RUNS}: pass --yes "
                         "(confirm=True) to run them")
    if not quiet and n > 100:
        print(f"checking {n} combinations ...", file=sys.stderr, flush=True)
    data = read_scene_yaml(base)
    root = Path(out_dir).resolve()
    jobs: list[Job] = []
    work: list[tuple[str, int]] = []
    structures: dict = {}
    folders: dict[Path, str] = {}
    for gi, g in enumerate(groups):
        scenes_seen: dict[str, str] = {}
        fixed = everywhere + [f"{k}={yaml_value(_fold_zero(v))}"
                              for k, v in (g.get("set") or {}).items()]
        vary = {k: _fold_zero(v) for k, v in (g.get("vary") or {}).items()}
        chain = chains[gi]
        # the chained key varies slowest-last: a chain's runs follow one another in its order
        keys = [k for k in vary if k != chain] + ([chain] if chain else [])
        group_dir = (root / g["name"]).resolve()
        if not _inside(root, group_dir):
            raise SceneError(f"{sweep_path}: groups.{gi}.name: {g['name']!r}: its folder "
                             f"{group_dir} is not inside {root}")
        for n, combo in enumerate(itertools.product(*(vary[k] for k in keys))):
            params = dict(zip(keys, combo, strict=True))
            params = {k: params[k] for k in vary}  # the sweep file's order, for tags and rows
            after = len(jobs) - 1 if chain and n % len(vary[chain]) else None
            where = f"groups.{gi} ({g['name']})" + (
                " " + ", ".join(f"{k}={yaml_value(v)}" for k, v in params.items())
                if params else "")
            folder = (group_dir / run_tag(params)).resolve()
            if not _inside(group_dir, folder):
                raise SceneError(f"{sweep_path}: {where}: its folder {folder} is not inside "
                                 f"{group_dir}")
            if folder in folders:
                raise SceneError(f"{sweep_path}: {where}: same run folder as {folders[folder]} "
                                 f"({folder.relative_to(root)}): remove the duplicate")
            folders[folder] = where
            overrides = (fixed + [f"{k}={yaml_value(v)}" for k, v in params.items()]
                         + ["output.render=false"])
            if after is not None:
                overrides.append(f"solver.initial_shape={jobs[after].out_dir}")
            try:
                scene = scene_from_dict(apply_overrides(data, overrides), source=str(base))
                check_size(scene, str(base))  # before size_estimate builds it
            except SceneError as exc:
                raise SceneError(f"{sweep_path}: {where}: {exc}") from None
            inputs = scene_inputs(scene, overrides)
            if inputs["scene_sha256"] in scenes_seen:
                raise SceneError(f"{sweep_path}: {where}: the same scene as "
                                 f"{scenes_seen[inputs['scene_sha256']]}: remove the duplicate")
            scenes_seen[inputs["scene_sha256"]] = where
            key = scene.model_dump_json(exclude=_NOT_STRUCTURE)
            if key not in structures and len(structures) < _MAX_BUILDS:
                structures[key] = scene
            work.append((key, _steps(scene)))
            # frozen here: the run computes from this scene, whatever becomes of the file
            jobs.append(Job(str(base), str(folder), overrides, {"group": g["name"], **params},
                            inputs, scene.model_dump_json(), out_root=str(root), after=after))
            if after is not None:
                jobs[after].feeds_next = True
    return jobs, work, structures


def expand(sweep_path: str | Path, out_dir: str | Path, confirm: bool = False,
           overrides=(), chain: str | None = None) -> list[Job]:
    """Every run of the sweep, checked (see the module notes); raises :class:`SceneError`
    with one line naming the group, the combination and the key."""
    return _plan(sweep_path, out_dir, confirm, overrides=overrides, chain=chain)[0]


#: at most this many distinct models are built for the size estimate (the rest are counted
#: with the largest node count seen)
_MAX_BUILDS = 50


def size_estimate(work: list[tuple[str, int]], structures: dict) -> dict:
    from .builders import build_structure

    nodes: dict[str, int] = {}
    for key, scene in list(structures.items())[:_MAX_BUILDS]:
        nodes[key] = build_structure(scene).n_nodes
    biggest = max(nodes.values())
    per_run = [(nodes.get(key, biggest), steps) for key, steps in work]
    return {"runs": len(work), "nodes_min": min(n for n, _ in per_run),
            "nodes_max": max(n for n, _ in per_run), "steps_max": max(s for _, s in per_run),
            "node_steps": float(sum(n * s for n, s in per_run))}


def describe_size(size: dict) -> str:
    nodes = (f"{size['nodes_max']}" if size["nodes_min"] == size["nodes_max"]
             else f"{size['nodes_min']}-{size['nodes_max']}")
    return (f"{size['runs']} runs x {nodes} nodes x at most {size['steps_max']} steps: at most "
            f"{size['node_steps']:.2g} node-steps")



def _duration(seconds: float) -> str:
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def label_text(label: dict) -> str:
    """A run's group and values as the run folder names them: ``egg_net speed_m_s=0.2,
    sinker_weight_N=0`` (no Python reprs)."""
    params = {k: v for k, v in label.items() if k != "group"}
    tag = ", ".join(f"{k}={_value_text(v)}" for k, v in params.items())
    return f"{label.get('group', '')} {tag}".strip()


def progress_line(done: int, total: int, label: dict, state: str, elapsed_s: float,
                  ran: int) -> str:
    """One progress line: bar, count, percentage, the run and its state, elapsed time and
    the estimated time left (from the runs that ran; reused runs take no time)."""
    bar = "#" * int(30 * done / total)
    left = total - done
    if left == 0:
        eta = "done"
    elif ran:
        eta = f"about {_duration(elapsed_s / ran * left)} left"
    else:
        eta = "time left not known yet"
    return (f"[{bar:<30}] {done:>3}/{total} {100 * done / total:3.0f}% {label_text(label)}: "
            f"{state} ({_duration(elapsed_s)} elapsed, {eta})")


def run_sweep(sweep_path: str | Path, out_dir: str | Path, workers: int | None = None,
              quiet: bool = False, backend: str = "pool", keep: str = "snapshots",
              confirm: bool = False, max_retries: int = 2, overrides=(),
              chain: str | None = None, **ray_options) -> list[dict]:
    """Run a sweep on the local process pool (``backend="pool"``) or on Ray (``"ray"``,
    ``ray_options`` for :func:`taichi_cage.cluster.run_jobs_ray`: address, task_cpus,
    task_gpus). Both give the same table. ``overrides`` (``dotted.key=value``, the CLI's
    ``--set``) apply to every run; ``chain`` (``--chain``) chains every group varying it.
    The sweep is checked whole first (raises :class:`SceneError`); on SIGINT/SIGTERM the
    running runs are stopped, the table written with every combination, and
    :class:`SweepInterrupted` raised."""
    if backend not in ("pool", "ray"):
        raise ValueError(f"unknown backend {backend!r} (pool or ray)")
    out = Path(out_dir)
    jobs, work, structures = _plan(sweep_path, out, confirm, quiet, overrides, chain)
    size = size_estimate(work, structures)
    if not quiet:
        print(f"sweep: {describe_size(size)}", file=sys.stderr, flush=True)
    if size["node_steps"] > MAX_NODE_STEPS and not confirm:
        raise SceneError(f"{sweep_path}: {describe_size(size)}, more than "
                         f"{MAX_NODE_STEPS:.0e}: pass --yes (confirm=True) to run it")
    table = ResultsTable(out / "results.csv", jobs)
    index = {id(j): k for k, j in enumerate(jobs)}
    t0 = time.perf_counter()
    done = [0, 0]  # finished, of which ran (not reused)

    def on_result(job: Job, summary: dict, skipped: bool) -> None:
        table.add(index[id(job)], summary)
        done[0] += 1
        done[1] += not skipped
        if not quiet:
            state = row_status(summary)
            if state == "ran" and not (summary.get("converged") or summary.get("completed")):
                state = "NOT converged" if "converged" in summary else "NOT completed"
            if summary.get("error") and not skipped:
                state += f" {summary['error']}"
            print(progress_line(done[0], len(jobs), job.label, state,
                                time.perf_counter() - t0, done[1]),
                  file=sys.stderr, flush=True)

    try:
        if backend == "ray":
            from .cluster import run_jobs_ray

            run_jobs_ray(jobs, workers=workers, keep=keep, on_result=on_result,
                         max_retries=max_retries, **ray_options)
        else:
            run_jobs(jobs, workers, on_result, keep=keep, max_retries=max_retries)
    except Interrupted as exc:
        for k, summary in exc.results.items():
            table.summaries.setdefault(k, summary)
        rows = table.write(every_job=True)
        counts = {st: sum(r["status"] == st for r in rows) for st in STATUSES}
        raise SweepInterrupted(exc.signum, counts, table.path) from None
    except BaseException:
        table.write(every_job=True)  # what finished stays in the table
        raise
    return table.write(every_job=True)
