"""The flags ``raytrace`` and ``radiosity`` share, defined once, and what every command does with them.

Each adder puts one flag on an argparse parser with the ``dest`` that is the matching keyword of
the API function the command calls (``raytrace.render``, ``radiosity.render``, ``radiosity.bake``):
``--device`` → ``device=``, ``--stats`` → ``stats=``, ``--seed`` → ``seed=``, ``--quality``,
``--time-budget``, ``--target-error`` → ``quality=``, ``time_budget=``, ``target_error=``,
``--effect`` → ``effects=`` (parsed by :func:`parse_effects`), ``-o/--output`` → ``out=``; and
``-q/--quiet`` → ``progress=not quiet`` (:func:`api_kwargs`).
"""
from __future__ import annotations

import argparse
import sys

from raytrace.render.effects import EFFECTS
from raytrace.render.quality import QUALITIES
from raytrace.scene.schema import SceneError

DEVICES = ("cpu", "cuda")
#: parser dests that are not API keywords by the same name (the rest are); ``radiosity bake
#: --view [--port N] [--open]`` serves the bake after baking (``radiosity.tools.viewer.serve``'s
#: keywords, not ``radiosity.bake``'s)
NOT_KEYWORDS = {"command", "func", "quiet", "view", "port", "open"}


def add_scene(parser, default: str):
    parser.add_argument("scene", nargs="?", help=f"scene file (.toml); default: the shipped {default}")


def add_output(parser, help: str):
    parser.add_argument("-o", "--output", dest="out", metavar="OUTPUT", help=help)


def add_device(parser, help: str = "where kernels run (default: cuda if present, else cpu)"):
    parser.add_argument("--device", choices=DEVICES, help=help)


def add_stats(parser, help: str = "write timings and statistics as JSON"):
    parser.add_argument("--stats", metavar="STATS.json", help=help)


def add_seed(parser, help: str = "random seed (default 0)"):
    parser.add_argument("--seed", type=int, default=0, help=help)


def add_quiet(parser, help: str = "no progress or summary"):
    parser.add_argument("-q", "--quiet", action="store_true", help=help)


def add_effect(parser):
    parser.add_argument("--effect", dest="effects", action="append", default=[], metavar="NAME=on|off",
                        help="force an effect on or off (repeatable): " + ", ".join(EFFECTS))


def add_quality_args(parser):
    """Add ``--quality``, ``--time-budget`` and ``--target-error`` to an argparse parser."""
    g = parser.add_argument_group("quality", "choose settings from the measured accuracy/time curves "
                                             "(docs/accuracy.md); explicit settings win over the choice")
    g.add_argument("--quality", choices=QUALITIES,
                   help="a preset target error: draft, default or high (render: relative RMSE 0.10, 0.05, 0.02; "
                        "bake: 0.25, 0.12, 0.08)")
    g.add_argument("--time-budget", type=float, metavar="SECONDS",
                   help="the most accurate settings predicted to finish within SECONDS")
    g.add_argument("--target-error", type=float, metavar="E",
                   help="the cheapest settings predicted to reach error E (the curve's metric)")
    return g


def parse_effects(items) -> dict:
    """``["NAME=on", ...]`` (``--effect``) → ``{NAME: True, ...}``, the API's ``effects=``."""
    out = {}
    for item in items or ():
        name, _, val = item.partition("=")
        if name not in EFFECTS or val not in ("on", "off"):
            raise ValueError(f"--effect {item}: expected NAME=on|off with NAME one of {', '.join(EFFECTS)}")
        out[name] = val == "on"
    return out


def api_kwargs(args, skip=()) -> dict:
    """The parsed options as the API's keywords: every dest by its own name, ``effects`` parsed,
    ``quiet`` as ``progress``; ``skip`` names dests the command handles itself."""
    kw = {k: v for k, v in vars(args).items() if k not in NOT_KEYWORDS and k not in skip}
    if "effects" in kw:
        kw["effects"] = parse_effects(kw["effects"])
    if "quiet" in vars(args):
        kw["progress"] = not args.quiet
    return kw


def run_guarded(prog: str, command, args) -> int:
    """Run ``command(args)``; a bad scene or bad arguments become one line on stderr and status 2."""
    try:
        return command(args)
    except SceneError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as e:
        print(f"{prog}: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
        return 2


def dests(parser: argparse.ArgumentParser) -> set[str]:
    """Every option's dest on ``parser`` (for the tests that hold the CLI and the API together)."""
    return {a.dest for a in parser._actions if a.dest not in (argparse.SUPPRESS, "help")}
