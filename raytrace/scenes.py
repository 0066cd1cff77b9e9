"""The shipped scenes by name: ``raytrace.scenes.path("spheres")`` → the path of ``spheres.toml``.

They live in ``scenes/`` of a source checkout, installed as the package ``warplight_scenes``.
"""
from __future__ import annotations

import os
from importlib import resources

from raytrace.scene.model import shipped_scene
from raytrace.scene.schema import SceneError


def names() -> list[str]:
    """The shipped scenes' names (file names without ``.toml``), sorted."""
    folder = os.path.dirname(shipped_scene("spheres.toml"))
    try:
        files = os.listdir(folder)
    except OSError:
        files = [p.name for p in resources.files("warplight_scenes").iterdir()]
    return sorted(f[:-5] for f in files if f.endswith(".toml"))


def path(name: str) -> str:
    """The path of the shipped scene ``name`` (with or without ``.toml``)."""
    stem = name[:-5] if name.endswith(".toml") else name
    if stem not in names():
        raise SceneError(f"no shipped scene '{name}' (scenes: {', '.join(names())})")
    return shipped_scene(stem + ".toml")
