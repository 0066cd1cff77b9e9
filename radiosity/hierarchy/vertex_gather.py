"""A hierarchical bake's vertex values gathered at the vertices (host side; the kernel is
``radiosity.hierarchy.link_kernels.vertex_kernel``).

Averaging the leaves' mean radiosities into their shared corners smears what varies within a
leaf: a concave edge's darkening, a penumbra, the dark line where a block stands on the floor. Here
each vertex of the bake mesh gathers over the links of one leaf it bounds (that leaf's and its
ancestors', so every source once, at the level the refinement chose for that leaf): B_v = E + ρ·H +
ρ·Σ F_v,s·B_s, F_v,s the point form factor from the vertex to s with visibility from the vertex to
s's sample points, traced only for the links that their receiver saw partly (``Links.seen``): on
the classic box that took the gather's time from 1.2 to 0.5 s for 0.03 % more error. A vertex that is buried (under another surface: the floor under a block) keeps
its averaged value.
"""
from __future__ import annotations

import time

import numpy as np
import warp as wp

from raytrace import numerics
from raytrace.accel.accel import Accel
from raytrace.parallel import chunk_size, launch_chunked

from radiosity.hierarchy.link_kernels import vertex_kernel
from radiosity.openness import buried


def _chain_links(sol, leaf_elem: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(owner, link) pairs: for each entry of ``leaf_elem`` (element ids), every link whose
    receiver is that element or one of its ancestors."""
    el, links = sol.elements, sol.links
    order = np.argsort(links.recv, kind="stable")
    start = np.searchsorted(links.recv[order], np.arange(el.count))
    end = np.searchsorted(links.recv[order], np.arange(el.count), side="right")
    owners, picks = [], []
    cur = np.asarray(leaf_elem, np.int64).copy()
    idx = np.arange(len(cur))
    while len(cur):
        cnt = end[cur] - start[cur]
        rep = np.repeat(idx, cnt)
        off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        owners.append(rep)
        picks.append(order[np.repeat(start[cur], cnt) + off])
        up = el.parent[cur]
        keep = up >= 0
        cur, idx = up[keep], idx[keep]
    return np.concatenate(owners), np.concatenate(picks)


def gather_vertices(scene, sol, vertices: np.ndarray, faces: np.ndarray, face_leaf: np.ndarray,
                    values: np.ndarray) -> np.ndarray:
    """(V, 3) radiance of the bake mesh's ``vertices`` gathered at each (module docstring), on the
    solve's device; ``faces`` (T, 3) index them, ``face_leaf`` (T,) is each face's leaf (an index
    into ``sol.leaf_ids``) and ``values`` (V, 3) the averaged radiance that buried vertices keep.
    Adds ``vertex_gather_s`` and ``vertex_gather_pairs`` (vertex–link pairs) to ``sol.stats``."""
    t0 = time.perf_counter()
    el = sol.elements
    pt = sol.patches
    V = len(vertices)
    # each vertex's leaf: among the faces using it, the most open leaf, then the smallest
    key = np.lexsort((-pt.area[face_leaf], sol.openness[face_leaf]))   # ascending: the best last
    vleaf = np.zeros(V, np.int64)
    for c in range(3):
        vleaf[faces[key, c]] = face_leaf[key]
    elem = sol.leaf_ids[vleaf]
    centre = el.corners[elem].mean(axis=1)
    size = el.size[elem]
    toward = centre - vertices
    dist = np.linalg.norm(toward, axis=1)
    step = np.minimum(numerics.VERTEX_GATHER_INSET_REL * size, dist)
    p = vertices + toward * (step / np.maximum(dist, 1e-300))[:, None]
    n = el.normal[elem]
    accel = Accel(scene, sol.stats.get("device"))
    out = np.asarray(values, np.float64).copy()
    open_ = ~buried(scene, accel, p[:, None, :], n, size)[:, 0]
    ids = np.flatnonzero(open_)
    if len(ids) == 0:
        sol.stats.update(vertex_gather_s=time.perf_counter() - t0, vertex_gather_pairs=0)
        return out
    owner, link = _chain_links(sol, elem[ids])
    tgts = sol.targets   # the sources' points the solve's links aimed at
    dev = accel.device
    local = lambda x: wp.array(accel.to_local(x), dtype=wp.vec3, device=dev)  # noqa: E731
    vert = wp.array(owner.astype(np.int32), dtype=wp.int32, device=dev)
    src_ids = sol.links.src[link]
    src = wp.array(src_ids.astype(np.int32), dtype=wp.int32, device=dev)
    # rays only where the link's own sample points saw the source partly: a link its receiver sees
    # whole (most of them) is taken as seen whole from the receiver's vertices too
    trace = wp.array((sol.links.seen[link] < 1.0).astype(np.int32), dtype=wp.int32, device=dev)
    F = wp.zeros(len(owner), dtype=float, device=dev)
    args = [accel.bvh, local(el.corners), wp.array(el.normal.astype(np.float32), dtype=wp.vec3, device=dev),
            wp.array(el.size.astype(np.float32), dtype=float, device=dev), local(tgts), local(p[ids]),
            wp.array(n[ids].astype(np.float32), dtype=wp.vec3, device=dev),
            wp.array(size[ids].astype(np.float32), dtype=float, device=dev), vert, src, trace]

    def inputs(off, cnt):
        return args + [off, F]
    launch_chunked(vertex_kernel, len(owner), inputs, dev, chunk=chunk_size(len(owner), 64, 1024, 1 << 18))
    Fv = F.numpy().astype(np.float64)
    Bfull = sol.element_B
    G = np.stack([np.bincount(owner, weights=Fv * Bfull[src_ids, c], minlength=len(ids)) for c in range(3)], 1)
    leaf = vleaf[ids]
    B = sol.E[leaf] + sol.rho[leaf] * (sol.H[leaf] + G)
    out[ids] = np.maximum(B, 0.0) / np.pi
    sol.stats.update(vertex_gather_s=time.perf_counter() - t0, vertex_gather_pairs=int(len(owner)))
    return out

