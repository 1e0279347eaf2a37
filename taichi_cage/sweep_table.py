"""The results table of a sweep: ``OUT/results.csv``, one row per run.

Columns: the group and the varied parameters, ``status`` (:data:`STATUSES`), the summary's
:data:`METRICS`, the result columns of
:func:`taichi_cage.output.result.result_columns`, for transient
runs the extremes of :func:`statistic_columns`, and ``volume_ratio_loss_pp`` where the sweep
has a cage-only group. Cells are written by :func:`csv_cell` (floats to 8 significant
digits; text a spreadsheet would read as a formula prefixed with ``'``), the file atomically
(:func:`write_results`), and while runs finish at most every :data:`TABLE_INTERVAL_S`
seconds (:class:`ResultsTable`). Beside it, for a sweep whose runs have mooring or anchor
lines, ``OUT/worst_cases.csv``: per line the run where its tension is largest
(:func:`worst_cases`).
"""

from __future__ import annotations

import csv
import io
import math
import time
from pathlib import Path

from .batch import Job, finished_cleanly
from .output.files import write_text
from .output.result import line_names, result_columns
from .scene.yaml_input import dump_flow

#: seconds between rewrites of results.csv while runs finish
TABLE_INTERVAL_S = 10.0
#: the table of each line's worst run, beside results.csv
WORST_CASES = "worst_cases.csv"
#: two runs whose tensions of a line differ by less than this fraction of the larger are a tie
#: (the steady solve stops at a residual of ``solver.residual_rtol`` = 1e-6 of each node's
#: load by default: tensions are not known closer), won by the first in the table's order
TIE_RTOL = 1e-6


#: summary keys copied into results.csv (when present)
METRICS = [
    "converged", "completed", "steps", "wall_time_s", "volume_initial_m3", "volume_m3",
    "volume_ratio", "drag_x_N", "max_tension_N", "egg_net_bottom_depth_upstream_m",
    "egg_net_bottom_depth_downstream_m", "contacts", "max_penetration_m",
    "contact_thickness_m", "bottom_centre_depth_m", "collar_freeboard_min_m", "error",
]
STATUSES = ("ran", "reused", "failed", "interrupted", "not started")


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
        # a value that did not exist is null in summary.json (strict JSON): not a maximum
        peaks = [v["max"] for k, v in stats.items() if k.startswith(f"{end}_tension_")
                 and isinstance(v, dict) and isinstance(v.get("max"), (int, float))]
        if peaks:
            out[f"max_{end}_tension_N"] = max(peaks)
    for key, v in stats.items():
        if key.startswith(TENSION_PREFIXES) and isinstance(v, dict):
            out[f"max_{key}"] = v["max"]
    return out


def yaml_value(v) -> str:
    """A value as YAML's flow text (the sweep's ``--set`` overrides and non-float cells), read
    back as the same value by the scene reader."""
    return dump_flow(v)


def row_status(summary: dict | None) -> str:
    if summary is None or summary.get("cancelled"):
        return "not started"
    if summary.get("reused"):
        return "reused"
    if summary.get("interrupted"):
        return "interrupted"
    return "ran" if finished_cleanly(summary) else "failed"


def results_rows(jobs: list[Job], summaries: dict[int, dict],
                 every_job: bool = False) -> list[dict]:
    """One row per finished job (``every_job``: per job, ``status`` "not started" where none
    finished)."""
    param_keys: list[str] = []
    for j in jobs:
        for k in j.label:
            if k not in param_keys:
                param_keys.append(k)
    rows = []
    for k, job in enumerate(jobs):
        if k not in summaries and not every_job:
            continue
        s = summaries.get(k)
        row = {p: job.label.get(p, "") for p in param_keys}
        row["status"] = row_status(s)
        s = s or {}
        row["scene"] = s.get("scene", "")
        for m in METRICS:
            if m == "drag_x_N":
                row[m] = (s.get("drag_N") or [math.nan])[0] if s else ""
            else:
                row[m] = s.get(m, "")
        row.update(result_columns(s) if s else {})
        row.update(statistic_columns(s))
        rows.append(row)
    _add_volume_differences(rows)
    # rows of steady and transient runs (or of different moorings) have different statistic
    # columns: every row gets all of them, in first-seen order, empty where a run has none
    keys: list[str] = []
    seen: set[str] = set()
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                keys.append(k)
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


#: first characters that make a spreadsheet read a text cell as a formula
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n")


def csv_cell(v, digits: int = 8) -> str:
    """A value as a CSV cell: floats to ``digits`` significant digits; text that a spreadsheet
    would take for a formula (starting with ``= + - @``, a tab or a line break) prefixed with
    ``'``; numbers are left as they are."""
    if isinstance(v, bool) or v is None:
        return "" if v is None else str(v)
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    if isinstance(v, int):
        return str(v)
    text = v if isinstance(v, str) else yaml_value(v)
    if text.startswith(_FORMULA_START):
        try:
            float(text)
        except ValueError:
            return "'" + text
    return text


