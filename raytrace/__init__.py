"""warplight's Whitted ray tracer on NVIDIA Warp.

Public API: :func:`load_scene`, :func:`render`, :func:`trace`, :func:`occluded`.
"""
import warp as _wp

_wp.config.log_level = _wp.LOG_WARNING  # no banner or per-module timing lines on stdout

from .accel import Accel, occluded, trace  # noqa: E402
from .scene import Scene, load_scene  # noqa: E402
from .schema import SceneError  # noqa: E402

__all__ = ["Accel", "Scene", "SceneError", "load_scene", "trace", "occluded", "render"]


def render(scene, **settings):
    """Render a scene; see :func:`raytrace.render_host.render` for the settings."""
    from .render_host import render as _render
    return _render(scene, **settings)
