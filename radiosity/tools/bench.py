"""``radiosity bench``: form-factor and solve throughput, and how they grow with the patch count.

For the classic Cornell box at several patch sizes it measures, in one process: patches, form-factor
pairs per second and rows per second, visibility rays per second (one per sample per pair of
patches with a non-zero form factor, dense; per non-zero form factor that shaft culling left
traced, clustered), the form factors' memory (the dense matrix up to
``pipeline.DENSE_MAX_PATCHES`` patches, clustered form factors beyond), solve time and iterations,
and the whole bake. It also renders a dense bake at a fine patch size as the reference and reports
each setting's relative RMSE of linear radiance (same camera, same pixels) against it, with the
time that setting took, and whether the 20,000-patch bake met its one-minute target. For the
shipped classic box it also compares with the shipped path-traced reference (Mitsuba 3, 8192 spp):
the bake alone, the split render (indirect light baked, direct light per pixel) and the
final-gather render (``GATHER_RENDER``), emitter pixels left out, and whether either reached 1.3 %
in 3.3 s (bake + render); and for each bake alone the seconds that path tracer needs for the same
error, from the shipped spp sweep (``radiosity.tools.reference.path_seconds_for``), with their ratio
to the bake's seconds (above 1: the bake is sooner). Both are CPU seconds over the cores
(``bake_cpu_s``; the sweep's ``seconds``): on an idle machine the wall seconds of work on every
core, and comparable on a shared one, where wall seconds are not.
"""
from __future__ import annotations

import os
import platform
import tempfile
import time

import numpy as np

import raytrace
from radiosity import vertex_bake
from radiosity.baking import bake_mesh, preview_scene
from radiosity.hierarchy.solve import solve_hierarchical
from radiosity.pipeline import diffuse_objects, solve
from radiosity.tools.reference import emitter_free_pixels, path_reference, path_seconds_for, path_sweep
from radiosity.two_pass import baked_scene
from raytrace.render.film import write_json
from raytrace.scene.model import shipped_scene, with_shadow_samples
from raytrace.tools import cli_args

DEFAULT_AREAS = (8000.0, 3000.0, 1800.0, 1400.0, 1000.0, 600.0, 300.0, 100.0)
#: the refinement thresholds (``--error``) of the hierarchical rows
DEFAULT_HIERARCHICAL = (0.02, 0.01, 0.005)
TARGET_PATCHES, TARGET_S = 20000, 60.0   # the target: a 20,000-patch bake in under a minute


def add_bench_parser(sub):
    b = sub.add_parser("bench", help="form-factor and solve throughput against patch count",
                       description=__doc__.split("\n\n")[0])
    b.add_argument("scene", nargs="?", help="scene (default: the shipped cornell_box_classic.toml)")
    b.add_argument("--areas", type=float, nargs="+", default=list(DEFAULT_AREAS),
                   help="max patch areas to sweep (scene units²)")
    b.add_argument("--reference-area", type=float, default=300.0, help="patch area of the reference bake")
    b.add_argument("--size", type=int, default=128, help="width and height of the comparison renders")
    b.add_argument("--samples", type=int, default=4,
                   help="form-factor sample points per patch in the sweep (the reference keeps 4; default 4)")
    b.add_argument("--matrix", choices=("auto", "dense", "clustered"), default="auto",
                   help="form-factor storage for the sweep (the reference is always dense; default auto)")
    b.add_argument("--hierarchical", type=float, nargs="*", default=list(DEFAULT_HIERARCHICAL), metavar="E",
                   help="also bake with --method hierarchical at these --error thresholds, rows of their own "
                        "(default 0.02 0.01 0.005; none: no such rows)")
    b.add_argument("--json", metavar="OUT.json", help="also write the figures as JSON")
    cli_args.add_device(b)
    cli_args.add_threads(b)
    cli_args.add_quiet(b, "print no table (write it with --json)")
    return b


TARGET_RMSE, TARGET_RMSE_S = 0.013, 3.3   # the target: 1.3 % relative RMSE against a converged reference in 3.3 s
REFERENCE_SPP = 16                       # our renders against the path-traced reference: box-filtered pixels
#: The bake alone drawn for its error against the reference: its per-vertex colours are fixed, so
#: what samples per pixel add is only a finer box filter, like the reference's 8192; at 16 spp the
#: drawing's own pixel noise was 1.4 % of the hierarchical bake's 3.1 % (the same mesh at 256 spp:
#: 2.75 %), so the figure measured the drawing as much as the bake.
BAKE_DRAW_SPP = 256
#: The final-gather render against the path-traced reference: camera samples per pixel, samples per
#: area light at each, gather rays at each (docs/performance.md: the choice within 3.3 s).
GATHER_RENDER = {"spp": 32, "light_samples": 8, "gather": 32}


