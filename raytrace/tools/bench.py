"""``raytrace bench``: Mrays/s of our closest-hit and any-hit queries against Embree, same rays.

For each mesh (a ~100k-triangle icosphere-and-torus mesh, and the Cornell box) and each ray set
(camera rays through the image, random rays from inside the bounds) it times:

* ours, closest hit (``raytrace.trace``) and any hit (``raytrace.occluded``), on every core;
* Embree (embreex), one ``run`` call (``INTERSECT`` and ``OCCLUDED``) on the same float32 rays.

Each is the best of ``--repeat`` runs after a warm-up, in one process, so machine noise mostly
cancels in the ratio ours/Embree (> 1: we are faster). The time to build each mesh's ``Accel``
(scene set-up and BVH) is reported too.
"""
from __future__ import annotations

import platform
import time

import numpy as np
import trimesh

from raytrace.accel.accel import Accel, occluded, trace
from raytrace.parallel import worker_count
from raytrace.render.camera import camera_params
from raytrace.render.film import write_json
from raytrace.scene.model import shipped_scene
from raytrace.scene.loading import load_scene
from raytrace.tools import cli_args
from raytrace.tools.embree_ref import EmbreeReference

BENCH_RAYS = 500_000


def add_bench_parser(sub):
    b = sub.add_parser("bench", help="ray-casting speed against Embree on the same rays",
                       description=__doc__.split("\n\n")[0])
    b.add_argument("--rays", type=int, default=BENCH_RAYS, help=f"rays per set (default {BENCH_RAYS})")
    b.add_argument("--repeat", type=int, default=3, help="best of this many timed runs (default 3)")
    b.add_argument("--json", metavar="OUT.json", help="also write the figures as JSON")
    cli_args.add_device(b, "where our kernels run")
    return b


def meshes():
    """name → scene (a ~100k-triangle mesh and the Cornell box)."""
    ico = trimesh.creation.icosphere(subdivisions=6)          # 81,920 triangles
    tor = trimesh.creation.torus(1.6, 0.3, 160, 64)           # 20,480 triangles
    v = np.concatenate([ico.vertices, tor.vertices])
    f = np.concatenate([ico.faces, tor.faces + len(ico.vertices)])
    big = load_scene({"camera": {"position": [0, 1.5, 5], "look_at": [0, 0, 0]}, "materials": {"m": {"kd": 0.5}},
                      "objects": [{"name": "mesh", "type": "mesh", "material": "m", "vertices": v.tolist(),
                                   "faces": f.tolist()}]})
    return {"sphere_torus_100k": big, "cornell_box": load_scene(shipped_scene("cornell_box.toml"))}


def ray_sets(scene, accel, n, seed=0):
    rng = np.random.default_rng(seed)
    side = int(np.sqrt(n))
    cam = camera_params(scene.camera, side, side, np.zeros(3))
    f, r, u = (np.array(list(x), np.float64) for x in (cam.forward, cam.right, cam.up))
    xs = (np.arange(side) + 0.5) / side * 2 - 1
    sx, sy = np.meshgrid(xs * cam.half_height, -xs * cam.half_height)
    d_cam = f + sx.reshape(-1, 1) * r + sy.reshape(-1, 1) * u
    o_cam = np.broadcast_to(scene.camera.position, d_cam.shape)
    lo, hi = scene.bounds
    o_rand = lo + rng.random((n, 3)) * (hi - lo)
    d_rand = rng.normal(size=(n, 3))
    return {"camera": (o_cam, d_cam), "random": (o_rand, d_rand)}


def _best(fn, repeat):
    fn()
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def run(rays=BENCH_RAYS, repeat=3, device=None, out=print):
    rows = []
    for name, scene in meshes().items():
        Accel(scene, device)  # warm-up: kernel loads
        t0 = time.perf_counter()
        accel = Accel(scene, device)
        build_s = time.perf_counter() - t0
        out(f"{name:<18} {scene.triangle_count} triangles: Accel (scene set-up and BVH build) {build_s:.3f} s")
        tri = (scene.triangles - accel.center).astype(np.float32)
        emb = EmbreeReference(tri)
        for kind, (o, d) in ray_sets(scene, accel, rays).items():
            d = d / np.linalg.norm(d, axis=1, keepdims=True)
            ol, dl = accel.to_local(o), d.astype(np.float32)
            n = len(o)
            ours_c = _best(lambda: trace(scene, o, d, accel=accel), repeat)
            ours_a = _best(lambda: occluded(scene, o, d, accel=accel), repeat)
            emb_c = _best(lambda: emb.scene.run(ol, dl, output=1), repeat)
            emb_a = _best(lambda: emb.scene.run(ol, dl, query="OCCLUDED"), repeat)
            row = {"mesh": name, "triangles": scene.triangle_count, "accel_build_s": build_s, "rays": kind, "n": n,
                   "ours_closest_mrays": n / ours_c / 1e6, "embree_closest_mrays": n / emb_c / 1e6,
                   "ours_anyhit_mrays": n / ours_a / 1e6, "embree_anyhit_mrays": n / emb_a / 1e6}
            row["closest_ratio"] = row["ours_closest_mrays"] / row["embree_closest_mrays"]
            row["anyhit_ratio"] = row["ours_anyhit_mrays"] / row["embree_anyhit_mrays"]
            rows.append(row)
            out(f"{name:<18} {kind:<7} closest: ours {row['ours_closest_mrays']:6.2f} Mrays/s, Embree "
                f"{row['embree_closest_mrays']:6.2f} (ours/Embree {row['closest_ratio']:.2f}); any-hit: ours "
                f"{row['ours_anyhit_mrays']:6.2f}, Embree {row['embree_anyhit_mrays']:6.2f} "
                f"(ours/Embree {row['anyhit_ratio']:.2f})")
    return {"machine": platform.machine(), "threads": worker_count(), "device": accel.device,
            "rays_per_set": rays, "results": rows}


def run_bench(args) -> int:
    if args.rays < 1 or args.repeat < 1:
        raise ValueError("--rays and --repeat must be at least 1")
    res = run(args.rays, args.repeat, args.device)
    if args.json:
        write_json(args.json, res)
    return 0
