"""Benchmark: render time with the planned effect set against every effect forced on.

    python benchmarks/effects_bench.py [--size 256] [--spp 4] [--repeat 3]

Both settings run in the same process, interleaved, best of ``--repeat``; the ratio is what counts
(machine noise cancels). Kernels are compiled before timing.
"""
from __future__ import annotations

import argparse
import time

import raytrace
from raytrace.tools.effect_scenes import FAMILY
from raytrace.render.effects import KERNEL_EFFECTS
from raytrace.scene.model import shipped_scene

ALL_ON = {k: True for k in KERNEL_EFFECTS if k != "baked"}


def best(scene, repeat, **kw):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        r = raytrace.render(scene, **kw)
        times.append(time.perf_counter() - t)
    return min(times), r.stats


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    scenes = {name: s for name, (s, _) in FAMILY.items()}
    scenes["cornell_box"] = shipped_scene("cornell_box.toml")
    scenes["cornell_box_classic"] = shipped_scene("cornell_box_classic.toml")
    kw = dict(width=a.size, height=a.size, spp=a.spp)
    print(f"{'scene':<20} {'planned s':>10} {'all-on s':>10} {'ratio':>7}  rays planned / all-on   effects on")
    for name, scene in scenes.items():
        raytrace.render(scene, width=8, height=8, spp=a.spp)            # compile both variants first
        raytrace.render(scene, width=8, height=8, spp=a.spp, effects=ALL_ON)
        tp, sp = best(scene, a.repeat, **kw)
        tf, sf = best(scene, a.repeat, effects=ALL_ON, **kw)
        on = [k for k, v in sp["effects"].items() if isinstance(v, dict) and v.get("on")]
        print(f"{name:<20} {tp:10.3f} {tf:10.3f} {tf / tp:7.2f}  {sp['rays_total']:>9} / {sf['rays_total']:<9}  "
              f"{', '.join(on)}")


if __name__ == "__main__":
    main()