def _render_bake(scene, sol, size, device):
    res = raytrace.render(baked_scene(scene, sol, direct=False), width=size, height=size, spp=1, device=device)
    return res.image


def _against_path(scene, sol, ref, mask, device):
    """Relative RMSE (emitter pixels left out) against the path-traced reference of the bake alone,
    the split render (bake of emission + indirect light, direct light from the area lights per
    pixel) and the final-gather render (``GATHER_RENDER``), with the two renders' seconds."""
    size = ref.shape[0]
    err = lambda img: float(np.sqrt(np.mean((img[mask] - ref[mask]) ** 2) / np.mean(ref[mask] ** 2)))  # noqa: E731
    ratio = lambda img: float(img[mask].mean() / ref[mask].mean())  # noqa: E731
    bake = raytrace.render(baked_scene(scene, sol, direct=False), width=size, height=size, spp=BAKE_DRAW_SPP,
                           device=device).image
    t0 = time.perf_counter()
    split = raytrace.render(baked_scene(scene, sol, split=True), width=size, height=size, spp=REFERENCE_SPP,
                            gather=0, device=device).image
    split_s = time.perf_counter() - t0
    g = GATHER_RENDER
    t0 = time.perf_counter()
    gs = with_shadow_samples(baked_scene(scene, sol, gather=True), g["light_samples"])
    gathered = raytrace.render(gs, width=size, height=size, spp=g["spp"], gather=g["gather"], device=device).image
    gather_s = time.perf_counter() - t0
    return {"rel_rmse_bake": err(bake), "rel_rmse_split": err(split), "split_render_s": split_s,
            "mean_ratio_split": ratio(split), "rel_rmse_gather": err(gathered), "gather_render_s": gather_s,
            "mean_ratio_gather": ratio(gathered)}


def _cpu_s(c0):
    """This process's CPU seconds since ``c0`` (``time.process_time``) over the cores: the wall
    seconds on an idle machine of work that keeps every core busy, and what the path tracer's
    sweep records, so that the two compare on a shared machine too."""
    return (time.process_time() - c0) / (os.cpu_count() or 1)


def _path_time(pr, bake_s, sweep):
    """Add to ``pr`` (a row's ``path_reference``) the path tracer's spp and seconds for the bake
    alone's error (None below the sweep's noise floor, seconds on the sweep's machine), their ratio
    to ``bake_s`` (the bake's CPU seconds over the cores, as the sweep's are; the ratio of the CPU
    seconds themselves) and whether the sweep's fit was extrapolated; returns the text for the
    row's line."""
    need = path_seconds_for(pr["rel_rmse_bake"], sweep)
    pr["path_tracer_spp"] = pr["path_tracer_s"] = pr["path_tracer_ratio"] = None
    pr["path_tracer_extrapolated"] = None
    if need is None:
        return "path tracer: never (below the reference's noise)"
    # CPU seconds against CPU seconds where this machine has other cores than the sweep's
    ratio = need["seconds"] * sweep["cores"] / (bake_s * (os.cpu_count() or 1))
    pr.update(path_tracer_spp=need["spp"], path_tracer_s=need["seconds"], path_tracer_ratio=ratio,
              path_tracer_extrapolated=need["extrapolated"])
    return (f"path tracer for this error {need['seconds']:.2f} s ({need['spp']:.0f} spp"
            f"{', extrapolated' if need['extrapolated'] else ''}), {pr['path_tracer_ratio']:.2f}× the bake's "
            f"{bake_s:.2f} s (CPU seconds over the cores, both)")


def _render_mesh(scene, sol, size, spp, device, mesh=None):
    """The bake alone as ``radiosity bake --preview`` draws it: the vertex-coloured mesh
    (``mesh``, default :func:`radiosity.baking.bake_mesh`), Gouraud-interpolated radiance, from the
    scene's camera."""
    verts, faces, values = mesh or bake_mesh(scene, sol)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "bake.ply")
        vertex_bake.write_baked_mesh(path, verts, faces, values, vertex_bake.to_display(values))
        return raytrace.render(preview_scene(scene, path), width=size, height=size, spp=spp, device=device).image


