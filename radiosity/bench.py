"""``radiosity bench``: form-factor and solve throughput, and how they grow with the patch count.

For the classic Cornell box at several patch sizes it measures, in one process: patches, form-factor
pairs per second and rows per second, visibility rays per second (one per sample per non-zero
form factor), the form factors' memory (the dense matrix up to ``pipeline.DENSE_MAX_PATCHES``
patches, clustered form factors beyond), solve time and iterations, and the whole bake. It also
renders a dense bake at a fine patch size as the reference and reports each setting's relative
RMSE of linear radiance (same camera, same pixels) against it, with the time that setting took,
and whether the 20,000-patch bake met its one-minute target.
"""
from __future__ import annotations

import platform
import time

import numpy as np

DEFAULT_AREAS = (8000.0, 3000.0, 1800.0, 1000.0, 600.0, 300.0, 100.0)
TARGET_PATCHES, TARGET_S = 20000, 60.0   # issue 7: a 20,000-patch bake in under a minute


def add_bench_parser(sub):
    b = sub.add_parser("bench", help="form-factor and solve throughput against patch count",
                       description=__doc__.split("\n\n")[0])
    b.add_argument("scene", nargs="?", help="scene (default: the shipped cornell_box_classic.toml)")
    b.add_argument("--areas", type=float, nargs="+", default=list(DEFAULT_AREAS),
                   help="max patch areas to sweep (scene units²)")
    b.add_argument("--reference-area", type=float, default=300.0, help="patch area of the reference bake")
    b.add_argument("--size", type=int, default=128, help="width and height of the comparison renders")
    b.add_argument("--matrix", choices=("auto", "dense", "clustered"), default="auto",
                   help="form-factor storage for the sweep (the reference is always dense; default auto)")
    b.add_argument("--json", metavar="OUT.json", help="also write the figures as JSON")
    b.add_argument("--device", choices=("cpu", "cuda"))
    return b


def _render_bake(scene, sol, size, device):
    import raytrace
    from raytrace.radiosity_pass import baked_scene
    res = raytrace.render(baked_scene(scene, sol, direct=False), width=size, height=size, spp=1, device=device)
    return res.image


def run(scene_path=None, areas=DEFAULT_AREAS, reference_area=300.0, size=128, device=None, out=print,
        matrix="auto"):
    import raytrace
    from raytrace.scene import shipped_scene

    from .pipeline import solve
    scene = raytrace.load_scene(scene_path or shipped_scene("cornell_box_classic.toml"))
    for m in ("dense", "clustered"):  # compile the kernels first
        solve(scene, max_patch_area=max(areas), device=device, matrix=m)
    t0 = time.perf_counter()
    ref = solve(scene, max_patch_area=reference_area, device=device, matrix="dense")
    ref_s = time.perf_counter() - t0
    ref_img = _render_bake(scene, ref, size, device)
    out(f"reference: {ref.stats['patches']} patches, bake {ref_s:.2f} s")
    rows = []
    for a in areas:
        t0 = time.perf_counter()
        sol = solve(scene, max_patch_area=a, device=device, matrix=matrix)
        bake_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        img = _render_bake(scene, sol, size, device)
        render_s = time.perf_counter() - t1
        s = sol.stats
        n = s["patches"]
        F = sol.F
        nonzero = int((F > 0).sum()) if isinstance(F, np.ndarray) else int(F.near.nnz + (F.far > 0).sum())
        rmse = float(np.sqrt(np.mean((img - ref_img) ** 2)) / np.sqrt(np.mean(ref_img ** 2)))
        row = {"max_patch_area": a, "patches": n, "matrix": s["matrix"], "clusters": s["clusters"],
               "form_factor_s": s["form_factor_s"], "solve_s": s["solve_s"], "solver": s["solver"],
               "iterations": s["iterations"], "bake_s": bake_s, "render_s": render_s,
               "rows_per_s": n / s["form_factor_s"], "form_factors_nonzero": nonzero,
               "visibility_rays_per_s": nonzero * s["samples"] / s["form_factor_s"],
               "form_factor_mib": s["form_factor_mib"], "dense_matrix_mib": n * n * 8 / 2 ** 20,
               "rel_rmse_vs_reference": rmse}
        rows.append(row)
        kind = "dense" if s["matrix"] == "dense" else f"clustered ({s['clusters']} clusters)"
        out(f"area {a:>7g}: {n:>6} patches, {kind}: form factors {s['form_factor_s']:6.2f} s "
            f"({row['rows_per_s']:8.0f} rows/s, {row['visibility_rays_per_s'] / 1e6:5.2f} M visibility rays/s, "
            f"{row['form_factor_mib']:.0f} MiB; dense {row['dense_matrix_mib']:.0f} MiB), "
            f"solve {s['solve_s']:.3f} s ({s['solver']}), bake {bake_s:.2f} s + render {render_s:.2f} s, "
            f"rel. RMSE {rmse:.4f}")
    big = [r for r in rows if r["patches"] >= TARGET_PATCHES]
    target = None
    if big:
        r = min(big, key=lambda r: r["patches"])
        target = {"patches": r["patches"], "bake_s": r["bake_s"], "met": r["bake_s"] < TARGET_S}
        out(f"target: {r['patches']} patches baked in {r['bake_s']:.1f} s "
            f"({'meets' if target['met'] else 'misses'} the {TARGET_S:g} s target for {TARGET_PATCHES} patches)")
    return {"machine": platform.machine(), "scene": scene.source, "reference_patches": ref.stats["patches"],
            "reference_bake_s": ref_s, "results": rows, "target_20k": target}


def run_bench(args) -> int:
    res = run(args.scene, args.areas, args.reference_area, args.size, args.device, matrix=args.matrix)
    if args.json:
        from raytrace.film import write_json
        write_json(args.json, res)
    return 0
