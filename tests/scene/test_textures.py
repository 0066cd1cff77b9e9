"""Textures through UVs: image texels, bilinear filtering, wrap modes, the checkerboard."""
import numpy as np
import pytest
from PIL import Image

import raytrace
from raytrace import SceneError
from conftest import pixel_camera


def srgb_to_linear(c):
    c = np.asarray(c, float) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@pytest.fixture
def texture_file(tmp_path):
    """A 4×4 image, each texel a distinct colour; row 0 of the file is the top (v = 1)."""
    rng = np.random.default_rng(0)
    px = rng.integers(0, 256, (4, 4, 3)).astype(np.uint8)
    Image.fromarray(px).save(tmp_path / "tex.png")
    return tmp_path, px


def textured_quad(material, at):
    """A unit quad (UV = position + ½) seen by a one-pixel camera at quad point `at`."""
    cam = pixel_camera()
    cam["position"] = [at[0] - 0.5, at[1] - 0.5, 5]
    cam["look_at"] = [at[0] - 0.5, at[1] - 0.5, 0]
    return {"camera": cam, "ambient": 1.0, "materials": {"m": {"ka": 1.0, **material}},
            "objects": [{"type": "quad", "material": "m"}]}


def pixel(scene, base_dir):
    sc = raytrace.load_scene(scene, base_dir=str(base_dir))
    return raytrace.render(sc, width=1, height=1, spp=1).image[0, 0]


@pytest.mark.parametrize("i,j", [(0, 0), (1, 2), (3, 3), (2, 1)])
def test_texel_at_its_centre(texture_file, i, j):
    # a directional light along the normal, no ambient: the pixel is k_d = the texel (k_d defaults to 1)
    base, px = texture_file
    u, v = (j + 0.5) / 4, (i + 0.5) / 4          # texel (row i from the bottom, column j)
    scene = textured_quad({"kd_texture": "tex.png"}, (u, v))
    scene["ambient"] = 0.0
    scene["lights"] = [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}]  # irradiance π: radiance k_d
    np.testing.assert_allclose(pixel(scene, base), srgb_to_linear(px[3 - i, j]), rtol=1e-5, atol=1e-6)


def test_bilinear_between_texels_and_wrap_modes(texture_file):
    base, px = texture_file
    lin = srgb_to_linear(px[::-1])           # row 0 = v = 0
    light = [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}]
    # halfway between texel (0, 0) and (0, 1) along u
    scene = textured_quad({"kd_texture": "tex.png"}, (0.25, 0.125))
    scene["lights"], scene["ambient"] = light, 0.0
    np.testing.assert_allclose(pixel(scene, base), 0.5 * (lin[0, 0] + lin[0, 1]), rtol=1e-4)
    # u = 0.01 under repeat blends with the last column; under clamp it is the first texel
    rep = textured_quad({"kd_texture": "tex.png"}, (0.01, 0.125))
    rep["lights"], rep["ambient"] = light, 0.0
    # x = 0.04 texels: 0.54 of the way from the last column's centre (−0.5, wrapped) to the first's (0.5)
    np.testing.assert_allclose(pixel(rep, base), (0.5 - 0.04) * lin[0, 3] + (0.5 + 0.04) * lin[0, 0], rtol=1e-3)
    cl = textured_quad({"kd_texture": "tex.png", "texture_wrap": "clamp"}, (0.01, 0.125))
    cl["lights"], cl["ambient"] = light, 0.0
    np.testing.assert_allclose(pixel(cl, base), lin[0, 0], rtol=1e-4)


def test_checkerboard_alternates(tmp_path):
    light = [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}]
    mat = {"kd_texture": "checker", "checker_squares": 4, "checker_colors": [[1, 1, 1], [0, 0, 0]]}
    vals = []
    for u in (0.1, 0.35, 0.6, 0.85):
        s = textured_quad(mat, (u, 0.1))
        s["lights"], s["ambient"] = light, 0.0
        vals.append(pixel(s, tmp_path)[0])
    assert vals == pytest.approx([1.0, 0.0, 1.0, 0.0], abs=1e-6)   # irradiance π: radiance k_d (k_d/π × π)


