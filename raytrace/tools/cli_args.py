"""The flags ``raytrace`` and ``radiosity`` share, defined once, and what every command does with them.

Each adder puts one flag on an argparse parser with the ``dest`` that is the matching keyword of
the API function the command calls (``raytrace.render``, ``radiosity.render``, ``radiosity.bake``):
``--device`` → ``device=``, ``--stats`` → ``stats=``, ``--seed`` → ``seed=``, ``--quality``,
``--time-budget``, ``--target-error`` → ``quality=``, ``time_budget=``, ``target_error=``,
``--effect`` → ``effects=`` (parsed by :func:`parse_effects`), ``-o/--output`` → ``out=``; and
``-q/--quiet`` → ``progress=not quiet`` (:func:`api_kwargs`), ``--threads`` → ``threads=``.

:func:`finish` gives every parser of a command the shared help layout (each option's default, the
exit statuses in the epilog) and ``--version``; :func:`run_guarded` turns errors into one line and
an exit status, and Ctrl-C into ``interrupted`` and status 130.
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import sys

from raytrace.render.effects import EFFECTS
from raytrace.render.quality import QUALITIES
from raytrace.parallel import using_threads
from raytrace.progress import end_line
from raytrace.scene.schema import SceneError
from raytrace.version import package_version

DEVICES = ("cpu", "cuda")
#: parser dests that are not API keywords by the same name (the rest are); ``radiosity bake
#: --view [--port N] [--open]`` serves the bake after baking (``radiosity.tools.viewer.serve``'s
#: keywords, not ``radiosity.bake``'s)
NOT_KEYWORDS = {"command", "func", "quiet", "view", "port", "open"}

#: exit statuses every command shares (:func:`run_guarded`)
EXIT_OK, EXIT_USAGE, EXIT_INTERRUPTED = 0, 2, 130
COMMON_EXITS = {EXIT_OK: "success",
                EXIT_USAGE: "bad arguments, a bad scene or a file that cannot be read or written (one line on stderr)",
                EXIT_INTERRUPTED: "interrupted (Ctrl-C); no partial output file is left"}


class HelpFormatter(argparse.HelpFormatter):
    """Help that shows every option's default (appended when its help does not say it) and keeps
    the line breaks of a text that has them (the exit statuses in the epilog)."""

    def _fill_text(self, text, width, indent):
        if "\n" in text:
            return "\n".join(indent + line for line in text.splitlines())
        return super()._fill_text(text, width, indent)

    def _get_help_string(self, action):
        text = action.help or ""
        if not action.option_strings or action.default is argparse.SUPPRESS or "default" in text.lower():
            return text
        return text + f" (default: {_shown_default(action.default)})"


def _shown_default(value) -> str:
    if value is None or value == []:
        return "none"
    if value is False:
        return "off"
    if isinstance(value, (list, tuple)):
        return " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return str(value)


def exit_epilog(extra: dict[int, str] | None = None) -> str:
    codes = {**COMMON_EXITS, **(extra or {})}
    return "exit status:\n" + "\n".join(f"  {k:>3}  {codes[k]}" for k in sorted(codes))


def subparsers_of(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    sub = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub[0].choices) if sub else {}


def finish(parser: argparse.ArgumentParser, exits: dict[str, dict[int, str]] | None = None):
    """Add ``--version`` to the command ``parser`` and give it and every subcommand the shared help
    layout, with the exit statuses (``exits``: subcommand → its own statuses) in each epilog."""
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}",
                        help="print the version and exit")
    parser.formatter_class = HelpFormatter
    parser.epilog = exit_epilog({code: f"{name}: {text}" for name, e in (exits or {}).items()
                                 for code, text in e.items()})
    parser.error = functools.partial(_one_line_error, parser)
    for name, sub in subparsers_of(parser).items():
        sub.formatter_class = HelpFormatter
        sub.epilog = exit_epilog((exits or {}).get(name))
        for p in [sub, *subparsers_of(sub).values()]:
            p.error = functools.partial(_one_line_error, p)
    return parser


def _one_line_error(parser, message: str):
    """argparse's error, as one line (no usage block): ``PROG: error: MESSAGE (see PROG --help)``, status 2."""
    parser.exit(EXIT_USAGE, f"{parser.prog}: error: {' '.join(message.split())} (see {parser.prog} --help)\n")


def add_scene(parser, default: str):
    parser.add_argument("scene", nargs="?", help=f"scene file (.toml, .glb, .gltf or .obj); default: the shipped {default}")


def add_camera(parser):
    parser.add_argument("--camera", type=camera_choice, metavar="NAME|INDEX",
                        help="a glTF scene's camera, by name or index (default: its first)")


def camera_choice(text: str) -> str | int:
    """``--camera``: a camera's index (digits) or its name."""
    return int(text) if text.isdigit() else text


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


def add_threads(parser):
    parser.add_argument("--threads", type=int, metavar="N",
                        help="CPU threads for the kernels (default: the environment variable WARPLIGHT_THREADS, "
                             "else every core this process may use; no effect on CUDA)")


def add_cluster(parser, help: str):
    parser.add_argument("--cluster", metavar="SPEC", help=help + "; SPEC: local (a worker process per core), "
                        "local:N, or tcp://HOST:PORT (a running scheduler); needs warplight[cluster] "
                        "(default: this process)")


def printer(quiet: bool):
    """``print``, or a function that prints nothing with ``-q``."""
    return (lambda *a, **k: None) if quiet else print


def add_effect(parser):
    parser.add_argument("--effect", dest="effects", action="append", default=[], metavar="NAME=on|off",
                        help="force an effect on or off (repeatable): " + ", ".join(EFFECTS))


def add_quality_args(parser):
    """Add ``--quality``, ``--time-budget`` and ``--target-error`` to an argparse parser."""
    g = parser.add_argument_group("quality", "choose settings from the measured accuracy/time curves "
                                             "(docs/accuracy.md); explicit settings win over the choice")
    g.add_argument("--quality", choices=QUALITIES,
                   help="a preset target error: draft, default or high (render: relative RMSE 0.10, 0.05, 0.02; "
                        "bake: 0.25, 0.12, 0.08; default: none)")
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
    """Run ``command(args)`` (with ``--threads`` in force); a bad scene or bad arguments become one
    line on stderr and status 2, Ctrl-C the line ``interrupted`` and status 130 (outputs are written
    atomically, so none is left half-written)."""
    try:
        with using_threads(getattr(args, "threads", None)) if getattr(args, "threads", None) is not None \
                else contextlib.nullcontext():
            return command(args)
    except KeyboardInterrupt:
        end_line()
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SceneError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except (ValueError, OSError) as e:
        print(f"{prog}: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
        return EXIT_USAGE


def dests(parser: argparse.ArgumentParser) -> set[str]:
    """Every option's dest on ``parser`` (for the tests that hold the CLI and the API together)."""
    return {a.dest for a in parser._actions if a.dest not in (argparse.SUPPRESS, "help")}
