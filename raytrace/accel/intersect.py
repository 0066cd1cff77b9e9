"""Ray–triangle and ray–scene queries as Warp functions (no kernels, no host code).

The triangle test is the watertight one of Woop, Benthin and Wald (JCGT 2013): the ray is sheared
into a frame where it runs along +z, the three 2-D edge functions U, V, W are evaluated, and when
any of them is exactly zero it is recomputed in float64 so that a ray through a shared edge or
vertex is claimed by at least one of the neighbouring triangles. No back-face culling.

Barycentrics follow Embree's convention: the hit point is (1 − u − v)·v0 + u·v1 + v·v2.

The distance t is taken from the plane equation, t = (v0 − o)·n / (d·n), once the edge tests
have accepted the hit: unlike the sheared-space t of the paper it stays accurate for slivers,
whose edge functions nearly cancel.

Scene queries traverse our own BVH (built by :mod:`raytrace.accel.bvh_build`, layout and slab test in
:mod:`raytrace.accel.bvh_traverse`) over *padded* triangle boxes (see :mod:`raytrace.numerics`), so the
float32 slab test cannot cull a box the triangle test would have hit. Both queries run over the
8-wide collapse of the tree, testing a node's eight boxes at once and picking each box's near
and far planes by the ray's signs. Closest hit goes on to the nearest child entered, leaves the
others on the stack (in a fixed order per ray octant, ``wide_order``) with their entry distances,
and skips every box entered beyond the current hit. Any hit pushes the children entered in that
order, in which a node's leaves pop before its subtrees and the nearest of each first, and stops
at the first hit.
Zero-area triangles are left out of the BVH (they cannot be hit); each leaf slot carries its
triangle's id and float32 vertices. Ties in t go to the lower triangle id, whatever order the BVH
visits them in.
"""
from typing import Any

import warp as wp

from raytrace import numerics
from raytrace.accel.bvh_traverse import (BVH_WIDTH, MISS, BvhNode, LeafTri, NearFar, leaf_count, leaf_start, near_far, order_slot,
                           safe_inv, slab_entry, vec_wide, vec_wide_i, vec_wide_stack_f, vec_wide_stack_i)


@wp.struct
class Bvh:
    """Kernel view of the BVH: what the ray queries read (re-centred world space, float32). The
    triangles' shading data (normals, UVs, materials, bakes) is apart, in ``mesh.Mesh``."""
    nodes: wp.array(dtype=BvhNode)          # the binary BVH's inner nodes, the root first
    wide_planes: wp.array(dtype=vec_wide)   # the same tree 8 wide (ray queries), per node: its
    wide_child: wp.array(dtype=vec_wide_i)  # children's box planes lox, loy, loz, hix, hiy, hiz, their
    wide_order: wp.array(dtype=wp.int32)    # references, and their order per ray octant (bvh_build)
    leaf_tris: wp.array(dtype=LeafTri)    # leaf slots: vertices and triangle id, in leaf order


@wp.struct
class Hit:
    t: float          # distance along the (unit) ray direction; tmax when nothing was hit
    tri: wp.int32     # triangle id, -1 on a miss
    u: float          # barycentric weight of v1
    v: float          # barycentric weight of v2


@wp.struct
class ShearedRay:
    """Per-ray constants of the watertight test."""
    o: wp.vec3
    d: wp.vec3
    kx: int
    ky: int
    kz: int
    sx: float
    sy: float
    sz: float


@wp.func
def shear_ray(o: wp.vec3, d: wp.vec3) -> ShearedRay:
    r = ShearedRay()
    r.o = o
    r.d = d
    ax = wp.abs(d[0])
    ay = wp.abs(d[1])
    az = wp.abs(d[2])
    kz = int(2)
    if ax >= ay and ax >= az:
        kz = 0
    elif ay >= az:
        kz = 1
    kx = (kz + 1) % 3
    ky = (kx + 1) % 3
    if d[kz] < 0.0:
        tmp = kx
        kx = ky
        ky = tmp
    r.kx = kx
    r.ky = ky
    r.kz = kz
    r.sx = d[kx] / d[kz]
    r.sy = d[ky] / d[kz]
    r.sz = 1.0 / d[kz]
    return r


@wp.func
def edge64(ax: float, ay: float, bx: float, by: float) -> float:
    """ax·by − ay·bx evaluated in float64 (the exact-zero fallback of the watertight test)."""
    return float(wp.float64(ax) * wp.float64(by) - wp.float64(ay) * wp.float64(bx))


