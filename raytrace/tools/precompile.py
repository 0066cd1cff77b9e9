"""Compiling the kernels of the common first runs ahead of time, for the package to ship.

``python -m raytrace.tools.precompile OUT_DIR`` is what the wheel build runs (``setup.py``, on
the source it is installing): it compiles, for this machine's CPU, the kernel modules that do not
depend on a scene (:data:`KERNEL_MODULES`, in parallel) and then runs :data:`FIRST_RUNS` (the
README's first commands at their default settings, on tiny images) so that the render-kernel
variants they plan are compiled too. The compiled modules (binary and metadata, as Warp's kernel
cache lays them out) are copied to ``OUT_DIR`` with ``manifest.json``; at start-up
:func:`raytrace.accel.shipped_kernels.seed_kernel_cache` hands them to Warp's cache.

It compiles into a temporary kernel cache of its own, so the user's cache is not touched.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import shutil
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import warp as wp

import radiosity
import raytrace
from raytrace.accel.accel import init_warp
from raytrace.accel.shipped_kernels import MANIFEST
from raytrace.parallel import load_module, worker_count
from raytrace.scene.model import shipped_scene

#: The modules of fixed kernels (every module of ``raytrace`` and ``radiosity`` that defines a
#: ``@wp.kernel``; the render kernels are made per effect set by
#: :func:`raytrace.render.integrator.make_render_kernel`).
KERNEL_MODULES = ("raytrace.accel.bvh_build_kernels", "raytrace.accel.collapse_kernels", "raytrace.accel.query_kernels",
                  "radiosity.ff_kernels", "radiosity.ff_refine_kernels", "radiosity.openness",
                  "radiosity.hierarchy.link_kernels")

#: Render and bake calls whose kernels are compiled: ``raytrace render``, ``radiosity bake
#: --preview`` and ``raytrace render cornell_box_classic.toml --effect radiosity=on`` at their
#: default settings (an image's size does not change the kernel), on the CPU (a build machine's
#: GPU would otherwise take them).
FIRST_RUNS = (
    ("raytrace render", lambda tmp: raytrace.render(shipped_scene("cornell_box.toml"), width=8, height=8,
                                                    device="cpu")),
    ("radiosity bake --preview", lambda tmp: radiosity.bake(shipped_scene("cornell_box_classic.toml"),
                                                             os.path.join(tmp, "bake.glb"),
                                                             preview=os.path.join(tmp, "bake.png"), preview_size=8,
                                                             device="cpu")),
    ("raytrace render --effect radiosity=on", lambda tmp: radiosity.render(
        shipped_scene("cornell_box_classic.toml"), width=8, height=8, effects={"radiosity": True}, device="cpu")),
)


def precompile(out_dir: str | os.PathLike, log=print) -> dict:
    """Compile :data:`KERNEL_MODULES` and the kernels of :data:`FIRST_RUNS` for the CPU and write
    them to ``out_dir`` (replaced) with the manifest; returns the manifest."""
    out = Path(out_dir)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="warplight-precompile-") as tmp:
        # a cache of our own: set before Warp initialises, which resolves it
        wp.config.kernel_cache_dir = os.path.join(tmp, "cache")
        init_warp("cpu")
        cache = Path(wp.config.kernel_cache_dir)
        # init_warp seeded it from the kernels of an earlier build, if any: ship only what this run compiles
        shutil.rmtree(cache)
        cache.mkdir(parents=True)
        modules = [importlib.import_module(m) for m in KERNEL_MODULES]
        # Warp generates code under a lock and compiles outside it: one module per core
        with ThreadPoolExecutor(max(1, min(len(modules), worker_count()))) as pool:
            list(pool.map(lambda m: load_module(wp.get_module(m.__name__), "cpu"), modules))
        log(f"precompile: {len(modules)} kernel modules in {time.perf_counter() - t0:.1f} s")
        for what, run in FIRST_RUNS:
            t1 = time.perf_counter()
            run(tmp)
            log(f"precompile: {what} in {time.perf_counter() - t1:.1f} s")
        manifest = ship_compiled(cache, out)
    log(f"precompile: {len(manifest['modules'])} modules to {out} in {time.perf_counter() - t0:.1f} s")
    return manifest


def ship_compiled(cache: Path, out: Path) -> dict:
    """Copy every compiled CPU module of the kernel cache folder ``cache`` (its binaries and
    metadata; not the generated source) to ``out`` (replaced) and write the manifest there:
    the running Warp's version and the module folders. Returns the manifest."""
    names = sorted(d.name for d in cache.iterdir() if d.is_dir() and d.name.startswith("wp_")
                   and any(f.suffix == ".o" for f in d.iterdir()))
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    for name in names:
        (out / name).mkdir()
        for f in (cache / name).iterdir():
            if f.suffix in (".o", ".meta") and f.is_file():
                shutil.copy2(f, out / name / f.name)
    manifest = {"warp": wp.config.version, "modules": names}
    (out / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m raytrace.tools.precompile",
                                description="Compile the kernels of the common first runs into OUT_DIR "
                                            "(what the wheel build ships; docs/performance.md, Start-up).")
    p.add_argument("out_dir", metavar="OUT_DIR", help="the folder to write (replaced)")
    args = p.parse_args(argv)
    precompile(args.out_dir, log=lambda line: print(line, file=sys.stderr))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
