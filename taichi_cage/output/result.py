"""The result of a run, one type for the Python interface, the command line and a sweep's
workers: what :func:`taichi_cage.run.simulate` returns and :func:`taichi_cage.solve` hands
on (``taichi_cage.Result``)."""

from __future__ import annotations

from collections.abc import MutableMapping
from pathlib import Path

import numpy as np

from .files import writes_below
from .run_files import write_csv, write_json, write_state


def _read_rows(path: Path) -> list[dict]:
    """``timeseries.csv`` as the rows a run kept (numbers as floats, empty cells left out)."""
    import csv

    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return [{k: _number(v) for k, v in row.items() if v not in ("", None)}
                for row in csv.DictReader(f)]


def _number(text: str):
    try:
        return float(text)
    except ValueError:
        return text


class Result(MutableMapping):
    """A solved scene. ``summary`` is what ``summary.json`` holds, and the result reads and
    sets its keys as a dict's (``result["volume_ratio"]``); ``positions`` (n × 3, m) and
    ``velocities`` (m/s) the final state of every node; ``tensions`` every spring's axial
    force (N, tension positive); ``rows`` the time series (as ``timeseries.csv`` has them);
    ``model`` the built structure (node sets: ``model.node_sets``, springs:
    ``model.springs``); ``scene`` the scene; ``failure`` None, or why the run stopped (then
    the state is the last one reached); ``interrupted`` whether Ctrl-C or a stop ended it."""

    def __init__(self, scene, model, summary: dict, rows: list[dict], positions, velocities,
                 tensions, failure: str | None = None, interrupted: bool = False):
        self.scene, self.model, self.summary, self.rows = scene, model, summary, rows
        self.positions, self.velocities, self.tensions = positions, velocities, tensions
        self.failure, self.interrupted = failure, interrupted

    def __getitem__(self, key):
        return self.summary[key]

    def __setitem__(self, key, value) -> None:
        self.summary[key] = value

    def __delitem__(self, key) -> None:
        del self.summary[key]

    def __iter__(self):
        return iter(self.summary)

    def __len__(self) -> int:
        return len(self.summary)

    def __repr__(self) -> str:
        state = "converged" if self.summary.get("converged") or self.summary.get(
            "completed") else "not converged"
        v = self.summary.get("volume_ratio")
        vol = f", volume ratio {v:.4f}" if v is not None else ""
        name = self.scene.name if self.scene is not None else self.summary.get("scene")
        return f"<Result {name!r}: {state}{vol}, {len(self.positions)} nodes>"

    @property
    def ok(self) -> bool:
        """A steady run converged, a transient reached ``t_end_s``; neither diverged."""
        s = self.summary
        return bool(s.get("converged", s.get("completed"))) and not s.get("diverged")

    @property
    def volume_ratio(self):
        return self.summary.get("volume_ratio")

    @property
    def drag_N(self) -> np.ndarray:
        return np.asarray(self.summary["drag_N"], float)

    @property
    def max_tension_N(self) -> float:
        return float(self.summary["max_tension_N"])

    @property
    def columns(self) -> dict:
        """The run's flat scalar columns, as one row of a sweep's ``results.csv``: every
        number of the summary's top level plus :func:`result_columns`."""
        out = {k: v for k, v in self.summary.items()
               if isinstance(v, (int, float, bool)) and v is not None}
        drag = self.summary.get("drag_N")
        if drag:
            out.update(drag_x_N=drag[0], drag_y_N=drag[1], drag_z_N=drag[2])
        out.update(result_columns(self.summary))
        return out

    @property
    def series_names(self) -> list[str]:
        names: dict = {}
        for r in self.rows:
            names.update(dict.fromkeys(r))
        return list(names)

    def series(self, name: str) -> np.ndarray:
        """One time-series column as a numpy array (a steady run's rows are its iterations:
        ``iteration``; a transient's ``time_s``); NaN where a row lacks it."""
        if name not in self.series_names:
            raise KeyError(f"{name!r}: not a time-series column (have: "
                           f"{', '.join(self.series_names)})")
        return np.array([float(r.get(name, np.nan)) for r in self.rows])

    @property
    def timeseries(self) -> dict:
        """Every time-series column as a numpy array."""
        return {k: self.series(k) for k in self.series_names}

    def node_positions(self, node_set: str) -> np.ndarray:
        """Final positions of a named node set (``model.node_sets``, e.g.
        ``bottom_net.centre``, ``lower_rim.all``)."""
        if self.model is None:
            raise KeyError(f"{node_set!r}: a result loaded from its folder has no model "
                           "(run the scene to get node sets)")
        sets = self.model.node_sets
        if node_set not in sets:
            raise KeyError(f"{node_set!r}: not a node set (have: {', '.join(sorted(sets))})")
        return self.positions[sets[node_set]]

    @writes_below(lambda a: a["out_dir"])
    def write(self, out_dir: str | Path, initial: bool = True) -> Path:
        """The run's files in ``out_dir``, as ``taichi-cage run`` writes them (renders and
        plots then work on it): ``summary.json``, ``timeseries.csv`` and the final
        (``last_good`` after a failure) and, with ``initial``, the initial snapshots."""
        out = Path(out_dir)
        model = self.model
        if initial:
            write_state(model, model.position_m, out / "snapshots" / "initial.vtu", 0.0)
        write_csv(out / "timeseries.csv", self.rows)
        write_state(model, self.positions,
                    out / "snapshots" / ("last_good.vtu" if self.failure else "final.vtu"),
                    self.summary["sim_time_s"], self.velocities, self.tensions)
        from .snapshots import write_series  # meshio: only when files are written

        write_series(out)  # the snapshots as one ParaView series
        write_json(out / "summary.json", self.summary)
        return out

    @classmethod
    def load(cls, run_dir: str | Path) -> Result:
        """A finished run read back from its folder: the summary, the time series, and the
        final (or last good) state's positions, velocities and spring tensions from its
        snapshot. It has no ``scene`` or ``model`` (the folder holds neither): node sets
        need the run itself. Raises :class:`~taichi_cage.output.run_folder.RunFileError`."""
        from .run_folder import RunFileError, read_summary
        from .snapshots import read_snapshot

        run = Path(run_dir)
        summary = read_summary(run)
        rows = _read_rows(run / "timeseries.csv")
        final = run / "snapshots" / "final.vtu"
        failed = not final.is_file()
        path = run / "snapshots" / "last_good.vtu" if failed else final
        if not path.is_file():
            raise RunFileError(f"{run}: no snapshots/final.vtu (or last_good.vtu) to load")
        snap = read_snapshot(path)
        return cls(None, None, summary, rows, snap.points, snap.point_data.get("velocity_m_s"),
                   snap.spring_data.get("tension_N"),
                   summary.get("message") if failed else None,
                   bool(summary.get("interrupted")))

    def table(self):
        """The time series as a pandas DataFrame (pandas is not a dependency: without it, a
        one-line ImportError; ``timeseries`` gives the same columns as numpy arrays)."""
        try:
            import pandas
        except ImportError:
            raise ImportError("Result.table needs pandas (pip install pandas); "
                              "Result.timeseries has the same columns as numpy arrays") from None
        return pandas.DataFrame(self.rows)

    save = write  # the name the Python interface documents