@wp.func
def plane_distance(o: wp.vec3, d: wp.vec3, p0: wp.vec3, p1: wp.vec3, p2: wp.vec3) -> float:
    """t where o + t·d meets the triangle's plane, in float64 from the float32 inputs (exact to
    rounding even for grazing rays and slivers); -1 when the ray is parallel to the plane."""
    ox = wp.float64(o[0])
    oy = wp.float64(o[1])
    oz = wp.float64(o[2])
    ax = wp.float64(p0[0])
    ay = wp.float64(p0[1])
    az = wp.float64(p0[2])
    e1x = wp.float64(p1[0]) - ax
    e1y = wp.float64(p1[1]) - ay
    e1z = wp.float64(p1[2]) - az
    e2x = wp.float64(p2[0]) - ax
    e2y = wp.float64(p2[1]) - ay
    e2z = wp.float64(p2[2]) - az
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    dn = wp.float64(d[0]) * nx + wp.float64(d[1]) * ny + wp.float64(d[2]) * nz
    if dn == wp.float64(0.0):
        return -1.0
    return float(((ax - ox) * nx + (ay - oy) * ny + (az - oz) * nz) / dn)


@wp.func
def intersect_triangle(r: ShearedRay, p0: wp.vec3, p1: wp.vec3, p2: wp.vec3, tmax: float) -> wp.vec3:
    """(t, u, v) of the hit, with t = -1 when the ray misses or the hit lies beyond tmax."""
    a = p0 - r.o
    b = p1 - r.o
    c = p2 - r.o
    axx = a[r.kx] - r.sx * a[r.kz]
    ayy = a[r.ky] - r.sy * a[r.kz]
    bxx = b[r.kx] - r.sx * b[r.kz]
    byy = b[r.ky] - r.sy * b[r.kz]
    cxx = c[r.kx] - r.sx * c[r.kz]
    cyy = c[r.ky] - r.sy * c[r.kz]
    eu = cxx * byy - cyy * bxx
    ev = axx * cyy - ayy * cxx
    ew = bxx * ayy - byy * axx
    if eu == 0.0 or ev == 0.0 or ew == 0.0:
        eu = edge64(cxx, cyy, bxx, byy)
        ev = edge64(axx, ayy, cxx, cyy)
        ew = edge64(bxx, byy, axx, ayy)
    miss = wp.vec3(-1.0, 0.0, 0.0)
    if (eu < 0.0 or ev < 0.0 or ew < 0.0) and (eu > 0.0 or ev > 0.0 or ew > 0.0):
        return miss
    det = eu + ev + ew
    if det == 0.0:
        return miss
    # screen with the float32 plane distance (within 25 % of the exact one unless the ray grazes
    # the plane closer than ~1e-6 rad), then take the exact one for the candidates that remain
    n = wp.cross(p1 - p0, p2 - p0)
    t32 = wp.dot(a, n) / wp.dot(r.d, n)
    if not (t32 >= 0.0 and t32 <= 1.34 * tmax):
        return miss
    t = plane_distance(r.o, r.d, p0, p1, p2)
    if t <= 0.0 or t > tmax:
        return miss
    inv = 1.0 / det
    return wp.vec3(t, ev * inv, ew * inv)


@wp.func
def octant_of(inv: wp.vec3) -> int:
    """The ray's octant: bit 0 set when its x direction is negative, bit 1 y, bit 2 z."""
    return wp.where(inv[0] < 0.0, 1, 0) + wp.where(inv[1] < 0.0, 2, 0) + wp.where(inv[2] < 0.0, 4, 0)


@wp.func
def wide_entries(g: Bvh, ref: int, nf: NearFar, o: wp.vec3, inv: wp.vec3, tcur: float) -> vec_wide:
    """Entry distances of the ray into node ref's child boxes (``MISS``: missed, or beyond tcur)."""
    b = 6 * ref
    lx = g.wide_planes[b + nf.nx]
    ly = g.wide_planes[b + nf.ny]
    lz = g.wide_planes[b + nf.nz]
    ux = g.wide_planes[b + nf.fx]
    uy = g.wide_planes[b + nf.fy]
    uz = g.wide_planes[b + nf.fz]
    tq = vec_wide()
    for q in range(BVH_WIDTH):
        tq[q] = slab_entry((lx[q] - o[0]) * inv[0], (ly[q] - o[1]) * inv[1], (lz[q] - o[2]) * inv[2],
                           (ux[q] - o[0]) * inv[0], (uy[q] - o[1]) * inv[1], (uz[q] - o[2]) * inv[2], tcur)
    return tq


