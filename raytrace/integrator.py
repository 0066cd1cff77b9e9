"""The Whitted integrator: one Warp kernel per combination of effects, one thread per pixel.

For every sample of its pixel a thread runs Whitted's recursion as a bounded loop over an explicit
stack of pending rays (origin, direction, RGB throughput, depth, kind): pop a ray, find its closest
hit, add throughput × (emission + ambient + Σ unshadowed Phong), then push the reflected and the
refracted ray when the depth allows and their throughput stays above the cut-off. With depth D at
most D + 2 rays are ever pending, so the stack never overflows.

:func:`make_render_kernel` specialises the kernel with ``wp.static`` flags: an effect that is off
(shadow rays, reflection, refraction, smooth normals, jittered supersampling) is absent from the
compiled code. Each variant is built once and cached (in memory here, on disk by Warp).
"""
from __future__ import annotations

from dataclasses import astuple, dataclass

import warp as wp

from . import numerics
from .camera import CameraParams, camera_ray
from .textures import TextureTable, height_gradient, sample_texture
from .intersect import Geometry, any_hit, closest_hit, intersect_triangle, shear_ray
from .shading import LIGHT_AREA, Lights, Materials, fresnel_dielectric, light_sample, phong, reflect, refract

RAY_PRIMARY = 0
RAY_SHADOW = 1
RAY_REFLECTION = 2
RAY_REFRACTION = 3
RAY_KINDS = ("primary", "shadow", "reflection", "refraction")

SHADE_FLAT = 0
SHADE_PHONG = 1     # interpolated normals, lit per sample ("smooth")
SHADE_GOURAUD = 2   # lit at the vertices, colours interpolated


@dataclass(frozen=True)
class Effects:
    """What the compiled kernel can do; each field off removes that code path."""
    shadows: bool = True
    reflection: bool = True
    refraction: bool = True
    smooth: bool = True
    supersampling: bool = True
    baked: bool = False
    area_lights: bool = False
    environment: bool = False
    textures: bool = False
    gouraud: bool = False
    bump: bool = False


@wp.struct
class RenderSettings:
    spp: int
    max_depth: int
    cutoff: float
    seed: int
    ambient: wp.vec3
    background: wp.vec3
    environment: wp.array2d(dtype=wp.vec3)  # lat-long radiance (used when the effect is on)
    offset_scale: float   # scene extent: secondary-ray offsets are relative to max(|p|, this)
    exposure_scale: float


@wp.struct
class RayStack:
    """Per-thread scratch for pending rays; row = thread within the launch."""
    origin: wp.array2d(dtype=wp.vec3)
    direction: wp.array2d(dtype=wp.vec3)
    weight: wp.array2d(dtype=wp.vec3)
    depth: wp.array2d(dtype=wp.int32)
    kind: wp.array2d(dtype=wp.int32)


@wp.func
def offset_origin(p: wp.vec3, n: wp.vec3, scale: float) -> wp.vec3:
    """Move p off its surface along n by RAY_OFFSET_REL × max(|p|_inf, scene extent)."""
    m = wp.max(wp.max(wp.abs(p[0]), wp.abs(p[1])), wp.max(wp.abs(p[2]), scale))
    return p + (wp.static(numerics.RAY_OFFSET_REL) * m) * n


@wp.func
def sample_offset(s: int, spp: int, state: wp.uint32) -> wp.vec2:
    """Stratified jitter in the pixel: a jittered grid for square spp, else a jittered lattice."""
    r = int(wp.floor(wp.sqrt(float(spp)) + 0.5))
    jx = wp.randf(state)
    jy = wp.randf(state)
    if r * r == spp:
        return wp.vec2((float(s % r) + jx) / float(r), (float(s / r) + jy) / float(r))
    fy = float(s) * 0.6180339887 + jy / float(spp)
    return wp.vec2((float(s) + jx) / float(spp), fy - wp.floor(fy))


@wp.func
def max3(v: wp.vec3) -> float:
    return wp.max(wp.max(v[0], v[1]), v[2])


