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

from raytrace import numerics
from raytrace.render.bake_lookup import baked_direct, baked_radiance
from raytrace.render.camera import CameraParams, camera_ray
from raytrace.scene.model import BAKE_REFLECTED
from raytrace.render.texture_sampling import TextureTable, sample_texture
from raytrace.accel.intersect import Bvh, closest_hit
from raytrace.accel.mesh import Mesh
from raytrace.render.lighting import direct_light, environment_lookup, gathered_light
from raytrace.render.sampling import STREAM_GATHER, PixelSample, cosine_in_frame, lattice_point, lattice_step, stream_shift, tangent_frame
from raytrace.render.surfaces import bumped_normal, coincident_dielectric, max3, offset_origin, terminator_point
from raytrace.render.shading import Lights, Materials, fresnel_dielectric, reflect, refract

RAY_PRIMARY = 0
RAY_SHADOW = 1
RAY_REFLECTION = 2
RAY_REFRACTION = 3
RAY_GATHER = 4
RAY_KINDS = ("primary", "shadow", "reflection", "refraction", "gather")

#: Decorrelates the lattice index of a gather ray's light sample from that of its direction: a
#: prime above any gather × spp count (both ≤ 2^15), so i → i·p mod count permutes the indices.
GATHER_LIGHT_SCRAMBLE = 2654435761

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
    glass_contact: bool = False
    final_gather: bool = False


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
    gather: int           # final-gather rays per camera sample at a reflected-light bake
    gather_near: float    # gather rays landing nearer than this sample the area lights there


@wp.struct
class RayStack:
    """Per-thread scratch for pending rays; row = thread within the launch."""
    origin: wp.array2d(dtype=wp.vec3)
    direction: wp.array2d(dtype=wp.vec3)
    weight: wp.array2d(dtype=wp.vec3)
    depth: wp.array2d(dtype=wp.int32)
    kind: wp.array2d(dtype=wp.int32)


@wp.func
def sample_offset(s: int, spp: int, step: int, state: wp.uint32):
    """Stratified jitter in the pixel, and the advanced random state: a jittered grid for square
    spp, else a jittered rank-1 lattice (N-rooks: every column and every row of the spp × spp grid
    holds exactly one sample, so the samples' mean is the pixel centre in expectation)."""
    r = int(wp.floor(wp.sqrt(float(spp)) + 0.5))
    jx = wp.randf(state)
    jy = wp.randf(state)
    if r * r == spp:
        return wp.vec2((float(s % r) + jx) / float(r), (float(s / r) + jy) / float(r)), state
    return wp.vec2((float(s) + jx) / float(spp), (float((s * step) % spp) + jy) / float(spp)), state


_cache: dict[tuple, object] = {}


