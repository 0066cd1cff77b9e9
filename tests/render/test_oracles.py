"""Pixel values a hand calculation predicts (shared/reference/oracles.md)."""
import numpy as np
import pytest

import raytrace
from conftest import DEVICES, pixel_camera

KA, KD, KS, IA, I = 0.2, 0.5, 0.3, 0.1, 2.0


def one_pixel(scene, **kw):
    return raytrace.render(scene, width=1, height=1, spp=1, **kw).image[0, 0]


def phong_sphere(falloff, d):
    return {
        "camera": pixel_camera(z=10.0), "ambient": IA,
        "materials": {"m": {"ka": KA, "kd": KD, "ks": KS, "shininess": 16}},
        "lights": [{"type": "point", "position": [0, 0, d], "intensity": I, "falloff": falloff}],
        # trimesh's UV sphere has a vertex at each pole: the camera ray hits the +z pole exactly
        "objects": [{"type": "uv_sphere", "radius": 1.0, "material": "m", "smooth": True}],
    }


@pytest.mark.parametrize("device", DEVICES)
def test_phong_at_nearest_point_of_lit_sphere(device):
    # n·l = 1 and r·v = 1 at the pole: I_a·k_a + I·(k_d + k_s)/π, no falloff (I an irradiance)
    got = one_pixel(phong_sphere("none", 3.0), device=device)
    np.testing.assert_allclose(got, IA * KA + I * (KD + KS) / np.pi, rtol=1e-5)


def test_phong_inverse_square_falloff():
    # the same point with irradiance I/d² (I in W/sr), d = 3 − 1 = 2 from the light to the surface
    got = one_pixel(phong_sphere("inverse_square", 3.0))
    np.testing.assert_allclose(got, IA * KA + I / 4.0 * (KD + KS) / np.pi, rtol=1e-5)


def test_point_in_shadow_reads_only_ambient():
    scene = {
        "camera": pixel_camera(), "ambient": [0.1, 0.2, 0.3],
        "materials": {"floor": {"kd": [0.5, 0.6, 0.7], "ka": [0.4, 0.5, 0.6]}, "blocker": {"kd": 0.5}},
        "lights": [{"type": "point", "position": [2, 0, 2], "intensity": 10}],
        "objects": [
            {"type": "quad", "size": [10, 10], "material": "floor"},
            # a small square halfway to the light, away from the camera's ray
            {"type": "quad", "size": [0.4, 0.4], "material": "blocker",
             "transforms": [{"rotate": [0, 1, 0], "degrees": 45}, {"translate": [1, 0, 1]}]},
        ],
    }
    np.testing.assert_allclose(one_pixel(scene), [0.04, 0.10, 0.18], rtol=1e-6)
    # without the blocker the same pixel is lit: the shadow ray is what made it dark
    del scene["objects"][1]
    assert one_pixel(scene)[0] > 0.04 + 0.1


def test_mirror_returns_kr_times_the_colour_it_faces():
    E = np.array([0.9, 0.5, 0.25])
    scene = {
        "camera": pixel_camera(z=5.0),
        "materials": {"mirror": {"kr": [0.8, 0.7, 0.6]}, "lamp": {"emission": E.tolist()}},
        "objects": [
            {"type": "quad", "size": [4, 4], "material": "mirror"},
            # behind the camera, facing the mirror: seen only in the reflection
            {"type": "quad", "size": [4, 4], "material": "lamp", "transforms": [{"translate": [0, 0, 10]}]},
        ],
    }
    np.testing.assert_allclose(one_pixel(scene, max_depth=1), E * [0.8, 0.7, 0.6], rtol=1e-6)
    np.testing.assert_allclose(one_pixel(scene, max_depth=0), 0.0, atol=0)  # no bounce allowed


@pytest.mark.parametrize("depth", [1, 2, 4, 10])
def test_glass_slab_at_normal_incidence(depth):
    """Transmission T·T·Σ F^(2k) (incoherent inter-reflections) up to the depth limit."""
    n, E = 1.5, 0.8
    F = ((n - 1) / (n + 1)) ** 2
    scene = {
        "camera": pixel_camera(z=5.0),
        "materials": {"glass": {"kt": 1.0, "ior": n}, "lamp": {"emission": E}},
        "objects": [
            {"type": "box", "size": [4, 4, 1], "material": "glass"},
            {"type": "quad", "size": [8, 8], "material": "lamp", "transforms": [{"translate": [0, 0, -5]}]},
        ],
    }
    # paths reaching the lamp: 2 refractions + 2k internal reflections, then the lamp at depth 2 + 2k
    k_max = (depth - 2) // 2
    expected = 0.0 if depth < 2 else E * (1 - F) ** 2 * sum(F ** (2 * k) for k in range(k_max + 1))
    got = one_pixel(scene, max_depth=depth, cutoff=0.0)
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-7)


