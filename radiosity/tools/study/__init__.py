"""``radiosity study``: what accuracy costs in time for the radiosity solver, measured in one run.

=================  ================================================================================
knob               reference, error metric
=================  ================================================================================
``patch-size``     max_patch_area as a multiple of the scene's default ((diagonal/16)²/2).
                   Cornell box (``cornell_box_classic.toml``): against the same scene solved once at
                   ``--reference`` × the default area (0.25); relative RMSE of the radiosity B at a
                   fixed set of points on the non-emissive surfaces (the B of the patch containing
                   each point). White furnace (a closed 1×2×3 box, ρ = 0.8, every surface emitting):
                   against the analytic B = E/(1 − ρ); relative RMSE of B over the patches; solved
                   directly so only the form factors err; once with analytic, once with Monte Carlo
                   form factors.
``form-factors``   method (analytic, montecarlo) × samples, on two unit squares facing each other at
                   distance 1 and two sharing an edge at 90°: against the closed forms
                   (``radiosity.analytic``); the larger absolute error of the two object-to-object
                   form factors (area-weighted over the patches). And analytic form factors on the
                   Cornell box at 4× the default patch area: B against 64 samples at the same
                   patches (relative RMSE at the fixed points), the sampling error alone in the
                   patch-size metric.
``solver``         solver (jacobi, gauss-seidel, progressive) × tol on the Cornell box at the default
                   patch size, one F for all: against the direct solve of the same F; relative RMSE
                   of B, and the final residual. Time: the solve alone.
=================  ================================================================================

Cost models: ``time = a·x^b`` and ``error = c·x^d`` (numpy least squares in log–log space), with x
the patch count (time) and the patch edge relative to the default, √(area/default) (error), the
sample count, or the tolerance.

The package: :mod:`~radiosity.tools.study.probes` (the fixed points, the object-level errors, the
closed-form configurations), :mod:`~radiosity.tools.study.bake_knobs` (the studies above) and
:mod:`~radiosity.tools.study.cli` (``radiosity study``'s parser and runner). Timing, results and
output are :mod:`raytrace.tools.study`'s.
"""
from __future__ import annotations

from radiosity.tools.study.bake_knobs import (CLUSTERED_TIMING_FRACTIONS, DEFAULT_REFERENCE_FRACTION, DEFAULT_SCENE,
                                              DEFAULT_VALUES, FF_PATCH_AREA, FURNACE_VALUES, KNOBS, METRIC_POINTS,
                                              PROJECT_DEFAULTS, furnace_series, run_sweep, study_form_factors,
                                              study_patch_size, study_solver)
from radiosity.tools.study.cli import add_study_parser, run_study
from radiosity.tools.study.probes import (fixed_points, furnace_scene, object_error, object_ff, patch_at,
                                          plates_scenes, point_values)

__all__ = [
    "CLUSTERED_TIMING_FRACTIONS", "DEFAULT_REFERENCE_FRACTION", "DEFAULT_SCENE", "DEFAULT_VALUES", "FF_PATCH_AREA",
    "FURNACE_VALUES", "KNOBS", "METRIC_POINTS", "PROJECT_DEFAULTS",
    "add_study_parser", "fixed_points", "furnace_scene", "furnace_series", "object_error", "object_ff", "patch_at",
    "plates_scenes", "point_values", "run_study", "run_sweep", "study_form_factors", "study_patch_size",
    "study_solver",
]