def result_columns(summary) -> dict:
    """Flat columns of a run for a results table (steady and transient alike): whether it
    converged (steady) or completed (transient), every line's final fairlead and anchor
    tension, its largest tension, utilisation and safety factor, and the number of
    warnings."""
    out: dict = {}
    for key in ("converged", "completed"):
        if key in summary:
            out[key] = summary[key]
    lines = (summary.get("moorings") or {}).get("lines") or {}
    strength = (summary.get("moorings") or {}).get("strength") or {}
    for name, entry in lines.items():
        for end in ("fairlead", "anchor"):
            if f"{end}_tension_N" in entry:
                out[f"{end}_tension_{name}_N"] = entry[f"{end}_tension_N"]
    for name, st in strength.items():
        out[f"max_tension_{name}_N"] = st["max_tension_N"]
        if st.get("utilisation") is not None:
            out[f"utilisation_{name}"] = st["utilisation"]
            out[f"safety_factor_{name}"] = st.get("safety_factor")
    used = [st["utilisation"] for st in strength.values() if st.get("utilisation") is not None]
    if used:
        out["max_utilisation"] = max(used)
    removed = (summary.get("moorings") or {}).get("removed_lines")
    if removed:  # a damaged case
        out["removed_lines"] = ",".join(removed)
    out["warnings"] = len(summary.get("warnings", []))
    return out


def line_names(columns) -> list[str]:
    """The lines of a table's ``max_tension_<line>_N`` columns (:func:`result_columns`: each
    line's and bridle leg's largest tension, the one its utilisation is of)."""
    head, tail = "max_tension_", "_N"
    return [k[len(head):-len(tail)] for k in columns
            if k.startswith(head) and k.endswith(tail) and len(k) > len(head + tail)]
