"""The acceleration structure: one BVH over every triangle of the scene, and ray queries on it.

Host side only: it re-centres the scene (float64) so kernels work near the origin, pads every
triangle box outward (see :mod:`raytrace.numerics`), builds a ``wp.Bvh`` and launches the query
kernels of :mod:`raytrace.query_kernels`.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from . import numerics
from .intersect import Geometry
from .parallel import launch_chunked
from .query_kernels import any_hit_kernel, closest_hit_kernel
from .scene import Scene, load_scene


#: Triangles per BVH leaf (Warp's SAH builder). Measured on the 100k-triangle bench mesh, one
#: thread: leaf size 1 → 0.70 Mrays/s, 2 → 0.77, 4 → 0.76, 8 → 0.79 (closest hit, random rays).
LEAF_SIZE = 2


def default_device() -> str:
    """``cuda`` when Warp sees a GPU, else ``cpu``."""
    init_warp()
    return "cuda" if wp.is_cuda_available() else "cpu"


def init_warp():
    if not getattr(init_warp, "done", False):
        wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)
        wp.init()
        init_warp.done = True


class Accel:
    """Device arrays and BVH of a scene.

    Attributes
    ----------
    center : (3,) float64
        The world-space point that kernels see as the origin (the scene's bounding-box centre).
    extent : float
        The scene's bounding-box diagonal (world units); every relative offset scales with it.
    geometry : Geometry
        The struct kernels take.
    """

    def __init__(self, scene: Scene, device: str | None = None):
        init_warp()
        self.device = device or default_device()
        verts, faces, normals, mats, objs = scene.flat()
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        self.center = 0.5 * (lo + hi)
        self.extent = float(np.linalg.norm(hi - lo)) or 1.0
        local = verts - self.center
        self.tri_object = objs
        modes = {"flat": 0, "phong": 1, "gouraud": 2}
        shading = np.array([modes[o.shading] for o in scene.objects], dtype=np.int32)[objs]
        baked = np.array([o.vertex_emission is not None for o in scene.objects], dtype=np.int32)[objs]
        tri = local[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        longest = np.max([np.sum((tri[:, a] - tri[:, b]) ** 2, axis=1) for a, b in ((0, 1), (1, 2), (2, 0))], axis=0)
        # zero-area triangles cannot be hit: keep them out of the BVH (ids stay the scene's)
        keep = np.linalg.norm(cross, axis=1) > numerics.DEGENERATE_REL * longest
        if not keep.any():
            keep[:1] = True  # a BVH needs one item; a zero-area triangle is never hit anyway
        self.items = np.flatnonzero(keep).astype(np.int32)
        self.degenerate = int((~keep).sum())
        lowers, uppers = padded_boxes(tri[self.items], self.extent)
        d = self.device
        self._arrays = dict(
            items=wp.array(self.items, dtype=wp.int32, device=d),
            vertices=wp.array(local.astype(np.float32), dtype=wp.vec3, device=d),
            faces=wp.array(faces.astype(np.int32), dtype=wp.vec3i, device=d),
            normals=wp.array(normals.astype(np.float32), dtype=wp.vec3, device=d),
            tri_material=wp.array(mats, dtype=wp.int32, device=d),
            tri_shading=wp.array(shading, dtype=wp.int32, device=d),
            tri_baked=wp.array(baked, dtype=wp.int32, device=d),
            vertex_emission=wp.array(scene.vertex_emission().astype(np.float32), dtype=wp.vec3, device=d),
            uvs=wp.array(scene.vertex_uvs().astype(np.float32), dtype=wp.vec2, device=d),
            lowers=wp.array(lowers, dtype=wp.vec3, device=d),
            uppers=wp.array(uppers, dtype=wp.vec3, device=d),
        )
        self.bvh = wp.Bvh(self._arrays["lowers"], self._arrays["uppers"], constructor="sah", leaf_size=LEAF_SIZE)
        g = Geometry()
        g.bvh = self.bvh.id
        for k in ("items", "vertices", "faces", "normals", "tri_material", "tri_shading", "tri_baked", "vertex_emission",
                  "uvs"):
            setattr(g, k, self._arrays[k])
        self.geometry = g

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """World points (…, 3) → the re-centred float32 frame the kernels use."""
        return (np.asarray(points, dtype=np.float64) - self.center).astype(np.float32)


def padded_boxes(tri: np.ndarray, extent: float):
    """Per-triangle (lower, upper) boxes, padded outward and rounded outward to float32."""
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    pad = numerics.BOX_PAD_REL * (hi - lo).max(axis=1, keepdims=True) + numerics.BOX_PAD_ABS_REL * extent
    lo32 = np.nextafter((lo - pad).astype(np.float32), np.float32(-np.inf))
    hi32 = np.nextafter((hi + pad).astype(np.float32), np.float32(np.inf))
    return lo32, hi32


def _rays(accel: Accel, origins, directions, tmax):
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    dvec = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    if o.shape != dvec.shape:
        raise ValueError(f"origins {o.shape} and directions {dvec.shape} differ in shape")
    norm = np.linalg.norm(dvec, axis=1, keepdims=True)
    if np.any(norm == 0) or not np.all(np.isfinite(dvec)) or not np.all(np.isfinite(o)):
        raise ValueError("directions must be non-zero and every component finite")
    tm = np.broadcast_to(np.asarray(tmax, dtype=np.float64), (len(o),))
    dev = accel.device
    return (wp.array(accel.to_local(o), dtype=wp.vec3, device=dev),
            wp.array((dvec / norm).astype(np.float32), dtype=wp.vec3, device=dev),
            wp.array(np.minimum(tm, np.finfo(np.float32).max).astype(np.float32), dtype=float, device=dev))


def trace(scene, origins, directions, tmax=np.inf, device: str | None = None, accel: Accel | None = None):
    """Closest hits of rays against the scene through our BVH.

    Parameters
    ----------
    scene : Scene | str | dict
        Anything :func:`raytrace.load_scene` takes.
    origins, directions : (n, 3) float
        World-space rays; directions need not be unit (they are normalised).
    tmax : float or (n,) float
        Farthest distance searched.

    Returns
    -------
    dict of numpy arrays
        ``t`` (n,) float32 distance along the unit direction, ``inf`` on a miss; ``triangle`` (n,)
        int32 index into the scene's triangle list (-1 on a miss); ``barycentric`` (n, 2) float32
        (u, v) with the hit at (1−u−v)·v0 + u·v1 + v·v2; ``object`` (n,) int32 object index (-1).
    """
    accel = accel or Accel(load_scene(scene), device)
    o, d, tm = _rays(accel, origins, directions, tmax)
    n, dev = o.shape[0], accel.device
    t = wp.zeros(n, dtype=float, device=dev)
    tri = wp.zeros(n, dtype=wp.int32, device=dev)
    uv = wp.zeros(n, dtype=wp.vec2, device=dev)
    launch_chunked(closest_hit_kernel, n, lambda off, cnt: [accel.geometry, o, d, tm, off, t, tri, uv], dev)
    tri_np = tri.numpy()
    t_np = np.where(tri_np >= 0, t.numpy(), np.inf).astype(np.float32)
    obj = np.where(tri_np >= 0, accel.tri_object[np.maximum(tri_np, 0)], -1).astype(np.int32)
    return {"t": t_np, "triangle": tri_np, "barycentric": uv.numpy(), "object": obj}


def occluded(scene, origins, directions, tmax=np.inf, device: str | None = None, accel: Accel | None = None):
    """(n,) bool: does any triangle lie on each ray within (0, tmax)? (shadow/visibility rays)."""
    accel = accel or Accel(load_scene(scene), device)
    o, d, tm = _rays(accel, origins, directions, tmax)
    n, dev = o.shape[0], accel.device
    out = wp.zeros(n, dtype=wp.int32, device=dev)
    launch_chunked(any_hit_kernel, n, lambda off, cnt: [accel.geometry, o, d, tm, off, out], dev)
    return out.numpy().astype(bool)
