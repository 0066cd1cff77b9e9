"""Helpers shared by the hard-case tests: ray targets, float32 reach, Embree comparison.

Imported by the test modules of this folder as ``hc_tools`` (pytest puts this folder on
``sys.path``). The general helpers (``mesh_scene``, ``pixel_camera``, the ``report`` fixture) come
from ``tests/conftest.py``, which pytest has already imported as ``conftest``.
"""
from __future__ import annotations

import numpy as np

import raytrace
from raytrace.accel.accel import Accel
from raytrace.tools.embree_ref import EmbreeReference
from raytrace.tools.verify import edge_margin, verify

#: float32 unit round-off
U32 = 2.0 ** -24


def unique_rows(a: np.ndarray) -> np.ndarray:
    return np.unique(np.asarray(a, np.float64).reshape(-1, 3), axis=0)


def vertex_and_edge_targets(vertices: np.ndarray, faces: np.ndarray):
    """Unique vertex positions and unique edge midpoints (by position) of a triangle mesh."""
    tri = np.asarray(vertices, np.float64)[faces]
    p = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2]])
    q = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0]])
    # each edge with its end positions in lexicographic order, so duplicated vertices do not matter
    swap = ((p[:, 0] > q[:, 0]) | ((p[:, 0] == q[:, 0]) & (p[:, 1] > q[:, 1]))
            | ((p[:, 0] == q[:, 0]) & (p[:, 1] == q[:, 1]) & (p[:, 2] > q[:, 2])))
    a = np.where(swap[:, None], q, p)
    b = np.where(swap[:, None], p, q)
    ends = np.unique(np.concatenate([a, b], axis=1), axis=0)
    return unique_rows(vertices), 0.5 * (ends[:, :3] + ends[:, 3:])


def trace_and_verify(scene, origins, directions, accel=None):
    """(our closest hits, verify Agreement) for the same world-space rays."""
    sc = raytrace.load_scene(scene)
    accel = accel or Accel(sc, "cpu")
    ours = raytrace.trace(sc, origins, directions, accel=accel)
    return ours, verify(sc, origins, directions, accel), accel


def embree_hits(scene, accel: Accel, origins, directions) -> dict:
    """Embree's closest hits on the same float32 triangles and rays as ours (verify's set-up)."""
    tri_local = (scene.triangles - accel.center).astype(np.float32)
    d = np.asarray(directions, np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return EmbreeReference(tri_local).closest(accel.to_local(origins), d.astype(np.float32))


def traced_rays(accel: Accel, origins, directions):
    """The rays as the kernels see them: float32 local origins and unit directions, as float64."""
    d = np.asarray(directions, np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return accel.to_local(origins).astype(np.float64), d.astype(np.float32).astype(np.float64)


def ray_margin(accel: Accel, scene, origins, directions, tri_ids) -> np.ndarray:
    """Signed distance (float64) from where each *traced* ray meets triangle tri_ids' plane to
    its nearest edge (positive inside), for the float32 triangle the kernels hold."""
    o, d = traced_rays(accel, origins, directions)
    tri = (scene.triangles - accel.center).astype(np.float32).astype(np.float64)
    return edge_margin(o, d, tri[tri_ids])


def unit_normals(tri: np.ndarray) -> np.ndarray:
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def conditioned_disagreements(scene, accel: Accel, origins, directions, ours: dict, ref: dict,
                              factor: float = 16.0) -> dict:
    """Classify our closest hits against Embree's, allowing for the conditioning of each ray.

    A float32 ray meets a plane at angle α (|cos| = |d·n| to the normal) with a distance error of
    about u·(|o| + |v| + t)/|d·n|, and whether it lands inside a triangle near an edge is decided
    within that reach too. A disagreement (hit/miss, distance, or unrelated triangles) is
    *excused* when it lies within ``factor`` × that reach; what is left is a real disagreement.
    """
    o, d = traced_rays(accel, origins, directions)
    tri = (scene.triangles - accel.center).astype(np.float32).astype(np.float64)
    vmax = np.abs(tri).max()
    h1, h2 = ours["triangle"] >= 0, ref["triangle"] >= 0
    both = h1 & h2
    t1 = np.where(h1, ours["t"], 0.0)
    t2 = np.where(h2, ref["t"], 0.0)
    tol_t = 1e-4 * accel.extent   # verify's distance rule
    cos = np.ones(len(o))
    margin = np.full(len(o), np.inf)
    for res, hit in ((ours, h1), (ref, h2)):
        k = np.maximum(res["triangle"], 0)
        c = np.abs((unit_normals(tri[k]) * d).sum(1))
        cos = np.where(hit, np.minimum(cos, c), cos)
        m = np.abs(edge_margin(o, d, tri[k]))
        margin = np.where(hit, np.minimum(margin, m), margin)
    reach = U32 * (np.abs(o).max(1) + vmax + np.maximum(t1, t2)) / np.maximum(cos, 1e-30)
    dt = np.abs(t1 - t2)
    hit_bad = h1 != h2
    t_bad = both & (dt > tol_t)
    bad = hit_bad | t_bad
    excused = bad & ((margin <= factor * reach) | ((dt <= factor * reach) & both))
    return {"rays": len(o), "hits_ours": int(h1.sum()), "hits_embree": int(h2.sum()),
            "hit_mismatch": int(hit_bad.sum()), "t_mismatch": int(t_bad.sum()),
            "excused": int(excused.sum()), "unexcused": int((bad & ~excused).sum())}


def summary(c: dict) -> str:
    return (f"{c['rays']} rays: ours hit {c['hits_ours']}, Embree hit {c['hits_embree']}; hit/miss differ "
            f"{c['hit_mismatch']}, distance differs {c['t_mismatch']}; excused by conditioning "
            f"{c['excused']}, unexcused {c['unexcused']}")
