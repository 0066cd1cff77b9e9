"""What the path tracer of the shipped reference needs for a given error: a samples-per-pixel sweep.

    pip install ".[peer]"            # or: pip install mitsuba
    python benchmarks/path_sweep.py [--spp 1 2 4 ... 512] [--repeat 2]
                                    [--out radiosity/data/reference/cornell_box_classic_path_96_sweep.json]

Renders the classic Cornell box with the renderer and settings that made the shipped reference
(``radiosity/data/reference/cornell_box_classic_path_96.npz``: Mitsuba 3 ``scalar_rgb`` ``path``,
unbounded depth, 96×96, box-filtered pixels; ``benchmarks/mitsuba_reference.py``) at each
``--spp``, with seeds the reference did not use, and records each image's relative RMSE against the
shipped reference over the pixels ``radiosity bench`` compares (no emitter pixels,
``radiosity.tools.reference.emitter_free_pixels``) and the render's seconds: this process's CPU
seconds over the cores (Mitsuba renders on every core), what its wall seconds are on an idle
machine; on a shared one the wall seconds (kept too) vary with the other load. The scene is loaded
once beforehand and rendered once at 1 spp to warm up; each spp is rendered ``--repeat`` times
with different seeds, the least seconds and the mean error kept.

Then it fits the two laws ``radiosity bench`` uses to turn a bake's error into the path tracer's
time for it (``radiosity.tools.reference.path_seconds_for``), by least squares:

* error² = noise² + c / spp: Monte Carlo noise falls as 1/√spp, and ``noise`` is what remains at
  infinite spp, the shipped reference's own noise (the two images are independent);
* seconds = s0 + s1 · spp (relative residuals, as for the error).

The JSON keeps the sweep, both fits and the machine, and is written atomically.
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

DEFAULT_SPP = (1, 2, 4, 8, 16, 32, 64, 128, 256, 512)
DEFAULT_OUT = os.path.join(peer.ROOT, "radiosity", "data", "reference", "cornell_box_classic_path_96_sweep.json")


def fit(rows):
    """The least-squares fits of error² = noise² + c/spp and seconds = s0 + s1·spp over ``rows``."""
    spp = np.array([r["spp"] for r in rows], np.float64)
    e2 = np.array([r["rel_rmse"] for r in rows], np.float64) ** 2
    sec = np.array([r["seconds"] for r in rows], np.float64)
    # weights 1/e²: every row counts alike in relative terms (the low-spp rows would otherwise decide)
    A = np.stack([np.ones_like(spp), 1.0 / spp], axis=1) / e2[:, None]
    (n2, c), *_ = np.linalg.lstsq(A, e2 / e2, rcond=None)
    (s0, s1), *_ = np.linalg.lstsq(np.stack([np.ones_like(spp), spp], axis=1) / sec[:, None], sec / sec, rcond=None)
    pred = np.sqrt(np.maximum(n2 + c / spp, 0.0))
    worst = float(np.max(np.abs(pred / np.sqrt(e2) - 1.0)))
    return {"error": {"law": "rel_rmse^2 = noise^2 + c / spp", "noise": float(np.sqrt(max(n2, 0.0))), "c": float(c),
                      "largest_relative_misfit": worst},
            "seconds": {"law": "seconds = s0 + s1 * spp", "s0": float(s0), "s1": float(s1)}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spp", type=int, nargs="+", default=list(DEFAULT_SPP), help="samples per pixel to sweep")
    ap.add_argument("--repeat", type=int, default=2, help="renders per spp, different seeds (default 2)")
    ap.add_argument("--out", default=DEFAULT_OUT, help="the JSON to write (default: beside the shipped reference)")
    args = ap.parse_args(argv)
    if min(args.spp) < 1 or args.repeat < 1:
        ap.error("--spp and --repeat must be ≥ 1")

    import raytrace
    from radiosity.tools.reference import PATH_REFERENCE, emitter_free_pixels, path_reference
    from raytrace.render.film import write_json
    from raytrace.scene.model import shipped_scene

    ref, info = path_reference()
    size = ref.shape[0]
    scene = raytrace.load_scene(shipped_scene("cornell_box_classic.toml"))
    mask = emitter_free_pixels(scene, size)
    mi = peer.import_mitsuba(info["variant"])
    ms, load_s, _, _ = peer.to_mitsuba(mi, scene, size, size, 1, point_scale=1.0)
    integ = mi.load_dict({"type": "path", "max_depth": -1})
    mi.render(ms, integrator=integ, spp=1, seed=1)   # warm-up
    cores = os.cpu_count() or 1
    rows, seed = [], 50000   # the reference used seeds 1000 + pass
    for spp in args.spp:
        secs, walls, errs = [], [], []
        for _ in range(args.repeat):
            seed += 1
            t0, c0 = time.perf_counter(), time.process_time()
            img = np.array(mi.render(ms, integrator=integ, spp=spp, seed=seed), np.float64)
            walls.append(time.perf_counter() - t0)
            secs.append((time.process_time() - c0) / cores)
            errs.append(peer.rel_rmse(img, ref, mask))
        row = {"spp": spp, "seconds": min(secs), "wall_s": min(walls), "rel_rmse": float(np.mean(errs)),
               "rel_rmse_each": errs}
        rows.append(row)
        print(f"{spp:>6} spp: {row['seconds']:7.3f} s (wall {row['wall_s']:7.3f} s), "
              f"rel. RMSE {row['rel_rmse']:.4f}", flush=True)
    f = fit(rows)
    print(f"fit: rel_rmse² = {f['error']['noise']:.4f}² + {f['error']['c']:.4g}/spp "
          f"(largest misfit {f['error']['largest_relative_misfit']:.1%}); "
          f"seconds = {f['seconds']['s0']:.4f} + {f['seconds']['s1']:.5f}·spp")
    res = {"reference": os.path.basename(PATH_REFERENCE),
           "renderer": f"Mitsuba {mi.__version__} {mi.variant()} path, max_depth -1, {size}x{size}, box filter",
           "pixels": "no emitter pixels (radiosity.tools.reference.emitter_free_pixels), "
                     f"{int(mask.sum())} of {mask.size}",
           "machine": platform.machine(), "cores": os.cpu_count(), "load_s": load_s,
           "made_by": "python benchmarks/path_sweep.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "date": time.strftime("%Y-%m-%d", time.gmtime()),
           "timing": f"seconds: process CPU seconds of one render over {cores} cores (wall_s: its wall seconds), "
                     f"least of {args.repeat}, the scene loaded and warmed up beforehand",
           "sweep": rows, "fit": f}
    write_json(args.out, res)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
