"""Direct light at a surface point, as Warp functions: point, spot, directional and area lights
with their shadow rays, and the environment seen by escaping rays."""
import warp as wp

from raytrace import numerics
from raytrace.accel.intersect import Bvh, any_hit, closest_hit
from raytrace.accel.mesh import Mesh
from raytrace.render.sampling import PixelSample, lattice_point, lattice_step, stream_shift
from raytrace.render.shading import LIGHT_AREA, Lights, Materials, fresnel_dielectric, light_sample, phong
from raytrace.render.surfaces import max3, offset_distance, offset_origin

#: the most glass faces one shadow ray passes through; behind more the light counts as blocked
MAX_GLASS_FACES = 16


@wp.func
def glass_transmittance(bvh: Bvh, mesh: Mesh, mats: Materials, o: wp.vec3, l: wp.vec3, dist: float,
                        scale: float) -> wp.vec3:
    """What of a light's light reaches o along the shadow ray o + t·l, t < dist, through
    transparent (k_t > 0) faces: at each, k_t·(1 − F), F the Fresnel reflectance at the ray's
    angle to the face (air to glass of the face's ``ior``; the ray is not bent, so there are no
    caustics and no total internal reflection). 0 behind an opaque face."""
    trans = wp.vec3(1.0)
    q = o
    left = dist
    done = int(0)
    for k in range(MAX_GLASS_FACES + 1):
        if done == 0:
            h = closest_hit(bvh, q, l, left)
            if h.tri < 0:
                done = 1
            else:
                m = mesh.tri_material[h.tri]
                kt = mats.kt[m]
                if max3(kt) <= 0.0 or k == MAX_GLASS_FACES:
                    trans = wp.vec3(0.0)
                    done = 1
                else:
                    f = mesh.faces[h.tri]
                    v0 = mesh.vertices[f[0]]
                    n = wp.normalize(wp.cross(mesh.vertices[f[1]] - v0, mesh.vertices[f[2]] - v0))
                    fres = fresnel_dielectric(wp.abs(wp.dot(l, n)), 1.0 / mats.ior[m])
                    trans = wp.cw_mul(trans, kt * (1.0 - fres))
                    p = q + h.t * l
                    step = offset_distance(p, scale)
                    q = p + step * l
                    left = left - h.t - step
                    if left <= 0.0 or max3(trans) <= 0.0:
                        done = 1
    return trans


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
def area_light(bvh: Bvh, mesh: Mesh, lights: Lights, li: int, n_s: int, p: wp.vec3, p_out: wp.vec3, ng: wp.vec3, ns: wp.vec3,
               view: wp.vec3, kd: wp.vec3, ks: wp.vec3, shininess: float, ps: PixelSample, shadows: bool,
               scale: float, mats: Materials, glass: bool):
    """Phong light from an area light: N = ``n_s`` samples by area over its triangles.

    Each sample q on the emitter (radiance L_e, area A) acts as a point light of intensity
    L_e·A·cos θ_q / N, so the sum estimates ∫ L_e·cos θ_q/d² (k_d (n·l) + k_s (r·v)^n)/π dA: a
    Lambertian surface sends k_d/π × the panel's irradiance, as in the radiosity solve.
    The samples are points of the pixel's lattice (:mod:`raytrace.render.sampling`): x picks the triangle
    in the cumulative-area table and, rescaled within its share, the first coordinate on it; y the
    second. Returns (RGB contribution, shadow rays cast). With ``glass`` the shadow rays pass
    through transparent faces (:func:`glass_transmittance`).
    """
    start = lights.area_start[li]
    count = lights.area_count[li]
    step = ps.step
    if step == 0 or n_s != 1:
        step = lattice_step(n_s * ps.count)
    shift = stream_shift(ps, li)
    acc = wp.vec3(0.0)
    rays = int(0)
    for s in range(n_s):
        uv = lattice_point(s, n_s, ps, step, shift)
        u = uv[0]
        lo = int(0)
        hi = count - 1
        while lo < hi:
            mid = (lo + hi) / 2
            if lights.area_cdf[start + mid] < u:
                lo = mid + 1
            else:
                hi = mid
        c0 = float(0.0)
        if lo > 0:
            c0 = lights.area_cdf[start + lo - 1]
        share = lights.area_cdf[start + lo] - c0
        a_t = wp.clamp((u - c0) / wp.max(share, 1.0e-30), 0.0, 1.0)
        tri = lights.area_tris[start + lo]
        f = mesh.faces[tri]
        a = mesh.vertices[f[0]]
        b = mesh.vertices[f[1]]
        c = mesh.vertices[f[2]]
        r1 = wp.sqrt(a_t)
        r2 = uv[1]
        q = (1.0 - r1) * a + r1 * (1.0 - r2) * b + r1 * r2 * c
        to = q - p
        dist = wp.length(to)
        if dist <= 0.0:
            continue
        l = to / dist
        nq = wp.normalize(wp.cross(b - a, c - a))
        cos_q = -wp.dot(l, nq)
        if cos_q <= 0.0:
            continue  # an area light emits from its front face only (its winding's normal)
        if wp.dot(ng, l) <= 0.0:
            continue
        contrib = phong(kd, ks, shininess, ns, l, view)
        if max3(contrib) <= 0.0:
            continue
        vis = wp.vec3(1.0)
        if shadows:
            rays += 1
            # the shadow ray runs between the two offset surface points (the lamp is geometry too)
            q_off = offset_origin(q, wp.where(wp.dot(nq, l) > 0.0, -nq, nq), scale)
            seg = q_off - p_out
            seg_len = wp.length(seg)
            if seg_len > 0.0:
                if any_hit(bvh, p_out, seg / seg_len, seg_len):
                    if not glass:
                        continue
                    vis = glass_transmittance(bvh, mesh, mats, p_out, seg / seg_len, seg_len, scale)
                    if max3(vis) <= 0.0:
                        continue
        acc += wp.cw_mul(vis, contrib) * (cos_q / (dist * dist))
    return wp.cw_mul(lights.intensity[li], acc) * (lights.area_total[li] / float(n_s)), rays


