"""Surface helpers of the integrator, as Warp functions: where secondary rays start, the media on
both sides of a glass surface, perturbed shading normals, the shadow-terminator lift, and the
back faces a ray passes through (objects with ``cull_backfaces``)."""
import warp as wp

from raytrace import numerics
from raytrace.accel.intersect import Bvh, Hit, any_hit_where, closest_hit
from raytrace.accel.mesh import Mesh
from raytrace.render.shading import Materials
from raytrace.render.texture_sampling import TextureTable, height_gradient, sample_footprint, uv_footprint
from raytrace.scene.textures import FILTER_TRILINEAR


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


#: the most culled back faces one ray passes through before the hit behind them is taken as it is
MAX_CULLED_FACES = 32


@wp.func
def unculled_hit(bvh: Bvh, mesh: Mesh, o: wp.vec3, d: wp.vec3, t_max: float, h: Hit, scale: float) -> Hit:
    """The first hit of the ray o + t·d that is not a back face (seen against its winding's
    normal) of an object with ``cull_backfaces`` (``Mesh.tri_cull``): from ``h``, the closest hit,
    the ray goes on past each such face (by ``offset_distance``); ``t`` stays measured from o."""
    t_base = float(0.0)
    q = o
    done = int(0)
    for k in range(MAX_CULLED_FACES):
        if done == 0:
            if h.tri < 0:
                done = 1
            elif mesh.tri_cull[h.tri] == 0:
                done = 1
            else:
                f = mesh.faces[h.tri]
                v0 = mesh.vertices[f[0]]
                if wp.dot(d, wp.cross(mesh.vertices[f[1]] - v0, mesh.vertices[f[2]] - v0)) < 0.0:
                    done = 1   # a front face
                else:
                    p = q + h.t * d
                    step = offset_distance(p, scale)
                    q = p + step * d
                    t_base += h.t + step
                    h = closest_hit(bvh, q, d, t_max - t_base)
    h.t = h.t + t_base
    return h


@wp.struct
class InterfaceQuery:
    """What :func:`other_dielectric` admits a triangle by: transparent, not the face the ray hit,
    and crossed the other way than that face (the ray leaves it where it enters this one)."""
    tri_material: wp.array(dtype=wp.int32)
    kt: wp.array(dtype=wp.vec3)
    skip: int          # the face the ray hit
    d: wp.vec3         # the ray's direction
    entering: bool     # the ray enters the face it hit


@wp.func
def other_dielectric(q: InterfaceQuery, tri: int, p0: wp.vec3, p1: wp.vec3, p2: wp.vec3) -> bool:
    if tri == q.skip:
        return False
    if max3(q.kt[q.tri_material[tri]]) <= 0.0:
        return False
    n = wp.cross(p1 - p0, p2 - p0)
    if (wp.dot(q.d, n) < 0.0) == q.entering:
        return False  # same sense as the face hit (e.g. its neighbour across an edge): not an interface pair
    return True


interface_hit = any_hit_where(other_dielectric)


@wp.func
def coincident_dielectric(bvh: Bvh, mesh: Mesh, mats: Materials, p: wp.vec3, d: wp.vec3, skip: int, scale: float,
                          entering: bool) -> wp.vec2:
    """(ior, 1) of another transparent surface that the ray crosses the other way (leaving it where
    it enters this one, or entering it where it leaves this one) within the offset distance of p:
    glass touching glass, where the interface is glass-to-glass. Else (1, 0): air."""
    eps = 2.0 * offset_distance(p, scale)
    q = InterfaceQuery()
    q.tri_material = mesh.tri_material
    q.kt = mats.kt
    q.skip = skip
    q.d = d
    q.entering = entering
    tri = interface_hit(bvh, p - eps * d, d, 2.0 * eps, q)
    if tri >= 0:
        return wp.vec2(mats.ior[mesh.tri_material[tri]], 1.0)
    return wp.vec2(1.0, 0.0)


@wp.func
def bumped_normal(mesh: Mesh, mats: Materials, tex: TextureTable, m: int, f: wp.vec3i, bu: float, bv: float,
                  n: wp.vec3, ng: wp.vec3, d: wp.vec3, width: float) -> wp.vec3:
    """The shading normal perturbed by a height map (Blinn: n − s·(h_u·T + h_v·B)) or set from a
    tangent-space normal map (T·x + B·y + n·z with (x, y, z) = 2·texel − 1). T and B are the
    triangle's ∂p/∂u and ∂p/∂v from its UVs, made orthogonal to n. A mip-mapped map (trilinear,
    anisotropic) is read over the footprint of the ray d's cone of diameter ``width`` at the hit."""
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
    k = wp.max(mats.bump_tex[m], mats.normal_tex[m])
    axis_a = wp.vec2(0.0)
    axis_b = wp.vec2(0.0)
    if tex.filter[k] >= wp.static(FILTER_TRILINEAR):
        axis_a, axis_b = uv_footprint(p0, p1, p2, t0, t1, t2, d, ng, width)
    out = n
    if mats.bump_tex[m] >= 0:
        gr = height_gradient(tex, k, uv, axis_a, axis_b)
        s = mats.bump_scale[m]
        # ∂p/∂u has length |∂p/∂u|: the height gradient per unit length is h_u / |∂p/∂u|²·∂p/∂u
        lu = wp.max(wp.dot(tu, tu), 1.0e-30)
        lv = wp.max(wp.dot(tv, tv), 1.0e-30)
        out = n - s * (gr[0] / lu * tu + gr[1] / lv * tv)
    else:
        c = sample_footprint(tex, k, uv, axis_a, axis_b)
        x = 2.0 * c[0] - 1.0
        y = 2.0 * c[1] - 1.0
        z = 2.0 * c[2] - 1.0
        # the map's x and y run along its own axes: ∂p/∂s = [∂p/∂u ∂p/∂v]·A⁻¹ for the texture's
        # lookup s = A·uv + b (a rotated or mirrored map turns its normals with it)
        ai = wp.inverse(tex.uv_matrix[k])
        ts = ai[0, 0] * tu + ai[1, 0] * tv
        tt = ai[0, 1] * tu + ai[1, 1] * tv
        out = x * wp.normalize(ts) + y * wp.normalize(tt) + z * n
    out = wp.normalize(out)
    if wp.dot(out, ng) <= 0.0:
        return n  # never turn the shading normal below the surface
    return out


@wp.func
def _edge_curvature(pa: wp.vec3, pb: wp.vec3, na: wp.vec3, nb: wp.vec3) -> float:
    e = pb - pa
    return wp.dot(nb - na, e) / wp.max(wp.dot(e, e), 1.0e-30)


@wp.func
def triangle_curvature(v0: wp.vec3, v1: wp.vec3, v2: wp.vec3, n0: wp.vec3, n1: wp.vec3, n2: wp.vec3) -> float:
    """The normal curvature of the smooth surface the vertex normals describe, the mean over the
    triangle's edges of Δn·e/|e|²: 1/R on a sphere of radius R with radial normals (convex on the
    normals' side > 0, concave < 0, 0 where the normals agree). Ray cones spread by it at mirrors
    and glass (Akenine-Möller et al.)."""
    return (_edge_curvature(v0, v1, n0, n1) + _edge_curvature(v1, v2, n1, n2)
            + _edge_curvature(v2, v0, n2, n0)) / 3.0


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
