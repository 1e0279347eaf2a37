"""Scene files: YAML in, a validated :class:`Scene` out (no Taichi here)."""

from .loader import SceneError, apply_overrides, load_scene, scene_from_dict
from .schema import Scene

__all__ = ["Scene", "SceneError", "load_scene", "scene_from_dict", "apply_overrides"]
