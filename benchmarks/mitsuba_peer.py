"""Benchmark against a peer: our Whitted renderer and Mitsuba 3 on the same Cornell box.

    pip install ".[peer]"            # or: pip install mitsuba
    python benchmarks/mitsuba_peer.py [--width 512 --height 512 --spp 4 --repeat 2]
                                      [--json OUT.json] [--out-dir DIR]

Loads our default scene (``scenes/cornell_box.toml``: the Cornell box with a mirror sphere, a glass
sphere and a point light), converts it to a Mitsuba scene (same triangles, per object; same camera;
diffuse → ``diffuse``, mirror → ``conductor`` with ``material = "none"``, glass → ``dielectric``;
the point light as a ``point`` emitter; the emissive panel as an ``area`` emitter) and renders it
in one process with ours (``raytrace.render``) and with Mitsuba's ``scalar_rgb`` variant using
its ``direct`` and ``path`` integrators, at equal resolution and samples per pixel.

Timing: best of ``--repeat`` rounds, each round timing ours, ``direct`` and ``path`` one after
another (interleaved, so other load on a shared machine falls on all three alike); each run's CPU
use (this process's CPU time over wall time × cores) is printed, below ~90 % meaning the machine
was shared. Warm-up is excluded for both: our kernel is compiled
(an 8×8 render with the same effects) and our BVH built before timing, and the prebuilt BVH is
passed to every timed render; Mitsuba's scene is loaded (its BVH built) and each integrator run
once at 1 spp before timing. Both use every core (Warp launches from a thread pool; Mitsuba's
own thread pool). The ratio printed is ours / Mitsuba (below 1: we are faster).

Image agreement (linear radiance, no exposure or tone mapping): the relative RMSE
sqrt(mean((a − b)²)) / sqrt(mean(b²)) of our image against Mitsuba's ``path`` and ``direct``
images at the same spp, and a *diffuse check*: on pixels that see only diffuse surfaces, our render
without the ambient term against Mitsuba ``direct`` lit by the point light alone (the two models
then compute the same thing, so this isolates camera, geometry, light and units). Mitsuba ``path``
at ``--spp`` is noisy, so the script also renders it untimed at ``--reference-spp`` and reports
our image, and Mitsuba's own ``--spp`` images, against that less noisy reference. Mitsuba ``path``
includes diffuse interreflection, which a Whitted tracer does not compute: that difference is the
models', not the renderers'.

Units need no factor: our diffuse term is k_d/π × irradiance (docs/scene-format.md "Units of
light"), as Mitsuba's ``diffuse`` with reflectance k_d, and a point light's intensity is a radiant
intensity in both. (Before that convention our BRDF was k_d and the script gave Mitsuba π·I; the
numbers in docs/performance.md were measured then, on the scene's old intensities, which is the
same image.) Emitted radiance (the panel) needs no factor either.

Mitsuba is an optional benchmark extra (``pip install ".[peer]"``), never a runtime dependency:
it is imported lazily here, and nothing in the package or the tests imports this script.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from raytrace.render.camera import camera_basis  # noqa: E402  (after the path is set)


def import_mitsuba(variant: str = "scalar_rgb"):
    """Import Mitsuba 3 and select ``variant``; exit with one line if it is not installed."""
    try:
        import mitsuba as mi
    except ImportError:
        sys.exit("error: Mitsuba 3 is not installed: pip install mitsuba (or pip install \".[peer]\")")
    try:
        mi.set_variant(variant)
    except Exception as e:  # noqa: BLE001 — one line for the user
        sys.exit(f"error: Mitsuba variant '{variant}' is not available: {e}".splitlines()[0])
    return mi


# -- scene conversion ---------------------------------------------------------------------------

def _rgb(v):
    return {"type": "rgb", "value": [float(x) for x in np.broadcast_to(np.asarray(v, float), (3,))]}


def material_dict(m) -> tuple[dict, str]:
    """A Mitsuba BSDF dict for one of our materials, and a word for what it became.

    * ``kt > 0`` (glass): ``dielectric`` with ``int_ior = ior``, ``ext_ior = 1``; exact Fresnel like
      ours, but Mitsuba samples reflection *or* refraction per path where we trace both.
      ``specular_transmittance`` / ``specular_reflectance`` are ``kt`` (ours adds ``kr`` to the
      reflection weight; the shipped glass has ``kr = 0``).
    * ``kr > 0`` (mirror): ``conductor`` with ``material = "none"`` (reflectance 1 at every angle,
      no Fresnel falloff) scaled by ``specular_reflectance = kr``: exactly our weight ``kr``.
    * otherwise: ``diffuse`` with reflectance ``kd``, two-sided like our shading.

    Our Phong highlight (``ks``, ``shininess``) and the ambient term (``ka``) have no counterpart:
    a highlight of a point light on a delta BSDF is invisible in Mitsuba, and it has no ambient.
    """
    kt, kr = float(np.max(m.kt)), float(np.max(m.kr))
    if kt > 0:
        return {"type": "dielectric", "int_ior": float(m.ior), "ext_ior": 1.0,
                "specular_transmittance": _rgb(m.kt), "specular_reflectance": _rgb(np.maximum(m.kt, m.kr))}, \
            "dielectric"
    if kr > 0:
        return {"type": "conductor", "material": "none", "specular_reflectance": _rgb(m.kr)}, "conductor"
    return {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": _rgb(m.kd)}}, "diffuse"


def _mesh(mi, name, obj, props):
    v = np.asarray(obj.vertices, np.float64)
    f = np.asarray(obj.faces, np.int64)
    # drop zero-area triangles (our BVH leaves them out as well)
    a = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    f = f[a > 0]
    smooth = obj.shading != "flat"
    mesh = mi.Mesh(name, len(v), len(f), props=props, has_vertex_normals=smooth)
    p = mi.traverse(mesh)
    p["vertex_positions"] = v.astype(np.float32).ravel()
    p["faces"] = f.astype(np.uint32).ravel()
    if smooth:
        p["vertex_normals"] = np.asarray(obj.normals, np.float32).ravel()
    p.update()
    return mesh


def to_mitsuba(mi, scene, width: int, height: int, spp: int, point_scale: float = 1.0,
               emitters: bool = True, point_lights: bool = True, area_emitters: bool = True):
    """Our :class:`raytrace.scene.model.Scene` as a loaded Mitsuba scene, and notes on the conversion.

    ``point_scale`` multiplies point-light intensities (1: our diffuse BRDF is k_d/π, as Mitsuba's). ``point_lights`` and
    ``area_emitters`` switch the two kinds of light off (for the checks).
    """
    cam = scene.camera
    if cam.kind != "perspective":
        raise ValueError("only perspective cameras are converted")
    notes = []
    d = {
        "type": "scene",
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",  # our fov is vertical; the image x extent follows from the aspect
            "fov": float(cam.fov_deg),
            "near_clip": 1e-3 * float(np.linalg.norm(scene.bounds[1] - scene.bounds[0])),
            "far_clip": 1e3 * float(np.linalg.norm(scene.bounds[1] - scene.bounds[0]) + np.linalg.norm(cam.position)),
            "to_world": mi.ScalarTransform4f().look_at(origin=[float(x) for x in cam.position],
                                                       target=[float(x) for x in cam.look_at],
                                                       up=[float(x) for x in cam.up]),
            "film": {"type": "hdrfilm", "width": int(width), "height": int(height), "pixel_format": "rgb",
                     "rfilter": {"type": "box"}},  # our pixels average jittered samples: a box filter
            "sampler": {"type": "independent", "sample_count": int(spp)},
        },
    }
    kinds = {}
    for i, o in enumerate(scene.objects):
        m = scene.materials[o.material]
        props = mi.Properties()
        bsdf, kind = material_dict(m)
        props["bsdf"] = mi.load_dict(bsdf)
        if emitters and area_emitters and np.any(m.emission > 0):
            props["emitter"] = mi.load_dict({"type": "area", "radiance": _rgb(m.emission)})
            kind += " + area emitter"
        kinds[o.name] = kind
        d[f"shape_{i}_{o.name}"] = _mesh(mi, o.name, o, props)
    for j, light in enumerate(scene.lights):
        if light.kind == "area":
            continue  # its object is an area emitter already
        if light.kind != "point" or light.falloff != "inverse_square":
            raise ValueError(f"light {j}: only inverse-square point lights are converted (got {light.kind})")
        if emitters and point_lights:
            d[f"light_{j}"] = {"type": "point", "position": [float(x) for x in light.position],
                               "intensity": _rgb(np.asarray(light.intensity) * point_scale)}
    if np.any(scene.ambient > 0):
        notes.append(f"our ambient term I_a = {scene.ambient.tolist()} (times k_a) has no Mitsuba counterpart")
    t0 = time.perf_counter()
    ms = mi.load_dict(d)
    return ms, time.perf_counter() - t0, kinds, notes


# -- measurements --------------------------------------------------------------------------------

def rel_rmse(a, b, mask=None) -> float:
    """sqrt(mean((a − b)²)) / sqrt(mean(b²)) over all channels (of the masked pixels)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if mask is not None:
        a, b = a[mask], b[mask]
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


def diffuse_mask(scene, accel, width, height):
    """Pixels whose 3×3 grid of film points (corners, edge midpoints, centre) all hit diffuse
    surfaces (no mirror, glass or emitter), through our camera convention (``raytrace/render/camera.py``)."""
    import raytrace
    cam = scene.camera
    f, r, u = camera_basis(cam)
    th = math.tan(math.radians(cam.fov_deg) / 2)
    ok = np.ones((height, width), bool)
    diffuse = np.array([kind_is_diffuse(m) for m in scene.materials])
    obj_mat = np.array([o.material for o in scene.objects])
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    for dy in (0.0, 0.5, 1.0):
        for dx in (0.0, 0.5, 1.0):
            sx = (2 * (xs + dx) / width - 1) * th * width / height
            sy = (1 - 2 * (ys + dy) / height) * th
            dirs = f + sx[..., None] * r + sy[..., None] * u
            dirs = dirs.reshape(-1, 3)
            hit = raytrace.trace(scene, np.broadcast_to(cam.position, dirs.shape), dirs, accel=accel)["object"]
            good = hit >= 0
            good[good] = diffuse[obj_mat[hit[good]]]
            ok &= good.reshape(height, width)
    return ok


def kind_is_diffuse(m) -> bool:
    return not (np.max(m.kt) > 0 or np.max(m.kr) > 0 or np.max(m.emission) > 0)


def timed(fn):
    """(wall seconds, result, CPU use: this process's CPU seconds over wall seconds × cores)."""
    import resource
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    res = fn()
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return dt, res, cpu / (dt * (os.cpu_count() or 1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Needs Mitsuba 3 (pip install mitsuba, or the 'peer' extra); "
                                        "its scalar_rgb variant runs on any CPU.")
    ap.add_argument("--scene", help="scene (default: the shipped cornell_box.toml)")
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--height", type=int, default=512)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--max-depth", type=int, help="our max_depth (default: the scene's); Mitsuba path "
                                                  "gets max_depth + 2 (camera segment and the light's)")
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds, best of each taken (default 3)")
    ap.add_argument("--variant", default="scalar_rgb", help="Mitsuba variant (default scalar_rgb)")
    ap.add_argument("--no-check", action="store_true", help="skip the untimed diffuse check renders")
    ap.add_argument("--reference-spp", type=int, default=64,
                    help="spp of an untimed Mitsuba path render used as a less noisy reference (0: none)")
    ap.add_argument("--json", metavar="OUT.json", help="also write the figures as JSON")
    ap.add_argument("--out-dir", help="save ours, mitsuba_direct, mitsuba_path (and the reference) here as "
                                      ".png (the scene's exposure, sRGB) and .npy (linear radiance)")
    args = ap.parse_args(argv)
    if min(args.width, args.height, args.spp, args.repeat) < 1 or args.reference_spp < 0:
        ap.error("--width, --height, --spp and --repeat must be ≥ 1 and --reference-spp ≥ 0")

    mi = import_mitsuba(args.variant)
    import drjit as dr

    import raytrace
    from raytrace.accel.accel import Accel
    from raytrace.render.film import save_image, write_json
    from raytrace.scene.model import shipped_scene

    path = args.scene or shipped_scene("cornell_box.toml")
    scene = raytrace.load_scene(path)
    W, H, spp = args.width, args.height, args.spp
    depth = scene.render["max_depth"] if args.max_depth is None else args.max_depth
    exposure = scene.render.get("exposure", 0.0)

    # ours: BVH once, kernel compiled by a tiny render with the same effects, then timed renders
    t0 = time.perf_counter()
    accel = Accel(scene)
    build_s = time.perf_counter() - t0
    raytrace.render(scene, width=8, height=8, spp=spp, max_depth=depth, accel=accel)

    # Mitsuba: scene loaded (BVH built), each integrator warmed up at 1 spp
    ms, load_s, kinds, notes = to_mitsuba(mi, scene, W, H, spp)
    integrators = {"direct": mi.load_dict({"type": "direct"}),
                   "path": mi.load_dict({"type": "path", "max_depth": depth + 2})}
    for integ in integrators.values():
        mi.render(ms, integrator=integ, spp=1)

    # timed rounds, interleaved (ours, direct, path, ours, ...) so that other load on the machine
    # falls on all three alike; the best of each is kept
    runs = {"ours": lambda k: raytrace.render(scene, width=W, height=H, spp=spp, max_depth=depth, accel=accel)}
    for name, integ in integrators.items():
        runs[name] = lambda k, integ=integ: np.array(mi.render(ms, integrator=integ, spp=spp, seed=1 + k))
    times = {name: [] for name in runs}
    best = {}
    for k in range(args.repeat):
        for name, fn in runs.items():
            dt, res, util = timed(lambda: fn(k))
            times[name].append({"seconds": dt, "cpu_use": util})
            if name not in best or dt < best[name][0]:
                best[name] = (dt, res, util)
            print(f"round {k + 1}: {name:<6} {dt:7.3f} s (CPU use {100 * util:3.0f} %)", flush=True)
    ours_s, ours, _ = best["ours"]
    mit = {name: {"seconds": best[name][0], "image": best[name][1], "cpu_use": best[name][2]}
           for name in integrators}
    print(f"ours: trace {ours.stats['trace_s']:.3f} s of the best, {ours.stats['rays_total'] / 1e6:.2f} M rays; "
          f"BVH build {build_s:.3f} s and Mitsuba scene load {load_s:.3f} s not timed", flush=True)

    img = ours.image.astype(np.float64)
    agree = {f"rel_rmse_vs_mitsuba_{k}": rel_rmse(img, v["image"]) for k, v in mit.items()}
    check = None
    if not args.no_check:
        # our model without ambient vs Mitsuba direct lit by the point light alone, diffuse pixels only
        import copy
        flat = copy.copy(scene)
        flat.ambient = np.zeros(3)
        ours0 = raytrace.render(flat, width=W, height=H, spp=spp, max_depth=depth, accel=accel).image
        ms_pt, _, _, _ = to_mitsuba(mi, scene, W, H, spp, area_emitters=False)
        m_pt = np.array(mi.render(ms_pt, integrator=integrators["direct"], spp=spp, seed=99))
        mask = diffuse_mask(scene, accel, W, H)
        rel = np.abs(ours0 - m_pt).mean(axis=-1)[mask] / np.maximum(m_pt.mean(axis=-1)[mask], 1e-12)
        check = {"pixels": int(mask.sum()), "rel_rmse": rel_rmse(ours0, m_pt, mask),
                 "median_rel_diff": float(np.median(rel)),
                 "mean_ratio": float(ours0[mask].mean() / m_pt[mask].mean())}
        agree["diffuse_check"] = check
    ref = None
    if args.reference_spp > 0:
        ref = np.array(mi.render(ms, integrator=integrators["path"], spp=args.reference_spp, seed=1234))
        agree["reference_spp"] = args.reference_spp
        agree["rel_rmse_ours_vs_path_reference"] = rel_rmse(img, ref)
        agree["rel_rmse_mitsuba_path_vs_path_reference"] = rel_rmse(mit["path"]["image"], ref)
        agree["rel_rmse_mitsuba_direct_vs_path_reference"] = rel_rmse(mit["direct"]["image"], ref)

    res = {
        "machine": platform.machine(), "cores": os.cpu_count(), "scene": scene.source,
        "triangles": scene.triangle_count, "width": W, "height": H, "spp": spp,
        "our_max_depth": depth, "mitsuba_path_max_depth": depth + 2,
        "mitsuba_version": mi.__version__, "mitsuba_variant": mi.variant(), "mitsuba_threads": dr.thread_count(),
        "repeat": args.repeat, "rounds": times,
        "cpu_use_of_best": {"ours": best["ours"][2], **{k: v["cpu_use"] for k, v in mit.items()}},
        "warm_up": "excluded: our BVH build and kernel compile, Mitsuba's scene load and a 1-spp run per integrator",
        "ours_s": ours_s, "ours_trace_s": ours.stats["trace_s"], "ours_rays": ours.stats["rays"],
        "ours_bvh_build_s": build_s, "mitsuba_load_s": load_s,
        "mitsuba_direct_s": mit["direct"]["seconds"], "mitsuba_path_s": mit["path"]["seconds"],
        "ratio_ours_over_direct": ours_s / mit["direct"]["seconds"],
        "ratio_ours_over_path": ours_s / mit["path"]["seconds"],
        "agreement": agree, "conversion": kinds, "notes": notes,
    }

    print()
    print(f"{W}x{H}, {spp} spp, {scene.triangle_count:,} triangles; Mitsuba {mi.__version__} {mi.variant()} "
          f"({dr.thread_count()} threads), best of {args.repeat}, warm-up excluded")
    print(f"{'renderer':<28} {'seconds':>9} {'ours / it':>10} {'rel. RMSE ours vs it':>21}")
    print(f"{'ours (Whitted, depth ' + str(depth) + ')':<28} {ours_s:9.3f} {'':>10} {'':>21}")
    for k, label in (("direct", "mitsuba direct"), ("path", f"mitsuba path (max_depth {depth + 2})")):
        print(f"{label:<28} {mit[k]['seconds']:9.3f} {ours_s / mit[k]['seconds']:10.3f} "
              f"{agree['rel_rmse_vs_mitsuba_' + k]:21.4f}")
    if check:
        print(f"diffuse check (no ambient vs direct, point light only, {check['pixels']} pixels): "
              f"rel. RMSE {check['rel_rmse']:.4f}, median |difference| {100 * check['median_rel_diff']:.2f} %, "
              f"mean ours/mitsuba {check['mean_ratio']:.4f}")
    if ref is not None:
        print(f"against Mitsuba path at {args.reference_spp} spp (untimed): rel. RMSE ours "
              f"{agree['rel_rmse_ours_vs_path_reference']:.4f}, Mitsuba path at {spp} spp "
              f"{agree['rel_rmse_mitsuba_path_vs_path_reference']:.4f}, Mitsuba direct at {spp} spp "
              f"{agree['rel_rmse_mitsuba_direct_vs_path_reference']:.4f}")
    for n in notes:
        print(f"note: {n}")

    if args.out_dir:
        os.makedirs(args.out_dir, exist_ok=True)
        ims = [("ours", img), ("mitsuba_direct", mit["direct"]["image"]), ("mitsuba_path", mit["path"]["image"])]
        if ref is not None:
            ims.append((f"mitsuba_path_{args.reference_spp}spp", ref))
        for name, im in ims:
            save_image(os.path.join(args.out_dir, name + ".png"), im, exposure)
            save_image(os.path.join(args.out_dir, name + ".npy"), im.astype(np.float32))
    if args.json:
        write_json(args.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
