"""Host side of our BVH: a binned-SAH build (kernels in :mod:`raytrace.accel.bvh_build_kernels`) and
the flat arrays the traversal of :mod:`raytrace.accel.intersect` reads (layout in
:mod:`raytrace.accel.bvh_traverse`).

The build first sorts the items along the Morton curve of their box centres (so its partitions
read neighbouring memory whatever the input order), then builds in waves from the root: each wave
runs its tasks on every core and hands back the ranges below ``WAVE_SHRINK`` of its largest task,
until every range holds at most ``n / (8 · workers)`` items and a last wave builds those subtrees
whole. Only the root's split runs on one thread. It stops SAH splitting at depth ``SAH_DEPTH_MAX``
and halves ranges from there, so the depth stays below the traversal stack. :func:`collapse_wide`
turns the binary tree into the ``BVH_WIDTH``-wide one the ray queries traverse, also on every core
below its top. Phase times: ``benchmarks/bvh_build_bench.py`` (docs/performance.md).

Measured (one thread, the 100k-triangle bench mesh and the Cornell box): leaf sizes 2, 4 and 8 and
traversal costs 0.5, 1 and 2 were within the machine's noise of each other; 4 and 1 are kept.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import warp as wp

from raytrace.accel import bvh_build_kernels as bk
from raytrace.accel import collapse_kernels as ck
from raytrace.accel.bvh_traverse import BVH_WIDTH, TRAVERSAL_STACK, WIDE_STACK, BvhNode, LeafTri, vec_wide, vec_wide_i
from raytrace.parallel import launch_chunked, load_kernel, worker_count

#: Most items in one leaf (the reference encoding allows up to 8).
LEAF_MAX = 4
#: Cost of one node visit relative to one triangle test, in the SAH.
TRAVERSAL_COST = 1.0
#: Below this depth the builder splits by SAH; from it on it halves ranges (depth ≤ this + log2 n).
SAH_DEPTH_MAX = 32
#: Wide nodes per core left waiting by the collapse's top, each then the root of one core's task.
COLLAPSE_WAITING = 64
#: Binary nodes from which the collapse runs on every core (below, on one thread it takes < 0.1 s,
#: and the unused numbers of the subtrees' blocks would be a noticeable share of the nodes).
COLLAPSE_PARALLEL_MIN = 200_000
#: A wave of the build hands back the ranges below this fraction of its largest task's items.
WAVE_SHRINK = 0.6


@dataclass
class BuiltBvh:
    nodes: np.ndarray      # structured (BvhNode.numpy_dtype()), node 0 is the root
    order: np.ndarray      # (n,) int32: item of each leaf slot
    depth: int             # deepest node (root = 0)
    node_count: int


def _i32(n, device, values=None):
    if values is None:
        return wp.zeros(max(n, 1), dtype=wp.int32, device=device)
    return wp.array(np.asarray(values, dtype=np.int32), dtype=wp.int32, device=device)


def _lap(timings, key, t0):
    """Add the seconds since ``t0`` to ``timings[key]`` (when timings is a dict); the time now."""
    t = time.perf_counter()
    if timings is not None:
        timings[key] = timings.get(key, 0.0) + t - t0
    return t


def _morton_sorted(lowers: np.ndarray, uppers: np.ndarray, d: str):
    """The item boxes and item indices sorted along the Morton curve of the box centres: the
    build's partitions then read neighbouring memory (on random input order the build took 3x as long)."""
    n = len(lowers)
    # bounds of the centres, column by column (numpy's min over axis 0 of (n, 3) was 20x slower)
    cen_lo = np.array([0.5 * lowers[:, a].min() + 0.5 * uppers[:, a].min() for a in range(3)])
    cen_hi = np.array([0.5 * lowers[:, a].max() + 0.5 * uppers[:, a].max() for a in range(3)])
    ext = (cen_hi - cen_lo).astype(np.float64)
    scale = np.where(ext > 0, 1024.0 / np.where(ext > 0, ext, 1.0), 0.0)
    cpu = d == "cpu"
    lo_in = wp.array(lowers, dtype=wp.vec3, device=d, copy=not cpu)
    hi_in = wp.array(uppers, dtype=wp.vec3, device=d, copy=not cpu)
    keys = wp.empty(n, dtype=wp.int64, device=d)
    box = wp.empty(n, dtype=bk.vec_box, device=d)
    launch_chunked(bk.morton_key_kernel, n, lambda off, cnt: [lo_in, hi_in, wp.vec3(*cen_lo), wp.vec3(*scale), off,
                                                              keys, box], d)
    if cpu:
        keys.numpy().sort()
    else:
        keys = wp.array(np.sort(keys.numpy()), dtype=wp.int64, device=d)
    out = [wp.empty(n, dtype=wp.vec3, device=d) for _ in range(2)] + [wp.empty(n, dtype=wp.int32, device=d)]
    launch_chunked(bk.gather_sorted_kernel, n, lambda off, cnt: [box, keys, off, *out], d)
    return out


