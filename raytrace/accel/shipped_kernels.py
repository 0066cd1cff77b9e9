"""The kernels compiled when the package was built, handed to Warp's kernel cache at start-up.

``pip install`` runs :mod:`raytrace.tools.precompile` during the wheel build (``setup.py``): it
compiles the kernel modules of the common first runs for this machine's CPU and installs them as
package data in ``raytrace/data/kernels/``, one folder per module as Warp's kernel cache lays
them out, with ``manifest.json`` naming the Warp version they were compiled with and the modules.

:func:`seed_kernel_cache` copies each shipped module file into Warp's kernel cache where it is
missing. Warp itself decides whether a file is valid: a module's folder name holds the hash of
its source and compile options, and a CPU binary's file name the hash of the LLVM version, the
target triple and (with ``-march=native``, Warp's default) the CPU's instruction-set features. A
module whose source, options or CPU differ is looked up under another name, misses, and is
compiled as usual. Only the Warp version is not in those names, so a manifest of another Warp
version is not used at all.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import warp as wp

#: Where the wheel build puts the compiled modules (absent in a source checkout).
SHIPPED_DIR = Path(__file__).resolve().parent.parent / "data" / "kernels"
MANIFEST = "manifest.json"


def shipped_modules(shipped_dir: Path = SHIPPED_DIR) -> list[str]:
    """The module folders shipped for the running Warp version (none without a manifest, or
    with one written by another Warp version)."""
    try:
        manifest = json.loads((shipped_dir / MANIFEST).read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(manifest, dict) or manifest.get("warp") != wp.config.version:
        return []
    return [m for m in manifest.get("modules", []) if isinstance(m, str) and "/" not in m and m.startswith("wp_")]


def seed_kernel_cache(cache_dir: str | os.PathLike | None = None, shipped_dir: Path = SHIPPED_DIR) -> int:
    """Copy the shipped module files missing from Warp's kernel cache (default: the one Warp
    initialised, ``wp.config.kernel_cache_dir``) into it; returns how many files were copied.

    Each file is copied to a temporary name and renamed, so a process starting beside this one
    sees a file whole or not at all; files already there are left as they are. Nothing is done
    when Warp's kernel cache is off, and a cache that cannot be written is left to Warp (which
    then compiles as it would have)."""
    if not wp.config.cache_kernels:
        return 0
    cache = Path(cache_dir if cache_dir is not None else wp.config.kernel_cache_dir)
    copied = 0
    for name in shipped_modules(shipped_dir):
        src = shipped_dir / name
        dst = cache / name
        try:
            files = [f for f in src.iterdir() if f.is_file()]
            missing = [f for f in files if not (dst / f.name).exists()]
            if not missing:
                continue
            dst.mkdir(parents=True, exist_ok=True)
            for f in missing:
                fd, tmp = tempfile.mkstemp(dir=dst, prefix=f".{f.name}.")
                os.close(fd)
                try:
                    shutil.copyfile(f, tmp)
                    os.replace(tmp, dst / f.name)
                finally:
                    if os.path.exists(tmp):
                        os.remove(tmp)
                copied += 1
        except OSError:
            continue
    return copied
