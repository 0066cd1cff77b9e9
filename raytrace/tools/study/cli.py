"""The ``raytrace study`` command line: its parser, its runner, and the output options and printing
that ``radiosity study`` shares."""
from __future__ import annotations

import os
import sys

from raytrace.scene.schema import SceneError
from raytrace.tools import cli_args
from raytrace.tools.study.output import check_plot_writer, plot, report, save_model, write_table
from raytrace.tools.study.render_knobs import KNOBS, run_sweep


def parse_values(text: str | None, cast=float) -> list | None:
    """``"1,2,4"`` → [1, 2, 4] (None stays None)."""
    if text is None:
        return None
    out = []
    for part in str(text).replace(" ", "").split(","):
        if part:
            try:
                out.append(cast(float(part)) if cast is int else cast(part))
            except ValueError:
                raise ValueError(f"--values: '{part}' is not a number") from None
    if not out:
        raise ValueError("--values: no values given")
    return out


def add_output_args(p):
    """The options every study shares: device, table and plot output, cost-model file, quiet."""
    cli_args.add_device(p)
    p.add_argument("-o", "--output", metavar="OUT.csv|OUT.json", help="write the table here")
    p.add_argument("--plot", metavar="OUT.png", help="write the log-log plot of error against time here (matplotlib)")
    p.add_argument("--save-model", metavar="MODELS.json",
                   help="merge the measured curve and fits into this cost-model file (raytrace/data/cost_models.json "
                        "is the one --quality and --time-budget read)")
    cli_args.add_threads(p)
    cli_args.add_quiet(p, "print no table")


def add_study_parser(subparsers):
    """Add ``raytrace study`` to an argparse subparsers object; it runs :func:`run_study`."""
    p = subparsers.add_parser(
        "study", help="measure error against time for one accuracy knob (table + log-log plot)",
        description="Sweep a knob that trades accuracy for time, time every setting (best of --repeat, "
                    "kernels compiled first), measure its error against a reference (relative RMSE of "
                    "linear radiance), fit time = a·x^b and error = c·x^d (depth: linear time, error = c·r^depth) "
                    "and write a table and a log-log plot. Knobs: spp (edge_rich.toml against 1024 spp), "
                    "depth and cutoff (mirror_corridor.toml against max_depth 96, cut-off 0), "
                    "shadow-samples (cornell_box_classic.toml's area light against 1024 shadow rays), "
                    "gather (the radiosity pass's final-gather rays; cornell_box_classic.toml against its "
                    "shipped path-traced reference).")
    p.add_argument("scene", nargs="?", help="scene file (.toml); default: edge_rich.toml for spp, "
                                            "mirror_corridor.toml for depth and cutoff, cornell_box_classic.toml "
                                            "for shadow-samples and gather")
    p.add_argument("--knob", choices=KNOBS, default="spp", help="what to sweep (default spp)")
    p.add_argument("--values", help="comma-separated settings to sweep (default: spp 1,2,4,…,64; "
                                    "depth 0,1,2,3,4,5,6,8,12,16,24; cutoff 0.3,0.1,…,1e-5)")
    p.add_argument("--reference", type=float,
                   help="the reference setting: spp (default 1024), max_depth (default 96), cut-off (default 0), "
                        "shadow samples (default 1024) or gather rays (default 256; another scene than the "
                        "classic box only)")
    p.add_argument("--width", type=int, help="image width (default: the scene's; 128 for shadow-samples)")
    p.add_argument("--height", type=int, help="image height (default: the scene's; 128 for shadow-samples)")
    p.add_argument("--spp", type=int, help="samples per pixel for the depth, cutoff and shadow-samples sweeps "
                                           "(default 1) and the gather sweep (default 16)")
    p.add_argument("--repeat", type=int, default=3, help="time each setting as the best of this many runs (default 3)")
    add_output_args(p)
    p.set_defaults(func=run_study)
    return p


def run_study(args) -> int:
    """Run ``raytrace study`` from parsed arguments; returns the exit status (0, or 2 on bad input)."""
    try:
        for target, exts in ((args.output, (".csv", ".json")), (args.plot, (".png",))):
            if target and os.path.splitext(target)[1].lower() not in exts:
                raise ValueError(f"{target}: expected {' or '.join(exts)}")
        check_plot_writer(args.plot)
        if args.repeat < 1:
            raise ValueError("--repeat must be at least 1")
        cast = float if args.knob == "cutoff" else int
        values = parse_values(args.values, cast)
        if values and args.knob in ("spp",) and min(values) < 1:
            raise ValueError("--values: spp must be ≥ 1")
        if values and args.knob == "shadow-samples" and min(values) < 1:
            raise ValueError("--values: shadow samples must be ≥ 1")
        if values and args.knob == "gather" and min(values) < 0:
            raise ValueError("--values: gather rays must be ≥ 0")
        if values and args.knob == "depth" and min(values) < 0:
            raise ValueError("--values: max_depth must be ≥ 0")
        result = run_sweep(args.knob, args.scene, values, args.reference, args.width, args.height, args.repeat,
                           args.device, args.spp, progress=not args.quiet)
    except (ValueError, OSError, SceneError) as e:
        print(f"raytrace study: error: {e}", file=sys.stderr)
        return 2
    return emit(result, args, "raytrace study")


def emit(result: dict, args, prog: str) -> int:
    """Print, write the table, the plot and the cost model as the arguments ask."""
    try:
        if not args.quiet:
            report(result)
        if args.output:
            write_table(args.output, result)
            if not args.quiet:
                print(f"wrote {args.output}", file=sys.stderr)
        if result.get("skipped"):
            print(f"{prog}: {args.knob} sweep skipped: {result['skipped']}", file=sys.stderr)
            return 0
        if args.plot and plot(args.plot, result) and not args.quiet:
            print(f"wrote {args.plot}", file=sys.stderr)
        if getattr(args, "save_model", None):
            save_model(args.save_model, result)
            if not args.quiet:
                print(f"updated {args.save_model} ({result['tool'].split()[0]}/{result['knob']})", file=sys.stderr)
    except (ValueError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    return 0