@wp.func
def direct_light(bvh: Bvh, mesh: Mesh, lights: Lights, p: wp.vec3, p_shadow: wp.vec3, ng: wp.vec3, ns: wp.vec3,
                 view: wp.vec3, kd: wp.vec3, ks: wp.vec3, shininess: float, bake_mode: int, ps: PixelSample,
                 scale: float, shadows: bool, area: bool, mats: Materials, glass: bool):
    """Σ over lights of unshadowed Phong (:func:`raytrace.render.shading.phong`: k_d/π per unit
    irradiance) at surface point p (geometric normal ng facing the viewer, shading normal ns),
    shadow rays leaving from p_shadow. Returns (RGB, shadow rays cast).

    ``bake_mode`` (``Mesh.tri_baked``): 0 plain surface; 1 a radiosity bake that already holds
    the diffuse light of emitters (area lights add their highlight only); 2 a bake of emission +
    indirect light only, or 3 one of reflected light gathered per pixel: area lights add their
    Phong light, whose diffuse part k_d/π · ∫ L cos cos / d² dA is the light the radiosity solve's
    first bounce carried. Point, spot and directional lights add their Phong light in every mode
    (the bakes leave out their first bounce ρ·H, ``radiosity.two_pass.baked_scene``). So a bake
    never takes direct light away: the highlight stays in every mode. With ``glass`` (the
    ``shadows_through_glass`` effect) shadow rays pass through transparent faces, attenuated by
    :func:`glass_transmittance`; without it every face is opaque to them."""
    out = wp.vec3(0.0)
    rays = int(0)
    p_out = offset_origin(p_shadow, ng, scale)
    for li in range(lights.count):
        if lights.kind[li] == LIGHT_AREA:
            # a bake of all light holds the area light's diffuse light: only its highlight adds
            kd_a = wp.where(bake_mode == 1, wp.vec3(0.0), kd)
            if area and max3(kd_a) + max3(ks) > 0.0:
                acc, n_rays = area_light(bvh, mesh, lights, li, lights.samples[li], p, p_out, ng, ns, view, kd_a,
                                         ks, shininess, ps, shadows, scale, mats, glass)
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
                reach = dist * (1.0 - wp.static(numerics.SHADOW_END_REL))
                if any_hit(bvh, p_out, l, reach):
                    if not glass:
                        continue
                    # blocked: by glass only? (the any-hit query first keeps clear rays as cheap as before)
                    lscale = wp.cw_mul(lscale, glass_transmittance(bvh, mesh, mats, p_out, l, reach, scale))
                    if max3(lscale) <= 0.0:
                        continue
        out += wp.cw_mul(lscale, contrib)
    return out, rays


@wp.func
def gathered_light(bvh: Bvh, mesh: Mesh, lights: Lights, p: wp.vec3, ng: wp.vec3, kd: wp.vec3, ps: PixelSample, scale: float,
                   shadows: bool, mats: Materials):
    """Direct light a final-gather ray finds reflected where it lands (p, geometric normal ng
    facing the ray), Lambertian, k_d/π × the irradiance there: one sample of each area light,
    k_d/π · ∫ L cos cos / d² dA, and each point, spot and directional light, k_d/π · H (the light
    of the solve's first bounce). Returns (RGB, shadow rays cast)."""
    out = wp.vec3(0.0)
    rays = int(0)
    p_out = offset_origin(p, ng, scale)
    for li in range(lights.count):
        if lights.kind[li] == LIGHT_AREA:
            acc, n_rays = area_light(bvh, mesh, lights, li, 1, p, p_out, ng, ng, ng, kd, wp.vec3(0.0), 1.0, ps, shadows, scale,
                                     mats, False)
            out += acc
            rays += n_rays
            continue
        l, dist, lscale = light_sample(lights, li, p)
        cos_l = wp.dot(ng, l)
        if max3(lscale) <= 0.0 or cos_l <= 0.0:
            continue
        if shadows:
            if lights.occludable[li] != 0:
                rays += 1
                if any_hit(bvh, p_out, l, dist * (1.0 - wp.static(numerics.SHADOW_END_REL))):
                    continue
        out += wp.cw_mul(lscale, kd) * (cos_l * wp.static(numerics.INV_PI))
    return out, rays
