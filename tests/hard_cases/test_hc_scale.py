"""Hard case 2, self-intersection and scale.

The same scene at scale 1e-4, 1 and 1e4, and translated 1e5 away from the origin, must render the
same image. Every length is scaled (vertices through a ``scale`` transform, the camera, the light)
and the point light's intensity by s², so the inverse-square falloff I/d² gives the same radiance.

What goes wrong in naive code: a fixed ray-offset epsilon is far too large at 1e-4 (shadow and
reflection rays start beyond thin features: light leaks, missing contact shadows) and far too small
at 1e4 or far from the origin (the offset drops below the rounding error of the hit point: shadow
acne, black speckles); float32 coordinates near 1e5 keep only ~0.008 units of resolution.
warplight re-centres the scene in float64 before casting to float32 and sizes every offset relative
to max(|p|, scene extent) (``raytrace/numerics.py``).
"""
import numpy as np
import pytest

import raytrace

SIZE = 48
MAX_DEPTH = 4


def scaled_scene(s=1.0, shift=0.0):
    """A diffuse sphere on a floor, a mirror, a glass sphere and a point light, scaled by s then
    moved by (shift, shift, shift)."""
    world = lambda p: (np.asarray(p, float) * s + shift).tolist()  # noqa: E731
    placed = lambda steps: [*steps, {"scale": s}, {"translate": [shift] * 3}]  # noqa: E731
    return {
        "camera": {"position": world([0, 2.0, 6.0]), "look_at": world([0, 0.6, 0]), "fov": 45},
        "ambient": 0.05,
        "materials": {"floor": {"kd": [0.6, 0.6, 0.5], "ks": 0.1},
                      "clay": {"kd": [0.7, 0.3, 0.2], "ks": 0.4, "shininess": 20},
                      "mirror": {"kd": 0.05, "kr": 0.85},
                      "glass": {"kt": 0.9, "ior": 1.5, "ks": 0.2, "shininess": 64}},
        "lights": [{"type": "point", "position": world([2.0, 5.0, 3.0]), "intensity": 60.0 * s * s}],
        "objects": [
            {"name": "floor", "type": "quad", "size": [8, 8], "material": "floor",
             "transforms": placed([{"rotate": [1, 0, 0], "degrees": -90}])},
            {"name": "ball", "type": "icosphere", "subdivisions": 3, "radius": 0.6, "material": "clay",
             "transforms": placed([{"translate": [-1.2, 0.6, 0]}])},
            {"name": "glass", "type": "icosphere", "subdivisions": 3, "radius": 0.5, "material": "glass",
             "transforms": placed([{"translate": [0.9, 0.5, 0.8]}])},
            {"name": "mirror", "type": "quad", "size": [3, 2], "material": "mirror",
             "transforms": placed([{"rotate": [0, 1, 0], "degrees": 20}, {"translate": [0.3, 1.0, -1.5]}])},
        ]}


@pytest.fixture(scope="module")
def unit_render():
    return raytrace.render(scaled_scene(), width=SIZE, height=SIZE, spp=1, max_depth=MAX_DEPTH, device="cpu")


# Tolerance: mean |difference| < 1e-3 (0.2 % of the image's mean radiance, ~0.47) and fewer than
# 0.5 % of the pixels (11 of 2304) differing by more than 0.05 in some channel. Rescaling rounds
# every vertex differently in float32, so a pixel-centre ray that passes within an ulp of a
# silhouette or shadow edge may land on the other side: a few such pixels are expected, a
# systematic offset problem (acne, leaks) changes hundreds. Measured: mean ≤ 1e-7, no pixel > 0.05.
MEAN_TOL = 1e-3
PIXEL_TOL, PIXEL_SHARE = 0.05, 0.005


@pytest.mark.parametrize("s,shift", [(1e-4, 0.0), (1e4, 0.0), (1.0, 1e5), (1e-4, 1e5), (1e4, 1e5)],
                         ids=["scale_1e-4", "scale_1e4", "shift_1e5", "scale_1e-4_shift_1e5", "scale_1e4_shift_1e5"])
def test_image_is_scale_and_translation_invariant(unit_render, s, shift, report):
    ref = unit_render
    got = raytrace.render(scaled_scene(s, shift), width=SIZE, height=SIZE, spp=1, max_depth=MAX_DEPTH, device="cpu")
    rays = ref.stats["rays"]
    # shadows, reflection and refraction are all exercised
    assert rays["shadow"] > 0 and rays["reflection"] > 0 and rays["refraction"] > 0, rays
    diff = np.abs(got.image - ref.image)
    mean, share = float(diff.mean()), float((diff.max(axis=-1) > PIXEL_TOL).mean())
    report(f"scale {s:g} shift {shift:g}: mean |Δ| {mean:.2e}, pixels > {PIXEL_TOL}: {share:.2%}, "
           f"rays {got.stats['rays']} (unit scale {rays})")
    assert np.isfinite(got.image).all()
    assert mean < MEAN_TOL and share < PIXEL_SHARE
    for kind in ("shadow", "reflection", "refraction"):
        assert abs(got.stats["rays"][kind] - rays[kind]) <= 0.005 * rays[kind] + 2, (kind, got.stats["rays"], rays)


def lone_sphere(s=1.0, shift=0.0):
    """A convex sphere lit from outside: no point of it can shadow another lit point of it."""
    return {"camera": {"position": [shift, shift, 4 * s + shift], "look_at": [shift] * 3, "fov": 40},
            "ambient": 0.02,
            "materials": {"clay": {"kd": [0.7, 0.5, 0.3], "ks": 0.3, "shininess": 16}},
            "lights": [{"type": "point", "position": [3 * s + shift, 2 * s + shift, 2 * s + shift],
                        "intensity": 20.0 * s * s}],
            "objects": [{"type": "icosphere", "subdivisions": 3, "radius": s, "material": "clay",
                         "transforms": [{"translate": [shift] * 3}]}]}


@pytest.mark.parametrize("s,shift", [(1e-4, 0.0), (1.0, 0.0), (1e4, 0.0), (1.0, 1e5)],
                         ids=["scale_1e-4", "scale_1", "scale_1e4", "shift_1e5"])
def test_shadow_rays_never_hit_their_own_convex_surface(s, shift, report):
    """Every lit pixel with shadow rays traced equals the same pixel with shadow rays off.

    Shadows are forced on (the effect planner would rightly skip them for a lone convex object);
    a shadow ray that starts too close to its surface re-hits a neighbouring facet (acne).
    """
    kw = dict(width=SIZE, height=SIZE, spp=1, device="cpu")
    on = raytrace.render(lone_sphere(s, shift), effects={"shadows": True}, **kw)
    off = raytrace.render(lone_sphere(s, shift), effects={"shadows": False}, **kw)
    assert on.stats["rays"]["shadow"] > 500  # the sphere's lit side covers ~580 pixels
    lit = off.image.max(axis=-1) > 0.02 * 0.7 + 1e-6   # above the ambient term: the light reaches it
    diff = np.abs(on.image - off.image).max(axis=-1)
    report(f"lone sphere scale {s:g} shift {shift:g}: {on.stats['rays']['shadow']} shadow rays, "
           f"{int(lit.sum())} lit pixels, {int((diff[lit] > 0).sum())} darkened by their own surface")
    assert int((diff[lit] > 1e-6).sum()) == 0
