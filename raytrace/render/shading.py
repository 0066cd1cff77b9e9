"""Local illumination and the optics of mirrors and glass, as Warp functions.

Phong, per RGB channel, in radiometric units (docs/scene-format.md "Units of light")::

    L = I_a·k_a + Σ_lights H_i·(k_d·(n·l) + k_s·(r·v)^n) / π

``H_i = I_i·att_i·spot_i`` is the light's irradiance on a surface facing it: ``att_i`` is the
distance falloff, ``1/d²`` for lights with ``falloff = "inverse_square"`` (the default: a point
source of radiant intensity I_i in W/sr), ``1`` for ``falloff = "none"`` and for directional lights
(whose I_i is an irradiance). ``spot_i`` is 1 inside a spot's inner cone, 0 outside its outer cone
and a smoothstep in between. Lights behind the surface (n·l ≤ 0) contribute nothing. So ``k_d`` is
a reflectance: a Lambertian surface sends k_d/π × its irradiance, for every light (area lights
too: :func:`raytrace.render.lighting.area_light`) and in every pass (radiosity's B = ρ·H + …,
radiance B/π). The highlight keeps its shape and its ratio to the diffuse term: ``k_s`` is the
lobe's peak relative to a white Lambertian surface facing the light (not energy-normalised). The
ambient term ``I_a·k_a`` is a radiance as it stands.

Mirrors and glass: a ray leaves a hit with reflection weight ``k_r + k_t·F`` and refraction
weight ``k_t·(1 − F)``, where F is the exact unpolarised Fresnel reflectance of a dielectric of
index ``ior`` in air (F = 1 under total internal reflection).
"""
import warp as wp

from raytrace import numerics


@wp.struct
class Materials:
    ka: wp.array(dtype=wp.vec3)
    kd: wp.array(dtype=wp.vec3)
    ks: wp.array(dtype=wp.vec3)
    kr: wp.array(dtype=wp.vec3)
    kt: wp.array(dtype=wp.vec3)
    emission: wp.array(dtype=wp.vec3)
    shininess: wp.array(dtype=float)
    ior: wp.array(dtype=float)
    kd_tex: wp.array(dtype=wp.int32)   # texture index or -1
    ks_tex: wp.array(dtype=wp.int32)
    kr_tex: wp.array(dtype=wp.int32)
    bump_tex: wp.array(dtype=wp.int32)
    normal_tex: wp.array(dtype=wp.int32)
    bump_scale: wp.array(dtype=float)
    ka_kd: wp.array(dtype=wp.int32)     # 1: the ambient term takes the hit's k_d (ka not given)


LIGHT_POINT = 0
LIGHT_SPOT = 1
LIGHT_DIRECTIONAL = 2
LIGHT_AREA = 3


@wp.struct
class Lights:
    count: int
    kind: wp.array(dtype=wp.int32)          # LIGHT_POINT | LIGHT_SPOT | LIGHT_DIRECTIONAL
    position: wp.array(dtype=wp.vec3)       # re-centred world space
    direction: wp.array(dtype=wp.vec3)      # unit; the way the light travels
    intensity: wp.array(dtype=wp.vec3)
    inverse_square: wp.array(dtype=wp.int32)
    cos_inner: wp.array(dtype=float)
    cos_outer: wp.array(dtype=float)
    occludable: wp.array(dtype=wp.int32)    # 0 when nothing in the scene can block this light
    # area lights: triangles [area_start, area_start + area_count) of area_tris / area_cdf
    area_start: wp.array(dtype=wp.int32)
    area_count: wp.array(dtype=wp.int32)
    area_total: wp.array(dtype=float)       # emitter area
    samples: wp.array(dtype=wp.int32)
    area_tris: wp.array(dtype=wp.int32)     # scene triangle ids
    area_cdf: wp.array(dtype=float)         # cumulative area fraction within each light, ends at 1


@wp.func
def reflect(d: wp.vec3, n: wp.vec3) -> wp.vec3:
    """Mirror direction of d about the unit normal n."""
    return d - 2.0 * wp.dot(d, n) * n


@wp.func
def fresnel_dielectric(cos_i: float, eta: float) -> float:
    """Unpolarised Fresnel reflectance; cos_i > 0 is on the incident side, eta = n_i / n_t."""
    sin2_t = eta * eta * (1.0 - cos_i * cos_i)
    if sin2_t >= 1.0:
        return 1.0
    cos_t = wp.sqrt(1.0 - sin2_t)
    rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return 0.5 * (rs * rs + rp * rp)


@wp.func
def refract(d: wp.vec3, n: wp.vec3, eta: float) -> wp.vec3:
    """Refracted direction of unit d through unit n (facing against d), eta = n_i / n_t.

    Returns the zero vector under total internal reflection.
    """
    cos_i = -wp.dot(d, n)
    sin2_t = eta * eta * (1.0 - cos_i * cos_i)
    if sin2_t >= 1.0:
        return wp.vec3(0.0)
    return wp.normalize(eta * d + (eta * cos_i - wp.sqrt(1.0 - sin2_t)) * n)


@wp.func
def light_sample(lights: Lights, i: int, p: wp.vec3):
    """(unit direction to the light, distance to it (``numerics.INF_DISTANCE`` for directional), radiance scale RGB)."""
    kind = lights.kind[i]
    if kind == LIGHT_DIRECTIONAL:
        return -lights.direction[i], float(wp.static(numerics.INF_DISTANCE)), lights.intensity[i]
    to = lights.position[i] - p
    dist = wp.length(to)
    l = to / wp.max(dist, 1.0e-30)
    scale = lights.intensity[i]
    if lights.inverse_square[i] != 0:
        scale = scale / wp.max(dist * dist, 1.0e-30)
    if kind == LIGHT_SPOT:
        c = wp.dot(-l, lights.direction[i])
        lo = lights.cos_outer[i]
        hi = lights.cos_inner[i]
        if hi - lo > 1.0e-6:
            scale = scale * wp.smoothstep(lo, hi, c)
        elif c < lo:
            scale = wp.vec3(0.0)
    return l, dist, scale


@wp.func
def phong(kd: wp.vec3, ks: wp.vec3, shininess: float, n: wp.vec3, l: wp.vec3, v: wp.vec3) -> wp.vec3:
    """(k_d·(n·l) + k_s·(r·v)^shininess)/π for unit n, l (toward the light) and v (toward the eye):
    the radiance reflected per unit irradiance of a light facing the surface (BRDF × cos)."""
    ndotl = wp.dot(n, l)
    if ndotl <= 0.0:
        return wp.vec3(0.0)
    r = 2.0 * ndotl * n - l
    rv = wp.max(wp.dot(r, v), 0.0)
    spec = float(0.0)
    if rv > 0.0:
        spec = wp.pow(rv, shininess)
    return (kd * ndotl + ks * spec) * wp.static(numerics.INV_PI)
