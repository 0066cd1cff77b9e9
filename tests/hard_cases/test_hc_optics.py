"""Hard case 4, glass and mirrors: total internal reflection, glass touching glass, the depth
limit and the cut-off (two facing mirrors must terminate and sum the right geometric series).

Whitted model (docs/architecture.md, Conventions): at a hit the reflected ray carries
k_r + k_t·F and the refracted one k_t·(1 − F), F the exact Fresnel reflectance (1 under total
internal reflection); a ray is traced while its depth ≤ max_depth and its throughput > cutoff.
There is no medium stack: every transparent surface is an interface between its material and air
(entering when the ray meets its front, leaving — index ratio ior — when it meets its back).
"""
import math

import numpy as np
import pytest

import raytrace
from conftest import pixel_camera

N_GLASS = 1.5
F0 = ((N_GLASS - 1) / (N_GLASS + 1)) ** 2     # normal-incidence Fresnel reflectance, 0.04


def one_pixel(scene, **kw):
    r = raytrace.render(scene, width=1, height=1, spp=1, device="cpu", **kw)
    return r.image[0, 0], r.stats["rays"]


def fresnel(cos_i, eta):
    """Unpolarised Fresnel reflectance, eta = n_i / n_t (numpy twin of shading.fresnel_dielectric)."""
    s2 = eta * eta * (1 - cos_i * cos_i)
    if s2 >= 1:
        return 1.0
    ct = math.sqrt(1 - s2)
    rs = (eta * cos_i - ct) / (eta * cos_i + ct)
    rp = (cos_i - eta * ct) / (cos_i + eta * ct)
    return 0.5 * (rs * rs + rp * rp)


# -- total internal reflection ---------------------------------------------------------------------

KA, IA, LAMP = 0.5, 0.1, 3.0


def slab_from_inside(angle_deg):
    """A pixel camera inside a long glass slab (z ∈ [−0.5, 0.5]) looking at `angle_deg` from the
    faces' normal; emissive panels above and below the slab show any light that gets out. The glass
    has an ambient term only (k_a·I_a = 0.05), so each hit of the ray adds 0.05 × its weight."""
    a = math.radians(angle_deg)
    pos = np.array([-15.0, 0.0, 0.0])
    d = np.array([math.sin(a), 0.0, -math.cos(a)])
    return {"camera": {"type": "orthographic", "position": pos.tolist(), "look_at": (pos + d).tolist(),
                       "up": [0, 1, 0], "view_height": 1e-4},
            "ambient": IA,
            "materials": {"glass": {"kt": 1.0, "ior": N_GLASS, "ka": KA}, "lamp": {"emission": LAMP}},
            "objects": [{"name": "slab", "type": "box", "size": [40, 4, 1], "material": "glass"},
                        {"name": "top", "type": "quad", "size": [60, 20], "material": "lamp",
                         "transforms": [{"translate": [0, 0, 3]}]},
                        {"name": "bottom", "type": "quad", "size": [60, 20], "material": "lamp",
                         "transforms": [{"translate": [0, 0, -3]}]}]}


@pytest.mark.parametrize("angle", [45.0, 60.0])        # critical angle asin(1/1.5) = 41.81°
@pytest.mark.parametrize("depth", [0, 1, 3, 6])
def test_total_internal_reflection_stays_inside(angle, depth):
    """Beyond the critical angle F = 1: the ray bounces between the faces with weight 1 until the
    depth limit, never refracts out. Hand value: (max_depth + 1) hits × k_a·I_a, no lamp light."""
    value, rays = one_pixel(slab_from_inside(angle), max_depth=depth, cutoff=0.0)
    np.testing.assert_allclose(value, (depth + 1) * KA * IA, rtol=1e-6)
    assert rays == {"primary": 1, "shadow": 0, "reflection": depth, "refraction": 0, "gather": 0}


def test_below_the_critical_angle_light_gets_out():
    """The contrast: at 30° the first hit splits by Fresnel (glass → air, eta = 1.5). With
    max_depth 1: 0.05 (first hit) + (1 − F)·3 (the lamp, seen refracted) + F·0.05 (the reflected
    ray's hit on the other face)."""
    F = fresnel(math.cos(math.radians(30)), N_GLASS)
    value, rays = one_pixel(slab_from_inside(30.0), max_depth=1, cutoff=0.0)
    np.testing.assert_allclose(value, KA * IA + (1 - F) * LAMP + F * KA * IA, rtol=1e-5)
    assert rays["reflection"] == 1 and rays["refraction"] == 1


# -- glass touching glass --------------------------------------------------------------------------

E_LAMP = 0.8


def glass_stack(boxes):
    """Glass boxes (z ranges) in front of a lamp, seen at normal incidence by a pixel camera."""
    objs = [{"name": f"g{i}", "type": "box", "size": [4, 4, hi - lo], "material": "glass",
             "transforms": [{"translate": [0, 0, (hi + lo) / 2]}]} for i, (lo, hi) in enumerate(boxes)]
    return {"camera": pixel_camera(z=5.0),
            "materials": {"glass": {"kt": 1.0, "ior": N_GLASS}, "lamp": {"emission": E_LAMP}},
            "objects": objs + [{"name": "lamp", "type": "quad", "size": [8, 8], "material": "lamp",
                                "transforms": [{"translate": [0, 0, -5]}]}]}


# incoherent transmission of one slab (two interfaces, all inter-reflections), and of two slabs
T_SLAB = (1 - F0) / (1 + F0)
R_SLAB = 2 * F0 / (1 + F0)
T_TWO_SLABS = T_SLAB ** 2 / (1 - R_SLAB ** 2)
DEEP = 16   # deep enough that the truncated series is exact to < 1e-9