@wp.func
def bumped_normal(g: Geometry, mats: Materials, tex: TextureTable, m: int, f: wp.vec3i, bu: float, bv: float,
                  n: wp.vec3, ng: wp.vec3) -> wp.vec3:
    """The shading normal perturbed by a height map (Blinn: n − s·(h_u·T + h_v·B)) or set from a
    tangent-space normal map (T·x + B·y + n·z with (x, y, z) = 2·texel − 1). T and B are the
    triangle's ∂p/∂u and ∂p/∂v from its UVs, made orthogonal to n."""
    p0 = g.vertices[f[0]]
    p1 = g.vertices[f[1]]
    p2 = g.vertices[f[2]]
    t0 = g.uvs[f[0]]
    t1 = g.uvs[f[1]]
    t2 = g.uvs[f[2]]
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


@wp.func
def direct_light(g: Geometry, lights: Lights, p: wp.vec3, p_shadow: wp.vec3, ng: wp.vec3, ns: wp.vec3,
                 view: wp.vec3, kd: wp.vec3, ks: wp.vec3, shininess: float, baked: bool, state: wp.uint32,
                 scale: float, shadows: bool, area: bool):
    """Σ over lights of unshadowed Phong at surface point p (geometric normal ng facing the viewer,
    shading normal ns), shadow rays leaving from p_shadow. Returns (RGB, shadow rays cast, the
    advanced random state)."""
    out = wp.vec3(0.0)
    rays = int(0)
    p_out = offset_origin(p_shadow, ng, scale)
    for li in range(lights.count):
        if lights.kind[li] == LIGHT_AREA:
            if area and not baked:  # a radiosity bake already holds the light of emitters
                acc, n_rays, state = area_light(g, lights, li, p, p_out, ng, ns, view, kd, ks, shininess, state,
                                                shadows, scale)
                rays += n_rays
                out += acc
            continue
        l, dist, lscale = light_sample(lights, li, p)
        if max3(lscale) <= 0.0:
            continue  # (a light behind the shading normal gets n·l ≤ 0 in phong())
        contrib = phong(kd, ks, shininess, ns, l, view)
        if max3(contrib) <= 0.0:
            continue
        if shadows:
            if lights.occludable[li] != 0:
                rays += 1
                if any_hit(g, p_out, l, dist * (1.0 - wp.static(numerics.SHADOW_END_REL))):
                    continue
        out += wp.cw_mul(lscale, contrib)
    return out, rays, state


@wp.func
def environment_lookup(env: wp.array2d(dtype=wp.vec3), d: wp.vec3) -> wp.vec3:
    """Bilinear lat-long lookup (y up): u = ½ + atan2(d_x, −d_z)/2π across, v = acos(d_y)/π down;
    wraps around in u, clamps in v."""
    h = env.shape[0]
    w = env.shape[1]
    u = 0.5 + wp.atan2(d[0], -d[2]) / (2.0 * wp.pi)
    v = wp.acos(wp.clamp(d[1], -1.0, 1.0)) / wp.pi
    x = u * float(w) - 0.5
    y = wp.clamp(v * float(h) - 0.5, 0.0, float(h - 1))
    x0 = int(wp.floor(x))
    y0 = int(wp.floor(y))
    fx = x - float(x0)
    fy = y - float(y0)
    xa = ((x0 % w) + w) % w
    xb = (xa + 1) % w
    ya = y0
    yb = wp.min(y0 + 1, h - 1)
    top = (1.0 - fx) * env[ya, xa] + fx * env[ya, xb]
    bottom = (1.0 - fx) * env[yb, xa] + fx * env[yb, xb]
    return (1.0 - fy) * top + fy * bottom


