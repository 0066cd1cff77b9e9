"""The wheel build: setuptools as ``pyproject.toml`` declares it, plus one step after copying the
packages, compiling the kernels of the common first runs for this machine's CPU into the package
(``python -m raytrace.tools.precompile``, on the source being installed; ``docs/performance.md``,
Start-up). Set ``WARPLIGHT_PRECOMPILE=0`` to skip it: the first run then compiles them.
"""
import os
import subprocess
import sys

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithKernels(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False) or os.environ.get("WARPLIGHT_PRECOMPILE", "1") == "0":
            return   # an editable install runs the source tree: kernels compile on first use
        lib = os.path.abspath(self.build_lib)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (lib, os.environ.get("PYTHONPATH")) if p))
        out = os.path.join(lib, "raytrace", "data", "kernels")
        done = subprocess.run([sys.executable, "-m", "raytrace.tools.precompile", out], env=env, check=False)
        if done.returncode != 0:
            self.warn("compiling the kernels ahead of time failed; the first run will compile them")


setup(cmdclass={"build_py": BuildPyWithKernels})
