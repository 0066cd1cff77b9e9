"""``raytrace bench``: Mrays/s of our closest-hit and any-hit queries against Embree, same rays.

For each mesh (a ~100k-triangle icosphere-and-torus mesh, the Cornell box and a 1.3M-triangle
bumpy icosphere) and each ray set (camera rays through the image, random rays from inside the
bounds) it times:

* ours, closest hit (``raytrace.trace``) and any hit (``raytrace.occluded``), on every core (or
  ``--threads``);
* Embree (embreex), one ``run`` call (``INTERSECT`` and ``OCCLUDED``) on the same float32 rays,
  which casts them one after another on one thread;
* Embree on as many threads as ours: the rays in chunks, one ``run`` per chunk, from that many
  Python threads (``EmbreeReference.run_threads``; embreex releases the GIL in ``run``).

Each is the best of ``--repeat`` rounds after a warm-up, the six queries taking turns within each
round, in one process, so machine noise mostly cancels in the ratios ours/Embree (> 1: we are
faster). Embree on N threads over Embree in one call shows how far its threads scale. The time
to build each mesh's ``Accel`` (scene set-up and BVH) is reported too.
"""
from __future__ import annotations

import platform
import time

import numpy as np
import trimesh

from raytrace.accel.accel import Accel, default_device, occluded, trace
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
    b.add_argument("--mesh", action="append", choices=MESHES, metavar="NAME",
                   help="measure only this mesh (repeatable): " + ", ".join(MESHES) + " (default: all)")
    b.add_argument("--json", metavar="OUT.json", help="also write the figures as JSON")
    cli_args.add_device(b, "where our kernels run")
    cli_args.add_threads(b)
    cli_args.add_quiet(b, "print no table (write it with --json)")
    return b


def _sphere_torus():
    ico = trimesh.creation.icosphere(subdivisions=6)          # 81,920 triangles
    tor = trimesh.creation.torus(1.6, 0.3, 160, 64)           # 20,480 triangles
    v = np.concatenate([ico.vertices, tor.vertices])
    f = np.concatenate([ico.faces, tor.faces + len(ico.vertices)])
    return trimesh.Trimesh(v, f, process=False)


def _bumpy_sphere():
    """An icosphere of 1,310,720 triangles, its radius varied by low-frequency bumps (±8 %) and
    a little per-vertex noise, so the triangles face every way and few are coplanar."""
    ico = trimesh.creation.icosphere(subdivisions=8)
    v = ico.vertices
    rng = np.random.default_rng(1)
    bumps = 0.08 * np.sin(5 * v[:, 0]) * np.sin(6 * v[:, 1] + 1) * np.sin(7 * v[:, 2] + 2)
    r = 1 + bumps + 2e-4 * rng.standard_normal(len(v))
    return trimesh.Trimesh(v * r[:, None], ico.faces, process=False)


def _mesh_scene(mesh):
    return load_scene({"camera": {"position": [0, 1.5, 5], "look_at": [0, 0, 0]}, "materials": {"m": {"kd": 0.5}},
                       "objects": [{"name": "mesh", "type": "mesh", "material": "m", "mesh": mesh}]})


#: name → a function making its scene, in the order the bench measures them
_SCENES = {"sphere_torus_100k": lambda: _mesh_scene(_sphere_torus()),
           "cornell_box": lambda: load_scene(shipped_scene("cornell_box.toml")),
           "bumpy_sphere_1m": lambda: _mesh_scene(_bumpy_sphere())}
MESHES = tuple(_SCENES)


def meshes(names=MESHES):
    """name → scene, for the named bench meshes (all by default), built one at a time."""
    for name in names:
        yield name, _SCENES[name]()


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


def _best(fns: dict, repeat: int) -> dict:
    """name → the least seconds of ``repeat`` timed calls of each function, after one warm-up call
    of each; the functions take turns within each round, so a slow spell of the machine falls on
    all of them."""
    for fn in fns.values():
        fn()
    best = dict.fromkeys(fns, np.inf)
    for _ in range(repeat):
        for name, fn in fns.items():
            t = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t)
    return best


