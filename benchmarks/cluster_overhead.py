"""What a Dask cluster costs against the threaded render in one process, on the same cores.

    PYTHONPATH=. python benchmarks/cluster_overhead.py [--workers 2] [--size 512] [--spp 16] [--tile 128]
                                                      [--frames 4 --frame-size 128 --frame-spp 4] [--json OUT.json]

Tiles: the default scene (cornell_box.toml) at SIZE², SPP spp, cut into TILE-pixel tiles (512 / 128:
16 tiles) on a LocalCluster of WORKERS worker processes (one thread each), against
``raytrace.render`` in this process with WORKERS threads; both after a warm-up (kernels compiled,
the cluster started), so the figures are the steady state: tiles per second, the overhead in %
of the threaded render's time, and the overhead per tile in ms; also against the threaded render
given its BVH (as the workers keep theirs between renders of a scene), and the cluster's render of
a scene its workers have not seen (sent, and its BVH built on each); and the CPU seconds of each
(this process and the workers: what the cluster adds when the cores are not shared). Frames: FRAMES frames of
FRAME_SIZE², one task each, the same way. The cluster's start-up (seconds: worker processes,
their imports and kernel loads) is reported apart. Both images are checked bit-identical.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

import numpy as np


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--spp", type=int, default=16)
    p.add_argument("--tile", type=int, default=128)
    p.add_argument("--frames", type=int, default=4)
    p.add_argument("--frame-size", type=int, default=128)
    p.add_argument("--frame-spp", type=int, default=4)
    p.add_argument("--repeat", type=int, default=2, help="timed runs of each (the best is kept)")
    p.add_argument("--json", help="also write the figures here")
    a = p.parse_args(argv)

    import raytrace
    from raytrace.scene.model import shipped_scene
    from raytrace.accel.accel import Accel
    from raytrace.tools.cluster import DaskEngine

    scene = raytrace.load_scene(shipped_scene("cornell_box.toml"))
    img = dict(width=a.size, height=a.size, spp=a.spp)

    def cpu(engine=None):
        """CPU seconds so far of this process (its threads, and a LocalCluster's scheduler) and the
        engine's worker processes."""
        return time.process_time() + (sum(engine.client.run(time.process_time).values()) if engine else 0.0)

    cpu_of = {}

    def best(fn, engine=None, name=None):
        times, out = [], None
        for _ in range(a.repeat):
            c0, t0 = cpu(engine), time.perf_counter()
            out = fn()
            times.append((time.perf_counter() - t0, cpu(engine) - c0))
        wall, cpu_s = min(times)
        if name:
            cpu_of[name] = cpu_s   # of the fastest run
        return wall, out

    raytrace.render(scene, width=32, height=32, spp=1, threads=a.workers)  # compile here
    local_s, local = best(lambda: raytrace.render(scene, **img, threads=a.workers), name="local")
    bvh = Accel(scene, "cpu")   # the BVH kept, as the cluster's workers keep theirs between renders
    kept_s, kept = best(lambda: raytrace.render(scene, **img, threads=a.workers, accel=bvh), name="kept")
    local_tiles_s, tiled = best(lambda: raytrace.render(scene, **img, tile=a.tile, threads=a.workers))
    lf_s, _ = best(lambda: raytrace.render(scene, width=a.frame_size, height=a.frame_size, spp=a.frame_spp,
                                           frames=f"0:{a.frames}", threads=a.workers))
    t0 = time.perf_counter()
    with DaskEngine(f"local:{a.workers}") as eng:
        start_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        raytrace.render(scene, width=32, height=32, spp=1, cluster=eng, tile=16)  # warm: workers load kernels
        warm_s = time.perf_counter() - t0
        cl_s, cl = best(lambda: raytrace.render(scene, **img, cluster=eng, tile=a.tile), eng, "cluster")
        # a scene the workers have not seen (another key, the same image): sent, BVH built on each
        fresh = iter(range(1000))
        new_s, _ = best(lambda: raytrace.render(dataclasses.replace(scene, source=f"{scene.source}#{next(fresh)}"),
                                                **img, cluster=eng, tile=a.tile))
        cf_s, _ = best(lambda: raytrace.render(scene, width=a.frame_size, height=a.frame_size, spp=a.frame_spp,
                                               frames=f"0:{a.frames}", cluster=eng))
        # the fixed cost of a task: 64 tiles of 4x4 pixels at 1 spp (next to no tracing)
        tiny = dict(width=32, height=32, spp=1, tile=4)
        tiny_s, tr = best(lambda: raytrace.render(scene, **tiny, cluster=eng))
        tiny_local_s, _ = best(lambda: raytrace.render(scene, **tiny, threads=1))
    n_tiny = tr.stats["cluster"]["tasks"]
    n_tiles = cl.stats["cluster"]["tasks"]
    assert np.array_equal(local.image, cl.image) and np.array_equal(local.image, tiled.image), "not bit-identical"
    assert np.array_equal(local.image, kept.image), "not bit-identical"
    res = {
        "cpu_cores": len(os.sched_getaffinity(0)), "workers": a.workers,
        "tiles": {"image": f"{a.size}x{a.size}", "spp": a.spp, "tile": a.tile, "tiles": n_tiles,
                  "local_threaded_s": local_s, "local_tiled_s": local_tiles_s, "cluster_s": cl_s,
                  "tiles_per_s_cluster": n_tiles / cl_s, "tiles_per_s_local": n_tiles / local_s,
                  "overhead_pct": 100 * (cl_s - local_s) / local_s,
                  "overhead_per_tile_ms": 1000 * (cl_s - local_s) / n_tiles, "bit_identical": True,
                  "local_bvh_kept_s": kept_s, "overhead_bvh_kept_pct": 100 * (cl_s - kept_s) / kept_s,
                  "cluster_new_scene_s": new_s, "overhead_new_scene_pct": 100 * (new_s - local_s) / local_s,
                  "cpu_s": cpu_of, "cpu_overhead_bvh_kept_pct": 100 * (cpu_of["cluster"] - cpu_of["kept"]) / cpu_of["kept"]},
        "frames": {"image": f"{a.frame_size}x{a.frame_size}", "spp": a.frame_spp, "frames": a.frames,
                   "local_threaded_s": lf_s, "cluster_s": cf_s, "frames_per_s_cluster": a.frames / cf_s,
                   "frames_per_s_local": a.frames / lf_s, "overhead_pct": 100 * (cf_s - lf_s) / lf_s,
                   "overhead_per_frame_ms": 1000 * (cf_s - lf_s) / a.frames},
        "per_task": {"tasks": n_tiny, "cluster_s": tiny_s, "local_s": tiny_local_s,
                     "cluster_ms_per_task": 1000 * tiny_s / n_tiny, "local_ms_per_task": 1000 * tiny_local_s / n_tiny},
        "cluster_start_s": start_s, "cluster_warm_up_s": warm_s,
    }
    t, f = res["tiles"], res["frames"]
    print(f"tiles : {n_tiles} of {a.tile}px at {a.size}², {a.spp} spp: local threaded {local_s:.2f} s "
          f"(tile by tile {local_tiles_s:.2f} s), cluster {cl_s:.2f} s = {t['tiles_per_s_cluster']:.2f} tiles/s; "
          f"overhead {t['overhead_pct']:+.1f}% ({t['overhead_per_tile_ms']:+.0f} ms/tile)")
    print(f"        both keeping the BVH: local {kept_s:.2f} s, cluster {cl_s:.2f} s: overhead "
          f"{t['overhead_bvh_kept_pct']:+.1f}%; a scene new to the workers: cluster {new_s:.2f} s, "
          f"{t['overhead_new_scene_pct']:+.1f}% against the local render that builds its BVH")
    print(f"        CPU seconds (all processes): local {cpu_of['local']:.2f}, with its BVH kept {cpu_of['kept']:.2f}, "
          f"cluster {cpu_of['cluster']:.2f} ({t['cpu_overhead_bvh_kept_pct']:+.1f}%; on a busy machine the "
          "wall-clock figures mostly measure the other jobs)")
    print(f"frames: {a.frames} of {a.frame_size}², {a.frame_spp} spp: local {lf_s:.2f} s, cluster {cf_s:.2f} s = "
          f"{f['frames_per_s_cluster']:.2f} frames/s; overhead {f['overhead_pct']:+.1f}% "
          f"({f['overhead_per_frame_ms']:+.0f} ms/frame)")
    print(f"per task: {n_tiny} tasks of 4x4 px at 1 spp: cluster {1000 * tiny_s / n_tiny:.1f} ms/task, "
          f"in process {1000 * tiny_local_s / n_tiny:.1f} ms/task")
    print(f"cluster start {start_s:.2f} s, first render (workers load the kernel) {warm_s:.2f} s; "
          f"{a.workers} workers on {res['cpu_cores']} cores")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
