"""The acceleration structure: one BVH over every triangle of the scene, and ray queries on it.

Host side only: it re-centres the scene (float64) so kernels work near the origin, pads every
triangle box outward (see :mod:`raytrace.numerics`), builds our BVH (:mod:`raytrace.accel.bvh_build`)
and launches the query kernels of :mod:`raytrace.accel.query_kernels`.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from raytrace.accel import bvh_build
from raytrace import numerics
from raytrace.accel.bvh_traverse import BvhNode, LeafTri, vec_wide, vec_wide_i
from raytrace.scene.model import BAKE_CODES, BAKE_NONE
from raytrace.accel.intersect import Bvh
from raytrace.accel.mesh import Mesh
from raytrace.parallel import launch_claimed
from raytrace.accel.query_kernels import any_hit_kernel, closest_hit_kernel
from raytrace.accel.shipped_kernels import seed_kernel_cache
from raytrace.scene.model import Scene
from raytrace.scene.loading import load_scene


def default_device() -> str:
    """``cuda`` when Warp sees a GPU, else ``cpu``."""
    init_warp()
    return "cuda" if wp.is_cuda_available() else "cpu"


def init_warp(device: str | None = None):
    """Initialise Warp once. Its native start-up prints a warning on stderr when there is no CUDA
    driver; that is noise unless CUDA was asked for (``device`` "cuda..."), so it is silenced
    otherwise (:func:`raytrace.render.host.check_device` then reports a missing GPU clearly).
    Then the kernels compiled at install go into Warp's kernel cache where they are missing
    (:mod:`raytrace.accel.shipped_kernels`)."""
    if getattr(init_warp, "done", False):
        return
    wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)
    if device is not None and str(device).startswith("cuda"):
        wp.init()
    else:
        from raytrace.accel.quiet_init import stderr_silenced
        with stderr_silenced():
            wp.init()
    seed_kernel_cache()
    init_warp.done = True


class Accel:
    """Device arrays and BVH of a scene.

    Attributes
    ----------
    center : (3,) float64
        The world-space point that kernels see as the origin (the scene's bounding-box centre).
    extent : float
        The scene's bounding-box diagonal (world units); every relative offset scales with it.
    bvh : Bvh
        The struct the ray queries take (the tree and its leaf triangles).
    mesh : Mesh
        The struct shading takes (vertices, normals, UVs, materials, bakes of every triangle).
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
        baked = np.array([BAKE_CODES[o.bake] if o.baked else BAKE_NONE for o in scene.objects], dtype=np.int32)[objs]
        grid_k, grid_start, grid_values, grid_direct = scene.bake_grids()
        # a face of an in-memory bake left without patches (degenerate) carries no bake
        baked[np.array([o.bake_grid is not None for o in scene.objects])[objs] & (grid_k == 0)] = BAKE_NONE
        pad = lambda a: a if len(a) else np.zeros((1, 3))  # noqa: E731  (Warp arrays may not be empty)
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
        built = bvh_build.build(lowers, uppers, "cpu")
        self.bvh_depth, self.bvh_nodes = built.depth, built.node_count
        wide = bvh_build.collapse_wide(built.nodes)
        self.wide_stack_need = wide.stack_need
        slots = self.items[built.order]
        leaf = bvh_build.leaf_triangles(local.astype(np.float32)[faces[slots]], slots)
        self._arrays = dict(
            nodes=wp.array(built.nodes, dtype=BvhNode, device=d, copy=d != "cpu"),
            wide_planes=wp.array(wide.planes, dtype=vec_wide, device=d),
            wide_order=wp.array(wide.order, dtype=wp.int32, device=d),
            wide_child=wp.array(wide.child, dtype=vec_wide_i, device=d),
            leaf_tris=wp.array(leaf, dtype=LeafTri, device=d),
            vertices=wp.array(local.astype(np.float32), dtype=wp.vec3, device=d),
            faces=wp.array(faces.astype(np.int32), dtype=wp.vec3i, device=d),
            normals=wp.array(normals.astype(np.float32), dtype=wp.vec3, device=d),
            tri_material=wp.array(mats, dtype=wp.int32, device=d),
            tri_shading=wp.array(shading, dtype=wp.int32, device=d),
            tri_baked=wp.array(baked, dtype=wp.int32, device=d),
            tri_cull=wp.array(np.array([int(o.cull_backfaces) for o in scene.objects], np.int32)[objs], dtype=wp.int32,
                              device=d),
            vertex_emission=wp.array(scene.vertex_emission().astype(np.float32), dtype=wp.vec3, device=d),
            tri_grid=wp.array(grid_k.astype(np.int32), dtype=wp.int32, device=d),
            tri_grid_start=wp.array(grid_start.astype(np.int32), dtype=wp.int32, device=d),
            grid_values=wp.array(pad(grid_values).astype(np.float32), dtype=wp.vec3, device=d),
            grid_direct=wp.array(pad(grid_direct).astype(np.float32), dtype=wp.vec3, device=d),
            uvs=wp.array(scene.vertex_uvs().astype(np.float32), dtype=wp.vec2, device=d),
            colors=wp.array((scene.vertex_colors() if scene.has_vertex_colors else np.ones((1, 3))).astype(np.float32),
                            dtype=wp.vec3, device=d),
        )
        self.bvh = Bvh()
        for k in ("nodes", "wide_planes", "wide_child", "wide_order", "leaf_tris"):
            setattr(self.bvh, k, self._arrays[k])
        self.mesh = Mesh()
        for k in ("vertices", "faces", "normals", "tri_material", "tri_shading", "tri_baked", "tri_cull", "vertex_emission",
                  "tri_grid", "tri_grid_start", "grid_values", "grid_direct", "uvs", "colors"):
            setattr(self.mesh, k, self._arrays[k])
        self.tri_object_dev = wp.array(objs.astype(np.int32), dtype=wp.int32, device=d)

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


def _ray_rows(a, name: str) -> np.ndarray:
    """(n, 3) or (1, 3) contiguous float64 rows. One point or direction for every ray, as (3,),
    (1, 3) or a stride-0 view (``np.broadcast_to``), stays one row: the kernels index it with 0
    instead of copying it n times (for 300k camera rays the copy cost 4 ms of a 25 ms query)."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape == (3,) or (a.ndim == 2 and len(a) > 1 and a.strides[0] == 0):
        a = a.reshape(-1, a.shape[-1])[:1]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must be (n, 3) or (3,), not {a.shape}")
    return np.ascontiguousarray(a)


def _rays(accel: Accel, origins, directions, tmax):
    """The rays as float64 device arrays (no copy on the CPU when they already are contiguous
    float64; one shared origin or direction is passed as one row), tmax as one value or one per
    ray, and the ray count; the kernels re-centre and normalise them."""
    o, dvec = _ray_rows(origins, "origins"), _ray_rows(directions, "directions")
    n = max(len(o), len(dvec))
    if len(o) not in (1, n) or len(dvec) not in (1, n):
        raise ValueError(f"origins {o.shape} and directions {dvec.shape} differ in shape")
    tm = np.asarray(tmax, dtype=np.float64)
    tm = tm.reshape(1) if tm.size == 1 else np.ascontiguousarray(np.broadcast_to(tm, (n,)))
    dev = accel.device
    cpu = dev == "cpu"
    return (wp.array(o, dtype=wp.vec3d, device=dev, copy=not cpu),
            wp.array(dvec, dtype=wp.vec3d, device=dev, copy=not cpu),
            wp.array(tm, dtype=wp.float64, device=dev, copy=not cpu), n)


def _out(shape, dtype, wp_dtype, device):
    """A numpy output array and the Warp array kernels write it through (the same memory on the CPU)."""
    host = np.empty(shape, dtype=dtype)
    if device == "cpu":
        return host, wp.array(host, dtype=wp_dtype, device=device, copy=False)
    return host, wp.empty(shape[0], dtype=wp_dtype, device=device)


def _check(bad) -> None:
    if bad.numpy()[0]:
        raise ValueError("directions must be non-zero and every component finite")


def _center(accel: Accel):
    return wp.vec3d(*(float(c) for c in accel.center))


def trace(scene, origins, directions, tmax=np.inf, device: str | None = None, accel: Accel | None = None):
    """Closest hits of rays against the scene through our BVH.

    Parameters
    ----------
    scene : Scene | str | dict
        Anything :func:`raytrace.load_scene` takes.
    origins, directions : (n, 3) float
        World-space rays; directions need not be unit (they are normalised). Either may be one
        row, (3,) or a broadcast view, shared by every ray (it is not copied).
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
    o, d, tm, n = _rays(accel, origins, directions, tmax)
    dev, c = accel.device, _center(accel)
    (t_np, t), (tri_np, tri), (uv_np, uv), (obj, ob) = (
        _out((n,), np.float32, float, dev), _out((n,), np.int32, wp.int32, dev),
        _out((n, 2), np.float32, wp.vec2, dev), _out((n,), np.int32, wp.int32, dev))
    bad = wp.zeros(1, dtype=wp.int32, device=dev)
    launch_claimed(closest_hit_kernel, n, lambda q, claimed, block: [
        accel.bvh, accel.tri_object_dev, o, d, tm, c, q, claimed, block, t, tri, uv, ob, bad], dev)
    _check(bad)
    if dev != "cpu":
        t_np, tri_np, uv_np, obj = t.numpy(), tri.numpy(), uv.numpy(), ob.numpy()
    return {"t": t_np, "triangle": tri_np, "barycentric": uv_np, "object": obj}


def occluded(scene, origins, directions, tmax=np.inf, device: str | None = None, accel: Accel | None = None):
    """(n,) bool: does any triangle lie on each ray within (0, tmax)? (shadow/visibility rays)."""
    accel = accel or Accel(load_scene(scene), device)
    o, d, tm, n = _rays(accel, origins, directions, tmax)
    dev = accel.device
    c = _center(accel)
    host, out = _out((n,), np.uint8, wp.uint8, dev)
    bad = wp.zeros(1, dtype=wp.int32, device=dev)
    launch_claimed(any_hit_kernel, n, lambda q, claimed, block: [accel.bvh, o, d, tm, c, q, claimed, block, out, bad],
                   dev)
    _check(bad)
    return (host if dev == "cpu" else out.numpy()).view(bool)
