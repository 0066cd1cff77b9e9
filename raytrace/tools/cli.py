"""The ``raytrace`` command: ``render``, ``merge``, ``info``, ``verify``, ``bench`` and ``study`` (a thin layer over the API).

``main(argv)`` can be called in-process; it returns the exit status instead of exiting:
0 success, 1 verification disagreement, 2 a bad scene or bad arguments, 130 interrupted (Ctrl-C).
"""
from __future__ import annotations

import argparse
import os
import sys

import raytrace
from raytrace.accel.accel import Accel
from raytrace.render import effects
from raytrace.render.effects import radiosity_requested
from raytrace.render.host import check_device, check_settings
from raytrace.scene.model import shipped_scene
from raytrace.tools import bench, cli_args, cluster, merge, study  # noqa: F401 (cluster: the --cluster engine)
from raytrace.tools.verify import camera_and_random_rays, verify

DEFAULT_SCENE = "cornell_box.toml"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="raytrace", description="Whitted ray tracing of triangle-mesh scenes on NVIDIA Warp.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("render", help="render a scene to an image",
                       description="Render a scene with Whitted ray tracing (Phong, shadows, mirrors, glass): "
                                   "raytrace.render(scene, ...), or radiosity.render with --effect radiosity=on; "
                                   "each option is the function's keyword of the same name.")
    cli_args.add_scene(r, DEFAULT_SCENE)
    cli_args.add_camera(r)
    cli_args.add_output(r, "output image: .png (8-bit sRGB), .hdr, .npy or .exr (linear); "
                           "default: SCENE_NAME.png in the current folder")
    r.add_argument("--hdr", metavar="OUT.hdr", help="also write the linear radiance to this .hdr/.npy/.exr file")
    r.add_argument("--width", type=int, help="image width in pixels (default: the scene's, else 512)")
    r.add_argument("--height", type=int, help="image height in pixels (default: the scene's, else 512)")
    r.add_argument("--spp", type=int, help="samples per pixel, stratified jitter (default: the scene's, else 4)")
    r.add_argument("--max-depth", type=int, help="deepest reflection/refraction bounce; 0 = local only (default 5)")
    r.add_argument("--cutoff", type=float, help="skip secondary rays whose contribution is below this (default 1e-3)")
    r.add_argument("--exposure", type=float,
                   help="exposure in stops applied before display (default: the scene's [render] exposure, else 0)")
    cli_args.add_seed(r, "random seed of the pixel jitter (default 0)")
    r.add_argument("--gather", type=int, metavar="N",
                   help="with --effect radiosity on a scene lit by area lights: final-gather rays per sample "
                        "(the indirect light gathered per pixel from the bake; 0: the bake drawn as it is; "
                        "default: the scene's [render] gather, else 16)")
    r.add_argument("--light-samples", type=int, metavar="N",
                   help="shadow rays per area light at each shading point (default: each light's own samples)")
    cli_args.add_device(r)
    cli_args.add_threads(r)
    cli_args.add_stats(r, "write timings, ray counts and effects as JSON")
    cli_args.add_effect(r)
    cli_args.add_quiet(r)
    cli_args.add_quality_args(r)
    sp = r.add_argument_group("splitting", "render a part, frames of the camera path, or on a Dask cluster "
                                           "(docs/guide.md, Running on a cluster)")
    sp.add_argument("--crop", metavar="X0,Y0,X1,Y1",
                    help="render only these pixels (X1, Y1 exclusive) with the samples they get in the whole image; "
                         "writes the crop's pixels and OUTPUT.crop.json for raytrace merge (default: the whole image)")
    sp.add_argument("--frames", metavar="A:B",
                    help="render frames A to B-1 of the scene's camera path ([[camera.keys]]; frame i at time "
                         "i / [camera] fps) to OUTPUT.format(i), e.g. -o frame_{:04d}.png (default: one still)")
    cli_args.add_cluster(sp, "run the render's tiles (or frames) on Dask")
    sp.add_argument("--tile", type=int, metavar="N",
                    help="tile side in pixels of a split render (default: 64 with --cluster; frames are one task each)")
    g = r.add_argument_group("radiosity pass", "the bake's own settings, with --effect radiosity=on (or a scene "
                                               "whose [effects] turn radiosity on): radiosity bake's options")
    g.add_argument("--max-patch-area", type=float, metavar="AREA", help="largest patch, scene units² (default: (diagonal/16)²/2)")
    g.add_argument("--form-factors", choices=("analytic", "montecarlo"),
                   help="point-to-polygon (Lambert) or area-to-area Monte Carlo form factors (default analytic)")
    g.add_argument("--samples", type=int, metavar="N", help="form-factor sample points per patch (default 4; 2 when the render "
                                               "gathers the bake)")

    i = sub.add_parser("info", help="describe a scene: objects, triangles, materials, lights, bounds")
    cli_args.add_scene(i, DEFAULT_SCENE)
    cli_args.add_camera(i)
    i.add_argument("--explain", action="store_true", help="also list every effect the renderer turns on or off, and why")
    i.add_argument("--spp", type=int, help="samples per pixel to plan for (default: the scene's)")
    i.add_argument("--max-depth", type=int, help="bounce depth to plan for (default: the scene's)")
    cli_args.add_effect(i)
    cli_args.add_quiet(i, "print the summary lines only: no object, material or light listing and no warnings")

    v = sub.add_parser("verify", help="cross-check our BVH against Embree on camera and random rays",
                       description="Cast N rays (half through the camera, half random) through our BVH and "
                                   "through Embree on the same triangles; exit 0 only when they agree.")
    cli_args.add_scene(v, DEFAULT_SCENE)
    v.add_argument("--rays", type=int, default=100000, help="number of rays (default 100000)")
    cli_args.add_seed(v)
    cli_args.add_device(v, "where our kernels run")
    cli_args.add_threads(v)
    cli_args.add_quiet(v, "print nothing: the exit status says whether they agree")

    m = sub.add_parser("merge", help="put crops of a render (render --crop) back together",
                       description="Assemble the parts that `raytrace render --crop` wrote (each image with its "
                                   "PART.crop.json) into the whole image, bit-identical to the whole render in the "
                                   "same format (.npy to .npy, .png to .png); written atomically.")
    m.add_argument("parts", nargs="+", metavar="PART", help="the crops' images (.npy or .png)")
    m.add_argument("-o", "--output", dest="out", metavar="OUTPUT", required=True, help="the whole image")
    cli_args.add_quiet(m)

    bench.add_bench_parser(sub)
    study.add_study_parser(sub)
    return cli_args.finish(p, {"verify": {1: "our BVH and Embree disagree on some ray"}})


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    commands = {"render": _render, "info": _info, "verify": _verify, "bench": bench.run_bench,
                "study": study.run_study, "merge": _merge}
    return cli_args.run_guarded("raytrace", commands[args.command], args)


