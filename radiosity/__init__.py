"""warplight's patch radiosity: form factors with visibility on the ray tracer's BVH, and solvers.

Public API: :func:`solve`, :func:`form_factors`, :func:`bake` (what ``radiosity bake`` does),
:func:`render` (the two-pass render).
"""
import warp as _wp

_wp.config.log_level = _wp.LOG_WARNING

from radiosity.pipeline import RadiositySolution, form_factors, solve  # noqa: E402
from radiosity.baking import bake  # noqa: E402
from radiosity.two_pass import render  # noqa: E402
from raytrace.version import package_version as _package_version  # noqa: E402

__version__ = _package_version()

__all__ = ["RadiositySolution", "bake", "form_factors", "render", "solve"]
