"""Shadows through glass (the ``shadows_through_glass`` effect): a shadow ray through a
transparent face carries k_t·(1 − F) of the light, F the Fresnel reflectance at its angle."""
import numpy as np
import pytest

import raytrace
from raytrace.render.effects import plan


def fresnel(cos_i, n):
    """Unpolarised Fresnel reflectance from air into index n (a hand formula, not the kernel's)."""
    sin_t = np.sqrt(1 - cos_i ** 2) / n
    cos_t = np.sqrt(1 - sin_t ** 2)
    rs = (cos_i - n * cos_t) / (cos_i + n * cos_t)
    rp = (n * cos_i - cos_t) / (n * cos_i + cos_t)
    return 0.5 * (rs ** 2 + rp ** 2)


def slab_scene(kt=1.0, ior=1.5, direction=(0, 0, -1), blocker=False):
    """A white floor (z = 0) lit by a directional light of irradiance π (radiance 1 where lit)
    through a glass slab (x in [−3, 1], z in [2, 2.5]); seen obliquely at the origin, past the slab."""
    cam = {"type": "orthographic", "position": [5, 0, 5], "look_at": [0, 0, 0], "view_height": 1e-3}
    d = np.asarray(direction, float)
    objs = [{"name": "floor", "type": "quad", "material": "white", "size": [20, 20]},
            {"name": "slab", "type": "box", "material": "glass", "size": [4, 2, 0.5],
             "transforms": [{"translate": [-1, 0, 2.25]}]}]
    if blocker:
        objs.append({"name": "card", "type": "quad", "material": "white", "size": [2, 2],
                     "transforms": [{"translate": [0, 0, 3]}]})
    return {"camera": cam, "materials": {"white": {"kd": 1.0}, "glass": {"kd": 0.0, "kt": kt, "ior": ior}},
            "lights": [{"type": "directional", "direction": (d / np.linalg.norm(d)).tolist(),
                        "intensity": np.pi * np.linalg.norm(d) / abs(d[2])}],   # irradiance π on the floor
            "objects": objs}


def floor(scene, **kw):
    return raytrace.render(scene, width=1, height=1, spp=1, max_depth=2, **kw).image[0, 0]


def test_slab_shadow_at_normal_incidence():
    # two faces, each passing (1 − F), F = ((n − 1)/(n + 1))² = 0.04: 0.96² = 0.9216
    np.testing.assert_allclose(floor(slab_scene()), 0.9216, rtol=1e-5)
    np.testing.assert_allclose(floor(slab_scene(kt=0.5)), 0.25 * 0.9216, rtol=1e-5)
    np.testing.assert_allclose(floor(slab_scene(ior=2.0)), (1 - 1 / 9) ** 2, rtol=1e-5)


def test_slab_shadow_at_an_angle():
    # light at 40° from the normal: each face passes 1 − F(cos 40°) (the ray is not bent)
    d = (np.sin(np.radians(40)), 0, -np.cos(np.radians(40)))
    t = (1 - fresnel(np.cos(np.radians(40)), 1.5)) ** 2
    np.testing.assert_allclose(floor(slab_scene(direction=d)), t, rtol=1e-4)


def test_opaque_blocker_and_effect_off_give_solid_shadows():
    assert np.all(floor(slab_scene(blocker=True)) == 0.0)
    assert np.all(floor(slab_scene(), effects={"shadows_through_glass": False}) == 0.0)


def test_planner_turns_it_on_for_glass_only():
    p = plan(raytrace.load_scene(slab_scene()), 1, 2)
    assert p.decisions["shadows_through_glass"].on
    opaque = slab_scene(kt=0.0)
    assert not plan(raytrace.load_scene(opaque), 1, 2).decisions["shadows_through_glass"].on


def test_area_light_through_glass():
    # a small emitter far above the slab: nearly normal incidence, the same 0.9216 of its light
    d = slab_scene()
    d["lights"] = [{"type": "area", "object": "lamp", "samples": 4}]
    d["materials"]["lamp"] = {"emission": 1.0}
    d["objects"].append({"name": "lamp", "type": "quad", "material": "lamp", "size": [0.5, 0.5],
                         "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 40]}]})
    lit = floor(d, effects={"shadows_through_glass": True})
    d["objects"] = [o for o in d["objects"] if o["name"] != "slab"]
    clear = floor(d)
    assert clear[0] > 0
    np.testing.assert_allclose(lit / clear, 0.9216, rtol=2e-3)