def _row(name, scene, build_s, kind, n, secs, threads):
    mr = {k: n / v / 1e6 for k, v in secs.items()}
    row = {"mesh": name, "triangles": scene.triangle_count, "accel_build_s": build_s, "rays": kind, "n": n}
    for q in ("closest", "anyhit"):
        row.update({f"ours_{q}_mrays": mr[f"ours_{q}"], f"embree_{q}_mrays": mr[f"embree_{q}"],
                    f"embree_threads_{q}_mrays": mr[f"embree_threads_{q}"]})
    for q in ("closest", "anyhit"):
        row[f"{q}_ratio"] = mr[f"ours_{q}"] / mr[f"embree_{q}"]
        row[f"{q}_ratio_same_threads"] = mr[f"ours_{q}"] / mr[f"embree_threads_{q}"]
        row[f"embree_{q}_thread_scaling"] = mr[f"embree_threads_{q}"] / mr[f"embree_{q}"]
    row["embree_threads"] = threads
    return row


def _line(row, threads):
    parts = []
    for q, label in (("closest", "closest"), ("anyhit", "any-hit")):
        parts.append(f"{label}: ours {row[f'ours_{q}_mrays']:6.2f} Mrays/s, Embree {row[f'embree_{q}_mrays']:6.2f} "
                     f"(ours/Embree {row[f'{q}_ratio']:.2f}), Embree×{threads} "
                     f"{row[f'embree_threads_{q}_mrays']:6.2f} (ours/Embree×{threads} "
                     f"{row[f'{q}_ratio_same_threads']:.2f})")
    return f"{row['mesh']:<18} {row['rays']:<7} " + "; ".join(parts)


def run(rays=BENCH_RAYS, repeat=3, device=None, out=print, mesh_names=MESHES):
    rows = []
    threads = worker_count()
    warm = False
    for name, scene in meshes(mesh_names):
        if not warm:
            Accel(scene, device)  # warm-up: kernel loads
            warm = True
        t0 = time.perf_counter()
        accel = Accel(scene, device)
        build_s = time.perf_counter() - t0
        out(f"{name:<18} {scene.triangle_count} triangles: Accel (scene set-up and BVH build) {build_s:.3f} s")
        tri = (scene.triangles - accel.center).astype(np.float32)
        emb = EmbreeReference(tri)
        for kind, (o, d) in ray_sets(scene, accel, rays).items():
            d = d / np.linalg.norm(d, axis=1, keepdims=True)
            ol, dl = accel.to_local(o), d.astype(np.float32)
            secs = _best({
                "ours_closest": lambda: trace(scene, o, d, accel=accel),
                "ours_anyhit": lambda: occluded(scene, o, d, accel=accel),
                "embree_closest": lambda: emb.scene.run(ol, dl, output=1),
                "embree_anyhit": lambda: emb.scene.run(ol, dl, query="OCCLUDED"),
                "embree_threads_closest": lambda: emb.run_threads(ol, dl, "INTERSECT", threads),
                "embree_threads_anyhit": lambda: emb.run_threads(ol, dl, "OCCLUDED", threads)}, repeat)
            row = _row(name, scene, build_s, kind, len(o), secs, threads)
            rows.append(row)
            out(_line(row, threads))
        del accel, emb
    return {"machine": platform.machine(), "threads": threads, "device": device or default_device(),
            "rays_per_set": rays, "results": rows}


def run_bench(args) -> int:
    if args.rays < 1 or args.repeat < 1:
        raise ValueError("--rays and --repeat must be at least 1")
    res = run(args.rays, args.repeat, args.device, out=cli_args.printer(args.quiet),
              mesh_names=tuple(dict.fromkeys(args.mesh or MESHES)))
    if args.json:
        write_json(args.json, res)
    return 0
