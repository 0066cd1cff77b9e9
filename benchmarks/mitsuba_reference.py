"""Our radiosity bake against an independent converged reference: Mitsuba 3's ``path`` integrator.

    pip install ".[peer]"            # or: pip install mitsuba
    python benchmarks/mitsuba_reference.py [--size 96] [--spp 4096] [--reference REF.npy]
                                           [--areas 8000 3000 1800] [--json OUT.json]

Renders the classic Cornell box (``scenes/cornell_box_classic.toml``: all diffuse, lit by its area
light) with Mitsuba ``scalar_rgb`` ``path`` (unbounded depth, Russian roulette from depth 5) at
``--size``² and ``--spp`` from the scene's camera, in ``--chunks`` passes with different seeds,
and saves the linear radiance as ``.npy`` (``--reference``; an existing file is loaded instead
unless ``--rerender``), with ``.var.npy`` beside it: the per-pixel variance of the mean, from the
spread of the passes, which gives the reference's own noise as a relative RMSE.

Then, for each ``--areas`` max patch area, it bakes our radiosity (``radiosity.solve``, the
defaults of ``radiosity bench``) and renders the bake alone from the same camera, as ``radiosity
bench`` does (``radiosity.two_pass.baked_scene(..., direct=False)``: the baked radiance B/π,
no lights, no ambient, no exposure), and reports the relative RMSE of linear radiance
sqrt(mean((ours − ref)²)) / sqrt(mean(ref²)):

* ``1 spp, all``: exactly the bench's measure (one ray through each pixel centre, every pixel),
  and ``1 spp, no emitter`` (the pixels below);
* ``16 spp, all``: our render box-filtered like Mitsuba's pixels (16 jittered samples);
* ``16 spp, no emitter``: pixels that see the emitter, or whose neighbours do, left out
  (``radiosity.tools.reference.emitter_free_pixels``, the pixels ``radiosity bench`` compares). The
  panel's radiance is ~40× the walls', so in the other two measures the emitter's outline pixels
  carry much of the figure; with it, the mean of ours over the reference's (no emitter, 16 spp),
  which shows a bias in brightness apart from the pixel-to-pixel error.

Conversion: the same triangles (``Scene.objects``), two-sided ``diffuse`` with reflectance ``kd``
(the radiosity ρ), the panel an ``area`` emitter of radiance ``emission`` (our emission is
radiance L and the radiosity emitter's exitance πL, the same Lambertian emitter), the same
perspective camera (vertical fov), a box pixel filter. Mitsuba is imported lazily; nothing in the
package or tests imports this script.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import mitsuba_peer as peer  # noqa: E402  (adds the repository root to sys.path)


def mitsuba_reference(scene, size, spp, chunks, out=print):
    mi = peer.import_mitsuba("scalar_rgb")
    per = max(1, spp // chunks)
    ms, load_s, _, _ = peer.to_mitsuba(mi, scene, size, size, per, point_scale=1.0)
    integ = mi.load_dict({"type": "path", "max_depth": -1})
    passes = []
    t0 = time.perf_counter()
    for k in range(chunks):
        passes.append(np.array(mi.render(ms, integrator=integ, spp=per, seed=1000 + k), np.float64))
        out(f"  mitsuba pass {k + 1}/{chunks}: {per} spp, {time.perf_counter() - t0:.1f} s", flush=True)
    p = np.stack(passes)
    ref = p.mean(axis=0)
    # the variance of the mean, per pixel: the passes' spread around it over the number of passes
    var = p.var(axis=0, ddof=1) / chunks if chunks > 1 else None
    info = {"spp": per * chunks, "chunks": chunks, "seconds": time.perf_counter() - t0, "load_s": load_s,
            "mitsuba_version": mi.__version__, "variant": mi.variant(),
            "integrator": "path, max_depth -1 (Russian roulette from depth 5)"}
    return ref.astype(np.float32), var, info


def noise(ref, var, mask=None):
    """The reference's own noise as a relative RMSE: sqrt(mean(var)) / sqrt(mean(ref²))."""
    if var is None:
        return None
    if mask is not None:
        ref, var = ref[mask], var[mask]
    return float(np.sqrt(np.mean(var)) / np.sqrt(np.mean(np.asarray(ref, np.float64) ** 2)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", help="scene (default: the shipped cornell_box_classic.toml)")
    ap.add_argument("--size", type=int, default=96, help="image width and height (default 96, as radiosity bench)")
    ap.add_argument("--spp", type=int, default=4096, help="Mitsuba samples per pixel (default 4096)")
    ap.add_argument("--chunks", type=int, default=8, help="Mitsuba passes (different seeds) for the noise estimate")
    ap.add_argument("--reference", default="mitsuba_reference.npy",
                    help="the reference .npy: loaded if it exists (and matches --size), else rendered and saved")
    ap.add_argument("--rerender", action="store_true", help="render the reference even if the file exists")
    ap.add_argument("--areas", type=float, nargs="*", default=[8000.0, 3000.0, 1800.0],
                    help="max patch areas of our bakes (scene units²)")
    ap.add_argument("--json", metavar="OUT.json", help="also write the figures as JSON")
    args = ap.parse_args(argv)
    if min(args.size, args.spp, args.chunks) < 1:
        ap.error("--size, --spp and --chunks must be ≥ 1")

    import raytrace
    from raytrace.render.film import write_json
    from radiosity.two_pass import baked_scene
    from raytrace.scene.model import shipped_scene

    from radiosity.tools.reference import emitter_free_pixels
    from radiosity.pipeline import solve

    scene = raytrace.load_scene(args.scene or shipped_scene("cornell_box_classic.toml"))
    S = args.size
    info, var = None, None
    var_path = os.path.splitext(args.reference)[0] + ".var.npy"
    if os.path.isfile(args.reference) and not args.rerender:
        ref = np.load(args.reference)
        if ref.shape != (S, S, 3):
            sys.exit(f"error: {args.reference} is {ref.shape}, not ({S}, {S}, 3): use --rerender")
        print(f"reference: loaded {args.reference}")
        if os.path.isfile(var_path):
            var = np.load(var_path)
        meta = args.reference + ".json"
        if os.path.isfile(meta):
            import json
            with open(meta) as fh:
                info = json.load(fh)
    else:
        print(f"reference: Mitsuba path, {S}x{S}, {args.spp} spp in {args.chunks} passes")
        ref, var, info = mitsuba_reference(scene, S, args.spp, args.chunks)
        np.save(args.reference, ref)
        if var is not None:
            np.save(var_path, var.astype(np.float32))
        write_json(args.reference + ".json", info)
        print(f"reference: {info['seconds']:.1f} s, saved {args.reference}")
    ref = ref.astype(np.float64)
    mask = emitter_free_pixels(scene, S)   # the same pixels radiosity bench compares
    ref_noise = {"all": noise(ref, var), "no_emitter": noise(ref, var, mask)}
    if var is not None:
        print(f"reference noise (rel. RMSE of the mean, from its passes): all {ref_noise['all']:.4f}, "
              f"no emitter {ref_noise['no_emitter']:.4f}")

    def measures(img1, img16):
        return {"rel_rmse_1spp_all": peer.rel_rmse(img1, ref), "rel_rmse_1spp_no_emitter": peer.rel_rmse(img1, ref, mask),
                "rel_rmse_16spp_all": peer.rel_rmse(img16, ref),
                "mean_ratio_16spp_no_emitter": float(np.mean(img16[mask]) / np.mean(ref[mask])),
                "rel_rmse_16spp_no_emitter": peer.rel_rmse(img16, ref, mask)}

    warm = baked_scene(scene, solve(scene, max_patch_area=8000.0), direct=False)  # compile the kernels first
    for n in (1, 16):
        raytrace.render(warm, width=8, height=8, spp=n)
    rows = []
    print(f"{'max patch area':>14} {'patches':>8} {'bake s':>8} {'render s':>9} {'1 spp, all':>11} "
          f"{'1 spp, no emitter':>18} {'16 spp, all':>12} {'16 spp, no emitter':>19} {'mean ours/ref':>14}")
    for a in args.areas:
        t0 = time.perf_counter()
        sol = solve(scene, max_patch_area=a)
        bake_s = time.perf_counter() - t0
        bs = baked_scene(scene, sol, direct=False)
        t1 = time.perf_counter()
        img1 = raytrace.render(bs, width=S, height=S, spp=1).image
        render_s = time.perf_counter() - t1
        img16 = raytrace.render(bs, width=S, height=S, spp=16).image
        row = {"max_patch_area": a, "patches": sol.stats["patches"], "bake_s": bake_s, "render_1spp_s": render_s,
               **measures(img1, img16)}
        rows.append(row)
        print(f"{a:>14g} {row['patches']:>8} {bake_s:8.2f} {render_s:9.2f} {row['rel_rmse_1spp_all']:11.4f} "
              f"{row['rel_rmse_1spp_no_emitter']:18.4f} "
              f"{row['rel_rmse_16spp_all']:12.4f} {row['rel_rmse_16spp_no_emitter']:19.4f} "
              f"{row['mean_ratio_16spp_no_emitter']:14.4f}", flush=True)
    res = {"machine": platform.machine(), "cores": os.cpu_count(), "scene": scene.source, "size": S,
           "reference": {"file": os.path.abspath(args.reference), **(info or {}), "noise_rel_rmse": ref_noise},
           "no_emitter_pixels": int(mask.sum()), "results": rows}
    if args.json:
        write_json(args.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
