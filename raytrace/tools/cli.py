"""The ``raytrace`` command: ``render``, ``info``, ``verify``, ``bench`` and ``study`` (a thin layer over the API).

``main(argv)`` can be called in-process; it returns the exit status instead of exiting:
0 success, 1 verification disagreement, 2 a bad scene or bad arguments.
"""
from __future__ import annotations

import argparse
import os
import sys

import radiosity
import raytrace
from raytrace.render.effects import radiosity_requested

DEFAULT_SCENE = "cornell_box.toml"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="raytrace", description="Whitted ray tracing of triangle-mesh scenes on NVIDIA Warp.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def scene_arg(sp):
        sp.add_argument("scene", nargs="?", help=f"scene file (.toml); default: the shipped {DEFAULT_SCENE}")

    r = sub.add_parser("render", help="render a scene to an image",
                       description="Render a scene with Whitted ray tracing (Phong, shadows, mirrors, glass).")
    scene_arg(r)
    r.add_argument("-o", "--output", help="output image: .png (8-bit sRGB), .hdr, .npy or .exr (linear); "
                                          "default: SCENE_NAME.png in the current folder")
    r.add_argument("--hdr", metavar="OUT.hdr", help="also write the linear radiance to this .hdr/.npy/.exr file")
    r.add_argument("--width", type=int, help="image width in pixels (default: the scene's, else 512)")
    r.add_argument("--height", type=int, help="image height in pixels (default: the scene's, else 512)")
    r.add_argument("--spp", type=int, help="samples per pixel, stratified jitter (default: the scene's, else 4)")
    r.add_argument("--max-depth", type=int, help="deepest reflection/refraction bounce; 0 = local only (default 5)")
    r.add_argument("--cutoff", type=float, help="skip secondary rays whose contribution is below this (default 1e-3)")
    r.add_argument("--exposure", type=float, help="exposure in stops applied before display (default 0)")
    r.add_argument("--seed", type=int, default=0, help="random seed of the pixel jitter (default 0)")
    r.add_argument("--gather", type=int, metavar="N",
                   help="with --effect radiosity on a scene lit by area lights: final-gather rays per sample "
                        "(the indirect light gathered per pixel from the bake; 0: the bake drawn as it is; "
                        "default: the scene's [render] gather, else 16)")
    r.add_argument("--device", choices=("cpu", "cuda"), help="where kernels run (default: cuda if present, else cpu)")
    r.add_argument("--stats", metavar="STATS.json", help="write timings, ray counts and effects as JSON")
    effect_arg(r)
    r.add_argument("-q", "--quiet", action="store_true", help="no progress or summary")
    from raytrace.tools import quality
    quality.add_quality_args(r)

    i = sub.add_parser("info", help="describe a scene: objects, triangles, materials, lights, bounds")
    scene_arg(i)
    i.add_argument("--explain", action="store_true", help="also list every effect the renderer turns on or off, and why")
    i.add_argument("--spp", type=int, help="samples per pixel to plan for (default: the scene's)")
    i.add_argument("--max-depth", type=int, help="bounce depth to plan for (default: the scene's)")
    effect_arg(i)

    v = sub.add_parser("verify", help="cross-check our BVH against Embree on camera and random rays",
                       description="Cast N rays (half through the camera, half random) through our BVH and "
                                   "through Embree on the same triangles; exit 0 only when they agree.")
    scene_arg(v)
    v.add_argument("--rays", type=int, default=100000, help="number of rays (default 100000)")
    v.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    v.add_argument("--device", choices=("cpu", "cuda"), help="where our kernels run")

    from raytrace.tools import bench
    from raytrace.tools import study
    bench.add_bench_parser(sub)
    study.add_study_parser(sub)
    return p


def effect_arg(sp):
    from raytrace.render.effects import EFFECTS
    sp.add_argument("--effect", action="append", default=[], metavar="NAME=on|off",
                    help="force an effect on or off (repeatable): " + ", ".join(EFFECTS))


def parse_effects(items) -> dict:
    from raytrace.render.effects import EFFECTS
    out = {}
    for item in items:
        name, _, val = item.partition("=")
        if name not in EFFECTS or val not in ("on", "off"):
            raise ValueError(f"--effect {item}: expected NAME=on|off with NAME one of {', '.join(EFFECTS)}")
        out[name] = val == "on"
    return out


