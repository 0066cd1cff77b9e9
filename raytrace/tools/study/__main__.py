"""``python -m raytrace.tools.study ARGS``: the same as ``raytrace study ARGS``."""
import sys

from raytrace.tools.cli import main

sys.exit(main(["study", *sys.argv[1:]]))
