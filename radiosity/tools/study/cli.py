"""The ``radiosity study`` command line: its parser and its runner (the output options, the
printing and the writing are ``raytrace study``'s)."""
from __future__ import annotations

import os
import sys

from radiosity.tools.study.bake_knobs import DEFAULT_REFERENCE_FRACTION, DEFAULT_SCENE, FF_PATCH_AREA, KNOBS, run_sweep
from raytrace.scene.schema import SceneError
from raytrace.tools.study.cli import add_output_args, emit, parse_values
from raytrace.tools.study.output import check_plot_writer


def add_study_parser(subparsers):
    """Add ``radiosity study`` to an argparse subparsers object; it runs :func:`run_study`."""
    p = subparsers.add_parser(
        "study", help="measure error against time for one accuracy knob (table + log-log plot)",
        description="Sweep a knob that trades accuracy for time and measure error against a reference: "
                    "patch-size (Cornell box against a fine solve, furnace against E/(1-ρ)), form-factors "
                    "(method × samples against the closed forms for parallel and perpendicular squares), "
                    "solver (solver × tol against the direct solve). Fits time = a·x^b and error = c·x^d.")
    p.add_argument("scene", nargs="?", help=f"scene for patch-size and solver (default: the shipped {DEFAULT_SCENE})")
    p.add_argument("--knob", choices=KNOBS, default="patch-size", help="what to sweep (default patch-size)")
    p.add_argument("--values", help="comma-separated settings: patch-size as multiples of the default area "
                                    "(default 16,8,4,2,1), form-factors as sample counts (1,2,4,…,64), "
                                    "solver as tolerances (0.1,…,1e-8)")
    p.add_argument("--reference", type=float, help="patch-size: the reference's area as a multiple of the default "
                                                   f"(default {DEFAULT_REFERENCE_FRACTION:g})")
    p.add_argument("--methods", help="form-factors: comma-separated methods (default analytic,montecarlo)")
    p.add_argument("--solvers", help="solver: comma-separated solvers (default jacobi,gauss-seidel,progressive)")
    p.add_argument("--patch-area", type=float,
                   help=f"form-factors: max_patch_area on the unit squares (default {FF_PATCH_AREA:g}); "
                        "solver: patch area as a multiple of the default (default 1)")
    p.add_argument("--points", type=int, default=4000, help="patch-size: fixed points B is compared at (default 4000)")
    p.add_argument("--no-furnace", action="store_true", help="patch-size: skip the white-furnace series")
    p.add_argument("--no-cornell", action="store_true", help="form-factors: skip the Cornell-box series")
    p.add_argument("--repeat", type=int, help="time each setting as the best of this many runs "
                                              "(default 3 for form-factors, else 2)")
    add_output_args(p)
    p.set_defaults(func=run_study)
    return p


def _names(text, allowed, what):
    if text is None:
        return None
    names = [x for x in text.replace(" ", "").split(",") if x]
    bad = [x for x in names if x not in allowed]
    if bad or not names:
        raise ValueError(f"--{what}: expected a comma-separated list of {', '.join(allowed)}")
    return names


def run_study(args) -> int:
    """Run ``radiosity study`` from parsed arguments; returns the exit status (0, or 2 on bad input)."""
    try:
        for target, exts in ((args.output, (".csv", ".json")), (args.plot, (".png",))):
            if target and os.path.splitext(target)[1].lower() not in exts:
                raise ValueError(f"{target}: expected {' or '.join(exts)}")
        check_plot_writer(args.plot)
        if args.repeat is not None and args.repeat < 1:
            raise ValueError("--repeat must be at least 1")
        values = parse_values(args.values, int if args.knob == "form-factors" else float)
        if values and min(values) <= 0:
            raise ValueError("--values must be positive")
        methods = _names(args.methods, ("analytic", "montecarlo"), "methods")
        solvers = _names(args.solvers, ("jacobi", "gauss-seidel", "progressive"), "solvers")
        if args.points < 10:
            raise ValueError("--points must be at least 10")
        result = run_sweep(args.knob, args.scene, values, args.reference, args.repeat, args.device,
                           progress=not args.quiet, methods=methods, solvers=solvers, patch_area=args.patch_area,
                           points=args.points, furnace=not args.no_furnace,
                           cornell=not getattr(args, "no_cornell", False))
    except (ValueError, OSError, SceneError) as e:
        print(f"radiosity study: error: {e}", file=sys.stderr)
        return 2
    return emit(result, args, "radiosity study")

