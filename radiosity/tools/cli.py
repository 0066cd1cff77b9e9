"""The ``radiosity`` command: ``bake`` a scene's diffuse global illumination to per-vertex colours,
``view`` a bake in the browser, ``bench`` and ``study``.

``main(argv)`` returns the exit status: 0 converged, 3 the solver stopped before reaching the
tolerance (the result is still written, and says so), 2 a bad scene or bad arguments, 130
interrupted (Ctrl-C).
"""
from __future__ import annotations

import argparse
import os
import sys

import radiosity
from radiosity.tools import bench, study, viewer
from raytrace.scene.model import shipped_scene
from raytrace.tools import cli_args, cluster  # noqa: F401 (cluster: the --cluster engine)

DEFAULT_SCENE = "cornell_box_classic.toml"
EXIT_NOT_CONVERGED = 3


def _parser():
    p = argparse.ArgumentParser(prog="radiosity", description="Patch radiosity for triangle-mesh scenes on NVIDIA Warp.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    b = sub.add_parser("bake", help="solve the radiosity of a scene and bake it to per-vertex colours",
                       description="Cut the scene into patches, compute form factors (with visibility on the "
                                   "BVH), solve B = E + ρ·H + ρ·F·B per RGB channel (H: direct irradiance from point, spot and directional lights) and write a mesh with vertex colours: "
                                   "radiosity.bake(scene, out, ...), each option its keyword of the same name.")
    cli_args.add_scene(b, DEFAULT_SCENE)
    cli_args.add_camera(b)
    cli_args.add_output(b, "baked mesh: .glb, .gltf (metres, linear COLOR_0) or .ply (an .npz with the radiance "
                           "goes beside it); default: SCENE_NAME_radiosity.glb")
    b.add_argument("--max-patch-area", type=float, help="largest patch, scene units² (default: (diagonal/16)²/2)")
    b.add_argument("--method", choices=("uniform", "hierarchical"), default="uniform",
                   help="uniform patches, or hierarchical radiosity: links between elements refined where the "
                        "light varies, leaves as an adaptive bake mesh (default uniform)")
    b.add_argument("--error", type=float,
                   help="hierarchical: refinement threshold, a share of the lit surfaces' mean radiosity "
                        "(default 0.01; smaller: more elements)")
    b.add_argument("--min-area", type=float,
                   help="hierarchical: smallest element, scene units² (default: the uniform default / 16); "
                        "--max-patch-area is the largest (default: 16× the uniform default)")
    b.add_argument("--form-factors", choices=("analytic", "montecarlo"), default="analytic",
                   help="point-to-polygon (Lambert, finite for touching patches) or area-to-area Monte Carlo")
    b.add_argument("--matrix", choices=("auto", "dense", "clustered"), default="auto",
                   help="form-factor storage: the dense P×P matrix, or clustered (patch to patch nearby, patch "
                        "to cluster far away; O(P^1.5), solved with jacobi); auto: dense up to 4000 patches")
    b.add_argument("--samples", type=int,
                   help="sample points per patch = visibility rays per pair (default 4; hierarchical 12)")
    b.add_argument("--solver", choices=("direct", "jacobi", "gauss-seidel", "progressive"),
                   help="linear solver (default gauss-seidel)")
    b.add_argument("--tol", type=float, help="relative residual to stop at (default 1e-4)")
    b.add_argument("--max-iters", type=int, default=10000, help="iteration cap (default 10000)")
    b.add_argument("--exposure", type=float,
                   help="stops applied to the vertex colours and preview (default: the scene's [render] exposure, "
                        "as raytrace render uses, else 0)")
    b.add_argument("--tonemap", choices=("clamp", "reinhard"), default="clamp", help="display mapping (default clamp)")
    b.add_argument("--preview", metavar="OUT.png", help="also render the baked mesh from the scene's camera")
    b.add_argument("--wireframe", action="store_true", help="draw the bake's element edges over the preview")
    b.add_argument("--preview-size", type=int, default=512, help="preview width and height (default 512)")
    cli_args.add_seed(b, "random seed of the form-factor sample points (default 0)")
    cli_args.add_device(b)
    cli_args.add_threads(b)
    cli_args.add_cluster(b, "compute the form factors on Dask, in blocks of rows (the solve runs here)")
    cli_args.add_stats(b, "write timings, residuals and energy figures as JSON")
    cli_args.add_quiet(b)
    cli_args.add_quality_args(b)
    g = b.add_argument_group("viewer")
    g.add_argument("--view", action="store_true", help="then serve the bake in the browser viewer (radiosity view)")
    _add_viewer_args(g)
    v = sub.add_parser("view", help="show a bake in the browser (a local page: three.js, unlit, the scene's camera)",
                       description="Serve a viewer page for a .glb/.gltf bake on 127.0.0.1 and print its address: "
                                   "the vertex colours unlit from the scene's camera, orbit controls, an exposure "
                                   "slider on the radiance, the bake's statistics. Ctrl-C stops it.")
    v.add_argument("bake", metavar="BAKE.glb", help="a bake written by radiosity bake (.glb or .gltf)")
    _add_viewer_args(v)
    cli_args.add_quiet(v, "print only the page's address, on stdout")
    bench.add_bench_parser(sub)
    study.add_study_parser(sub)
    return cli_args.finish(p, {"bake": {EXIT_NOT_CONVERGED: "the solver stopped at --max-iters before reaching "
                                                            "--tol; the unconverged result is still written"}})


def _add_viewer_args(parser):
    parser.add_argument("--port", type=int, default=0, help="port on 127.0.0.1 (default: a free one)")
    parser.add_argument("--open", action="store_true", help="also open the page in the default browser")


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    commands = {"bake": _bake, "view": _view, "bench": bench.run_bench, "study": study.run_study}
    return cli_args.run_guarded("radiosity", commands[args.command], args)


def _bake(args) -> int:
    path = args.scene or shipped_scene(DEFAULT_SCENE)
    kw = cli_args.api_kwargs(args, skip=("scene",))
    kw["out"] = args.out or os.path.splitext(os.path.basename(path))[0] + "_radiosity.glb"
    if args.view and os.path.splitext(kw["out"])[1].lower() not in viewer.VIEWABLE:
        raise ValueError(f"--view: the viewer shows .glb or .gltf bakes, not {kw['out']}")
    st = radiosity.bake(path, **kw)
    if not args.quiet:
        what = (f"{st['elements']} elements ({st['links']} links, {st['levels']} levels)"
                if st.get("method") == "hierarchical" else f"{st['patches']} patches")
        print(f"wrote {', '.join(st['output'])}: {what}, form factors {st['form_factor_s']:.2f} s, "
              f"solve {st['solve_s']:.2f} s ({st['iterations']} iterations, residual {st['residual']:.2e}), "
              f"total {st['total_s']:.2f} s", file=sys.stderr)
    if not st["converged"]:
        print(f"radiosity: warning: NOT converged: residual {st['residual']:.3e} > tol {st['tol']:g} after "
              f"{st['iterations']} iterations; the written result is unconverged", file=sys.stderr)
    if args.view:
        viewer.serve(kw["out"], port=args.port, open=args.open)
    return 0 if st["converged"] else EXIT_NOT_CONVERGED


def _view(args) -> int:
    return viewer.serve(args.bake, port=args.port, open=args.open, quiet=args.quiet)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
