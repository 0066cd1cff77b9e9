"""The kernels compiled at install: the build's list of kernel modules is complete, the shipped
modules go into Warp's kernel cache only where missing and only for the Warp version that compiled
them, and Warp then loads a shipped module without compiling it."""
from __future__ import annotations

import ast
import json
import os
import pathlib
import subprocess
import sys

import warp as wp

from raytrace.accel.shipped_kernels import MANIFEST, seed_kernel_cache, shipped_modules
from raytrace.tools.precompile import KERNEL_MODULES, ship_compiled

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _defines_a_kernel(path: pathlib.Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef):
            for d in node.decorator_list:
                if ast.unparse(d).split("(")[0] == "wp.kernel":
                    return True
    return False


def test_kernel_modules_are_every_module_with_a_kernel():
    found = {".".join(p.relative_to(ROOT).with_suffix("").parts) for pkg in ("raytrace", "radiosity")
             for p in (ROOT / pkg).rglob("*.py") if _defines_a_kernel(p)}
    assert found == set(KERNEL_MODULES)


def _shipped(tmp_path, version=None, files=("wp_m_1234567.cpu0.o", "wp_m_1234567.meta")):
    shipped = tmp_path / "shipped"
    (shipped / "wp_m_1234567").mkdir(parents=True)
    for i, f in enumerate(files):
        (shipped / "wp_m_1234567" / f).write_text(f"shipped {i}")
    (shipped / MANIFEST).write_text(json.dumps({"warp": version or wp.config.version, "modules": ["wp_m_1234567"]}))
    return shipped


def test_seed_copies_the_missing_files_only(tmp_path):
    shipped = _shipped(tmp_path)
    cache = tmp_path / "cache"
    (cache / "wp_m_1234567").mkdir(parents=True)
    (cache / "wp_m_1234567" / "wp_m_1234567.meta").write_text("the user's")
    assert seed_kernel_cache(cache, shipped) == 1
    assert (cache / "wp_m_1234567" / "wp_m_1234567.cpu0.o").read_text() == "shipped 0"
    assert (cache / "wp_m_1234567" / "wp_m_1234567.meta").read_text() == "the user's"
    assert sorted(p.name for p in (cache / "wp_m_1234567").iterdir()) == ["wp_m_1234567.cpu0.o", "wp_m_1234567.meta"]
    assert seed_kernel_cache(cache, shipped) == 0


def test_seed_ignores_another_warp_version_and_odd_manifests(tmp_path):
    cache = tmp_path / "cache"
    assert seed_kernel_cache(cache, _shipped(tmp_path / "a", version="0.0.1")) == 0
    assert seed_kernel_cache(cache, tmp_path / "nothing shipped") == 0
    odd = _shipped(tmp_path / "b")
    (odd / MANIFEST).write_text(json.dumps({"warp": wp.config.version, "modules": ["../escape", "other"]}))
    assert shipped_modules(odd) == []
    (odd / MANIFEST).write_text("{not json")
    assert seed_kernel_cache(cache, odd) == 0
    assert not cache.exists()


_LOAD = """
import pathlib, sys
import warp as wp
import radiosity.openness
from raytrace.accel.accel import init_warp
from raytrace.accel.shipped_kernels import seed_kernel_cache
from raytrace.parallel import load_module
init_warp()
if len(sys.argv) > 1:
    seed_kernel_cache(shipped_dir=pathlib.Path(sys.argv[1]))
load_module(wp.get_module("radiosity.openness"), "cpu")
print(wp.config.kernel_cache_dir)
"""


def _load_openness(cache, *args) -> pathlib.Path:
    env = dict(os.environ, WARP_CACHE_PATH=str(cache), PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", _LOAD, *args], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return pathlib.Path(done.stdout.strip())


def test_a_shipped_module_is_loaded_without_compiling(tmp_path):
    built = _load_openness(tmp_path / "build")          # the wheel build's compile
    manifest = ship_compiled(built, tmp_path / "shipped")
    (name,) = manifest["modules"]
    assert name.startswith("wp_radiosity.openness_")
    assert {p.suffix for p in (tmp_path / "shipped" / name).iterdir()} == {".o", ".meta"}
    assert any(p.suffix == ".cpp" for p in (built / name).iterdir())   # Warp writes its source when compiling
    user = _load_openness(tmp_path / "user", str(tmp_path / "shipped"))
    assert {p.suffix for p in (user / name).iterdir()} == {".o", ".meta"}, "compiled again"


def test_precompile_ships_what_it_compiled_and_nothing_else(tmp_path):
    """The build's step, cut down to one module and no first runs (in its own process: it points
    Warp's cache at a folder of its own). A module already in the output (an earlier build's) is
    not carried over."""
    out = tmp_path / "kernels"
    (out / "wp_stale_0000000").mkdir(parents=True)
    (out / "wp_stale_0000000" / "wp_stale_0000000.cpu0.o").write_text("old")
    (out / MANIFEST).write_text(json.dumps({"warp": wp.config.version, "modules": ["wp_stale_0000000"]}))
    code = ("import sys; import raytrace.tools.precompile as p; p.KERNEL_MODULES = ('radiosity.openness',); "
            "p.FIRST_RUNS = (); sys.exit(p.main([sys.argv[1]]))")
    env = dict(os.environ, WARP_CACHE_PATH=str(tmp_path / "user"), PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", code, str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["warp"] == wp.config.version
    (name,) = manifest["modules"]
    assert name.startswith("wp_radiosity.openness_")
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, name])
    assert not (tmp_path / "user").exists() or not any((tmp_path / "user").rglob("*.o"))   # the user's cache untouched
