"""Textures in every term: the ambient term follows the textured k_d when k_a is not given, and a
reflectance texture (``kr_texture``) scales the mirror coating like ``kd_texture`` scales k_d."""
import numpy as np
import pytest

import raytrace
from conftest import pixel_camera

CHECKER = {"kd_texture": "checker", "checker_squares": 4, "checker_colors": [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]]}


def quad_at(material, at, **extra):
    """A unit quad (UV = position + ½) seen by a one-pixel camera at UV ``at``."""
    cam = pixel_camera()
    cam["position"] = [at[0] - 0.5, at[1] - 0.5, 5]
    cam["look_at"] = [at[0] - 0.5, at[1] - 0.5, 0]
    d = {"camera": cam, "materials": {"m": material, "blocker": {"kd": 0.5}},
         "objects": [{"name": "quad", "type": "quad", "material": "m"}]}
    d.update(extra)
    return d


def pixel(scene, **kw):
    return raytrace.render(scene, width=1, height=1, spp=1, **kw).image[0, 0]


def shadowed(material, at):
    """The quad under ambient light 0.5 with a directional light that a second, larger quad
    (behind the camera, facing it) blocks everywhere: the quad lies in that quad's shadow."""
    d = quad_at(material, at, ambient=0.5,
                lights=[{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}])
    d["objects"].append({"name": "roof", "type": "quad", "material": "blocker", "size": [8, 8],
                         "transforms": [{"translate": [0, 0, 10]}]})
    return d


def test_ambient_term_is_textured_in_shadow():
    # k_a not given: the ambient term is I_a × the textured k_d, so the squares differ in the shadow
    light_sq = pixel(shadowed(dict(CHECKER), (0.1, 0.1)))
    dark_sq = pixel(shadowed(dict(CHECKER), (0.35, 0.1)))
    np.testing.assert_allclose(light_sq, 0.5 * 0.9, rtol=1e-5)
    np.testing.assert_allclose(dark_sq, 0.5 * 0.1, rtol=1e-5)


def test_explicit_ka_stays_untextured():
    mat = {**CHECKER, "ka": 0.4}
    a, b = pixel(shadowed(dict(mat), (0.1, 0.1))), pixel(shadowed(dict(mat), (0.35, 0.1)))
    np.testing.assert_allclose(a, 0.5 * 0.4, rtol=1e-5)
    np.testing.assert_allclose(b, 0.5 * 0.4, rtol=1e-5)


@pytest.mark.parametrize("u,expected", [(0.1, 0.8), (0.35, 0.2)])
def test_kr_texture_scales_the_mirror(u, expected):
    # a black mirror under a grey background of radiance 1 seen head-on: the reflected ray sees
    # the background, weighted by k_r × the texel (k_r defaults to 1 with a texture)
    mat = {"kd": 0.0, "kr_texture": "checker", "checker_squares": 4, "checker_colors": [[0.8] * 3, [0.2] * 3]}
    d = quad_at(mat, (u, 0.1), background=1.0)
    np.testing.assert_allclose(pixel(d, max_depth=1), expected, rtol=1e-5)


def test_kr_texture_needs_uvs():
    d = quad_at({"kr_texture": "checker"}, (0.5, 0.5))
    d["objects"][0] = {"type": "mesh", "material": "m", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                       "faces": [[0, 1, 2]]}   # an inline mesh has no texture coordinates
    with pytest.raises(raytrace.SceneError, match=r"objects\[0\]\.material: material 'm' has a texture"):
        raytrace.load_scene(d)
