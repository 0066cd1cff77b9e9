"""``python -m radiosity.tools.study ARGS``: the same as ``radiosity study ARGS``."""
import sys

from radiosity.tools.cli import main

sys.exit(main(["study", *sys.argv[1:]]))
