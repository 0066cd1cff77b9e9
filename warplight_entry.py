"""The console scripts ``raytrace`` and ``radiosity`` (``pyproject.toml``).

A module outside both packages, importing nothing heavy itself: importing ``raytrace`` loads Warp,
numpy and trimesh (most of a warm run's start-up), and a Ctrl-C then should end as one during a
command does, with the line ``interrupted`` and exit status 130, not a traceback of the imports.

Python's cyclic garbage collector stays off during those imports and then leaves their objects out
of every later collection (``gc.freeze``): they live as long as the process, and the full passes
over them that the imports would trigger (Warp's builtins, numpy, trimesh, our kernels' sources)
cost about 0.07 s CPU of a warm render otherwise.
"""
import gc
import importlib
import sys

EXIT_INTERRUPTED = 130   # raytrace.tools.cli_args.EXIT_INTERRUPTED, which this cannot import first


def _run(module: str) -> int:
    try:
        gc.disable()
        try:
            command = importlib.import_module(module)
        finally:
            gc.freeze()
            gc.enable()
        return command.main()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def raytrace() -> int:
    """``raytrace``: :func:`raytrace.tools.cli.main`."""
    return _run("raytrace.tools.cli")


def radiosity() -> int:
    """``radiosity``: :func:`radiosity.tools.cli.main`."""
    return _run("radiosity.tools.cli")