def test_texture_errors(tmp_path):
    s = textured_quad({"kd_texture": "missing.png"}, (0.5, 0.5))
    with pytest.raises(SceneError, match="materials.m.kd_texture: no such file"):
        raytrace.load_scene(s, base_dir=str(tmp_path))
    s = textured_quad({"kd": 0.5, "texture_wrap": "clamp"}, (0.5, 0.5))
    with pytest.raises(SceneError, match="materials.m.texture_wrap: only meaningful"):
        raytrace.load_scene(s)
    s = textured_quad({"kd_texture": "checker"}, (0.5, 0.5))
    s["objects"][0] = {"type": "mesh", "material": "m", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                       "faces": [[0, 1, 2]]}   # an inline mesh has no UVs; every primitive has
    with pytest.raises(SceneError, match="no texture coordinates"):
        raytrace.load_scene(s)


def test_textures_effect_is_planned():
    from raytrace.render.effects import plan
    s = textured_quad({"kd_texture": "checker"}, (0.5, 0.5))
    assert plan(raytrace.load_scene(s), 1, 5).decisions["textures"].on


def test_bumped_plane_tilts_as_the_height_gradient_says(tmp_path):
    # height h = u: a 256-texel ramp 0..255; ∂h/∂u = 256/255 per unit u; the quad's ∂p/∂u = x̂
    ramp = np.tile(np.arange(256, dtype=np.uint8), (4, 1))
    Image.fromarray(np.stack([ramp] * 3, -1)).save(tmp_path / "ramp.png")
    s = 0.5
    scene = textured_quad({"kd": 0.8, "bump_texture": "ramp.png", "bump_scale": s}, (0.5, 0.5))
    scene["ambient"] = 0.0
    scene["lights"] = [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}]
    got = pixel(scene, tmp_path)[0]
    slope = s * 256 / 255
    assert got == pytest.approx(0.8 / np.sqrt(1 + slope ** 2), rel=2e-3)
    # the tilt is toward −x (downhill): light from −x brightens, light from +x darkens
    tilt = np.array([-slope, 0, 1]) / np.sqrt(1 + slope ** 2)
    for lx in (-0.6, 0.6):
        l = np.array([lx, 0, 0.8])
        scene["lights"][0]["direction"] = (-l).tolist()
        assert pixel(scene, tmp_path)[0] == pytest.approx(0.8 * max(tilt @ l, 0), rel=3e-3)


def test_normal_map_sets_the_shading_normal(tmp_path):
    c = np.array([204, 128, 230], np.uint8)
    Image.fromarray(np.tile(c, (2, 2, 1))).save(tmp_path / "n.png")
    scene = textured_quad({"kd": 1.0, "normal_texture": "n.png"}, (0.5, 0.5))
    scene["ambient"] = 0.0
    scene["lights"] = [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}]
    n = 2 * c.astype(float) / 255.0 - 1
    n /= np.linalg.norm(n)
    assert pixel(scene, tmp_path)[0] == pytest.approx(n[2], rel=1e-3)


@pytest.mark.parametrize("rotation", [0, 90])
def test_normal_map_turns_with_the_texture_rotation(tmp_path, rotation):
    # the map tilts normals towards its own +x; turned 90° counter-clockwise on the quad, its +x
    # runs along the quad's +y (and its +y along −x): light from +y then meets the tilted normal
    c = np.array([204, 128, 230], np.uint8)
    Image.fromarray(np.tile(c, (2, 2, 1))).save(tmp_path / "n.png")
    scene = textured_quad({"kd": 1.0, "normal_texture": "n.png", "texture_rotation": rotation}, (0.5, 0.5))
    scene["ambient"] = 0.0
    light = np.array([0, np.sqrt(0.5), np.sqrt(0.5)])
    scene["lights"] = [{"type": "directional", "direction": (-light).tolist(), "intensity": np.pi}]
    x, y, z = 2 * c.astype(float) / 255.0 - 1
    n = np.array([x, y, z]) if rotation == 0 else np.array([-y, x, z])
    n /= np.linalg.norm(n)
    assert pixel(scene, tmp_path)[0] == pytest.approx(n @ light, rel=1e-3)
