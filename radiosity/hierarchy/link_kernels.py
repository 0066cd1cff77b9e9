"""The link kernel of hierarchical radiosity: one thread per link (receiver r gathers from source s).

For each of r's sample points p_k (on its open part: ``points``): the Lambert point-to-triangle
form factor to s clipped to the half-space in front of r (``radiosity.ff_visibility.lambert_clipped``),
times the visibility of one ray from p_k to s's k-th target point (``targets``, spread over all of
s, so rays to a buried part of s are blocked and F_rs is the form factor to s's visible part; or
to the centroid of s's part in front of r, ``clipped_target``; ``visible`` with the local ray
offsets). F_rs is their mean. The spread is
what the refinement oracle weighs: the larger of the terms' spread (largest minus smallest: large
where r is partly in shadow of s, a shadow boundary) and the spread of the unoccluded
point-to-triangle form factor over r's sample points and corners, times the visible share
F_rs / F_rs unoccluded (large in the near field, where the form factor peaks at the edge r shares
with s, which sample points inside r miss).
"""
import warp as wp

from raytrace.accel.intersect import Bvh

from radiosity.ff_visibility import clipped_target, lambert_clipped, visible

# No kernel here is differentiated: without the adjoint code the module compiles several times
# faster on a user's first run (docs/performance.md, Start-up).
wp.set_module_options({"enable_backward": False})


@wp.kernel
def link_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                points: wp.array2d(dtype=wp.vec3), targets: wp.array2d(dtype=wp.vec3), sizes: wp.array(dtype=float),
                recv: wp.array(dtype=wp.int32), src: wp.array(dtype=wp.int32), first: int,
                use_visibility: int, F: wp.array(dtype=float), spread: wp.array(dtype=float),
                terms: wp.array2d(dtype=float), seen: wp.array(dtype=float)):
    """F[l], spread[l], terms[l] and seen[l] of link ``first + tid`` (r = recv[l] gathers from
    s = src[l]): terms[l, k] the k-th sample point's term, terms[l, m + c] the unoccluded form
    factor at r's corner c times the visible share, seen[l] that share (F over F unoccluded; 1
    where F unoccluded is 0)."""
    l = first + wp.tid()
    if l >= recv.shape[0]:
        return
    r = recv[l]
    s = src[l]
    a = corners[s, 0]
    b = corners[s, 1]
    c = corners[s, 2]
    nr = normals[r]
    ns = normals[s]
    m = points.shape[1]
    total = float(0.0)
    open_total = float(0.0)
    lo = float(1.0e30)
    hi = float(0.0)
    glo = float(1.0e30)
    ghi = float(0.0)
    for k in range(m):
        p = points[r, k]
        f = float(0.0)
        if wp.dot(p - a, ns) > 0.0:
            f = lambert_clipped(p, nr, a, b, c)
        open_total += f
        glo = wp.min(glo, f)
        ghi = wp.max(ghi, f)
        if f > 0.0 and use_visibility != 0:
            q = clipped_target(p, nr, a, b, c, targets[s, k])
            f = f * visible(g, p, nr, sizes[r], q, ns, sizes[s])
        total += f
        lo = wp.min(lo, f)
        hi = wp.max(hi, f)
        terms[l, k] = f
    share = float(0.0)
    seen[l] = 1.0
    if open_total > 0.0:
        share = total / open_total
        seen[l] = share
    for k in range(3):
        p = corners[r, k]
        f = float(0.0)
        if wp.dot(p - a, ns) > 0.0:
            f = lambert_clipped(p, nr, a, b, c)
        glo = wp.min(glo, f)
        ghi = wp.max(ghi, f)
        terms[l, m + k] = f * share
    F[l] = total / float(m)
    spread[l] = wp.max(hi - lo, (ghi - glo) * share)



@wp.func
def point_link_ff(g: Bvh, p: wp.vec3, n: wp.vec3, size_p: float, corners: wp.array2d(dtype=wp.vec3),
                  normals: wp.array(dtype=wp.vec3), sizes: wp.array(dtype=float),
                  targets: wp.array2d(dtype=wp.vec3), s: int, trace: int) -> float:
    """The point form factor from p (facing n) to element s, clipped to p's half-space, times the
    share of the rays from p to s's sample points (``targets``) that are unobstructed (with
    ``trace``; else 1)."""
    ns = normals[s]
    if wp.dot(p - corners[s, 0], ns) <= 0.0:
        return 0.0
    f = lambert_clipped(p, n, corners[s, 0], corners[s, 1], corners[s, 2])
    if f <= 0.0 or trace == 0:
        return f
    m = targets.shape[1]
    seen = float(0.0)
    for k in range(m):
        q = clipped_target(p, n, corners[s, 0], corners[s, 1], corners[s, 2], targets[s, k])
        seen += visible(g, p, n, size_p, q, ns, sizes[s])
    return f * seen / float(m)


@wp.kernel
def vertex_kernel(g: Bvh, corners: wp.array2d(dtype=wp.vec3), normals: wp.array(dtype=wp.vec3),
                  sizes: wp.array(dtype=float), targets: wp.array2d(dtype=wp.vec3), pos: wp.array(dtype=wp.vec3),
                  nrm: wp.array(dtype=wp.vec3), vsize: wp.array(dtype=float), vert: wp.array(dtype=wp.int32),
                  src: wp.array(dtype=wp.int32), trace: wp.array(dtype=wp.int32), first: int,
                  F: wp.array(dtype=float)):
    """F[l] of pair ``first + tid``: :func:`point_link_ff` from mesh vertex vert[l] (at pos, facing
    nrm, its leaf's size vsize) to element src[l], its visibility traced where trace[l]."""
    l = first + wp.tid()
    if l < vert.shape[0]:
        v = vert[l]
        F[l] = point_link_ff(g, pos[v], nrm[v], vsize[v], corners, normals, sizes, targets, src[l], trace[l])