def write_results(path: Path, rows: list[dict]) -> None:
    """``rows`` as CSV (:func:`csv_cell`), written atomically."""
    buf = io.StringIO()
    if rows:
        w = csv.writer(buf, lineterminator="\r\n")
        keys = list(rows[0])
        w.writerow([csv_cell(k) for k in keys])
        for r in rows:
            w.writerow([csv_cell(r.get(k, "")) for k in keys])
    write_text(path, buf.getvalue())


def _finished(row: dict) -> bool:
    """A run that ran (or was reused) and converged (steady) or completed (transient)."""
    return row.get("status") in ("ran", "reused") and (
        row.get("converged") is True or row.get("completed") is True)


def worst_cases(rows: list[dict], runs: list[str] | None = None) -> list[dict]:
    """Per line (:func:`line_names`), the row of ``rows`` (:func:`results_rows`) where its
    largest tension ``max_tension_<line>_N`` is largest, over the runs that converged or
    completed (failed, interrupted, not converged and not started runs are left out): the
    line, that tension, its utilisation (where the line has an MBL), the run's group and
    varied values (the columns before ``status``), its folder (``runs``, one per row) and
    ``tied_with``: the folders (else the row numbers) of the other runs within
    :data:`TIE_RTOL` of it. A tie goes to the first run in the table's order."""
    if not rows:
        return []
    keys = list(rows[0])
    params = keys[:keys.index("status")] if "status" in keys else []
    where = runs if runs is not None else [f"row {k + 1}" for k in range(len(rows))]
    out = []
    for line in line_names(keys):
        col = f"max_tension_{line}_N"
        found = [(k, float(r[col])) for k, r in enumerate(rows) if _finished(r)
                 and isinstance(r.get(col), int | float) and math.isfinite(r[col])]
        if not found:
            continue
        top = max(t for _, t in found)
        tied = [k for k, t in found if t >= top - TIE_RTOL * abs(top)]
        k = tied[0]
        row = rows[k]
        entry = {"line": line, "max_tension_N": row[col],
                 "utilisation": row.get(f"utilisation_{line}", "")}
        entry.update({p: row[p] for p in params})
        if runs is not None:
            entry["run"] = runs[k]
        entry["tied_with"] = " ".join(where[j] for j in tied[1:])
        out.append(entry)
    return out


def worst_case_line(rows: list[dict], table: Path) -> str | None:
    """One line on the sweep's largest line tension (the first line of the largest where
    several tie), its run and where the per-line table is; None without lines."""
    worst = worst_cases(rows)
    if not worst:
        return None
    top = max(worst, key=lambda w: w["max_tension_N"])
    keys = list(rows[0])
    values = ", ".join(f"{p}={csv_cell(top[p])}" for p in keys[:keys.index("status")]
                       if p != "group")
    group = f"group {top['group']}" if top.get("group") not in (None, "") else ""
    where = "; ".join(t for t in (group, values) if t)
    return (f"largest line tension {top['max_tension_N'] / 1e3:.4g} kN: line {top['line']}"
            f"{f' ({where})' if where else ''}; worst case per line -> {table}")


class ResultsTable:
    """``results.csv`` of a running sweep: rewritten (atomically) when a result comes in and
    :data:`TABLE_INTERVAL_S` passed since the last write, and by :meth:`write` at the end."""

    def __init__(self, path: Path, jobs: list[Job], interval_s: float = TABLE_INTERVAL_S):
        self.path, self.jobs, self.interval_s = path, jobs, interval_s
        self.summaries: dict[int, dict] = {}
        self.last = -math.inf
        self.writes = 0

    def add(self, k: int, summary: dict) -> None:
        self.summaries[k] = summary
        if time.monotonic() - self.last >= self.interval_s:
            self.write()

    def write(self, every_job: bool = False) -> list[dict]:
        """``results.csv`` and, with lines, ``worst_cases.csv`` (:func:`worst_cases`)."""
        rows = results_rows(self.jobs, self.summaries, every_job)
        write_results(self.path, rows)
        jobs = [j for k, j in enumerate(self.jobs) if every_job or k in self.summaries]
        worst = worst_cases(rows, [_folder(j) for j in jobs])
        if worst:
            write_results(self.path.with_name(WORST_CASES), worst)
        self.last = time.monotonic()
        self.writes += 1
        return rows


def _folder(job: Job) -> str:
    """The job's run folder relative to the sweep's ``OUT`` (``<group>/<tag>``)."""
    out, root = Path(job.out_dir), Path(job.out_root) if job.out_root else None
    return out.relative_to(root).as_posix() if root and out.is_relative_to(root) else str(out)
