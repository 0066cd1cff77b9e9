"""The stages of the integrator's loop, as Warp functions specialised to the kernel's effects.

One ray popped off a pixel's stack goes through, in order:

1. ``miss`` when it hits nothing: the environment or the background behind it;
2. ``surface_at`` at its closest hit: the point, its geometric and shading normals (smooth
   normals, bump or normal maps), the point shadow rays start from, and the material with its
   textures applied, as a :class:`Surface`;
3. ``emitted``: what the surface sends back before any light reaches it (emission, ambient, or a
   radiosity bake's radiance);
4. ``direct``: the light sources' Phong light, per pixel or per vertex (Gouraud);
5. ``final_gather`` at a bake of reflected light: the bake's and the area lights' light where
   cosine-distributed rays land;
6. ``push_secondary``: the reflected and refracted rays, pushed onto the stack.

:func:`make_stages` builds the six for one :class:`raytrace.render.integrator.Effects` (cached):
each reads the effect flags through ``wp.static``, so an effect that is off is absent from the
compiled function, as it was from the single kernel before. Each variant of a stage has its own
name (the effects' code), so Warp never mistakes one variant for another.
"""
from __future__ import annotations

from dataclasses import astuple
from types import SimpleNamespace

import warp as wp

from raytrace import numerics
from raytrace.accel.intersect import Bvh, Hit, closest_hit
from raytrace.accel.mesh import Mesh
from raytrace.render.bake_lookup import baked_direct, baked_radiance
from raytrace.render.lighting import direct_light, environment_lookup, gathered_light
from raytrace.render.sampling import PixelSample, cosine_in_frame, lattice_point, scrambled_index, tangent_frame
from raytrace.render.shading import Lights, Materials, fresnel_dielectric, reflect, refract
from raytrace.render.surfaces import (bumped_normal, coincident_dielectric, max3, offset_origin, terminator_point,
                                      triangle_curvature)
from raytrace.render.texture_sampling import TextureTable, sample_footprint, uv_footprint
from raytrace.scene.textures import FILTER_TRILINEAR
from raytrace.scene.model import BAKE_REFLECTED

RAY_PRIMARY = 0
RAY_SHADOW = 1
RAY_REFLECTION = 2
RAY_REFRACTION = 3
RAY_GATHER = 4
RAY_KINDS = ("primary", "shadow", "reflection", "refraction", "gather")

SHADE_FLAT = 0
SHADE_PHONG = 1     # interpolated normals, lit per sample ("smooth")
SHADE_GOURAUD = 2   # lit at the vertices, colours interpolated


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
    exposure_scale: float   # 2^exposure: each sample's display value is clamp(radiance × this, 0, 1)
    gather: int           # final-gather rays per camera sample at a reflected-light bake
    gather_near: float    # gather rays landing nearer than this sample the area lights there
    cone_width: float     # a camera ray's cone: width at the camera (orthographic) and spread angle
    cone_spread: float    # (perspective), a sample's share of a pixel


@wp.struct
class RayStack:
    """Per-thread scratch for pending rays; row = thread within the launch."""
    origin: wp.array2d(dtype=wp.vec3)
    direction: wp.array2d(dtype=wp.vec3)
    weight: wp.array2d(dtype=wp.vec3)
    depth: wp.array2d(dtype=wp.int32)
    kind: wp.array2d(dtype=wp.int32)
    cone: wp.array2d(dtype=wp.vec2)   # (width at the origin, spread angle); written with textures on


@wp.struct
class Surface:
    """A ray's closest hit, ready to shade."""
    p: wp.vec3          # the hit point
    p_light: wp.vec3    # where its shadow rays start (lifted onto the smooth surface, else p)
    ng: wp.vec3         # unit geometric normal, facing the incoming ray
    ns: wp.vec3         # unit shading normal (interpolated, bumped; else ng)
    entering: bool      # the ray meets the face's front (its winding's normal)
    face: wp.vec3i      # the triangle's vertex ids
    m: int              # its material
    bake_mode: int      # Mesh.tri_baked when the bake effect is on, else 0
    kd: wp.vec3         # diffuse, specular and mirror colours, textures applied
    ks: wp.vec3
    kr: wp.vec3
    cone: wp.vec2       # the ray cone at the hit (width, spread angle): what secondary rays start with
    curvature: float    # of the smooth surface along the footprint, convex towards the ray > 0 (flat: 0)


