"""What a warm ``raytrace render`` loads before its work: the console entry imports the command
with the cyclic garbage collector off and then freezes the imported objects (collections go on
for the command itself), and a plain render loads no radiosity module."""
from __future__ import annotations

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]

_SCRIPT = """
import gc, sys
import warplight_entry
enabled_during = []
real_main = None
def spy():
    enabled_during.append(gc.isenabled())
    return real_main()
import importlib
real_import = importlib.import_module
def imported(name):
    global real_main
    enabled_during.append(gc.isenabled())
    module = real_import(name)
    real_main = module.main
    module.main = spy
    return module
importlib.import_module = imported
sys.argv = ["raytrace", "render", "--width", "8", "--height", "6", "--spp", "1", "-q", "-o", sys.argv[1]]
rc = warplight_entry.raytrace()
rad = sorted(m for m in sys.modules if m == "radiosity" or m.startswith("radiosity."))
print(rc, enabled_during, gc.isenabled(), gc.get_freeze_count() > 1000, rad)
"""


def test_entry_imports_without_gc_and_a_plain_render_loads_no_radiosity(tmp_path):
    out = tmp_path / "x.png"
    done = subprocess.run([sys.executable, "-c", _SCRIPT, str(out)], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    # off while the command module is imported, on again for the command; the imports frozen
    assert done.stdout.split("\n")[-2] == "0 [False, True] True True []"
    assert out.stat().st_size > 0
