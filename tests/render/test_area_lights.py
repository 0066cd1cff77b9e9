"""Area lights: an emissive object sampled with N stratified shadow rays (soft shadows)."""
import numpy as np
import pytest

import raytrace
from raytrace import SceneError
from raytrace.render.effects import plan


def scene(light_size, samples=64, blocker=True):
    """A floor (z = 0, facing +z), a square blocker at height 1 covering x < 0, and a square lamp of
    side `light_size` at height 2, centred over the blocker's edge (x = 0)."""
    objs = [{"name": "floor", "type": "quad", "size": [8, 8], "material": "floor"},
            {"name": "lamp", "type": "quad", "size": [light_size, light_size], "material": "lamp",
             "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 2]}]}]
    if blocker:
        objs.append({"name": "blocker", "type": "quad", "size": [4, 4], "material": "floor",
                     "transforms": [{"translate": [-2, 0, 1]}]})
    return {"camera": {"type": "orthographic", "position": [0, 0, 0.5], "look_at": [0, 0, 0], "up": [0, 1, 0],
                       "view_height": 0.02},
            "materials": {"floor": {"kd": 0.5}, "lamp": {"emission": 1.0}},
            "lights": [{"type": "area", "object": "lamp", "samples": samples}], "objects": objs}


def profile(light_size, blocker=True, width=121):
    """Floor brightness along x ∈ [-1.5, 1.5] under the blocker's edge (camera looks down at z=0)."""
    d = scene(light_size, blocker=blocker)
    d["camera"]["view_height"] = 3.0 / width
    res = raytrace.render(d, width=width, height=1, spp=4)
    return np.linspace(-1.5, 1.5, width), res.image[0, :, 0]


def penumbra(light_size):
    """Width of the band where the visible fraction of the lamp is between 10 % and 90 %."""
    x, shadowed = profile(light_size)
    _, open_ = profile(light_size, blocker=False)
    seen = shadowed / open_
    inside = (seen > 0.1) & (seen < 0.9)
    return x[inside].max() - x[inside].min()


def test_penumbra_widens_with_the_light_as_geometry_predicts():
    # similar triangles: a floor point at x sees the lamp's part u > −x, so the visible fraction
    # rises linearly from 0 at x = −s/2 to 1 at x = s/2: 10 %–90 % spans 0.8·s
    w1, w2 = penumbra(0.5), penumbra(1.0)
    assert w2 / w1 == pytest.approx(2.0, rel=0.2)
    assert w1 == pytest.approx(0.4, rel=0.15) and w2 == pytest.approx(0.8, rel=0.15)


def test_unoccluded_area_light_matches_the_integral():
    # a point right under a small lamp at height h: irradiance ≈ L·A/h² (cos θ ≈ 1 both ends),
    # radiance k_d/π of it (the same Lambertian term as every other light and as radiosity)
    d = scene(0.02, samples=16, blocker=False)
    v = raytrace.render(d, width=1, height=1, spp=1).image[0, 0, 0]
    assert v == pytest.approx(0.5 / np.pi * 1.0 * 0.02 ** 2 / 4.0, rel=1e-3)


def test_area_light_effect_and_validation():
    sc = raytrace.load_scene(scene(0.5))
    p = plan(sc, 1, 5)
    assert p.decisions["area_lights"].on and p.decisions["shadows"].on
    bad = scene(0.5)
    bad["lights"][0]["object"] = "floor"
    with pytest.raises(SceneError, match="not emissive"):
        raytrace.load_scene(bad)
    bad["lights"][0]["object"] = "nothing"
    with pytest.raises(SceneError, match="lights\\[0\\].object: no object named"):
        raytrace.load_scene(bad)


def test_shadow_rays_per_hit_equal_the_samples():
    d = scene(0.5, samples=8, blocker=False)
    res = raytrace.render(d, width=4, height=4, spp=1, effects={"shadows": True})
    assert res.stats["rays"]["shadow"] == 4 * 4 * 8
