"""Benchmark: whole renders, and how their time grows with resolution, triangles and depth.

    python benchmarks/render_scaling.py

Prints, for the default scene (the Cornell box with a mirror and a glass sphere): 512×512 at 1 and
16 spp; time against resolution (128² … 1024², 1 spp); against triangle count (the spheres'
tessellation, 1e3 … 1e6 triangles in the scene, 256², 1 spp); and against max_depth (0 … 8).
Kernels are compiled before timing; each figure is the best of 2 runs.
"""
from __future__ import annotations

import time

import raytrace
from raytrace.scene.model import shipped_scene


def best(scene, n=2, **kw):
    raytrace.render(scene, width=8, height=8, **{k: v for k, v in kw.items() if k not in ("width", "height")})
    out = None
    for _ in range(n):
        t = time.perf_counter()
        r = raytrace.render(scene, **kw)
        dt = time.perf_counter() - t
        if out is None or dt < out[0]:
            out = (dt, r.stats)
    return out


def tessellated(rings):
    import tomllib
    with open(shipped_scene("cornell_box.toml"), "rb") as fh:
        d = tomllib.load(fh)
    for o in d["objects"]:
        if o["type"] == "uv_sphere":
            o["rings"], o["segments"] = rings, 2 * rings
    return raytrace.load_scene(d, base_dir=None)


def main():
    scene = raytrace.load_scene(shipped_scene("cornell_box.toml"))
    print("default scene, 512x512:")
    for spp in (1, 16):
        t, s = best(scene, width=512, height=512, spp=spp)
        print(f"  {spp:>2} spp: {t:6.2f} s, {s['rays_total'] / 1e6:6.2f} M rays, {s['rays_total'] / s['trace_s'] / 1e6:5.2f} Mrays/s")
    print("resolution (1 spp):")
    for side in (128, 256, 512, 1024):
        t, s = best(scene, width=side, height=side, spp=1)
        print(f"  {side:>4}²: {t:6.3f} s (trace {s['trace_s']:.3f} s)")
    print("triangles (256², 1 spp):")
    for rings in (16, 64, 256, 512):
        sc = tessellated(rings)
        t, s = best(sc, width=256, height=256, spp=1)
        print(f"  {sc.triangle_count:>8} triangles: {t:6.3f} s (build {s['build_s']:.3f} s, trace {s['trace_s']:.3f} s)")
    print("max_depth (256², 1 spp):")
    for depth in (0, 1, 2, 4, 8):
        t, s = best(scene, width=256, height=256, spp=1, max_depth=depth)
        print(f"  depth {depth}: {t:6.3f} s, {s['rays_total']:>8} rays")


if __name__ == "__main__":
    main()
