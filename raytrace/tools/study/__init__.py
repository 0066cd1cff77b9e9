"""``raytrace study``: what accuracy costs in time, measured on this machine in one run.

Each study sweeps one knob that trades accuracy for time, renders (or solves) at every setting,
times it (best of ``--repeat`` runs, kernels compiled first by a tiny warm-up render), measures its
error against a reference, fits a cost model in log–log space and writes a table (CSV or JSON) and
a plot (log–log error against time).

=================  ===================  ==============================================================
knob               default scene        reference, error metric
=================  ===================  ==============================================================
``spp``            ``edge_rich.toml``   the same scene at ``--reference`` spp (default 1024), two
                                        other seeds averaged; relative RMSE of linear radiance
``depth``          ``mirror_corridor``  max_depth ``--reference`` (default 96) with cut-off 0, same
                                        primary rays; relative RMSE of linear radiance
``cutoff``         ``mirror_corridor``  cut-off 0 at max_depth 96; relative RMSE of linear radiance
``shadow-samples`` ``cornell_box_``     ``--reference`` (default 1024) shadow rays per area light, two
                   ``classic.toml``     seeds averaged, the same primary rays; relative RMSE of linear
                                        radiance. Skipped (exit 0, saying so) for a scene without
                                        area lights
``gather``         ``cornell_box_``     final-gather rays per sample of the radiosity pass (0: the
                   ``classic.toml``     split render), one bake shared by all: for the shipped classic
                                        box the shipped path-traced reference at 96² (its emitter
                                        pixels left out, ``radiosity.tools.bench``); for another scene
                                        ``--reference`` (default 256) gather rays, two seeds averaged
=================  ===================  ==============================================================

Relative RMSE of linear radiance: ``sqrt(mean((img - ref)^2)) / sqrt(mean(ref^2))`` over every
pixel and channel.

Cost models (numpy least squares): ``error = c·x^d`` in log–log space for spp (one fit for square
spp, a jittered grid, one for the others, a jittered lattice, and one over all), cut-off and shadow
samples, ``time = a + b·x`` for spp and shadow samples (a fixed cost plus a cost per sample; the
log–log exponent ``time = a·x^b`` is reported beside it) and ``time = a·x^b`` for the cut-off. For
depth ``error = c·r^depth`` (each bounce keeps a share r of the light, so the truncated tail falls
geometrically), the rays traced a geometric series ``a + b·(1 − q^depth)/(1 − q)`` and time linear
in the rays. Every series also gets the trade-off exponent k of ``error ∝ time^k``, the slope of the
plotted curve, and its knee (the point of the log–log curve farthest below the chord between its
ends, after scaling both axes to [0, 1]; none for a straight line).

The package, one concept a module (:mod:`radiosity.tools.study` uses the first four too):

* :mod:`~raytrace.tools.study.timing`: best of repeated runs, round-robin; the machine description;
* :mod:`~raytrace.tools.study.results`: the result dict, each series' fits and knee;
* :mod:`~raytrace.tools.study.output`: tables, plots, the cost-model file, the printed report;
* :mod:`~raytrace.tools.study.cli`: ``raytrace study``'s parser and runner, the shared output options;
* :mod:`~raytrace.tools.study.render_knobs`: the ray tracer's studies above.

The curve fits and the error metric are :mod:`raytrace.fits`.
"""
from __future__ import annotations

from raytrace.tools.study.cli import add_output_args, add_study_parser, emit, parse_values, run_study
from raytrace.tools.study.output import plot, report, save_model, table_csv, write_table
from raytrace.tools.study.render_knobs import (DEFAULT_REFERENCE, DEFAULT_SCENES, DEFAULT_VALUES, GATHER_SKIP, KNOBS,
                                               METRIC_IMAGE, PROJECT_DEFAULTS, SHADOW_SAMPLES_SKIP, SPP_FAMILIES,
                                               accel_build_seconds, run_sweep, skipped_result, spp_family,
                                               study_depth, study_gather, study_shadow_samples, study_spp)
from raytrace.tools.study.results import display_path, finish_series, new_result
from raytrace.tools.study.timing import best_of, machine, timed_rounds

__all__ = [
    "DEFAULT_REFERENCE", "DEFAULT_SCENES", "DEFAULT_VALUES", "GATHER_SKIP", "KNOBS", "METRIC_IMAGE",
    "PROJECT_DEFAULTS", "SHADOW_SAMPLES_SKIP", "SPP_FAMILIES",
    "accel_build_seconds", "add_output_args", "add_study_parser", "best_of", "display_path", "emit",
    "finish_series", "machine", "new_result", "parse_values", "plot", "report", "run_study", "run_sweep",
    "save_model", "skipped_result", "spp_family", "study_depth", "study_gather", "study_shadow_samples",
    "study_spp", "table_csv", "timed_rounds", "write_table",
]