def hierarchical_rows(scene, errors, ref_img, path_ref, mask, device, out, sweep=None):
    """Rows of hierarchical bakes (``--method hierarchical --error E``, its default samples): elements,
    links, time (the solve and the bake mesh with its vertex gather), the
    bake's relative RMSE against the reference bake and, with the path-traced reference, of the
    bake alone against it (emitter pixels left out) beside the uniform rows' ``rel_rmse_bake``."""
    rows = []
    objects = diffuse_objects(scene)
    for e in errors:
        t0, c0 = time.perf_counter(), time.process_time()
        sol = solve_hierarchical(scene, error=e, device=device, objects=objects)
        mesh = bake_mesh(scene, sol)
        bake_s, bake_cpu_s = time.perf_counter() - t0, _cpu_s(c0)
        s = sol.stats
        img = _render_mesh(scene, sol, ref_img.shape[0], 1, device, mesh)
        rmse = float(np.sqrt(np.mean((img - ref_img) ** 2)) / np.sqrt(np.mean(ref_img ** 2)))
        row = {"method": "hierarchical", "error": e, "elements": s["elements"], "links": s["links"],
               "levels": s["levels"], "refinements": s["refinements"], "link_mib": s["link_mib"],
               "form_factor_s": s["form_factor_s"], "solve_s": s["solve_s"], "vertex_gather_s": s["vertex_gather_s"],
               "bake_s": bake_s,
               "bake_cpu_s": bake_cpu_s, "rel_rmse_vs_reference": rmse}
        line = (f"hierarchical --error {e:g}: {s['elements']:>6} elements, {s['links']} links, {s['levels']} levels, "
                f"{s['link_mib']:.1f} MiB of links: links {s['form_factor_s']:.2f} s, solve {s['solve_s']:.3f} s, "
                f"vertex gather {s['vertex_gather_s']:.2f} s, "
                f"bake {bake_s:.2f} s, rel. RMSE {rmse:.4f}")
        if path_ref is not None:
            bake = _render_mesh(scene, sol, path_ref.shape[0], BAKE_DRAW_SPP, device, mesh)
            row["path_reference"] = {"rel_rmse_bake": float(np.sqrt(np.mean((bake[mask] - path_ref[mask]) ** 2)
                                                                    / np.mean(path_ref[mask] ** 2)))}
            line += f"; against path tracing, bake alone {row['path_reference']['rel_rmse_bake']:.4f}"
            line += "; " + _path_time(row["path_reference"], bake_cpu_s, sweep or path_sweep())
        rows.append(row)
        out(line)
    return rows


