"""``@wp.func``s of the analytic form factors' geometry and visibility (no kernels here): the
receiver clipped to the half-space in front of a sample point (``lambert_clipped``), the local
offset visibility rays start with (``radiosity_origin``), the visibility ray itself (``visible``),
where it aims when the receiver's point lies behind the source's plane (``clipped_target``) and the
weight of a ray between two surface points (``pair_kernel``). Used by the dense and clustered
kernels (:mod:`radiosity.ff_kernels`), the pairs looked at again (:mod:`radiosity.ff_refine_kernels`)
and the hierarchical links (:mod:`radiosity.hierarchy.link_kernels`).
"""
import warp as wp

from raytrace import numerics
from raytrace.accel.intersect import Bvh, any_hit

from radiosity.ff_funcs import FF_R2_MIN, lambert_point_triangle


@wp.func
def cut(u: wp.vec3, v: wp.vec3, du: float, dv: float) -> wp.vec3:
    """The point of segment u→v on the plane where the signed distance goes du → dv."""
    return u + (du / (du - dv)) * (v - u)


@wp.func
def lambert_clipped(p: wp.vec3, n: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3) -> float:
    """Point-to-triangle form factor of the part of (a, b, c) in front of the plane (p, n)."""
    da = wp.dot(a - p, n)
    db = wp.dot(b - p, n)
    dc = wp.dot(c - p, n)
    if da >= 0.0 and db >= 0.0 and dc >= 0.0:
        return lambert_point_triangle(p, n, a, b, c)
    if da <= 0.0 and db <= 0.0 and dc <= 0.0:
        return 0.0
    # rotate (a, b, c) cyclically so that v0 is the odd one out (alone on its side): the one in
    # front when only one is, else the one behind
    one_in_front = int(da > 0.0) + int(db > 0.0) + int(dc > 0.0) == 1
    odd = 0
    if one_in_front:
        if db > 0.0:
            odd = 1
        elif dc > 0.0:
            odd = 2
    elif db <= 0.0:
        odd = 1
    elif dc <= 0.0:
        odd = 2
    v0 = a
    v1 = b
    v2 = c
    d0 = da
    d1 = db
    d2 = dc
    if odd == 1:
        v0 = b
        v1 = c
        v2 = a
        d0 = db
        d1 = dc
        d2 = da
    elif odd == 2:
        v0 = c
        v1 = a
        v2 = b
        d0 = dc
        d1 = da
        d2 = db
    if one_in_front:
        return lambert_point_triangle(p, n, v0, cut(v0, v1, d0, d1), cut(v2, v0, d2, d0))
    c01 = cut(v0, v1, d0, d1)
    c20 = cut(v2, v0, d2, d0)
    return lambert_point_triangle(p, n, c01, v1, v2) + lambert_point_triangle(p, n, c01, v2, c20)


@wp.func
def radiosity_origin(p: wp.vec3, n: wp.vec3, size: float) -> wp.vec3:
    """p moved off its patch along n by ``numerics.RADIOSITY_OFFSET_REL`` × max(|p|_inf, size),
    size being the patch's longest edge: local, so thin gaps far larger than the rounding of p
    still block (host twin: ``numerics.radiosity_offset_points``)."""
    m = wp.max(wp.max(wp.abs(p[0]), wp.abs(p[1])), wp.max(wp.abs(p[2]), size))
    return p + wp.static(numerics.RADIOSITY_OFFSET_REL) * m * n


@wp.func
def visible(g: Bvh, p: wp.vec3, n_p: wp.vec3, size_p: float, q: wp.vec3, n_q: wp.vec3, size_q: float) -> float:
    """1 when the segment between the two surface points is unobstructed, else 0.

    Both ends are moved off their surfaces by the local offset, and the whole segment between
    them is tested: no ``SHADOW_END_REL`` shortening (1e-4 of the length, 0.26 mm over 2.6 m),
    which let a ray aimed at a lamp housing stop short of the panel 0.1 mm in front of it."""
    po = radiosity_origin(p, n_p, size_p)
    qo = radiosity_origin(q, n_q, size_q)
    d = qo - po
    dist = wp.length(d)
    if dist <= 0.0:
        return 1.0
    if any_hit(g, po, d / dist, dist):
        return 0.0
    return 1.0


@wp.func
def clipped_target(p: wp.vec3, n: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3, q: wp.vec3) -> wp.vec3:
    """Where the visibility ray from p to receiver (a, b, c) aims: its sample point q when q lies in
    front of the plane (p, n), else the centroid of the part of the receiver in front of it (the
    part the clipped Lambert integral counts). A ray to a q behind p's plane passes behind p's own
    surface (into the cube a floor patch reaches under), so it was blocked though the counted part
    is in plain view: rows of a closed room with a cube in it fell to 0.87."""
    e = wp.static(1e-4)
    da = wp.dot(a - p, n)
    db = wp.dot(b - p, n)
    dc = wp.dot(c - p, n)
    dmax = wp.max(wp.max(da, db), dc)
    if wp.dot(q - p, n) > e * dmax:
        return q
    # the clipped polygon's vertices: the corners in front, and the cuts of the edges that cross
    s = wp.vec3(0.0, 0.0, 0.0)
    k = float(0.0)
    if da > 0.0:
        s += a
        k += 1.0
    if db > 0.0:
        s += b
        k += 1.0
    if dc > 0.0:
        s += c
        k += 1.0
    if (da > 0.0) != (db > 0.0):
        s += cut(a, b, da, db)
        k += 1.0
    if (db > 0.0) != (dc > 0.0):
        s += cut(b, c, db, dc)
        k += 1.0
    if (dc > 0.0) != (da > 0.0):
        s += cut(c, a, dc, da)
        k += 1.0
    if k == 0.0:
        return q
    return s / k


@wp.func
def pair_kernel(p: wp.vec3, n_p: wp.vec3, q: wp.vec3, n_q: wp.vec3) -> float:
    """cos θ_p cos θ_q / r² of the two surface points (the form factor's integrand, times π), 0 when
    either faces away from the other or they coincide: the weight of the visibility ray p → q."""
    d = q - p
    r2 = wp.dot(d, d)
    w = float(0.0)
    if r2 > FF_R2_MIN:
        cp = wp.dot(n_p, d)
        cq = -wp.dot(n_q, d)
        if cp > 0.0 and cq > 0.0:
            w = (cp / r2) * (cq / r2)
    return w