@wp.func
def closest_hit(g: Bvh, o: wp.vec3, d: wp.vec3, tmax: float) -> Hit:
    """Nearest triangle along the unit-direction ray o + t·d, 0 < t ≤ tmax."""
    h = Hit()
    h.t = tmax
    h.tri = -1
    r = shear_ray(o, d)
    inv = safe_inv(d)
    nf = near_far(inv)
    octant = octant_of(inv)
    st_ref = vec_wide_stack_i()
    st_t = vec_wide_stack_f()
    sp = int(0)
    ref = int(0)
    while True:
        if ref >= 0:
            tq = wide_entries(g, ref, nf, o, inv, h.t)
            ch = g.wide_child[ref]
            pm = g.wide_order[8 * ref + octant]
            # go on to the nearest child entered; leave the others pending with their distances
            best = int(-1)
            tb = float(MISS)
            for q in range(BVH_WIDTH):
                j = order_slot(pm, q)
                if tq[j] < MISS and ch[j] != 0:
                    if best >= 0:
                        if tq[j] < tb:
                            st_ref[sp] = ch[best]
                            st_t[sp] = tb
                            best = j
                            tb = tq[j]
                        else:
                            st_ref[sp] = ch[j]
                            st_t[sp] = tq[j]
                        sp += 1
                    else:
                        best = j
                        tb = tq[j]
            if best >= 0:
                ref = ch[best]
                continue
        else:
            s0 = leaf_start(ref)
            for k in range(s0, s0 + leaf_count(ref)):
                lt = g.leaf_tris[k]
                res = intersect_triangle(r, lt.p0, lt.p1, lt.p2, h.t)
                if res[0] > 0.0 and (res[0] < h.t or (res[0] == h.t and (h.tri < 0 or lt.tri < h.tri))):
                    h.t = res[0]
                    h.tri = lt.tri
                    h.u = res[1]
                    h.v = res[2]
        # pop the latest pending entry that still starts before the current hit
        found = bool(False)
        tcut = h.t * wp.static(numerics.BOX_TFAR_SCALE)
        while sp > 0 and not found:
            sp -= 1
            if st_t[sp] <= tcut:
                ref = st_ref[sp]
                found = True
        if not found:
            break
    return h


def any_hit_where(accept):
    """The any-hit query restricted to the triangles ``accept`` admits: a Warp function
    ``(g, o, d, tmax, ctx) -> int``, the id of a triangle on the ray o + t·d with 0 < t < tmax for
    which the Warp function ``accept(ctx, tri, p0, p1, p2) -> bool`` holds (its id and float32
    vertices; ``ctx`` is the caller's, of any type), or -1 when there is none. The traversal is
    :func:`any_hit`'s (which is this query admitting every triangle); among several admitted
    hits it returns the first it meets."""

    def query(g: Bvh, o: wp.vec3, d: wp.vec3, tmax: float, ctx: Any) -> int:
        r = shear_ray(o, d)
        inv = safe_inv(d)
        nf = near_far(inv)
        octant = octant_of(inv)
        st_ref = vec_wide_stack_i()
        sp = int(0)
        ref = int(0)
        while True:
            if ref >= 0:
                tq = wide_entries(g, ref, nf, o, inv, tmax)
                ch = g.wide_child[ref]
                pm = g.wide_order[8 * ref + octant]
                for q in range(BVH_WIDTH):
                    j = order_slot(pm, q)
                    if tq[j] < MISS and ch[j] != 0:
                        st_ref[sp] = ch[j]
                        sp += 1
            else:
                s0 = leaf_start(ref)
                for k in range(s0, s0 + leaf_count(ref)):
                    lt = g.leaf_tris[k]
                    if accept(ctx, lt.tri, lt.p0, lt.p1, lt.p2):
                        res = intersect_triangle(r, lt.p0, lt.p1, lt.p2, tmax)
                        if res[0] > 0.0 and res[0] < tmax:
                            return lt.tri
            if sp == 0:
                break
            sp -= 1
            ref = st_ref[sp]
        return -1

    return wp.func(query, name=f"any_hit_where_{accept.key.replace('.', '_')}", module="unique")


@wp.func
def admit_all(ctx: int, tri: int, p0: wp.vec3, p1: wp.vec3, p2: wp.vec3) -> bool:
    return True


_any_hit_all = any_hit_where(admit_all)


@wp.func
def any_hit(g: Bvh, o: wp.vec3, d: wp.vec3, tmax: float) -> bool:
    """True when some triangle lies on the ray o + t·d with 0 < t < tmax (shadow rays)."""
    return _any_hit_all(g, o, d, tmax, 0) >= 0