@wp.func
def area_light(g: Geometry, lights: Lights, li: int, p: wp.vec3, p_out: wp.vec3, ng: wp.vec3, ns: wp.vec3,
               view: wp.vec3, kd: wp.vec3, ks: wp.vec3, shininess: float, state: wp.uint32, shadows: bool,
               scale: float):
    """Phong light from an area light: N stratified samples by area over its triangles.

    Each sample q on the emitter (radiance L_e, area A) acts as a point light of intensity
    L_e·A·cos θ_q / N, so the sum estimates ∫ L_e·cos θ_q/d² (k_d (n·l) + k_s (r·v)^n) dA.
    Returns (RGB contribution, shadow rays cast, the advanced random state).
    """
    n_s = lights.samples[li]
    start = lights.area_start[li]
    count = lights.area_count[li]
    acc = wp.vec3(0.0)
    rays = int(0)
    for s in range(n_s):
        # stratified in the cumulative-area table, then uniform on the chosen triangle
        u = (float(s) + wp.randf(state)) / float(n_s)
        lo = int(0)
        hi = count - 1
        while lo < hi:
            mid = (lo + hi) / 2
            if lights.area_cdf[start + mid] < u:
                lo = mid + 1
            else:
                hi = mid
        tri = lights.area_tris[start + lo]
        f = g.faces[tri]
        a = g.vertices[f[0]]
        b = g.vertices[f[1]]
        c = g.vertices[f[2]]
        r1 = wp.sqrt(wp.randf(state))
        r2 = wp.randf(state)
        q = (1.0 - r1) * a + r1 * (1.0 - r2) * b + r1 * r2 * c
        to = q - p
        dist = wp.length(to)
        if dist <= 0.0:
            continue
        l = to / dist
        nq = wp.normalize(wp.cross(b - a, c - a))
        cos_q = wp.abs(wp.dot(l, nq))
        if wp.dot(ng, l) <= 0.0:
            continue
        contrib = phong(kd, ks, shininess, ns, l, view)
        if max3(contrib) <= 0.0:
            continue
        if shadows:
            rays += 1
            # the shadow ray runs between the two offset surface points (the lamp is geometry too)
            q_off = offset_origin(q, wp.where(wp.dot(nq, l) > 0.0, -nq, nq), scale)
            seg = q_off - p_out
            seg_len = wp.length(seg)
            if seg_len > 0.0:
                if any_hit(g, p_out, seg / seg_len, seg_len):
                    continue
        acc += contrib * (cos_q / (dist * dist))
    return wp.cw_mul(lights.intensity[li], acc) * (lights.area_total[li] / float(n_s)), rays, state


@wp.func
def coincident_dielectric(g: Geometry, mats: Materials, p: wp.vec3, d: wp.vec3, skip: int, scale: float,
                          entering: bool) -> wp.vec2:
    """(ior, 1) of another transparent surface that the ray crosses the other way (leaving it where
    it enters this one, or entering it where it leaves this one) within the offset distance of p:
    glass touching glass, where the interface is glass-to-glass. Else (1, 0): air."""
    eps = 2.0 * wp.static(numerics.RAY_OFFSET_REL) * wp.max(wp.max(wp.abs(p[0]), wp.abs(p[1])), wp.max(wp.abs(p[2]), scale))
    o = p - eps * d
    r = shear_ray(o, d)
    query = wp.bvh_query_ray(g.bvh, o, d)
    item = int(0)
    out = wp.vec2(1.0, 0.0)
    while wp.bvh_query_next(query, item, 2.0 * eps):
        idx = g.items[item]
        if idx == skip:
            continue
        m = g.tri_material[idx]
        if max3(mats.kt[m]) <= 0.0:
            continue
        f = g.faces[idx]
        n = wp.cross(g.vertices[f[1]] - g.vertices[f[0]], g.vertices[f[2]] - g.vertices[f[0]])
        if (wp.dot(d, n) < 0.0) == entering:
            continue  # same sense as this face (e.g. its neighbour across an edge): not an interface pair
        res = intersect_triangle(r, g.vertices[f[0]], g.vertices[f[1]], g.vertices[f[2]], 2.0 * eps)
        if res[0] > 0.0:
            out = wp.vec2(mats.ior[m], 1.0)
    return out


_cache: dict[tuple, object] = {}