def _scene_path(args) -> str:
    return args.scene or shipped_scene(DEFAULT_SCENE)


def _render(args) -> int:
    path = _scene_path(args)
    kw = cli_args.api_kwargs(args, skip=("scene",))
    stem = os.path.splitext(os.path.basename(path))[0]
    kw["out"] = args.out or (stem + ("_{:04d}" if args.frames is not None else "") + ".png")
    scene = raytrace.load_scene(path, camera=kw.pop("camera"))
    # radiosity.render is the layer above raytrace.render: the command picks it, the renderer cannot
    # (and imports it only then: a plain render does not load the radiosity package)
    render = raytrace.render
    if radiosity_requested(scene, kw["effects"]):
        import radiosity
        render = radiosity.render
    s = render(scene, **kw).stats
    if not args.quiet:
        on = [k for k, v in s["effects"].items() if isinstance(v, dict) and v.get("on")]
        mrays = (s["rays_per_s"] or 0) / 1e6
        what = s["output"] if "frames" not in s else f"{len(s['frames'])} frames (the last {s['output']})"
        print(f"wrote {what}: {s['width']}x{s['height']}, {s['spp']} spp, {s['triangles']} triangles, "
              f"{s['time_s']:.2f} s (trace {s['trace_s']:.2f} s, {mrays:.2f} Mrays/s on {s['device']}); "
              f"effects on: {', '.join(on) or 'none'}", file=sys.stderr)
    return 0


