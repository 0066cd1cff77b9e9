"""The ``radiosity`` command: ``bake`` a scene's diffuse global illumination to per-vertex colours.

``main(argv)`` returns the exit status: 0 converged, 3 the solver stopped before reaching the
tolerance (the result is still written, and says so), 2 a bad scene or bad arguments.
"""
from __future__ import annotations

import argparse
import os
import sys

DEFAULT_SCENE = "cornell_box_classic.toml"
EXIT_NOT_CONVERGED = 3


def _parser():
    p = argparse.ArgumentParser(prog="radiosity", description="Patch radiosity for triangle-mesh scenes on NVIDIA Warp.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    b = sub.add_parser("bake", help="solve the radiosity of a scene and bake it to per-vertex colours",
                       description="Cut the scene into patches, compute form factors (with visibility on the "
                                   "BVH), solve B = E + ρ·F·B per RGB channel and write a mesh with vertex colours.")
    b.add_argument("scene", nargs="?", help=f"scene file (.toml); default: the shipped {DEFAULT_SCENE}")
    b.add_argument("-o", "--output", help="baked mesh: .glb or .ply (an .npz with the radiance goes beside it); "
                                          "default: SCENE_NAME_radiosity.glb")
    b.add_argument("--max-patch-area", type=float, help="largest patch, scene units² (default: (diagonal/16)²/2)")
    b.add_argument("--form-factors", choices=("analytic", "montecarlo"), default="analytic",
                   help="point-to-polygon (Lambert, finite for touching patches) or area-to-area Monte Carlo")
    b.add_argument("--matrix", choices=("auto", "dense", "clustered"), default="auto",
                   help="form-factor storage: the dense P×P matrix, or clustered (patch to patch nearby, patch "
                        "to cluster far away; O(P^1.5), solved with jacobi); auto: dense up to 4000 patches")
    b.add_argument("--samples", type=int, help="sample points per patch = visibility rays per pair (default 4)")
    b.add_argument("--solver", choices=("direct", "jacobi", "gauss-seidel", "progressive"),
                   help="linear solver (default gauss-seidel)")
    b.add_argument("--tol", type=float, help="relative residual to stop at (default 1e-4)")
    b.add_argument("--max-iters", type=int, default=10000, help="iteration cap (default 10000)")
    b.add_argument("--exposure", type=float, default=0.0, help="stops applied to the vertex colours and preview")
    b.add_argument("--tonemap", choices=("clamp", "reinhard"), default="clamp", help="display mapping (default clamp)")
    b.add_argument("--preview", metavar="OUT.png", help="also render the baked mesh from the scene's camera")
    b.add_argument("--preview-size", type=int, default=512, help="preview width and height (default 512)")
    b.add_argument("--device", choices=("cpu", "cuda"), help="where kernels run (default: cuda if present)")
    b.add_argument("--stats", metavar="STATS.json", help="write timings, residuals and energy figures as JSON")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress or summary")
    from raytrace.tools import quality
    quality.add_quality_args(b)
    from radiosity.tools import bench
    from radiosity.tools import study
    bench.add_bench_parser(sub)
    study.add_study_parser(sub)
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from raytrace.tools.cli import run_guarded

    from radiosity.tools import bench
    from radiosity.tools import study
    commands = {"bake": _bake, "bench": bench.run_bench, "study": study.run_study}
    return run_guarded("radiosity", commands[args.command], args)


def _bake(args) -> int:
    import numpy as np

    import raytrace
    from raytrace.render.film import write_json
    from raytrace.scene.model import shipped_scene

    from radiosity import bake
    from radiosity.pipeline import solve

    path = args.scene or shipped_scene(DEFAULT_SCENE)
    scene = raytrace.load_scene(path)
    out = args.output or os.path.splitext(os.path.basename(path))[0] + "_radiosity.glb"
    if os.path.splitext(out)[1].lower() not in (".glb", ".ply"):
        raise ValueError(f"{out}: the baked mesh must be .glb or .ply")
    from raytrace.tools import quality
    fixed = {k: v for k, v in (("max_patch_area", args.max_patch_area), ("samples", args.samples),
                               ("solver", args.solver), ("tol", args.tol)) if v is not None}
    choice = quality.from_args(args, "bake", scene=scene, fixed=fixed)
    settings = {"max_patch_area": args.max_patch_area, "samples": 4, "solver": "gauss-seidel", "tol": 1e-4}
    if choice is not None:
        settings.update({k: choice["solve_kwargs"][k] for k in settings if k in choice["solve_kwargs"]})
        if not args.quiet:
            print(quality.summary(choice), file=sys.stderr)
    settings.update(fixed)
    if settings["samples"] < 1 or args.max_iters < 1 or settings["tol"] <= 0:
        raise ValueError("--samples and --max-iters must be ≥ 1 and --tol > 0")
    sol = solve(scene, form_factor_method=args.form_factors, max_iters=args.max_iters, device=args.device,
                progress=not args.quiet, matrix=args.matrix, **settings)
    pt, st = sol.patches, sol.stats
    if not args.quiet:
        for note in st["notes"]:
            print(f"radiosity: {note}", file=sys.stderr)
    if choice is not None:
        st["quality"] = choice
    groups = pt.object * (len(scene.materials) + 1) + pt.material
    verts, faces, values = bake.bake_vertices(pt.corners, sol.radiance, groups, pt.normal, bake.vertex_weights(sol))
    colors = bake.to_display(values, exposure=args.exposure, tonemap=args.tonemap)
    written = bake.write_baked_mesh(out, verts, faces, values, colors)
    st["output"] = [str(w) for w in written]
    st["baked_vertices"] = int(len(verts))
    if args.preview:
        from raytrace.render.film import save_image
        res = raytrace.render(preview_scene(scene, out), width=args.preview_size, height=args.preview_size,
                              spp=4, device=args.device, progress=not args.quiet)
        save_image(args.preview, res.image, args.exposure)
        st["preview"] = args.preview
        st["preview_s"] = res.stats["time_s"]
    if args.stats:
        write_json(args.stats, st)
    if not args.quiet:
        print(f"wrote {', '.join(st['output'])}: {st['patches']} patches, form factors {st['form_factor_s']:.2f} s, "
              f"solve {st['solve_s']:.2f} s ({st['iterations']} iterations, residual {st['residual']:.2e}), "
              f"total {st['total_s']:.2f} s", file=sys.stderr)
    if not st["converged"]:
        print(f"radiosity: warning: NOT converged: residual {st['residual']:.3e} > tol {settings['tol']:g} after "
              f"{st['iterations']} iterations; the written result is unconverged", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    del np
    return 0


def preview_scene(scene, mesh_path: str):
    """A scene showing the baked mesh (radiance per vertex, Gouraud) from ``scene``'s camera."""
    return raytrace_scene_dict(scene, os.path.abspath(mesh_path))


def raytrace_scene_dict(scene, mesh_path):
    import raytrace
    c = scene.camera
    cam = {"type": c.kind, "position": c.position.tolist(), "look_at": c.look_at.tolist(), "up": c.up.tolist()}
    if c.kind == "perspective":
        cam["fov"] = c.fov_deg
    else:
        cam["view_height"] = c.view_height
    return raytrace.load_scene({
        "camera": cam, "materials": {"baked": {"kd": 0.0}},
        "objects": [{"name": "bake", "type": "mesh", "file": mesh_path, "material": "baked", "baked": True}],
    })


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