def make_render_kernel(effects: Effects):
    """The render kernel specialised to ``effects`` (cached)."""
    key = astuple(effects)
    if key in _cache:
        return _cache[key]
    SHADOWS, REFLECT, REFRACT = effects.shadows, effects.reflection, effects.refraction
    SMOOTH, JITTER, BAKED, AREA = effects.smooth, effects.supersampling, effects.baked, effects.area_lights
    GOURAUD = effects.gouraud
    ENV, TEX, BUMP = effects.environment, effects.textures, effects.bump

    def render_kernel(g: Geometry, mats: Materials, tex: TextureTable, lights: Lights, cam: CameraParams, st: RenderSettings,
                      offset: int, stack: RayStack, image: wp.array(dtype=wp.vec3),
                      counts: wp.array2d(dtype=wp.int32)):
        tid = wp.tid()
        pix = offset + tid
        if pix >= cam.width * cam.height:
            return
        px = pix % cam.width
        py = pix / cam.width
        state = wp.rand_init(st.seed, pix)
        total = wp.vec3(0.0)
        n_primary = int(0)
        n_shadow = int(0)
        n_reflect = int(0)
        n_refract = int(0)
        for s in range(st.spp):
            jitter = wp.vec2(0.5, 0.5)
            if wp.static(JITTER):
                jitter = sample_offset(s, st.spp, state)
            o, d = camera_ray(cam, float(px) + jitter[0], float(py) + jitter[1])
            stack.origin[tid, 0] = o
            stack.direction[tid, 0] = d
            stack.weight[tid, 0] = wp.vec3(1.0)
            stack.depth[tid, 0] = 0
            stack.kind[tid, 0] = RAY_PRIMARY
            sp = int(1)
            radiance = wp.vec3(0.0)
            while sp > 0:
                sp -= 1
                o = stack.origin[tid, sp]
                d = stack.direction[tid, sp]
                w = stack.weight[tid, sp]
                depth = stack.depth[tid, sp]
                kind = stack.kind[tid, sp]
                if kind == RAY_PRIMARY:
                    n_primary += 1
                elif kind == RAY_REFLECTION:
                    n_reflect += 1
                else:
                    n_refract += 1
                h = closest_hit(g, o, d, 1.0e30)
                if h.tri < 0:
                    if wp.static(ENV):
                        radiance += wp.cw_mul(w, environment_lookup(st.environment, d))
                    else:
                        radiance += wp.cw_mul(w, st.background)
                    continue
                f = g.faces[h.tri]
                v0 = g.vertices[f[0]]
                v1 = g.vertices[f[1]]
                v2 = g.vertices[f[2]]
                p = o + h.t * d
                ng = wp.cross(v1 - v0, v2 - v0)
                ng = ng / wp.max(wp.length(ng), 1.0e-30)
                entering = wp.dot(d, ng) < 0.0
                if not entering:
                    ng = -ng  # ng now faces the incoming ray
                ns = ng
                p_light = p  # where shadow rays start
                if wp.static(SMOOTH):
                    if g.tri_shading[h.tri] == SHADE_PHONG:
                        b0 = 1.0 - h.u - h.v
                        nn = b0 * g.normals[f[0]] + h.u * g.normals[f[1]] + h.v * g.normals[f[2]]
                        if wp.dot(nn, ng) < 0.0:
                            nn = -nn
                        if wp.length(nn) > 0.0 and wp.dot(nn, d) < 0.0:
                            ns = wp.normalize(nn)
                            p_light = terminator_point(p, v0, v1, v2, g.normals[f[0]], g.normals[f[1]],
                                                       g.normals[f[2]], b0, h.u, h.v, ng)
                m = g.tri_material[h.tri]
                if wp.static(BUMP):
                    if mats.bump_tex[m] >= 0 or mats.normal_tex[m] >= 0:
                        ns = bumped_normal(g, mats, tex, m, f, h.u, h.v, ns, ng)
                view = -d
                baked = False
                if wp.static(BAKED):
                    baked = g.tri_baked[h.tri] != 0
                local = wp.vec3(0.0)
                if baked:
                    # a radiosity bake: its Gouraud-interpolated radiance replaces emission and
                    # ambient (it holds both); direct light from point/spot/directional lights adds
                    b0 = 1.0 - h.u - h.v
                    local = b0 * g.vertex_emission[f[0]] + h.u * g.vertex_emission[f[1]] + h.v * g.vertex_emission[f[2]]
                else:
                    local = mats.emission[m] + wp.cw_mul(mats.ka[m], st.ambient)
                kd = mats.kd[m]
                ks = mats.ks[m]
                if wp.static(TEX):
                    if mats.kd_tex[m] >= 0 or mats.ks_tex[m] >= 0:
                        b0 = 1.0 - h.u - h.v
                        uv = b0 * g.uvs[f[0]] + h.u * g.uvs[f[1]] + h.v * g.uvs[f[2]]
                        if mats.kd_tex[m] >= 0:
                            kd = wp.cw_mul(kd, sample_texture(tex, mats.kd_tex[m], uv))
                        if mats.ks_tex[m] >= 0:
                            ks = wp.cw_mul(ks, sample_texture(tex, mats.ks_tex[m], uv))
                if max3(kd) + max3(ks) > 0.0:
                    gouraud = False
                    if wp.static(GOURAUD):
                        gouraud = g.tri_shading[h.tri] == SHADE_GOURAUD
                    if gouraud:
                        # Gouraud: light each vertex with its own normal, interpolate the result
                        bary = wp.vec3(1.0 - h.u - h.v, h.u, h.v)
                        for k in range(3):
                            vk = g.vertices[f[k]]
                            nk = g.normals[f[k]]
                            if wp.dot(nk, ng) < 0.0:
                                nk = -nk
                            lit, rays, state = direct_light(g, lights, vk, vk, ng, nk, view, kd, ks, mats.shininess[m],
                                                            baked, state, st.offset_scale,
                                                            wp.static(SHADOWS), wp.static(AREA))
                            local += bary[k] * lit
                            n_shadow += rays
                    else:
                        lit, rays, state = direct_light(g, lights, p, p_light, ng, ns, view, kd, ks, mats.shininess[m], baked,
                                                        state, st.offset_scale, wp.static(SHADOWS), wp.static(AREA))
                        local += lit
                        n_shadow += rays
                radiance += wp.cw_mul(w, local)
                if baked:
                    continue
                if wp.static(REFLECT or REFRACT):
                    if depth < st.max_depth:
                        kr = mats.kr[m]
                        kt = mats.kt[m]
                        fres = float(0.0)
                        eta = float(1.0)
                        t_dir = wp.vec3(0.0)
                        if wp.static(REFRACT):
                            if max3(kt) > 0.0:
                                # the media on both sides: this object's glass and, where another
                                # dielectric's face coincides with this one, that glass (else air)
                                other = coincident_dielectric(g, mats, p, d, h.tri, st.offset_scale, entering)
                                n_other = wp.where(other[1] != 0.0, other[0], 1.0)
                                eta = n_other / mats.ior[m]
                                if not entering:
                                    eta = mats.ior[m] / n_other
                                fres = fresnel_dielectric(wp.dot(view, ns), eta)
                                t_dir = refract(d, ns, eta)
                                if wp.length(t_dir) == 0.0:
                                    fres = 1.0
                        w_r = wp.cw_mul(w, kr + fres * kt)
                        w_t = wp.cw_mul(w, (1.0 - fres) * kt)
                        if wp.static(REFLECT):
                            if max3(w_r) > st.cutoff:
                                stack.origin[tid, sp] = offset_origin(p, ng, st.offset_scale)
                                stack.direction[tid, sp] = wp.normalize(reflect(d, ns))
                                stack.weight[tid, sp] = w_r
                                stack.depth[tid, sp] = depth + 1
                                stack.kind[tid, sp] = RAY_REFLECTION
                                sp += 1
                        if wp.static(REFRACT):
                            if max3(w_t) > st.cutoff and wp.dot(t_dir, ng) < 0.0:
                                stack.origin[tid, sp] = offset_origin(p, -ng, st.offset_scale)
                                stack.direction[tid, sp] = t_dir
                                stack.weight[tid, sp] = w_t
                                stack.depth[tid, sp] = depth + 1
                                stack.kind[tid, sp] = RAY_REFRACTION
                                sp += 1
            total += radiance
        c = total / float(st.spp)
        if not (wp.isfinite(c[0]) and wp.isfinite(c[1]) and wp.isfinite(c[2])):
            c = wp.vec3(0.0)  # NaN/Inf guard before the film
        image[pix] = c
        counts[pix, RAY_PRIMARY] = n_primary
        counts[pix, RAY_SHADOW] = n_shadow
        counts[pix, RAY_REFLECTION] = n_reflect
        counts[pix, RAY_REFRACTION] = n_refract

    name = "render_" + "".join(str(int(x)) for x in key)
    kernel = wp.kernel(render_kernel, name=name, enable_backward=False, module="unique")
    _cache[key] = kernel
    return kernel