def _merge(args) -> int:
    s = merge.merge(args.parts, args.out)
    if not args.quiet:
        print(f"wrote {s['output']}: {s['width']}x{s['height']} from {s['parts']} parts", file=sys.stderr)
    return 0


def _info(args) -> int:
    path = _scene_path(args)
    check_settings(spp=args.spp, max_depth=args.max_depth)
    sc = raytrace.load_scene(path, camera=args.camera)
    print(f"scene: {path}")
    lo, hi = sc.bounds
    print(f"bounds: min {_fmt(lo)}  max {_fmt(hi)}  (diagonal {float(((hi - lo) ** 2).sum() ** 0.5):.6g})")
    c = sc.camera
    view = f"fov {c.fov_deg:g}°" if c.kind == "perspective" else f"view height {c.view_height:g}"
    lens = (([f"near {c.near:g}"] if c.near > 0 else []) + ([f"far {c.far:g}"] if c.far != float("inf") else [])
            + ([f"shift {_fmt(c.shift)}"] if any(c.shift) else []) + ([f"aspect {c.aspect:g}"] if c.aspect else []))
    print(f"camera: {c.kind}, position {_fmt(c.position)}, look_at {_fmt(c.look_at)}, up {_fmt(c.up)}, {view}"
          + "".join(", " + x for x in lens))
    print(f"objects: {len(sc.objects)}, triangles: {sc.triangle_count}")
    for o in ([] if args.quiet else sc.objects):
        print(f"  {o.name:<16} {o.kind:<10} {len(o.faces):>8} triangles  material {sc.materials[o.material].name:<10}"
              f" {o.shading}")
    print(f"materials: {len(sc.materials)}")
    for m in ([] if args.quiet else sc.materials):
        extras = [f"{k}={_fmt(getattr(m, k))}" for k in ("ks", "kr", "kt", "emission") if getattr(m, k).any()]
        extras += [f"ior={m.ior:g}"] if m.kt.any() else []
        print(f"  {m.name:<16} kd={_fmt(m.kd)} " + " ".join(extras))
    print(f"lights: {len(sc.lights)}  ambient {_fmt(sc.ambient)}")
    for L in ([] if args.quiet else sc.lights):
        where = f"direction {_fmt(L.direction)}" if L.kind == "directional" else f"at {_fmt(L.position)}, {L.falloff} falloff"
        cone = f", cone {L.inner_deg:g}°/{L.outer_deg:g}°" if L.kind == "spot" else ""
        print(f"  {L.kind:<12} intensity {_fmt(L.intensity)} {where}{cone}")
    if args.explain or args.effects:
        r = sc.render
        spp = r["spp"] if args.spp is None else args.spp
        depth = r["max_depth"] if args.max_depth is None else args.max_depth
        cutoff = r.get("cutoff", 1e-3)
        p = effects.plan(sc, spp, depth, cutoff, cli_args.parse_effects(args.effects))
        print(f"effects (at spp={spp}, max_depth={depth}, cutoff={cutoff:g}):")
        for line in p.lines():
            print(line)
        for w in ([] if args.quiet else p.warnings):
            print(f"warning: {w}", file=sys.stderr)
    return 0


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def _verify(args) -> int:
    if args.rays < 1:
        raise ValueError("--rays must be at least 1")
    path = _scene_path(args)
    sc = raytrace.load_scene(path)
    check_device(args.device)
    accel = Accel(sc, args.device)
    o, d = camera_and_random_rays(sc, accel, args.rays, args.seed)
    a = verify(sc, o, d, accel)
    if not args.quiet:
        print(f"{path}: {sc.triangle_count} triangles")
        print(a.summary())
        print("agree" if a.ok else "DISAGREE")
    return 0 if a.ok else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
