"""The Whitted integrator: one Warp kernel per combination of effects, one thread per pixel.

For every sample of its pixel a thread runs Whitted's recursion as a bounded loop over an explicit
stack of pending rays (origin, direction, RGB throughput, depth, kind): pop a ray, find its closest
hit, add throughput × (emission + ambient + Σ unshadowed Phong), then push the reflected and the
refracted ray when the depth allows and their throughput stays above the cut-off. The pixel gets
the samples' mean radiance and, for display, the mean of each sample's radiance × exposure clamped
to [0, 1] (clamped before the average, so a lamp's edge is as smooth as any other). With depth D at
most D + 2 rays are ever pending, so the stack never overflows.

The kernel is that loop only; each step of it is a stage of :mod:`raytrace.render.stages`
(the surface at the hit, its emitted and direct light, the final gather, the secondary rays).
:func:`make_render_kernel` specialises kernel and stages with ``wp.static`` flags: an effect that
is off (shadow rays, reflection, refraction, smooth normals, jittered supersampling, …) is absent
from the compiled code. Each variant is built once and cached (in memory here, on disk by Warp).
"""
from __future__ import annotations

from dataclasses import astuple, dataclass

import warp as wp

from raytrace import numerics
from raytrace.accel.intersect import Bvh, closest_hit
from raytrace.accel.mesh import Mesh
from raytrace.render.camera import CameraParams, camera_clip, camera_ray
from raytrace.render.sampling import STREAM_GATHER, PixelSample, lattice_step, stream_shift
from raytrace.render.shading import Lights, Materials
from raytrace.render.stages import (RAY_GATHER, RAY_KINDS, RAY_PRIMARY, RAY_REFLECTION, RAY_REFRACTION, RAY_SHADOW,
                                    RayStack, RenderSettings, make_stages)
from raytrace.render.surfaces import unculled_hit
from raytrace.render.texture_sampling import TextureTable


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
    backface_culling: bool = False
    vertex_colors: bool = False
    shadows_through_glass: bool = False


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
    stage = make_stages(effects)
    miss, surface_at, emitted, direct = stage.miss, stage.surface_at, stage.emitted, stage.direct
    final_gather, push_secondary = stage.final_gather, stage.push_secondary
    REFLECT, REFRACT, JITTER = effects.reflection, effects.refraction, effects.supersampling
    BAKED, GATHER, CULL = effects.baked, effects.final_gather, effects.backface_culling
    CONES = effects.textures or effects.bump   # rays carry their cones (mip-mapped lookups)

    def render_kernel(bvh: Bvh, mesh: Mesh, mats: Materials, tex: TextureTable, lights: Lights, cam: CameraParams,
                      st: RenderSettings, offset: int, stack: RayStack, image: wp.array(dtype=wp.vec3),
                      display: wp.array(dtype=wp.vec3), counts: wp.array2d(dtype=wp.int32)):
        tid = wp.tid()
        i = offset + tid   # the pixel's index in the crop (the whole image without one)
        if i >= cam.crop_width * cam.crop_height:
            return
        px = cam.crop_x0 + i % cam.crop_width
        py = cam.crop_y0 + i / cam.crop_width
        pix = py * cam.width + px   # its index in the whole image: its samples' seed
        state = wp.rand_init(st.seed, pix)
        total = wp.vec3(0.0)
        total_display = wp.vec3(0.0)   # each sample's radiance × exposure, clamped to [0, 1]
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
            o, primary_max = camera_clip(cam, o, d)
            stack.origin[tid, 0] = o
            stack.direction[tid, 0] = d
            stack.weight[tid, 0] = wp.vec3(1.0)
            stack.depth[tid, 0] = 0
            stack.kind[tid, 0] = RAY_PRIMARY
            if wp.static(CONES):
                stack.cone[tid, 0] = wp.vec2(st.cone_width, st.cone_spread)
            sp = int(1)
            radiance = wp.vec3(0.0)
            while sp > 0:
                sp -= 1
                o = stack.origin[tid, sp]
                d = stack.direction[tid, sp]
                w = stack.weight[tid, sp]
                depth = stack.depth[tid, sp]
                kind = stack.kind[tid, sp]
                cone = wp.vec2(0.0)
                if wp.static(CONES):
                    cone = stack.cone[tid, sp]
                t_max = float(wp.static(numerics.INF_DISTANCE))
                if kind == RAY_PRIMARY:
                    n_primary += 1
                    t_max = primary_max
                elif kind == RAY_REFLECTION:
                    n_reflect += 1
                else:
                    n_refract += 1
                h = closest_hit(bvh, o, d, t_max)
                if wp.static(CULL):
                    h = unculled_hit(bvh, mesh, o, d, t_max, h, st.offset_scale)
                if h.tri < 0:
                    radiance += wp.cw_mul(w, miss(st, d))
                    continue
                surf = surface_at(mesh, mats, tex, o, d, h, cone)
                local = emitted(mesh, mats, st, surf, h)
                local, rays = direct(bvh, mesh, mats, lights, st, ps, surf, h, -d, local)
                n_shadow += rays
                if wp.static(GATHER):
                    local, rays, n_g = final_gather(bvh, mesh, mats, lights, st, ps, s, ps_g, gather_step, gather_shift,
                                                    surf, local)
                    n_shadow += rays
                    n_gather += n_g
                radiance += wp.cw_mul(w, local)
                if wp.static(BAKED):
                    if surf.bake_mode != 0:
                        continue  # a bake holds the light its surface reflects
                if wp.static(REFLECT or REFRACT):
                    if depth < st.max_depth:
                        sp = push_secondary(bvh, mesh, mats, st, stack, tid, sp, surf, h, d, w, depth)
            total += radiance
            shown = radiance * st.exposure_scale
            total_display += wp.vec3(wp.clamp(shown[0], 0.0, 1.0), wp.clamp(shown[1], 0.0, 1.0),
                                     wp.clamp(shown[2], 0.0, 1.0))
        c = total / float(st.spp)
        shown_mean = total_display / float(st.spp)
        if not (wp.isfinite(c[0]) and wp.isfinite(c[1]) and wp.isfinite(c[2])):
            c = wp.vec3(0.0)  # NaN/Inf guard before the film
            shown_mean = wp.vec3(0.0)
        image[i] = c
        display[i] = shown_mean
        counts[i, RAY_PRIMARY] = n_primary
        counts[i, RAY_SHADOW] = n_shadow
        counts[i, RAY_REFLECTION] = n_reflect
        counts[i, RAY_REFRACTION] = n_refract
        counts[i, RAY_GATHER] = n_gather

    name = "render_" + "".join(str(int(x)) for x in key)
    kernel = wp.kernel(render_kernel, name=name, enable_backward=False, module="unique")
    _cache[key] = kernel
    return kernel