def make_render_kernel(effects: Effects):
    """The render kernel specialised to ``effects`` (cached)."""
    key = astuple(effects)
    if key in _cache:
        return _cache[key]
    SHADOWS, REFLECT, REFRACT = effects.shadows, effects.reflection, effects.refraction
    SMOOTH, JITTER, BAKED, AREA = effects.smooth, effects.supersampling, effects.baked, effects.area_lights
    GOURAUD = effects.gouraud
    ENV, TEX, BUMP, CONTACT = effects.environment, effects.textures, effects.bump, effects.glass_contact
    GATHER = effects.final_gather

    def render_kernel(bvh: Bvh, mesh: Mesh, mats: Materials, tex: TextureTable, lights: Lights, cam: CameraParams, st: RenderSettings,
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
        n_gather = int(0)
        step = int(1)
        if wp.static(JITTER):
            step = lattice_step(st.spp)
        ps = PixelSample()
        ps.key = wp.rand_init(int(wp.rand_init(st.seed, pix)), 1)  # not the jitter's stream
        ps.count = st.spp
        ps.step = 0
        gather_step = int(1)
        gather_shift = wp.vec2(0.0)
        ps_g = PixelSample()   # the gather rays' light samples: one lattice over all of the pixel's
        if wp.static(GATHER):
            ps_g.key = wp.rand_init(int(ps.key), 2)
            ps_g.count = wp.max(st.gather, 1) * st.spp
            ps_g.step = lattice_step(ps_g.count)
            gather_step = ps_g.step     # the directions' lattice has the same count
            gather_shift = stream_shift(ps, STREAM_GATHER)
        for s in range(st.spp):
            # the camera samples' order in the lattices, scrambled: the pixel's sample grid is
            # row-major, and a plain s would tie the light samples' strata to its rows
            ps.index = (s * step) % st.spp
            jitter = wp.vec2(0.5, 0.5)
            if wp.static(JITTER):
                jitter, state = sample_offset(s, st.spp, step, state)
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
                h = closest_hit(bvh, o, d, wp.static(numerics.INF_DISTANCE))
                if h.tri < 0:
                    if wp.static(ENV):
                        radiance += wp.cw_mul(w, environment_lookup(st.environment, d))
                    else:
                        radiance += wp.cw_mul(w, st.background)
                    continue
                f = mesh.faces[h.tri]
                v0 = mesh.vertices[f[0]]
                v1 = mesh.vertices[f[1]]
                v2 = mesh.vertices[f[2]]
                p = o + h.t * d
                ng = wp.cross(v1 - v0, v2 - v0)
                ng = ng / wp.max(wp.length(ng), 1.0e-30)
                entering = wp.dot(d, ng) < 0.0
                if not entering:
                    ng = -ng  # ng now faces the incoming ray
                ns = ng
                p_light = p  # where shadow rays start
                if wp.static(SMOOTH):
                    if mesh.tri_shading[h.tri] == SHADE_PHONG:
                        b0 = 1.0 - h.u - h.v
                        nn = b0 * mesh.normals[f[0]] + h.u * mesh.normals[f[1]] + h.v * mesh.normals[f[2]]
                        if wp.dot(nn, ng) < 0.0:
                            nn = -nn
                        if wp.length(nn) > 0.0 and wp.dot(nn, d) < 0.0:
                            ns = wp.normalize(nn)
                            p_light = terminator_point(p, v0, v1, v2, mesh.normals[f[0]], mesh.normals[f[1]],
                                                       mesh.normals[f[2]], b0, h.u, h.v, ng)
                m = mesh.tri_material[h.tri]
                if wp.static(BUMP):
                    if mats.bump_tex[m] >= 0 or mats.normal_tex[m] >= 0:
                        ns = bumped_normal(mesh, mats, tex, m, f, h.u, h.v, ns, ng)
                view = -d
                baked = False
                bake_mode = int(0)
                if wp.static(BAKED):
                    bake_mode = mesh.tri_baked[h.tri]
                    baked = bake_mode != 0
                local = wp.vec3(0.0)
                if bake_mode == BAKE_REFLECTED:
                    local = mats.emission[m]  # the bake's light is gathered below
                elif baked:
                    # a radiosity bake: its interpolated radiance replaces emission and ambient (it
                    # holds both); direct light from point/spot/directional lights adds
                    local = baked_radiance(mesh, h.tri, h.u, h.v)
                else:
                    local = mats.emission[m] + wp.cw_mul(mats.ka[m], st.ambient)
                kd = mats.kd[m]
                ks = mats.ks[m]
                if wp.static(TEX):
                    if mats.kd_tex[m] >= 0 or mats.ks_tex[m] >= 0:
                        b0 = 1.0 - h.u - h.v
                        uv = b0 * mesh.uvs[f[0]] + h.u * mesh.uvs[f[1]] + h.v * mesh.uvs[f[2]]
                        if mats.kd_tex[m] >= 0:
                            kd = wp.cw_mul(kd, sample_texture(tex, mats.kd_tex[m], uv))
                        if mats.ks_tex[m] >= 0:
                            ks = wp.cw_mul(ks, sample_texture(tex, mats.ks_tex[m], uv))
                if max3(kd) + max3(ks) > 0.0:
                    gouraud = False
                    if wp.static(GOURAUD):
                        gouraud = mesh.tri_shading[h.tri] == SHADE_GOURAUD
                    if gouraud:
                        # Gouraud: light each vertex with its own normal, interpolate the result
                        bary = wp.vec3(1.0 - h.u - h.v, h.u, h.v)
                        for k in range(3):
                            vk = mesh.vertices[f[k]]
                            nk = mesh.normals[f[k]]
                            if wp.dot(nk, ng) < 0.0:
                                nk = -nk
                            lit, rays = direct_light(bvh, mesh, lights, vk, vk, ng, nk, view, kd, ks, mats.shininess[m],
                                                            bake_mode, ps, st.offset_scale,
                                                            wp.static(SHADOWS), wp.static(AREA))
                            local += bary[k] * lit
                            n_shadow += rays
                    else:
                        lit, rays = direct_light(bvh, mesh, lights, p, p_light, ng, ns, view, kd, ks, mats.shininess[m], bake_mode,
                                                 ps, st.offset_scale, wp.static(SHADOWS), wp.static(AREA))
                        local += lit
                        n_shadow += rays
                if wp.static(GATHER):
                    if bake_mode == BAKE_REFLECTED and st.gather > 0 and max3(kd) > 0.0:
                        # final gather: k_d/π ∫ L_r cos dω over cosine-distributed rays = k_d · mean L_r,
                        # L_r the light reflected where each ray lands (0 off the bake): the bake's
                        # indirect light plus the direct light, from the bake where the ray lands far
                        # away, from one sample of each area light where it lands near (there the
                        # bake's patch-sized steps would show: corners, contact shadows)
                        g_o = offset_origin(p, ng, st.offset_scale)
                        g_sum = wp.vec3(0.0)
                        frame = tangent_frame(ng)
                        for k in range(st.gather):
                            g_d = cosine_in_frame(lattice_point(k, st.gather, ps, gather_step, gather_shift), frame)
                            gh = closest_hit(bvh, g_o, g_d, wp.static(numerics.INF_DISTANCE))
                            if gh.tri >= 0:
                                if mesh.tri_baked[gh.tri] == BAKE_REFLECTED:
                                    g_sum += baked_radiance(mesh, gh.tri, gh.u, gh.v)
                                    if gh.t >= st.gather_near:
                                        g_sum += baked_direct(mesh, gh.tri, gh.u, gh.v)
                                    else:
                                        gf = mesh.faces[gh.tri]
                                        q0 = mesh.vertices[gf[0]]
                                        n_q = wp.normalize(wp.cross(mesh.vertices[gf[1]] - q0, mesh.vertices[gf[2]] - q0))
                                        if wp.dot(n_q, g_d) > 0.0:
                                            n_q = -n_q
                                        i_g = k * st.spp + s
                                        ps_g.index = int((wp.int64(i_g) * wp.int64(GATHER_LIGHT_SCRAMBLE))
                                                         % wp.int64(ps_g.count))
                                        lit_q, rays_q = gathered_light(bvh, mesh, lights, g_o + gh.t * g_d, n_q,
                                                                       mats.kd[mesh.tri_material[gh.tri]], ps_g,
                                                                       st.offset_scale, wp.static(SHADOWS))
                                        n_shadow += rays_q
                                        g_sum += lit_q
                        local += wp.cw_mul(kd, g_sum / float(st.gather))
                        n_gather += st.gather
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
                                n_other = float(1.0)
                                if wp.static(CONTACT):
                                    other = coincident_dielectric(bvh, mesh, mats, p, d, h.tri, st.offset_scale, entering)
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
        counts[pix, RAY_GATHER] = n_gather

    name = "render_" + "".join(str(int(x)) for x in key)
    kernel = wp.kernel(render_kernel, name=name, enable_backward=False, module="unique")
    _cache[key] = kernel
    return kernel
