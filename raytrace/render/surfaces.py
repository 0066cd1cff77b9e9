"""Surface helpers of the integrator, as Warp functions: where secondary rays start, the media on
both sides of a glass surface, perturbed shading normals, and the shadow-terminator lift."""
import warp as wp

from raytrace import numerics
from raytrace.accel.bvh_traverse import MISS, box_entry, leaf_count, leaf_start, safe_inv, vec_stack_i
from raytrace.accel.intersect import Bvh, intersect_triangle, shear_ray
from raytrace.accel.mesh import Mesh
from raytrace.render.shading import Materials
from raytrace.render.texture_sampling import TextureTable, height_gradient, sample_texture


@wp.func
def offset_distance(p: wp.vec3, scale: float) -> float:
    """How far secondary rays start off a surface at p: ``numerics.RAY_OFFSET_REL`` ×
    max(|p|_inf, scene extent) (host twin: ``numerics.offset_points``)."""
    m = wp.max(wp.max(wp.abs(p[0]), wp.abs(p[1])), wp.max(wp.abs(p[2]), scale))
    return wp.static(numerics.RAY_OFFSET_REL) * m


@wp.func
def offset_origin(p: wp.vec3, n: wp.vec3, scale: float) -> wp.vec3:
    """Move p off its surface along n by ``offset_distance``."""
    return p + offset_distance(p, scale) * n


@wp.func
def max3(v: wp.vec3) -> float:
    return wp.max(wp.max(v[0], v[1]), v[2])


@wp.func
def coincident_dielectric(bvh: Bvh, mesh: Mesh, mats: Materials, p: wp.vec3, d: wp.vec3, skip: int, scale: float,
                          entering: bool) -> wp.vec2:
    """(ior, 1) of another transparent surface that the ray crosses the other way (leaving it where
    it enters this one, or entering it where it leaves this one) within the offset distance of p:
    glass touching glass, where the interface is glass-to-glass. Else (1, 0): air."""
    eps = 2.0 * offset_distance(p, scale)
    o = p - eps * d
    r = shear_ray(o, d)
    inv = safe_inv(d)
    reach = 2.0 * eps
    out = wp.vec2(1.0, 0.0)
    st_ref = vec_stack_i()
    sp = int(0)
    ref = int(0)
    while True:
        if ref >= 0:
            nd = bvh.nodes[ref]
            hit0 = box_entry(nd.lo0, nd.hi0, o, inv, reach) < MISS
            hit1 = box_entry(nd.lo1, nd.hi1, o, inv, reach) < MISS
            if hit0 and hit1:
                st_ref[sp] = nd.c1
                sp += 1
            if hit0:
                ref = nd.c0
                continue
            if hit1:
                ref = nd.c1
                continue
        else:
            s0 = leaf_start(ref)
            for k in range(s0, s0 + leaf_count(ref)):
                lt = bvh.leaf_tris[k]
                idx = lt.tri
                if idx == skip:
                    continue
                m = mesh.tri_material[idx]
                if max3(mats.kt[m]) <= 0.0:
                    continue
                n = wp.cross(lt.p1 - lt.p0, lt.p2 - lt.p0)
                if (wp.dot(d, n) < 0.0) == entering:
                    continue  # same sense as this face (e.g. its neighbour across an edge): not an interface pair
                res = intersect_triangle(r, lt.p0, lt.p1, lt.p2, reach)
                if res[0] > 0.0:
                    out = wp.vec2(mats.ior[m], 1.0)
        if sp == 0:
            break
        sp -= 1
        ref = st_ref[sp]
    return out


@wp.func
def bumped_normal(mesh: Mesh, mats: Materials, tex: TextureTable, m: int, f: wp.vec3i, bu: float, bv: float,
                  n: wp.vec3, ng: wp.vec3) -> wp.vec3:
    """The shading normal perturbed by a height map (Blinn: n − s·(h_u·T + h_v·B)) or set from a
    tangent-space normal map (T·x + B·y + n·z with (x, y, z) = 2·texel − 1). T and B are the
    triangle's ∂p/∂u and ∂p/∂v from its UVs, made orthogonal to n."""
    p0 = mesh.vertices[f[0]]
    p1 = mesh.vertices[f[1]]
    p2 = mesh.vertices[f[2]]
    t0 = mesh.uvs[f[0]]
    t1 = mesh.uvs[f[1]]
    t2 = mesh.uvs[f[2]]
    e1 = p1 - p0
    e2 = p2 - p0
    d1 = t1 - t0
    d2 = t2 - t0
    det = d1[0] * d2[1] - d2[0] * d1[1]
    if det == 0.0:
        return n
    tu = (e1 * d2[1] - e2 * d1[1]) / det   # ∂p/∂u
    tv = (e2 * d1[0] - e1 * d2[0]) / det   # ∂p/∂v
    tu = tu - wp.dot(tu, n) * n
    tv = tv - wp.dot(tv, n) * n
    uv = (1.0 - bu - bv) * t0 + bu * t1 + bv * t2
    out = n
    if mats.bump_tex[m] >= 0:
        gr = height_gradient(tex, mats.bump_tex[m], uv)
        s = mats.bump_scale[m]
        # ∂p/∂u has length |∂p/∂u|: the height gradient per unit length is h_u / |∂p/∂u|²·∂p/∂u
        lu = wp.max(wp.dot(tu, tu), 1.0e-30)
        lv = wp.max(wp.dot(tv, tv), 1.0e-30)
        out = n - s * (gr[0] / lu * tu + gr[1] / lv * tv)
    else:
        c = sample_texture(tex, mats.normal_tex[m], uv)
        x = 2.0 * c[0] - 1.0
        y = 2.0 * c[1] - 1.0
        z = 2.0 * c[2] - 1.0
        out = x * wp.normalize(tu) + y * wp.normalize(tv) + z * n
    out = wp.normalize(out)
    if wp.dot(out, ng) <= 0.0:
        return n  # never turn the shading normal below the surface
    return out


@wp.func
def terminator_point(p: wp.vec3, v0: wp.vec3, v1: wp.vec3, v2: wp.vec3, n0: wp.vec3, n1: wp.vec3, n2: wp.vec3,
                     b0: float, b1: float, b2: float, ng: wp.vec3) -> wp.vec3:
    """The shading point lifted onto the smooth surface the vertex normals describe (Hanika,
    "Hacking the shadow terminator", Ray Tracing Gems II ch. 4): p projected onto each vertex's
    tangent plane, interpolated. Shadow rays from there do not catch the facets' own silhouette,
    so smooth objects lose the faceted dark band at the terminator. Falls back to p when the
    lifted point would lie behind the facet."""
    t0 = p - wp.min(wp.dot(p - v0, n0), 0.0) * n0
    t1 = p - wp.min(wp.dot(p - v1, n1), 0.0) * n1
    t2 = p - wp.min(wp.dot(p - v2, n2), 0.0) * n2
    q = b0 * t0 + b1 * t1 + b2 * t2
    if wp.dot(q - p, ng) < 0.0:
        return p
    return q
