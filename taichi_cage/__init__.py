"""taichi_cage: mass-spring simulation of aquaculture fish cages in currents and waves.

The Python interface (the command line uses the same functions)::

    import taichi_cage as tc

    scene = tc.load("scenes/tuna_cage.yaml", {"current.speed_m_s": 0.3})
    scene = tc.with_values(scene, {"cage.meshes_around": 24})   # the same dotted keys as --set
    result = tc.solve(scene)                                      # nothing is written
    result.volume_ratio, result["drag_N"], result.series("max_tension_N")
    result.save("runs/first")                                     # the files of taichi-cage run

Nothing here imports Taichi until a scene is solved.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__", "load", "with_values", "default_scene", "solve", "Result",
           "SceneError", "RunFailed"]


def __getattr__(name):  # SceneError, RunFailed without importing the package's parts early
    if name == "SceneError":
        from .scene import SceneError

        return SceneError
    if name == "RunFailed":
        from .run import RunFailed

        return RunFailed
    raise AttributeError(f"module 'taichi_cage' has no attribute {name!r}")


def _pairs(values) -> list[tuple[str, object]]:
    """``{"dotted.key": value}`` or ``["dotted.key=value", ...]`` (values as YAML text, as
    ``--set`` takes them) as (key, Python value) pairs."""
    from .scene.loader import SceneError, parse_value

    if values is None:
        return []
    if isinstance(values, dict):
        return [(str(k), v) for k, v in values.items()]
    out = []
    for item in values:
        if not isinstance(item, str) or "=" not in item:
            raise SceneError(f"{item!r}: expected 'dotted.key=value'")
        key, text = item.split("=", 1)
        out.append((key, parse_value(text, key)))
    return out


def _apply(data: dict, values) -> dict:
    import copy

    from .scene.loader import assign
    from .scene.run_schema import retarget_solver

    data = copy.deepcopy(data)
    before = copy.deepcopy(data.get("solver"))
    given = set()
    for key, value in _pairs(values):
        assign(data, key, copy.deepcopy(value))
        given.add(key.strip())
    retarget_solver(before, data, given)  # a new solver.kind: the scene's other keys left out
    return data


def load(path=None, values=None):
    """The scene of the YAML file ``path`` (None: the default scene, 002's 25 m cage) with
    ``values`` applied: ``{"current.speed_m_s": 0.3}`` or ``["current.speed_m_s=0.3"]``, the
    dotted keys of ``--set``. Validated as ``taichi-cage validate`` does: a bad key or value
    raises :class:`SceneError` naming it."""
    from .scene.loader import read_scene_yaml, scene_from_dict

    if path is None:
        return scene_from_dict(_apply({}, values), source="scene")
    data = read_scene_yaml(path)
    return scene_from_dict(_apply(data, values), source=str(path))


def default_scene():
    """The scene every key left out gives (002's 25 m tuna cage, no current)."""
    return load(None)


def with_values(scene, values):
    """A copy of ``scene`` with ``values`` (dotted keys, as :func:`load`) applied and the whole
    scene validated again; ``scene`` itself is left as it was."""
    from .scene.loader import scene_from_dict

    return scene_from_dict(_apply(scene.model_dump(mode="json"), values),
                           source=scene.name)


class Result:
    """A solved scene. ``summary`` is what ``summary.json`` holds (``result["volume_ratio"]``
    reads it); ``positions`` (n × 3, m) and ``velocities`` the final state of every node;
    ``tensions`` every spring's axial force (N); ``rows`` the time series; ``model`` the built
    structure (node sets: ``model.node_sets``, springs: ``model.springs``)."""

    def __init__(self, outcome):
        self._o = outcome
        self.scene = outcome.scene
        self.model = outcome.model
        self.summary = outcome.summary
        self.rows = outcome.rows
        self.positions = outcome.positions
        self.velocities = outcome.velocities
        self.tensions = outcome.tensions

    def __getitem__(self, key):
        return self.summary[key]

    def get(self, key, default=None):
        return self.summary.get(key, default)

    def __repr__(self) -> str:
        state = "converged" if self.summary.get("converged") or self.summary.get(
            "completed") else "not converged"
        v = self.summary.get("volume_ratio")
        vol = f", volume ratio {v:.4f}" if v is not None else ""
        return f"<Result {self.scene.name!r}: {state}{vol}, {self.model.n_nodes} nodes>"

    @property
    def ok(self) -> bool:
        """A steady run converged, a transient reached ``t_end_s``; neither diverged."""
        s = self.summary
        return bool(s.get("converged", s.get("completed"))) and not s.get("diverged")

    @property
    def volume_ratio(self):
        return self.summary.get("volume_ratio")

    @property
    def drag_N(self):
        import numpy as np

        return np.asarray(self.summary["drag_N"], float)

    @property
    def max_tension_N(self) -> float:
        return float(self.summary["max_tension_N"])

    @property
    def columns(self) -> dict:
        """The run's flat scalar columns, as one row of a sweep's ``results.csv``: every
        number of the summary's top level plus :func:`taichi_cage.run.result_columns`."""
        from .run import result_columns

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

    def series(self, name: str):
        """One time-series column as a numpy array (a steady run's rows are its iterations:
        ``iteration``; a transient's ``time_s``); NaN where a row lacks it."""
        import numpy as np

        if name not in self.series_names:
            raise KeyError(f"{name!r}: not a time-series column (have: "
                           f"{', '.join(self.series_names)})")
        return np.array([float(r.get(name, np.nan)) for r in self.rows])

    @property
    def timeseries(self) -> dict:
        """Every time-series column as a numpy array."""
        return {k: self.series(k) for k in self.series_names}

    def node_positions(self, node_set: str):
        """Final positions of a named node set (``model.node_sets``, e.g.
        ``bottom_net.centre``, ``lower_rim.all``)."""
        sets = self.model.node_sets
        if node_set not in sets:
            raise KeyError(f"{node_set!r}: not a node set (have: {', '.join(sorted(sets))})")
        return self.positions[sets[node_set]]

    def save(self, out_dir):
        """Write ``summary.json``, ``timeseries.csv`` and the initial and final snapshots
        into ``out_dir`` (as ``taichi-cage run`` does; renders and plots then work on it)."""
        return self._o.write(out_dir)


def solve(scene, out=None, *, quiet: bool = True, threads: int | None = None,
          arch: str = "cpu") -> Result:
    """Solve ``scene`` (a :class:`~taichi_cage.scene.Scene`, or the path of a YAML file) with
    the solver its ``solver.kind`` names, and return a :class:`Result`. Nothing is written
    unless ``out`` names a folder (then the files of ``taichi-cage run``, intermediate
    snapshots included). A run that diverges raises :class:`RunFailed` (its state is in the
    exception's ``result``); ``quiet=False`` prints the progress lines."""
    from .run import RunFailed, simulate

    if not hasattr(scene, "model_dump"):
        scene = load(scene)
    outcome = simulate(scene, out, quiet=quiet, arch=arch, threads=threads)
    result = Result(outcome)
    if outcome.failure:
        exc = RunFailed(outcome.failure)
        exc.result = result
        raise exc
    return result
