"""Benchmark: our BVH build's phases on a large mesh.

    python benchmarks/bvh_build_bench.py                      # 5 M random triangles, 3 rounds
    python benchmarks/bvh_build_bench.py --mesh sphere --triangles 1000000 --repeat 5

Builds the BVH of one mesh the way ``Accel`` does (padded float32 triangle boxes, the binary
build, the collapse to 8-wide nodes and their child orders) and prints the seconds of each phase
per round (wall clock; ``cpu``: the process's CPU seconds in the round, all threads, the SAH cost
included, which tells a loaded machine's missing cores from slower code), then each phase's
median and the tree's statistics (nodes, depth, SAH cost of the wide tree, traversal-stack need).
Meshes: ``random`` (the default), random small triangles in a unit cube (memory order unrelated
to position: the hard case); ``sphere``, a uv sphere of 791 rings and 1582 segments (about 5 M
triangles; ``--triangles`` scales it). Kernels are loaded before the first round; threads as
``--threads`` (default every core).

To compare two versions of the code, run this script alternately from each checkout
(``PYTHONPATH=<checkout>``), in the same load conditions.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import trimesh

from raytrace.accel import bvh_build
from raytrace.accel.accel import init_warp, padded_boxes
from raytrace.accel.bvh_traverse import BVH_WIDTH
from raytrace.parallel import using_threads, worker_count

#: ``boxes``: the padded triangle boxes (``Accel``'s, before the build); the rest as ``timings`` of
#: ``bvh_build.build`` and ``collapse_wide`` (``orders``: the code before the collapse made them).
PHASES = ("boxes", "setup", "top", "subtrees", "nodes", "collapse", "orders")


def mesh_triangles(kind: str, triangles: int, seed: int = 1) -> np.ndarray:
    """(n, 3, 3) float64 triangles of the named mesh, about ``triangles`` of them."""
    if kind == "sphere":
        rings = max(4, int(round((triangles / 8) ** 0.5)))
        m = trimesh.creation.uv_sphere(radius=1.0, count=[rings, 2 * rings])
        return np.asarray(m.vertices)[np.asarray(m.faces)]
    rng = np.random.default_rng(seed)
    size = 2.0 / triangles ** (1 / 3)
    base = rng.random((triangles, 1, 3))
    return base + size * (rng.random((triangles, 3, 3)) - 0.5)


def wide_sah(wide: bvh_build.WideBvh) -> float:
    """SAH cost of the wide tree relative to its root box: Σ over visited nodes of P(visit)·1 +
    Σ over leaves of P(visit)·count (one node visit = one triangle test, as the build's cost)."""
    box = wide.planes.reshape(-1, 6, BVH_WIDTH).astype(np.float64)
    ext = np.maximum(box[:, 3:] - box[:, :3], 0.0)
    area = ext[:, 0] * ext[:, 1] + ext[:, 1] * ext[:, 2] + ext[:, 2] * ext[:, 0]  # (m, W)
    ch = wide.child
    used = ch != 0
    root = np.max(np.where(used[0], box[0, 3:], -np.inf), axis=1) - np.min(np.where(used[0], box[0, :3], np.inf), axis=1)
    root_area = root[0] * root[1] + root[1] * root[2] + root[2] * root[0]
    count = np.where(ch < 0, (-ch - 1) % 8 + 1, 0)
    return float(1.0 + (area * np.where(ch > 0, 1.0, 0.0)).sum() / root_area + (area * count).sum() / root_area)


def one_round(tri: np.ndarray, extent: float) -> tuple[dict, dict, float]:
    t = {}
    c0 = time.process_time()
    t0 = time.perf_counter()
    lo, hi = padded_boxes(tri, extent)
    t["boxes"] = time.perf_counter() - t0
    built = bvh_build.build(lo, hi, "cpu", timings=t)
    wide = bvh_build.collapse_wide(built.nodes, timings=t)
    stats = dict(binary_nodes=built.node_count, depth=built.depth, wide_nodes=len(wide.child),
                 stack_need=wide.stack_need, sah=wide_sah(wide))
    return t, stats, time.process_time() - c0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mesh", choices=("sphere", "random"), default="random")
    ap.add_argument("--triangles", type=int, default=5_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args(argv)
    init_warp()
    tri = mesh_triangles(args.mesh, args.triangles)
    extent = float(np.linalg.norm(tri.reshape(-1, 3).max(0) - tri.reshape(-1, 3).min(0)))
    with using_threads(args.threads):
        small = tri[:1000]
        one_round(small, extent)  # loads the kernels
        print(f"{args.mesh}: {len(tri):,} triangles, {worker_count()} threads")
        print("round " + " ".join(f"{p:>8}" for p in PHASES) + "    total      cpu")
        rows, cpus = [], []
        for r in range(args.repeat):
            t, stats, cpu = one_round(tri, extent)
            rows.append(t)
            cpus.append(cpu)
            print(f"{r:>5} " + " ".join(f"{t.get(p, 0.0):8.3f}" for p in PHASES) + f" {sum(t.values()):8.3f} {cpu:8.3f}")
    med = {p: statistics.median(row.get(p, 0.0) for row in rows) for p in PHASES}
    print("  med " + " ".join(f"{med[p]:8.3f}" for p in PHASES)
          + f" {statistics.median(sum(row.values()) for row in rows):8.3f} {statistics.median(cpus):8.3f}")
    print("tree: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in stats.items()))


if __name__ == "__main__":
    main()
