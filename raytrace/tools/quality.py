"""The quality choosers as the command line offers them.

The choosing is the engine's: :mod:`raytrace.render.quality` (render settings, which
``raytrace.render(quality=..., time_budget=..., target_error=...)`` uses) and
:mod:`radiosity.quality` (bake settings, for ``radiosity.bake``); the flags are
:func:`raytrace.tools.cli_args.add_quality_args`. This module keeps the names scripts and tests
imported from here, and :func:`from_args` (a choice from parsed flags, without running anything).
"""
from __future__ import annotations

from radiosity.quality import (AREA_FRACTIONS, SAMPLE_CANDIDATES, SOLVER_SHARE, SOLVERS,  # noqa: F401
                               bake_candidates, choose_bake)
from radiosity.quality import summary as bake_summary
from raytrace.render.quality import (DEPTH_CANDIDATES, MODELS_PATH, PRESETS, QUALITIES, SHADOW_CANDIDATES,  # noqa: F401
                                     SPP_CANDIDATES, apply_scene, choose_render, load_models, render_candidates)
from raytrace.render.quality import requested as _requested
from raytrace.render.quality import summary as render_summary
from raytrace.tools.cli_args import add_quality_args  # noqa: F401


def requested(args) -> bool:
    """Did the command line ask for a choice?"""
    return _requested(getattr(args, "quality", None), getattr(args, "time_budget", None),
                      getattr(args, "target_error", None))


def from_args(args, kind: str = "render", scene=None, width=None, height=None, fixed=None) -> dict | None:
    """``choose_render`` / ``choose_bake`` from parsed arguments; None when no quality flag was given."""
    if not requested(args):
        return None
    kw = dict(quality=args.quality, time_budget=args.time_budget, target_error=args.target_error, scene=scene,
              fixed=fixed)
    if kind == "render":
        return choose_render(width=width, height=height, **kw)
    if kind == "bake":
        return choose_bake(**kw)
    raise ValueError(f"kind must be 'render' or 'bake', not {kind!r}")


def summary(choice: dict) -> str:
    """One line for the console: what was chosen, and the predicted error and time."""
    return render_summary(choice) if "spp" in choice else bake_summary(choice)
