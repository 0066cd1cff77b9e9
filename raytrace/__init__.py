"""warplight's Whitted ray tracer on NVIDIA Warp.

Public API: :func:`load_scene`, :func:`render`, :func:`trace`, :func:`occluded`.
"""
import warp as _wp

_wp.config.log_level = _wp.LOG_WARNING  # no banner or per-module timing lines on stdout

from raytrace.accel.accel import Accel, occluded, trace  # noqa: E402
from raytrace.scene.model import Scene
from raytrace.scene.loading import load_scene  # noqa: E402
from raytrace.scene.schema import SceneError  # noqa: E402
from raytrace import render  # noqa: E402  (the render layer, callable as the render function)
from raytrace import scenes  # noqa: E402

__all__ = ["Accel", "Scene", "SceneError", "load_scene", "trace", "occluded", "render", "scenes"]
