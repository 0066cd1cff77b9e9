"""The ``radiosity`` command (``bake``); ``main(argv)`` returns the exit status."""
from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="radiosity", description="Patch radiosity for triangle-mesh scenes.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("bake", help="solve the radiosity of a scene and bake it to per-vertex colours")
    p.parse_args(argv)
    print("radiosity: error: 'bake' is not available yet (issue 3)", file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