def test_one_slab_and_two_separate_slabs():
    """The per-interface model on its home ground: one slab of thickness 2, and two slabs with an
    air gap (four air↔glass interfaces), against the incoherent closed forms."""
    one, _ = one_pixel(glass_stack([(-1.0, 1.0)]), max_depth=DEEP, cutoff=0.0)
    np.testing.assert_allclose(one, E_LAMP * T_SLAB, rtol=1e-5)
    gap, _ = one_pixel(glass_stack([(0.01, 1.0), (-1.0, 0.0)]), max_depth=DEEP, cutoff=0.0)
    np.testing.assert_allclose(gap, E_LAMP * T_TWO_SLABS, rtol=1e-5)


@pytest.mark.parametrize("order", ["upper_first", "lower_first"])
def test_glass_touching_glass_is_one_medium(order):
    boxes = [(0.0, 1.0), (-1.0, 0.0)]
    if order == "lower_first":
        boxes = boxes[::-1]
    value, _ = one_pixel(glass_stack(boxes), max_depth=DEEP, cutoff=0.0)
    np.testing.assert_allclose(value, E_LAMP * T_SLAB, rtol=1e-5)


# -- the depth limit: ray counts by kind -----------------------------------------------------------

def slab_tree(max_depth, cutoff=0.0):
    """Whitted's tree for the normal-incidence slab of glass_stack([(-1, 1)]) by hand: (pixel value,
    rays by kind). States: 'down_above' (the primary), 'up_above' (leaves), 'down_in', 'up_in',
    'down_below' (reaches the lamp). A glass hit at depth < max_depth spawns a reflected ray (F)
    and a refracted one (1 − F) at depth + 1, each only if its weight exceeds the cut-off."""
    counts = {"primary": 0, "shadow": 0, "reflection": 0, "refraction": 0, "gather": 0}
    nxt = {"down_above": ("up_above", "down_in"), "down_in": ("up_in", "down_below"),
           "up_in": ("down_in", "up_above")}
    value = 0.0
    stack = [("down_above", 0, "primary", 1.0)]
    while stack:
        state, depth, kind, w = stack.pop()
        counts[kind] += 1
        if state == "down_below":
            value += w * E_LAMP
            continue
        if state == "up_above" or depth >= max_depth:
            continue
        refl, refr = nxt[state]
        if w * F0 > cutoff:
            stack.append((refl, depth + 1, "reflection", w * F0))
        if w * (1 - F0) > cutoff:
            stack.append((refr, depth + 1, "refraction", w * (1 - F0)))
    return value, counts


@pytest.mark.parametrize("max_depth", [0, 1, 2, 3, 5, 8])
@pytest.mark.parametrize("cutoff", [0.0, 1e-3])
def test_depth_limit_and_cutoff_ray_counts(max_depth, cutoff):
    value, rays = one_pixel(glass_stack([(-1.0, 1.0)]), max_depth=max_depth, cutoff=cutoff)
    expect_value, expect_rays = slab_tree(max_depth, cutoff)
    assert rays == expect_rays
    np.testing.assert_allclose(value, expect_value, rtol=1e-5, atol=1e-9)


# -- two facing mirrors ----------------------------------------------------------------------------

KR, E_MIRROR = 0.5, 1.0


def facing_mirrors():
    """Two parallel 50 % mirrors facing each other (z = −1 and z = +1) with an emissive coating
    (each hit adds E × the ray's weight), a pixel camera between them looking along −z: the ray
    bounces back and forth on one line forever unless max_depth or the cut-off stops it."""
    mirror = {"kr": KR, "emission": E_MIRROR}
    return {"camera": pixel_camera(z=0.5),
            "materials": {"mirror": mirror},
            "objects": [{"name": "a", "type": "quad", "size": [4, 4], "material": "mirror",
                         "transforms": [{"translate": [0, 0, -1]}]},
                        {"name": "b", "type": "quad", "size": [4, 4], "material": "mirror",
                         "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]}]}


def bounces(max_depth, cutoff):
    """Reflections traced: the depth limit, or the last k whose float32 weight kr^k exceeds the
    cut-off, whichever is less (with cutoff 0 the weight underflows to 0 after 0.5^149)."""
    k, w = 0, np.float32(1.0)
    while k < max_depth and np.float32(w * np.float32(KR)) > cutoff:
        k, w = k + 1, np.float32(w * np.float32(KR))
    return k


@pytest.mark.parametrize("max_depth,cutoff", [(3, 1e-3), (50, 1e-3), (50, 2.0 ** -10), (50, 0.0), (400, 0.0)])
def test_facing_mirrors_terminate_and_sum_the_series(max_depth, cutoff):
    k = bounces(max_depth, cutoff)
    value, rays = one_pixel(facing_mirrors(), max_depth=max_depth, cutoff=cutoff)
    assert rays == {"primary": 1, "shadow": 0, "reflection": k, "refraction": 0, "gather": 0}
    series = E_MIRROR * sum(KR ** j for j in range(k + 1))
    np.testing.assert_allclose(value, series, rtol=1e-6)
    if max_depth == 400:
        assert k == 149   # terminated by the float32 weight reaching 0, not by max_depth
    if k >= 50:   # converged to the infinite series E / (1 − kr)
        np.testing.assert_allclose(value, E_MIRROR / (1 - KR), rtol=1e-6)
