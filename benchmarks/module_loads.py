"""Where a command's kernel time goes: every Warp module load of one ``raytrace`` or ``radiosity``
command, with wall and CPU seconds of the loading thread (a compile, or a load from Warp's cache).

    WARP_CACHE_PATH=$(mktemp -d) python benchmarks/module_loads.py raytrace render -q -o a.png
    WARP_CACHE_PATH=$(mktemp -d) python benchmarks/module_loads.py radiosity bake -q -o b.glb

An empty ``WARP_CACHE_PATH`` is a first run (outside an installed package, with nothing shipped
to seed it: what each module costs to compile); CPU seconds are the figure to compare on a
loaded machine. docs/notes/cold-start.md has the figures.
"""
from __future__ import annotations

import sys
import time

from warp._src.context import Module

from radiosity.tools import cli as radiosity_cli
from raytrace.tools import cli as raytrace_cli

_rows = []
_real_load = Module.load


def _timed_load(self, *args, **kwargs):
    first = not self.execs   # later calls find the module loaded and return at once
    t0, c0 = time.perf_counter(), time.thread_time()
    try:
        return _real_load(self, *args, **kwargs)
    finally:
        if first:
            _rows.append((self.name, time.perf_counter() - t0, time.thread_time() - c0))


def main(argv) -> int:
    if not argv or argv[0] not in ("raytrace", "radiosity"):
        print(__doc__, file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    Module.load = _timed_load
    rc = (raytrace_cli if argv[0] == "raytrace" else radiosity_cli).main(argv[1:])
    for name, wall, cpu in _rows:
        print(f"{wall:8.3f} s wall {cpu:8.3f} s CPU  {name}", file=sys.stderr)
    print(f"module loads {sum(r[1] for r in _rows):.3f} s wall {sum(r[2] for r in _rows):.3f} s CPU; the command "
          f"{time.perf_counter() - t0:.2f} s wall; the process {time.process_time():.2f} s CPU", file=sys.stderr)
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
