"""Kernels behind :func:`raytrace.trace` and :func:`raytrace.occluded`: one ray per thread."""
import warp as wp

from .intersect import Geometry, any_hit, closest_hit


@wp.kernel
def closest_hit_kernel(g: Geometry, origins: wp.array(dtype=wp.vec3), directions: wp.array(dtype=wp.vec3),
                       tmax: wp.array(dtype=float), offset: int,
                       t_out: wp.array(dtype=float), tri_out: wp.array(dtype=wp.int32),
                       uv_out: wp.array(dtype=wp.vec2)):
    i = wp.tid() + offset
    if i >= origins.shape[0]:
        return
    h = closest_hit(g, origins[i], directions[i], tmax[i])
    t_out[i] = h.t
    tri_out[i] = h.tri
    uv_out[i] = wp.vec2(h.u, h.v)


@wp.kernel
def any_hit_kernel(g: Geometry, origins: wp.array(dtype=wp.vec3), directions: wp.array(dtype=wp.vec3),
                   tmax: wp.array(dtype=float), offset: int, hit_out: wp.array(dtype=wp.int32)):
    i = wp.tid() + offset
    if i >= origins.shape[0]:
        return
    hit_out[i] = wp.where(any_hit(g, origins[i], directions[i], tmax[i]), 1, 0)