_cache: dict[tuple, SimpleNamespace] = {}


def _stage(f, code: str):
    """``f`` as a Warp function named for its effects variant."""
    return wp.func(f, name=f"{f.__name__}_{code}", module="unique")


def make_stages(effects) -> SimpleNamespace:
    """The stage functions specialised to ``effects`` (cached): ``miss``, ``surface_at``,
    ``emitted``, ``direct``, ``final_gather``, ``push_secondary``."""
    key = astuple(effects)
    if key in _cache:
        return _cache[key]
    code = "".join(str(int(x)) for x in key)
    SHADOWS, REFLECT, REFRACT = effects.shadows, effects.reflection, effects.refraction
    SMOOTH, BAKED, AREA, GOURAUD = effects.smooth, effects.baked, effects.area_lights, effects.gouraud
    ENV, TEX, BUMP, CONTACT = effects.environment, effects.textures, effects.bump, effects.glass_contact
    VCOL, GLASS_SHADOWS = effects.vertex_colors, effects.shadows_through_glass
    CONES = TEX or BUMP   # rays carry their cones for mip-mapped colour, height and normal maps

    def miss(st: RenderSettings, d: wp.vec3) -> wp.vec3:
        """Radiance along a ray that leaves the scene."""
        if wp.static(ENV):
            return environment_lookup(st.environment, d)
        return st.background

    def surface_at(mesh: Mesh, mats: Materials, tex: TextureTable, o: wp.vec3, d: wp.vec3, h: Hit,
                   cone: wp.vec2) -> Surface:
        """The surface at hit h of the ray o + t·d, whose cone (width at o, spread angle) sets
        the footprint of trilinear and anisotropic texture lookups."""
        s = Surface()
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
        curvature = float(0.0)
        if wp.static(SMOOTH):
            if mesh.tri_shading[h.tri] == SHADE_PHONG:
                b0 = 1.0 - h.u - h.v
                nn = b0 * mesh.normals[f[0]] + h.u * mesh.normals[f[1]] + h.v * mesh.normals[f[2]]
                if wp.static(CONES):
                    curvature = triangle_curvature(v0, v1, v2, mesh.normals[f[0]], mesh.normals[f[1]],
                                                   mesh.normals[f[2]])
                if wp.dot(nn, ng) < 0.0:
                    nn = -nn
                    curvature = -curvature
                if wp.length(nn) > 0.0 and wp.dot(nn, d) < 0.0:
                    ns = wp.normalize(nn)
                    p_light = terminator_point(p, v0, v1, v2, mesh.normals[f[0]], mesh.normals[f[1]],
                                               mesh.normals[f[2]], b0, h.u, h.v, ng)
        m = mesh.tri_material[h.tri]
        width = cone[0] + cone[1] * h.t   # the cone's width at the hit
        if wp.static(BUMP):
            if mats.bump_tex[m] >= 0 or mats.normal_tex[m] >= 0:
                ns = bumped_normal(mesh, mats, tex, m, f, h.u, h.v, ns, ng, d, width)
        kd = mats.kd[m]
        ks = mats.ks[m]
        kr = mats.kr[m]
        if wp.static(TEX):
            kd_t = mats.kd_tex[m]
            ks_t = mats.ks_tex[m]
            kr_t = mats.kr_tex[m]
            if kd_t >= 0 or ks_t >= 0 or kr_t >= 0:
                b0 = 1.0 - h.u - h.v
                uv = b0 * mesh.uvs[f[0]] + h.u * mesh.uvs[f[1]] + h.v * mesh.uvs[f[2]]
                axis_a = wp.vec2(0.0)
                axis_b = wp.vec2(0.0)
                mipped = wp.max(wp.max(wp.where(kd_t >= 0, tex.filter[wp.max(kd_t, 0)], 0),
                                       wp.where(ks_t >= 0, tex.filter[wp.max(ks_t, 0)], 0)),
                                wp.where(kr_t >= 0, tex.filter[wp.max(kr_t, 0)], 0))
                if mipped >= wp.static(FILTER_TRILINEAR):
                    axis_a, axis_b = uv_footprint(v0, v1, v2, mesh.uvs[f[0]], mesh.uvs[f[1]], mesh.uvs[f[2]], d, ng,
                                                  width)
                if kd_t >= 0:
                    kd = wp.cw_mul(kd, sample_footprint(tex, kd_t, uv, axis_a, axis_b))
                if ks_t >= 0:
                    ks = wp.cw_mul(ks, sample_footprint(tex, ks_t, uv, axis_a, axis_b))
                if kr_t >= 0:
                    kr = wp.cw_mul(kr, sample_footprint(tex, kr_t, uv, axis_a, axis_b))
        if wp.static(VCOL):
            if mesh.colors.shape[0] == mesh.vertices.shape[0]:   # (forced on in a scene without colours: one row)
                b0 = 1.0 - h.u - h.v
                kd = wp.cw_mul(kd, b0 * mesh.colors[f[0]] + h.u * mesh.colors[f[1]] + h.v * mesh.colors[f[2]])
        s.p = p
        s.p_light = p_light
        s.ng = ng
        s.ns = ns
        s.entering = entering
        s.face = f
        s.m = m
        s.bake_mode = int(0)
        if wp.static(BAKED):
            s.bake_mode = mesh.tri_baked[h.tri]
        s.kd = kd
        s.ks = ks
        s.kr = kr
        s.cone = wp.vec2(width, cone[1])
        s.curvature = curvature
        return s

    def emitted(mesh: Mesh, mats: Materials, st: RenderSettings, s: Surface, h: Hit) -> wp.vec3:
        """What the surface sends back before any light source reaches it: emission + ambient, or
        a radiosity bake's interpolated radiance (which holds both; a bake of reflected light keeps
        the emission, its light is gathered by ``final_gather``)."""
        if wp.static(BAKED):
            if s.bake_mode == BAKE_REFLECTED:
                return mats.emission[s.m]
            if s.bake_mode != 0:
                return baked_radiance(mesh, h.tri, h.u, h.v)
        # k_a defaults to k_d: then it is the k_d at the hit, textured (equal to mats.ka untextured)
        ka = mats.ka[s.m]
        if mats.ka_kd[s.m] != 0:
            ka = s.kd
        return mats.emission[s.m] + wp.cw_mul(ka, st.ambient)

    def direct(bvh: Bvh, mesh: Mesh, mats: Materials, lights: Lights, st: RenderSettings, ps: PixelSample, s: Surface,
               h: Hit, view: wp.vec3, local: wp.vec3):
        """``local`` plus the light sources' Phong light at the surface, lit per sample, or at the
        vertices and interpolated (Gouraud). Returns (RGB, shadow rays cast)."""
        rays = int(0)
        if max3(s.kd) + max3(s.ks) > 0.0:
            gouraud = False
            if wp.static(GOURAUD):
                gouraud = mesh.tri_shading[h.tri] == SHADE_GOURAUD
            if gouraud:
                # Gouraud: light each vertex with its own normal, interpolate the result
                bary = wp.vec3(1.0 - h.u - h.v, h.u, h.v)
                for k in range(3):
                    vk = mesh.vertices[s.face[k]]
                    nk = mesh.normals[s.face[k]]
                    if wp.dot(nk, s.ng) < 0.0:
                        nk = -nk
                    lit, n_rays = direct_light(bvh, mesh, lights, vk, vk, s.ng, nk, view, s.kd, s.ks, mats.shininess[s.m],
                                               s.bake_mode, ps, st.offset_scale, wp.static(SHADOWS), wp.static(AREA),
                                               mats, wp.static(GLASS_SHADOWS))
                    local += bary[k] * lit
                    rays += n_rays
            else:
                lit, n_rays = direct_light(bvh, mesh, lights, s.p, s.p_light, s.ng, s.ns, view, s.kd, s.ks,
                                           mats.shininess[s.m], s.bake_mode, ps, st.offset_scale, wp.static(SHADOWS),
                                           wp.static(AREA), mats, wp.static(GLASS_SHADOWS))
                local += lit
                rays += n_rays
        return local, rays

    def final_gather(bvh: Bvh, mesh: Mesh, mats: Materials, lights: Lights, st: RenderSettings, ps: PixelSample,
                     sample: int, ps_g: PixelSample, gather_step: int, gather_shift: wp.vec2, s: Surface,
                     local: wp.vec3):
        """``local`` plus the light a bake of reflected light gathers at the surface (else
        ``local``): k_d/π ∫ L_r cos dω over cosine-distributed rays = k_d · mean L_r, L_r the light
        reflected where each ray lands (0 off the bake): the bake's indirect light plus the direct
        light, from the bake where the ray lands far away, from one sample of each area light
        where it lands near (there the bake's patch-sized steps would show: corners, contact
        shadows). ``ps_g`` numbers the light samples over all the pixel's gather rays (``sample``:
        the camera sample, unscrambled). Returns
        (RGB, shadow rays cast, gather rays cast)."""
        rays = int(0)
        if s.bake_mode == BAKE_REFLECTED and st.gather > 0 and max3(s.kd) > 0.0:
            g_o = offset_origin(s.p, s.ng, st.offset_scale)
            g_sum = wp.vec3(0.0)
            frame = tangent_frame(s.ng)
            pl = PixelSample()
            pl.key = ps_g.key
            pl.count = ps_g.count
            pl.step = ps_g.step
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
                            i_g = k * st.spp + sample
                            pl.index = scrambled_index(i_g, pl.count)
                            lit_q, rays_q = gathered_light(bvh, mesh, lights, g_o + gh.t * g_d, n_q,
                                                           mats.kd[mesh.tri_material[gh.tri]], pl,
                                                           st.offset_scale, wp.static(SHADOWS), mats)
                            rays += rays_q
                            g_sum += lit_q
            local += wp.cw_mul(s.kd, g_sum / float(st.gather))
            return local, rays, st.gather
        return local, rays, 0

    def push_secondary(bvh: Bvh, mesh: Mesh, mats: Materials, st: RenderSettings, stack: RayStack, tid: int, sp: int,
                       s: Surface, h: Hit, d: wp.vec3, w: wp.vec3, depth: int) -> int:
        """Push the reflected and the refracted ray of the ray d (throughput w) at the surface
        onto the stack, those whose throughput stays above the cut-off; returns the new top."""
        m = s.m
        kr = s.kr
        kt = mats.kt[m]
        fres = float(0.0)
        eta = float(1.0)
        t_dir = wp.vec3(0.0)
        if wp.static(REFRACT):
            if max3(kt) > 0.0:
                # the media on both sides: this object's glass and, where another dielectric's face
                # coincides with this one, that glass (else air)
                n_other = float(1.0)
                if wp.static(CONTACT):
                    other = coincident_dielectric(bvh, mesh, mats, s.p, d, h.tri, st.offset_scale, s.entering)
                    n_other = wp.where(other[1] != 0.0, other[0], 1.0)
                eta = n_other / mats.ior[m]
                if not s.entering:
                    eta = mats.ior[m] / n_other
                fres = fresnel_dielectric(wp.dot(-d, s.ns), eta)
                t_dir = refract(d, s.ns, eta)
                if wp.length(t_dir) == 0.0:
                    fres = 1.0
        w_r = wp.cw_mul(w, kr + fres * kt)
        w_t = wp.cw_mul(w, (1.0 - fres) * kt)
        if wp.static(REFLECT):
            if max3(w_r) > st.cutoff:
                stack.origin[tid, sp] = offset_origin(s.p, s.ng, st.offset_scale)
                stack.direction[tid, sp] = wp.normalize(reflect(d, s.ns))
                stack.weight[tid, sp] = w_r
                stack.depth[tid, sp] = depth + 1
                stack.kind[tid, sp] = RAY_REFLECTION
                if wp.static(CONES):   # a curved mirror turns the footprint's normals by κ·W: the rays by twice that
                    stack.cone[tid, sp] = wp.vec2(s.cone[0], s.cone[1] + 2.0 * s.curvature * s.cone[0])
                sp += 1
        if wp.static(REFRACT):
            if max3(w_t) > st.cutoff and wp.dot(t_dir, s.ng) < 0.0:
                stack.origin[tid, sp] = offset_origin(s.p, -s.ng, st.offset_scale)
                stack.direction[tid, sp] = t_dir
                stack.weight[tid, sp] = w_t
                stack.depth[tid, sp] = depth + 1
                stack.kind[tid, sp] = RAY_REFRACTION
                if wp.static(CONES):   # refracted rays turn by (η − 1) times the normals' turn
                    stack.cone[tid, sp] = wp.vec2(s.cone[0], s.cone[1] + (eta - 1.0) * s.curvature * s.cone[0])
                sp += 1
        return sp

    stages = SimpleNamespace(**{f.__name__: _stage(f, code) for f in (
        miss, surface_at, emitted, direct, final_gather, push_secondary)})
    _cache[key] = stages
    return stages