def test_total_internal_reflection_traps_light():
    # a ray inside glass hitting the face beyond the critical angle reflects fully
    from raytrace.render.shading import fresnel_dielectric  # noqa: F401  (the kernel function under test)
    import warp as wp

    @wp.kernel
    def k(out: wp.array(dtype=float)):
        out[0] = fresnel_dielectric(wp.cos(wp.radians(60.0)), 1.5)   # glass → air, 60° > 41.8°
        out[1] = fresnel_dielectric(1.0, 1.0 / 1.5)                  # air → glass, normal
        out[2] = fresnel_dielectric(wp.cos(wp.radians(40.0)), 1.5)   # just below critical

    out = wp.zeros(3, dtype=float, device="cpu")
    wp.launch(k, dim=1, inputs=[out], device="cpu")
    f = out.numpy()
    assert f[0] == 1.0
    assert f[1] == pytest.approx(0.04, rel=1e-5)
    assert 0.04 < f[2] < 1.0


def lit_quad(light):
    return {"camera": pixel_camera(), "ambient": 0.1,
            "materials": {"m": {"kd": 0.5, "ka": 0.2}},
            "lights": [light], "objects": [{"type": "quad", "size": [4, 4], "material": "m"}]}


def test_directional_light_follows_lambert_cosine():
    d = np.array([1.0, 0.0, -1.0]) / np.sqrt(2)   # 45° from the normal
    got = one_pixel(lit_quad({"type": "directional", "direction": d.tolist(), "intensity": 2.0}))
    # irradiance E·cos θ, radiance k_d/π of it
    np.testing.assert_allclose(got, 0.1 * 0.2 + 2.0 * np.cos(np.pi / 4) * 0.5 / np.pi, rtol=1e-5)


@pytest.mark.parametrize("axis_deg,expect_lit", [(0.0, 1.0), (25.0, 0.5), (40.0, 0.0)])
def test_spot_light_cone(axis_deg, expect_lit):
    # spot 2 above the origin, its axis tilted by axis_deg away from the lit point: inner 20°, outer 30°
    a = np.radians(axis_deg)
    spot = {"type": "spot", "position": [0, 0, 2], "direction": [np.sin(a), 0, -np.cos(a)], "intensity": 8.0,
            "inner_angle": 20, "outer_angle": 30}
    got = one_pixel(lit_quad(spot))[0]
    full = 8.0 / 4.0 * 0.5 / np.pi   # I/d² · k_d/π, n·l = 1
    c_in, c_out, c = np.cos(np.radians(20)), np.cos(np.radians(30)), np.cos(a)
    x = np.clip((c - c_out) / (c_in - c_out), 0, 1)
    smooth = x * x * (3 - 2 * x)
    assert got == pytest.approx(0.02 + full * smooth, rel=1e-5)
    assert (smooth == 1.0) == (expect_lit == 1.0) and (smooth == 0.0) == (expect_lit == 0.0)


def test_mirror_under_a_constant_environment_returns_kr_times_it():
    sky = [0.3, 0.6, 0.9]
    scene = {"camera": pixel_camera(z=5.0), "background": sky,
             "materials": {"mirror": {"kr": 0.5}}, "objects": [{"type": "quad", "size": [4, 4], "material": "mirror"}]}
    np.testing.assert_allclose(one_pixel(scene, max_depth=1), 0.5 * np.array(sky), rtol=1e-6)


def test_environment_image_is_seen_by_escaping_and_reflected_rays(tmp_path):
    # a lat-long image whose colour depends only on the row (elevation): the +y half red, −y half blue
    h, w = 8, 16
    env = np.zeros((h, w, 3), np.float32)
    env[: h // 2] = [1.0, 0.0, 0.0]
    env[h // 2:] = [0.0, 0.0, 1.0]
    np.save(tmp_path / "sky.npy", env)
    cam_up = {"type": "orthographic", "position": [0, 0, 0], "look_at": [0, 1, 0], "up": [0, 0, 1], "view_height": 1e-3}
    scene = {"camera": cam_up, "environment": "sky.npy", "materials": {"m": {"kr": 0.5}},
             "objects": [{"type": "quad", "material": "m", "transforms": [{"translate": [5, 5, 5]}]}]}
    sc = raytrace.load_scene(scene, base_dir=str(tmp_path))
    np.testing.assert_allclose(raytrace.render(sc, width=1, height=1, spp=1).image[0, 0], [1, 0, 0], atol=1e-6)
    # looking down at a mirror facing up: the reflection looks up, k_r · red
    cam_down = dict(cam_up, position=[0, 2, 0], look_at=[0, 0, 0])
    scene2 = dict(scene, camera=cam_down, objects=[{"type": "quad", "size": [4, 4], "material": "m",
                                                     "transforms": [{"rotate": [1, 0, 0], "degrees": -90}]}])
    sc2 = raytrace.load_scene(scene2, base_dir=str(tmp_path))
    np.testing.assert_allclose(raytrace.render(sc2, width=1, height=1, spp=1).image[0, 0], [0.5, 0, 0], atol=1e-6)
