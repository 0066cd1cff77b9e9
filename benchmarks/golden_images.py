"""Render every shipped scene and bake the default radiosity scene; record or check their hashes.

A refactor that must not change results runs ``--record`` before and ``--check`` after:

    python benchmarks/golden_images.py --record golden.json   # on the old code
    python benchmarks/golden_images.py --check golden.json    # on the new code; exit 1 on a change

Images are hashed as the exact float32 bytes of the linear radiance, bakes as the float32 bytes of
the patch radiosity, so "same" means bit for bit in float32. The bake is rounded to float32 because
its float64 last bits depend on the machine (two CPUs gave different float64 bytes, each deterministically,
while every float32 image was identical).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the checkout this script sits in, not whatever copy is installed

import radiosity  # noqa: E402
import raytrace  # noqa: E402

SCENES = ROOT / "scenes"
SIZE = dict(width=96, height=72, spp=2)


def _render(path, **extra):
    if "effects" not in extra:
        return raytrace.render(str(path), **SIZE, **extra).image
    if hasattr(radiosity, "render"):  # the two-pass render
        return radiosity.render(str(path), **SIZE, **extra).image
    return raytrace.render(str(path), **SIZE, force=extra.pop("effects"), **extra).image  # the code before it


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def results() -> dict:
    out = {}
    for path in sorted(SCENES.glob("*.toml")):
        out[f"render:{path.stem}"] = _digest(_render(path).astype(np.float32))
        print(f"rendered {path.stem}", file=sys.stderr)
    out["render:cornell_box_classic+radiosity"] = _digest(
        _render(SCENES / "cornell_box_classic.toml", effects={"radiosity": True}, gather=4).astype(np.float32))
    sol = radiosity.solve(str(SCENES / "cornell_box_classic.toml"))
    out["bake:cornell_box_classic"] = _digest(np.asarray(sol.radiance, np.float64).astype(np.float32))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--record", metavar="JSON", help="write the hashes of the current code")
    g.add_argument("--check", metavar="JSON", help="compare the current code's hashes with a recorded file")
    a = p.parse_args(argv)
    print(f"checking {pathlib.Path(raytrace.__file__).parent.parent}", file=sys.stderr)
    now = results()
    if a.record:
        pathlib.Path(a.record).write_text(json.dumps(now, indent=1) + "\n")
        print(f"recorded {len(now)} hashes in {a.record}")
        return 0
    before = json.loads(pathlib.Path(a.check).read_text())
    changed = [k for k in sorted(set(before) | set(now)) if before.get(k) != now.get(k)]
    for k in sorted(now):
        print(f"{'CHANGED' if k in changed else 'same   '} {k}")
    print(f"{len(now) - len(changed)} of {len(now)} identical")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