def run(scene_path=None, areas=DEFAULT_AREAS, reference_area=300.0, size=128, device=None, out=print,
        matrix="auto", samples=4, hierarchical=DEFAULT_HIERARCHICAL):
    scene = raytrace.load_scene(scene_path or shipped_scene("cornell_box_classic.toml"))
    for m in ("dense", "clustered"):  # compile the kernels first
        solve(scene, max_patch_area=max(areas), device=device, matrix=m)
    t0 = time.perf_counter()
    ref = solve(scene, max_patch_area=reference_area, device=device, matrix="dense")
    ref_s = time.perf_counter() - t0
    ref_img = _render_bake(scene, ref, size, device)
    out(f"reference: {ref.stats['patches']} patches, bake {ref_s:.2f} s")
    path_ref = path_info = mask = sweep = None
    if scene_path is None:   # the shipped classic box: also against the shipped path-traced reference
        path_ref, path_info = path_reference()
        sweep = path_sweep()
        mask = emitter_free_pixels(scene, path_ref.shape[0], device)
        out(f"path-traced reference: {path_info['made_by']}; {int(mask.sum())} of {mask.size} pixels "
            f"see no emitter; its own noise there {path_info['noise'].split('; ')[-1]}")
        fe, ft = sweep["fit"]["error"], sweep["fit"]["seconds"]
        out(f"its path tracer's spp sweep ({sweep['date']}, {sweep['cores']} cores): error² = {fe['noise']:.4f}² + "
            f"{fe['c']:.3f}/spp, seconds = {ft['s0']:.3f} + {ft['s1']:.4f}·spp")
    rows = []
    for a in areas:
        t0, c0 = time.perf_counter(), time.process_time()
        sol = solve(scene, max_patch_area=a, device=device, matrix=matrix, samples=samples)
        bake_s, bake_cpu_s = time.perf_counter() - t0, _cpu_s(c0)
        t1 = time.perf_counter()
        img = _render_bake(scene, sol, size, device)
        render_s = time.perf_counter() - t1
        s = sol.stats
        n = s["patches"]
        F = sol.F
        dense = isinstance(F, np.ndarray)
        nonzero = int((F > 0).sum()) if dense else int(F.near.nonzero + (F.far > 0).sum())
        # rays cast: the dense kernel casts one per sample for both F_ij and F_ji; shaft-culled
        # cluster pairs cast none
        traced = int(np.triu((F > 0) | (F.T > 0), 1).sum()) if dense else F.nonzero_with_rays()
        rmse = float(np.sqrt(np.mean((img - ref_img) ** 2)) / np.sqrt(np.mean(ref_img ** 2)))
        row = {"max_patch_area": a, "patches": n, "matrix": s["matrix"], "clusters": s["clusters"],
               "form_factor_s": s["form_factor_s"], "solve_s": s["solve_s"], "solver": s["solver"],
               "iterations": s["iterations"], "bake_s": bake_s, "render_s": render_s,
               "rows_per_s": n / s["form_factor_s"], "form_factors_nonzero": nonzero,
               "visibility_rays_per_s": traced * s["samples"] / s["form_factor_s"],
               "form_factor_mib": s["form_factor_mib"], "dense_matrix_mib": n * n * 8 / 2 ** 20,
               "bake_cpu_s": bake_cpu_s, "rel_rmse_vs_reference": rmse}
        if path_ref is not None:
            row["path_reference"] = _against_path(scene, sol, path_ref, mask, device)
        rows.append(row)
        kind = "dense" if s["matrix"] == "dense" else f"clustered ({s['clusters']} clusters)"
        out(f"area {a:>7g}: {n:>6} patches, {kind}: form factors {s['form_factor_s']:6.2f} s "
            f"({row['rows_per_s']:8.0f} rows/s, {row['visibility_rays_per_s'] / 1e6:5.2f} M visibility rays/s, "
            f"{row['form_factor_mib']:.0f} MiB; dense {row['dense_matrix_mib']:.0f} MiB), "
            f"solve {s['solve_s']:.3f} s ({s['solver']}), bake {bake_s:.2f} s + render {render_s:.2f} s, "
            f"rel. RMSE {rmse:.4f}")
        if path_ref is not None:
            pr = row["path_reference"]
            out(f"        against path tracing (no emitter pixels): bake alone {pr['rel_rmse_bake']:.4f}, "
                f"split (direct per pixel) {pr['rel_rmse_split']:.4f} in {bake_s + pr['split_render_s']:.2f} s "
                f"(mean ours/reference {pr['mean_ratio_split']:.3f}), final gather {pr['rel_rmse_gather']:.4f} in "
                f"{bake_s + pr['gather_render_s']:.2f} s (mean {pr['mean_ratio_gather']:.3f}); "
                + _path_time(pr, bake_cpu_s, sweep))
    hier = hierarchical_rows(scene, hierarchical or (), ref_img, path_ref, mask, device, out, sweep)
    big = [r for r in rows if r["patches"] >= TARGET_PATCHES]
    target = None
    if big:
        r = min(big, key=lambda r: r["patches"])
        target = {"patches": r["patches"], "bake_s": r["bake_s"], "met": r["bake_s"] < TARGET_S}
        out(f"target: {r['patches']} patches baked in {r['bake_s']:.1f} s "
            f"({'meets' if target['met'] else 'misses'} the {TARGET_S:g} s target for {TARGET_PATCHES} patches)")
    return {"machine": platform.machine(), "scene": scene.source, "reference_patches": ref.stats["patches"],
            "reference_bake_s": ref_s, "results": rows, "hierarchical": hier, "target_20k": target,
            "path_reference": path_info, "path_sweep": sweep and {k: sweep[k] for k in ("made_by", "date", "fit")},
            "target_rmse": _rmse_target(rows, out) if path_ref is not None else None}


def _rmse_target(rows, out):
    """The fastest render (split or final gather, at any swept patch size) that reached 1.3 %
    against the path-traced reference, and whether it took under 3.3 s (bake + render)."""
    cands = [{"render": kind, "patches": r["patches"], "rel_rmse": r["path_reference"][f"rel_rmse_{kind}"],
              "seconds": r["bake_s"] + r["path_reference"][f"{kind}_render_s"]}
             for r in rows for kind in ("split", "gather")]
    ok = [c for c in cands if c["rel_rmse"] <= TARGET_RMSE]
    best = min(cands, key=lambda c: c["rel_rmse"])
    if not ok:
        out(f"target: no setting reached {TARGET_RMSE:.1%} against path tracing (best {best['rel_rmse']:.2%}, "
            f"{best['render']} render at {best['patches']} patches in {best['seconds']:.2f} s)")
        return {"met": False, "best_rel_rmse": best["rel_rmse"], "patches": best["patches"],
                "render": best["render"], "seconds": best["seconds"]}
    c = min(ok, key=lambda c: c["seconds"])
    out(f"target: {c['rel_rmse']:.2%} ({c['render']} render) at {c['patches']} patches in {c['seconds']:.2f} s "
        f"({'meets' if c['seconds'] < TARGET_RMSE_S else 'misses'} the {TARGET_RMSE_S:g} s target)")
    return {"met": c["seconds"] < TARGET_RMSE_S, **c}


def run_bench(args) -> int:
    if args.samples < 1:
        raise ValueError("--samples must be at least 1")
    res = run(args.scene, args.areas, args.reference_area, args.size, args.device, matrix=args.matrix,
              samples=args.samples, out=cli_args.printer(args.quiet), hierarchical=args.hierarchical)
    if args.json:
        write_json(args.json, res)
    return 0
