"""Form-factor kernels: one thread per (i, j) patch pair, visibility by shadow rays on the BVH.

* ``analytic_kernel``: for each sample point p_k on patch i, Lambert's point-to-polygon form factor
  to patch j clipped to the half-space in front of patch i (exact and finite for touching patches),
  times the visibility of one shadow ray from p_k to the sample point q_k of patch j; averaged over k.
  One thread computes both F_ij and F_ji: the two share their visibility rays (p_k to q_k), so
  each ray is cast once per pair of patches.
* The visibility ray of sample k aims at q_k, or, where q_k lies behind the source's plane, at the
  centroid of the receiver's part in front of it (``clipped_target``), and starts off each patch by
  a *local* offset (``radiosity_origin``: a fraction of max(|p|, patch size), not of the scene).
* ``--form-factors montecarlo`` casts rays instead (``radiosity.form_factors.shoot_form_factors``).

A receiver that faces away from p contributes 0 (one-sided patches).
"""
import warp as wp

from raytrace import numerics
from raytrace.accel.intersect import Bvh, any_hit

from radiosity.ff_funcs import lambert_point_triangle

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})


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
def pair_indices(pair: int, n: int, F: wp.array(dtype=float)) -> wp.vec2i:
    """(i, j) of a flat pair index, after zeroing F[pair]; (-1, -1) past the end or for i == j
    (a planar patch does not see itself)."""
    if pair >= n * n:
        return wp.vec2i(-1, -1)
    F[pair] = 0.0
    i = pair / n
    j = pair % n
    if i == j:
        return wp.vec2i(-1, -1)
    return wp.vec2i(i, j)


@wp.func
def point_polygon_ff(g: Bvh, src_points: wp.array2d(dtype=wp.vec3), src_normals: wp.array(dtype=wp.vec3),
                     src_sizes: wp.array(dtype=float), i: int, corners: wp.array2d(dtype=wp.vec3),
                     normals: wp.array(dtype=wp.vec3), points: wp.array2d(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), j: int, use_visibility: int) -> float:
    """F from source patch i to receiver triangle j: the mean over i's sample points p_k of the clipped
    Lambert form factor to j, each times the visibility of the ray p_k → q_k (q_k: j's k-th point,
    or the clipped part's centroid, see ``clipped_target``).
    Source and receiver may come from different patch sets (fine patches to clusters)."""
    a = corners[j, 0]
    b = corners[j, 1]
    c = corners[j, 2]
    ni = src_normals[i]
    nj = normals[j]
    s = src_points.shape[1]
    total = float(0.0)
    for k in range(s):
        p = src_points[i, k]
        if wp.dot(p - a, nj) <= 0.0:
            continue  # p is behind the receiver
        f = lambert_clipped(p, ni, a, b, c)
        if f <= 0.0:
            continue
        if use_visibility != 0:
            q = clipped_target(p, ni, a, b, c, points[j, k])
            f = f * visible(g, p, ni, src_sizes[i], q, nj, sizes[j])
        total += f
    return total / float(s)


