"""Load a scene YAML, apply ``--set dotted.key=value`` overrides, validate strictly.

All failures raise :class:`SceneError` with one line naming the YAML key and what is allowed,
before anything is built or compiled.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from .schema import Scene


class SceneError(ValueError):
    """Bad scene input; ``str(err)`` is a one-line message naming the key."""


def _describe(err: dict) -> str:
    loc = ".".join(str(p) for p in err["loc"]) or "<scene>"
    msg = err["msg"]
    ctx = err.get("ctx") or {}
    if err["type"] == "extra_forbidden":
        return f"{loc}: unknown key (check the spelling; see the scene reference in README.md)"
    if "input" in err and err["type"] not in ("missing",):
        got = err["input"]
        if isinstance(got, (dict, list)):
            got = type(got).__name__
        msg = f"{msg} (got {got!r})"
    if ctx.get("error"):
        msg = str(ctx["error"]) + (f" (got {err.get('input')!r})" if "input" in err else "")
    return f"{loc}: {msg}"


def scene_from_dict(data: Any, source: str = "scene") -> Scene:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SceneError(f"{source}: the top level must be a mapping of keys, not "
                         f"{type(data).__name__}")
    try:
        scene = Scene.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        more = len(exc.errors()) - 1
        tail = f" (+{more} more error{'s' if more > 1 else ''})" if more else ""
        raise SceneError(f"{source}: {_describe(first)}{tail}") from None
    problem = _cross_check(scene)
    if problem:
        raise SceneError(f"{source}: {problem}")
    return scene


def _cross_check(scene: Scene) -> str | None:
    """Rules that join several keys (one line, naming the keys), or None."""
    return _collar_check(scene) or _wave_check(scene)


def _collar_check(scene: Scene) -> str | None:
    rim = scene.cage.upper_rim
    if not rim.free:
        return None
    if not rim.tubes:
        return "cage.upper_rim.tubes: a free collar (cage.upper_rim.free) needs at least one tube"
    circles = sorted(t.circle_diameter_m for t in rim.tubes)
    for a, b in zip(circles[:-1], circles[1:], strict=True):
        if b - a < 1e-3:
            return (f"cage.upper_rim.tubes: two tubes on the same circle ({a:g} m); a free "
                    "collar's tubes need distinct circle_diameter_m")
    d_max = max(t.tube_diameter_m for t in rim.tubes)
    if rim.lattice_size_m is not None and rim.lattice_size_m < d_max:
        return (f"cage.upper_rim.lattice_size_m: must be at least the largest pipe diameter "
                f"{d_max:g} m (the cuboids circumscribe the pipe, 000 §2.1.1)")
    if scene.egg_net.enabled:
        return ("egg_net.enabled: the egg net hangs from a fixed upper rim; a free collar "
                "(cage.upper_rim.free) does not carry it")
    return None


def _wave_check(scene: Scene) -> str | None:
    w = scene.waves
    if w.kind == "none":
        return None
    if scene.water.depth_m is None:
        return f"waves.kind: {w.kind} waves need water.depth_m (finite-depth kinematics)"
    if scene.solver.kind == "steady":
        return (f"waves.kind: {w.kind} waves need a transient solver (solver.kind: rk4 or "
                "symplectic_euler); the steady solver finds the current's equilibrium")
    if w.kind == "regular" and w.height_m <= 0:
        return "waves.height_m: must be > 0 for regular waves"
    if w.kind == "jonswap" and w.significant_height_m <= 0:
        return "waves.significant_height_m: must be > 0 for a JONSWAP sea"
    from ..run import sea_for  # numpy only: a wave the current blocks is an input error

    try:
        sea_for(scene)
    except SceneError as exc:
        return str(exc)
    return None


def _parse_value(text: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def apply_overrides(data: dict, overrides: list[str] | None) -> dict:
    """Return a copy of ``data`` with each ``dotted.key=value`` applied (value parsed as YAML)."""
    data = copy.deepcopy(data) if data else {}
    for item in overrides or []:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected dotted.key=value")
        key, text = item.split("=", 1)
        parts = [p for p in key.strip().split(".") if p]
        if not parts:
            raise SceneError(f"--set {item!r}: empty key")
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise SceneError(f"--set {key}: {part!r} is not an index of the list "
                                     f"(0..{len(node) - 1})")
                idx = int(part)
                if last:
                    node[idx] = _parse_value(text)
                else:
                    node = node[idx]
                continue
            if not isinstance(node, dict):
                raise SceneError(f"--set {key}: {'.'.join(parts[:i])} is not a mapping")
            if last:
                node[part] = _parse_value(text)
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
    return data


def read_scene_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: no such scene file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise SceneError(f"{path}: not valid YAML{where}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text (YAML) file") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SceneError(f"{path}: the top level must be a mapping of keys, not "
                         f"{type(data).__name__}")
    return data


def load_scene(path: str | Path, overrides: list[str] | None = None) -> Scene:
    data = apply_overrides(read_scene_yaml(path), overrides)
    return scene_from_dict(data, source=str(path))
