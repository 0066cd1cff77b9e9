"""Kernels behind :func:`raytrace.trace` and :func:`raytrace.occluded`: each thread takes a block of
rays from the shared queue of :mod:`raytrace.accel.work_queue` (one ray per thread on CUDA).

They take the caller's float64 world-space rays as they are and put each one into the kernels'
frame themselves (origin re-centred in float64, then rounded to float32; direction normalised in
float64, then rounded), with the same operations, in the same order, as numpy's
``((o - center).astype(float32), (d / norm(d)).astype(float32))``. A ray with a non-finite
component or a zero direction sets ``bad[0]`` and is reported as a miss. ``origins`` or
``directions`` may hold one row, shared by every ray; the outputs give the ray count.
"""
import warp as wp

from raytrace.accel.intersect import Bvh, any_hit, closest_hit
from raytrace import numerics
from raytrace.accel.work_queue import first_item

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})


@wp.struct
class LocalRay:
    o: wp.vec3
    d: wp.vec3
    tmax: float
    ok: bool


@wp.func
def local_ray(origins: wp.array(dtype=wp.vec3d), directions: wp.array(dtype=wp.vec3d), tmax: wp.array(dtype=wp.float64),
              center: wp.vec3d, i: int) -> LocalRay:
    r = LocalRay()
    o = origins[wp.where(origins.shape[0] > 1, i, 0)]  # one row: shared by every ray
    d = directions[wp.where(directions.shape[0] > 1, i, 0)]
    # one operation per statement: no fused multiply-add, so the result matches numpy's bit for bit
    s = d[0] * d[0]
    s = s + d[1] * d[1]
    s = s + d[2] * d[2]
    norm = wp.sqrt(s)
    tm = tmax[0]
    if tmax.shape[0] > 1:
        tm = tmax[i]
    r.ok = wp.isfinite(o) and wp.isfinite(d) and norm > wp.float64(0.0)
    r.o = wp.vec3(float(o[0] - center[0]), float(o[1] - center[1]), float(o[2] - center[2]))
    r.d = wp.vec3(float(d[0] / norm), float(d[1] / norm), float(d[2] / norm))
    r.tmax = float(wp.where(tm > wp.float64(wp.static(numerics.INF_DISTANCE)), wp.float64(wp.static(numerics.INF_DISTANCE)), tm))  # as np.minimum: NaN stays NaN
    return r


@wp.kernel
def closest_hit_kernel(g: Bvh, tri_object: wp.array(dtype=wp.int32), origins: wp.array(dtype=wp.vec3d),
                       directions: wp.array(dtype=wp.vec3d), tmax: wp.array(dtype=wp.float64), center: wp.vec3d,
                       queue: wp.array(dtype=wp.int32), claimed: int, block: int, t_out: wp.array(dtype=float),
                       tri_out: wp.array(dtype=wp.int32), uv_out: wp.array(dtype=wp.vec2),
                       obj_out: wp.array(dtype=wp.int32), bad: wp.array(dtype=wp.int32)):
    n = t_out.shape[0]
    start = first_item(queue, claimed, block, wp.tid())
    for i in range(start, wp.min(start + block, n)):
        r = local_ray(origins, directions, tmax, center, i)
        t = float(wp.inf)
        tri = int(-1)
        obj = int(-1)
        uv = wp.vec2(0.0, 0.0)
        if r.ok:
            h = closest_hit(g, r.o, r.d, r.tmax)
            if h.tri >= 0:
                t = h.t
                tri = h.tri
                obj = tri_object[h.tri]
                uv = wp.vec2(h.u, h.v)
        else:
            bad[0] = 1
        t_out[i] = t
        tri_out[i] = tri
        uv_out[i] = uv
        obj_out[i] = obj


@wp.kernel
def any_hit_kernel(g: Bvh, origins: wp.array(dtype=wp.vec3d), directions: wp.array(dtype=wp.vec3d),
                   tmax: wp.array(dtype=wp.float64), center: wp.vec3d, queue: wp.array(dtype=wp.int32), claimed: int,
                   block: int, hit_out: wp.array(dtype=wp.uint8), bad: wp.array(dtype=wp.int32)):
    n = hit_out.shape[0]
    start = first_item(queue, claimed, block, wp.tid())
    for i in range(start, wp.min(start + block, n)):
        r = local_ray(origins, directions, tmax, center, i)
        hit = wp.uint8(0)
        if r.ok:
            if any_hit(g, r.o, r.d, r.tmax):
                hit = wp.uint8(1)
        else:
            bad[0] = 1
        hit_out[i] = hit