@wp.func
def point_polygon_ff_both(g: Bvh, points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                          corners: wp.array2d(dtype=wp.vec3),
                          normals: wp.array(dtype=wp.vec3), sizes: wp.array(dtype=float), i: int, j: int,
                          use_visibility: int) -> wp.vec2:
    """(F_ij, F_ji) as ``point_polygon_ff`` gives each: the k-th visibility ray of one direction
    joins the same two sample points as that of the other, so it is cast once for both (twice where
    ``clipped_target`` moves an end, or a patch's ``targets`` differ from its ``points``: rays
    start from points on the open part of a partly buried patch, and aim at points spread over all
    of it, as the Lambert integral covers all of it)."""
    ni = normals[i]
    nj = normals[j]
    si = sizes[i]
    sj = sizes[j]
    s = points.shape[1]
    fij = float(0.0)
    fji = float(0.0)
    for k in range(s):
        p = points[i, k]
        q = points[j, k]
        f1 = float(0.0)
        f2 = float(0.0)
        if wp.dot(p - corners[j, 0], nj) > 0.0:
            f1 = lambert_clipped(p, ni, corners[j, 0], corners[j, 1], corners[j, 2])
        if wp.dot(q - corners[i, 0], ni) > 0.0:
            f2 = lambert_clipped(q, nj, corners[i, 0], corners[i, 1], corners[i, 2])
        if f1 <= 0.0 and f2 <= 0.0:
            continue
        v1 = float(1.0)
        v2 = float(1.0)
        if use_visibility != 0:
            t1 = targets[j, k]
            t2 = targets[i, k]
            if f1 > 0.0:
                t1 = clipped_target(p, ni, corners[j, 0], corners[j, 1], corners[j, 2], t1)
            if f2 > 0.0:
                t2 = clipped_target(q, nj, corners[i, 0], corners[i, 1], corners[i, 2], t2)
            if wp.length(t1 - q) == 0.0 and wp.length(t2 - p) == 0.0:
                v1 = visible(g, p, ni, si, q, nj, sj)
                v2 = v1
            else:
                if f1 > 0.0:
                    v1 = visible(g, p, ni, si, t1, nj, sj)
                if f2 > 0.0:
                    v2 = visible(g, q, nj, sj, t2, ni, si)
        fij += wp.max(f1, 0.0) * v1
        fji += wp.max(f2, 0.0) * v2
    return wp.vec2(fij / float(s), fji / float(s))


@wp.kernel
def analytic_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                    points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                    sizes: wp.array(dtype=float), n: int, first_pair: int,
                    use_visibility: int, F: wp.array(dtype=float)):
    """Pair i·n + j with i < j writes F_ij and F_ji (F starts zeroed; i ≥ j does nothing)."""
    pair = first_pair + wp.tid()
    if pair >= n * n:
        return
    i = pair / n
    j = pair % n
    if i >= j:
        return
    both = point_polygon_ff_both(g, points, targets, corners, normals, sizes, i, j, use_visibility)
    F[pair] = both[0]
    F[j * n + i] = both[1]


@wp.kernel
def far_field_kernel(g: Bvh, points: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), cluster_of: wp.array(dtype=wp.int32), far: wp.array2d(dtype=wp.int8),
                     c_corners: wp.array2d(dtype=wp.vec3), c_normals: wp.array(dtype=wp.vec3),
                     c_points: wp.array2d(dtype=wp.vec3), c_sizes: wp.array(dtype=float), m: int,
                     first_pair: int,
                     F: wp.array(dtype=float)):
    """F[i·m + J]: patch i to cluster J where ``far[I, J]`` is 1 (no visibility rays needed) or 2
    (with visibility rays); 0 elsewhere."""
    pair = first_pair + wp.tid()
    if pair >= F.shape[0]:
        return
    F[pair] = 0.0
    i = pair / m
    cj = pair % m
    mode = int(far[cluster_of[i], cj])
    if mode == 0:
        return
    F[pair] = point_polygon_ff(g, points, normals, sizes, i, c_corners, c_normals, c_points, c_sizes, cj, mode - 1)


@wp.kernel
def pair_list_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                     points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3),
                     sizes: wp.array(dtype=float), src: wp.array(dtype=wp.int32),
                     dst: wp.array(dtype=wp.int32), cluster_of: wp.array(dtype=wp.int32),
                     rays: wp.array2d(dtype=wp.int8), first_pair: int, F: wp.array(dtype=float)):
    """F[k]: patch src[k] to patch dst[k] (the near field of clustered form factors), with visibility
    rays where ``rays[I, J]`` of their clusters is 1."""
    k = first_pair + wp.tid()
    if k >= src.shape[0]:
        return
    i = src[k]
    j = dst[k]
    F[k] = point_polygon_ff(g, points, normals, sizes, i, corners, normals, targets, sizes, j,
                            int(rays[cluster_of[i], cluster_of[j]]))