def _next_wave(emitted: np.ndarray, bases: np.ndarray, used: np.ndarray):
    """The tasks a wave handed back (rows start, count, parent, side, depth), the largest first
    (for load balance), and the first node of each. Task i of the wave numbered its nodes from
    ``bases[i]`` on and used ``used[i]``; a subtree of c items needs at most c − 1 nodes, so each
    task's node range holds its nodes and then, one after another, the ranges of the tasks it
    handed back."""
    if not len(emitted):
        return emitted, bases
    owners = np.flatnonzero(used > 0)  # a task that made no node (one leaf) handed nothing back
    owners = owners[np.argsort(bases[owners], kind="stable")]
    owner = owners[np.searchsorted(bases[owners], emitted[:, 2], side="right") - 1]
    o = np.argsort(owner, kind="stable")
    emitted, owner = emitted[o], owner[o]
    need = emitted[:, 1].astype(np.int64) - 1
    before = np.cumsum(need) - need
    first = np.searchsorted(owner, owner, side="left")
    start = bases[owner] + used[owner] + before - before[first]
    big = np.argsort(-emitted[:, 1], kind="stable")
    return emitted[big], start[big]


def build(lowers: np.ndarray, uppers: np.ndarray, device: str = "cpu", leaf_max: int = LEAF_MAX,
          traversal_cost: float = TRAVERSAL_COST, timings: dict | None = None) -> BuiltBvh:
    """Binned-SAH BVH over float32 item boxes (n, 3). ``timings``, a dict, gets the seconds of
    each phase added (``setup``, ``top``: the waves before the last, ``subtrees``: the last wave,
    ``nodes``: the benchmark's rows)."""
    t0 = time.perf_counter()
    lowers = np.ascontiguousarray(lowers, dtype=np.float32)
    uppers = np.ascontiguousarray(uppers, dtype=np.float32)
    n = len(lowers)
    if n == 0:
        raise ValueError("a BVH needs at least one item")
    if not 1 <= leaf_max <= 8:
        raise ValueError("leaf_max must be in 1..8")
    dtype = BvhNode.numpy_dtype()
    if n == 1:
        nodes = np.zeros(1, dtype=dtype)
        for k in ("lo0", "lo1"):
            nodes[k][0] = lowers[0]
        for k in ("hi0", "hi1"):
            nodes[k][0] = uppers[0]
        nodes["c0"][0] = nodes["c1"][0] = -1  # leaf (0, 1) on both sides: a duplicate test is harmless
        return BuiltBvh(nodes, np.zeros(1, np.int32), 1, 1)
    d = device
    lo, hi, item = _morton_sorted(lowers, uppers, d)
    idx = wp.array(np.arange(n, dtype=np.int32), dtype=wp.int32, device=d)
    n_nodes = n - 1
    node_arr = wp.zeros(n_nodes, dtype=BvhNode, device=d)
    workers = worker_count()
    final_emit = max(leaf_max, n // (8 * workers)) if workers > 1 else 0
    out = [wp.empty(n, dtype=wp.int32, device=d) for _ in range(5)]
    out_n = _i32(1, d)
    load_kernel(bk.build_kernel, d)
    t0 = _lap(timings, "setup", t0)
    tasks = np.array([[0, n, -1, 0, 0]], dtype=np.int32)  # start, count, parent, side, depth
    bases = np.zeros(1, dtype=np.int64)
    node_count = depth = 0
    while len(tasks):
        biggest = int(tasks[:, 1].max())
        if final_emit == 0 or biggest <= final_emit:
            emit = 0  # one thread: one wave; else the last wave
        else:
            emit = max(final_emit, int(WAVE_SHRINK * biggest))
        k = len(tasks)
        cols = [_i32(k, d, tasks[:, c]) for c in range(5)]
        wb = _i32(k, d, bases)
        used_a, deep_a = _i32(k, d), _i32(k, d)
        out_n.zero_()
        launch_chunked(bk.build_kernel, k,
                       lambda off, cnt: [lo, hi, idx, *cols, wb, off, emit, leaf_max, SAH_DEPTH_MAX,
                                         float(traversal_cost), *out, out_n, node_arr, used_a, deep_a],
                       d, chunk=1)
        used = used_a.numpy()[:k].astype(np.int64)
        depth = max(depth, int(deep_a.numpy()[:k].max()))
        node_count += int(used.sum())
        m = int(out_n.numpy()[0])
        tasks, bases = _next_wave(np.stack([a.numpy()[:m] for a in out], axis=1), bases, used)
        t0 = _lap(timings, "top" if emit else "subtrees", t0)
    if depth + 1 >= TRAVERSAL_STACK:
        raise RuntimeError(f"BVH depth {depth} does not fit the traversal stack ({TRAVERSAL_STACK})")
    nodes = node_arr.numpy()
    order = item.numpy()[idx.numpy()]
    _lap(timings, "nodes", t0)
    return BuiltBvh(nodes, order, depth, node_count)


@dataclass
class WideBvh:
    planes: np.ndarray     # (6·m, BVH_WIDTH) float32: per node lox, loy, loz, hix, hiy, hiz of its children
    child: np.ndarray      # (m, BVH_WIDTH) int32 child references, 0 for an empty slot; node 0 is the root
    order: np.ndarray      # (8·m,) int32: per node and ray octant, the order its slots are pushed in
    stack_need: int        # the most traversal-stack slots a query over it can need


def collapse_wide(nodes: np.ndarray, timings: dict | None = None) -> WideBvh:
    """The ``BVH_WIDTH``-wide tree of a binary one, in the layout the queries read.

    ``order`` word 8k + octant (bit 0: x direction negative, bit 1: y, bit 2: z) lists node k's
    slots, ``ORDER_BITS`` bits each, the first lowest, in the order a query pushes them, the last
    popped first: empty slots, then the inner children, then the leaves (so a node's leaves are
    tested before its subtrees are entered: any hit on the bench's random rays 1.17–1.24× faster on
    the Cornell box, 1.03–1.06× on the 100k mesh), each group from the farthest to the nearest by
    the projection on the octant's diagonal of the box corner its rays reach first (measured better
    than the box centre on the Cornell box). The top of the wide tree is made breadth first on one
    thread until ``COLLAPSE_WAITING`` nodes per core wait, then their subtrees depth first on every
    core (:mod:`raytrace.accel.collapse_kernels`), each node with its orders. ``timings`` as in
    :func:`build` (``collapse``).
    """
    t0 = time.perf_counter()
    d = "cpu"
    n = len(nodes)
    node_arr = wp.array(np.ascontiguousarray(nodes), dtype=BvhNode, device=d, copy=False)
    workers = worker_count()
    parallel = workers > 1 and n >= COLLAPSE_PARALLEL_MIN
    waiting_max = COLLAPSE_WAITING * workers if parallel else n + 1
    # room for every node, and for the numbers each waiting subtree may leave unused
    cap = n + (ck.ID_BLOCK * (waiting_max + BVH_WIDTH) if parallel else 0)
    queue, pending = _i32(cap, d), _i32(cap, d)
    planes = wp.zeros(6 * cap, dtype=vec_wide, device=d)
    child = wp.zeros(cap, dtype=vec_wide_i, device=d)
    words = _i32(8 * cap, d)
    count = _i32(3, d)
    load_kernel(ck.collapse_top_kernel, d)
    wp.launch(ck.collapse_top_kernel, dim=1, inputs=[node_arr, waiting_max, queue, pending, planes, child, words, count],
              device=d)
    m, need, made = (int(x) for x in count.numpy())
    if made < m:
        counter = _i32(1, d, [m])
        need_out = _i32(m - made, d)
        launch_chunked(ck.collapse_subtree_kernel, m - made,
                       lambda off, cnt: [node_arr, made, off, queue, pending, planes, child, words, counter, need_out],
                       d, chunk=1)
        m = int(counter.numpy()[0])
        need = max(need, int(need_out.numpy().max()))
    if need > WIDE_STACK:
        raise RuntimeError(f"the {BVH_WIDTH}-wide BVH needs {need} traversal-stack slots, more than {WIDE_STACK}")
    pl = planes.numpy()[:6 * m]
    box = pl.reshape(m, 6, BVH_WIDTH)
    if not np.all(box[:, :3] <= box[:, 3:]):
        raise ValueError("a BVH box has lo > hi")
    out = WideBvh(pl, child.numpy()[:m], words.numpy()[:8 * m], need)
    _lap(timings, "collapse", t0)
    return out


def leaf_triangles(tri32: np.ndarray, tri_ids: np.ndarray) -> np.ndarray:
    """Structured (LeafTri) array: the float32 vertices (k, 3, 3) and ids of the leaf slots."""
    out = np.zeros(len(tri32), dtype=LeafTri.numpy_dtype())
    out["p0"], out["p1"], out["p2"] = tri32[:, 0], tri32[:, 1], tri32[:, 2]
    out["tri"] = tri_ids
    return out