def run_guarded(prog: str, command, args) -> int:
    """Run ``command(args)``; a bad scene or bad arguments become one line on stderr and status 2."""
    from raytrace.scene.schema import SceneError
    try:
        return command(args)
    except SceneError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as e:
        print(f"{prog}: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
        return 2


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from raytrace.tools import bench
    from raytrace.tools import study
    commands = {"render": _render, "info": _info, "verify": _verify, "bench": bench.run_bench,
                "study": study.run_study}
    return run_guarded("raytrace", commands[args.command], args)


def _scene_path(args) -> str:
    from raytrace.scene.model import shipped_scene
    return args.scene or shipped_scene(DEFAULT_SCENE)


def _check_device(device):
    if device == "cuda":
        from raytrace.accel.accel import init_warp
        import warp as wp
        init_warp()
        if not wp.is_cuda_available():
            raise ValueError("--device cuda: no CUDA device is available here (use --device cpu)")


def _render(args) -> int:
    import raytrace
    from raytrace.render.film import save_image

    path = _scene_path(args)
    scene = raytrace.load_scene(path)
    _check_device(args.device)
    out = args.output or os.path.splitext(os.path.basename(path))[0] + ".png"
    for target in filter(None, (out, args.hdr)):
        ext = os.path.splitext(target)[1].lower()
        if ext not in (".png", ".hdr", ".npy", ".exr"):
            raise ValueError(f"{target}: unsupported image type '{ext}' (use .png, .hdr, .npy or .exr)")
    from raytrace.tools import quality
    fixed = {k: getattr(args, k) for k in ("spp", "max_depth") if getattr(args, k) is not None}
    choice = quality.from_args(args, "render", scene=scene, width=args.width, height=args.height, fixed=fixed)
    spp, max_depth = args.spp, args.max_depth
    if choice is not None:
        scene = quality.apply_scene(scene, choice)
        spp = spp or choice["render_kwargs"].get("spp")
        max_depth = max_depth if max_depth is not None else choice["render_kwargs"].get("max_depth")
        if not args.quiet:
            print(quality.summary(choice), file=sys.stderr)
    forced = parse_effects(args.effect)
    render = radiosity.render if radiosity_requested(scene, forced) else raytrace.render
    res = render(scene, width=args.width, height=args.height, spp=spp, max_depth=max_depth,
                          cutoff=args.cutoff, device=args.device, seed=args.seed, progress=not args.quiet,
                          effects=forced, gather=args.gather)
    if choice is not None:
        res.stats["quality"] = choice
    exposure = scene.render["exposure"] if args.exposure is None else args.exposure
    save_image(out, res.image, exposure)
    if args.hdr:
        save_image(args.hdr, res.image, exposure)
    s = res.stats
    s["scene"], s["output"], s["exposure"] = path, out, exposure
    if args.stats:
        from raytrace.render.film import write_json
        write_json(args.stats, s)
    if not args.quiet:
        on = [k for k, v in s["effects"].items() if isinstance(v, dict) and v.get("on")]
        mrays = (s["rays_per_s"] or 0) / 1e6
        print(f"wrote {out}: {s['width']}x{s['height']}, {s['spp']} spp, {s['triangles']} triangles, "
              f"{s['time_s']:.2f} s (trace {s['trace_s']:.2f} s, {mrays:.2f} Mrays/s on {s['device']}); "
              f"effects on: {', '.join(on) or 'none'}", file=sys.stderr)
    return 0


def _info(args) -> int:
    import raytrace
    from raytrace.render import effects

    path = _scene_path(args)
    sc = raytrace.load_scene(path)
    print(f"scene: {path}")
    lo, hi = sc.bounds
    print(f"bounds: min {_fmt(lo)}  max {_fmt(hi)}  (diagonal {float(((hi - lo) ** 2).sum() ** 0.5):.6g})")
    c = sc.camera
    view = f"fov {c.fov_deg:g}°" if c.kind == "perspective" else f"view height {c.view_height:g}"
    print(f"camera: {c.kind}, position {_fmt(c.position)}, look_at {_fmt(c.look_at)}, up {_fmt(c.up)}, {view}")
    print(f"objects: {len(sc.objects)}, triangles: {sc.triangle_count}")
    for o in sc.objects:
        print(f"  {o.name:<16} {o.kind:<10} {len(o.faces):>8} triangles  material {sc.materials[o.material].name:<10}"
              f" {o.shading}")
    print(f"materials: {len(sc.materials)}")
    for m in sc.materials:
        extras = [f"{k}={_fmt(getattr(m, k))}" for k in ("ks", "kr", "kt", "emission") if getattr(m, k).any()]
        extras += [f"ior={m.ior:g}"] if m.kt.any() else []
        print(f"  {m.name:<16} kd={_fmt(m.kd)} " + " ".join(extras))
    print(f"lights: {len(sc.lights)}  ambient {_fmt(sc.ambient)}")
    for L in sc.lights:
        where = f"direction {_fmt(L.direction)}" if L.kind == "directional" else f"at {_fmt(L.position)}, {L.falloff} falloff"
        cone = f", cone {L.inner_deg:g}°/{L.outer_deg:g}°" if L.kind == "spot" else ""
        print(f"  {L.kind:<12} intensity {_fmt(L.intensity)} {where}{cone}")
    if args.explain or args.effect:
        r = sc.render
        spp = args.spp or r["spp"]
        depth = r["max_depth"] if args.max_depth is None else args.max_depth
        cutoff = r.get("cutoff", 1e-3)
        p = effects.plan(sc, spp, depth, cutoff, parse_effects(args.effect))
        print(f"effects (at spp={spp}, max_depth={depth}, cutoff={cutoff:g}):")
        for line in p.lines():
            print(line)
        for w in p.warnings:
            print(f"warning: {w}", file=sys.stderr)
    return 0


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def _verify(args) -> int:
    import raytrace
    from raytrace.accel.accel import Accel
    from raytrace.tools.verify import camera_and_random_rays, verify

    if args.rays < 1:
        raise ValueError("--rays must be at least 1")
    path = _scene_path(args)
    sc = raytrace.load_scene(path)
    _check_device(args.device)
    accel = Accel(sc, args.device)
    o, d = camera_and_random_rays(sc, accel, args.rays, args.seed)
    a = verify(sc, o, d, accel)
    print(f"{path}: {sc.triangle_count} triangles")
    print(a.summary())
    print("agree" if a.ok else "DISAGREE")
    return 0 if a.ok else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
