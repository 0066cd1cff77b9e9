"""What two render options cost, each against its baseline in the same process (interleaved
rounds, medians of ``stats["trace_s"]``): shadows through glass on the default scene, and the
texture filters on a checker floor that runs to the horizon.

    python benchmarks/render_options_bench.py [--rounds 3]
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import sys
import tempfile

import numpy as np
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import raytrace  # noqa: E402


def timed(cases: dict, rounds: int, **size) -> dict:
    for sc, eff in cases.values():
        raytrace.render(sc, width=16, height=16, spp=1, effects=eff)   # compile first
    t = {k: [] for k in cases}
    for _ in range(rounds):
        for k, (sc, eff) in cases.items():
            t[k].append(raytrace.render(sc, effects=eff, **size).stats["trace_s"])
    return {k: statistics.median(v) for k, v in t.items()}


def floor(folder, f):
    d = {"camera": {"position": [0, 1, 0], "look_at": [0, 0.8, -10], "fov": 40}, "ambient": 1.0,
         "materials": {"floor": {"kd_texture": "chk.png", "texture_scale": [50, 50], "texture_filter": f}},
         "objects": [{"name": "floor", "type": "quad", "material": "floor", "size": [400, 400],
                      "transforms": [{"rotate": [1, 0, 0], "degrees": -90}]}]}
    return raytrace.load_scene(d, base_dir=str(folder))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args(argv)
    box = raytrace.load_scene(str(ROOT / "scenes" / "cornell_box.toml"))
    g = timed({"on": (box, None), "off": (box, {"shadows_through_glass": False})}, a.rounds,
              width=256, height=256, spp=4)
    print(f"shadows_through_glass on/off (cornell_box 256², 4 spp): {g['on']:.3f} s / {g['off']:.3f} s = "
          f"{g['on'] / g['off']:.2f}")
    folder = pathlib.Path(tempfile.mkdtemp())
    ij = np.add.outer(np.arange(64) // 8, np.arange(64) // 8) % 2
    Image.fromarray(np.where(ij[..., None] == 0, 230, 26).repeat(3, 2).astype(np.uint8)).save(folder / "chk.png")
    names = ("bilinear", "nearest", "trilinear", "anisotropic")
    f = timed({n: (floor(folder, n), None) for n in names}, a.rounds, width=480, height=300, spp=1)
    for n in names:
        print(f"texture_filter {n:<12} {f[n]:.3f} s  {f[n] / f['bilinear']:.2f} × bilinear")
    return 0


if __name__ == "__main__":
    sys.exit(main())
