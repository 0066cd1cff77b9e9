"""Texture filtering (``texture_filter``): a distant checker floor, one sample per pixel. Nearest
and bilinear lookups alias (every far pixel is a random light or dark square: moiré); trilinear
and anisotropic lookups over the ray cone's footprint read the mip-maps and converge to the grey
mean, while the near squares stay sharp."""
import numpy as np
import pytest
from PIL import Image

import raytrace
from raytrace.numerics import srgb_decode
from raytrace.render.effects import plan
from raytrace.scene.textures import mip_levels

LIGHT, DARK = 230, 26


@pytest.fixture(scope="module")
def checker(tmp_path_factory):
    folder = tmp_path_factory.mktemp("checker")
    ij = np.add.outer(np.arange(64) // 8, np.arange(64) // 8) % 2    # 8 × 8 squares of 8 texels
    Image.fromarray(np.where(ij[..., None] == 0, LIGHT, DARK).repeat(3, 2).astype(np.uint8)).save(folder / "chk.png")
    return folder


def floor_scene(texture_filter):
    m = {"kd_texture": "chk.png", "texture_scale": [50, 50]}
    if texture_filter:
        m["texture_filter"] = texture_filter
    # ambient light only: a pixel is the texel value (k_a follows the textured k_d)
    return {"camera": {"position": [0, 1, 0], "look_at": [0, 0.8, -10], "fov": 40}, "ambient": 1.0,
            "materials": {"floor": m},
            "objects": [{"name": "floor", "type": "quad", "material": "floor", "size": [400, 400],
                         "transforms": [{"rotate": [1, 0, 0], "degrees": -90}]}]}


@pytest.fixture(scope="module")
def renders(checker):
    out = {}
    for f in (None, "nearest", "bilinear", "trilinear", "anisotropic"):
        sc = raytrace.load_scene(floor_scene(f), base_dir=str(checker))
        out[f] = raytrace.render(sc, width=160, height=100, spp=1).image[..., 0]
    return out


GREY = float(srgb_decode(np.array([LIGHT, DARK]) / 255.0).mean())


def test_default_is_bilinear_for_images(renders):
    np.testing.assert_array_equal(renders[None], renders["bilinear"])


def test_mip_mapped_far_field_converges_to_grey(renders):
    far = slice(52, 60)   # rows just below the horizon (row 48): hundreds of squares per pixel
    var = {f: float(renders[f][far].var()) for f in renders}
    assert var["nearest"] > 0.1 and var["bilinear"] > 0.1            # moiré: light or dark at random
    assert var["trilinear"] < 0.05 * var["nearest"]
    assert var["anisotropic"] < 0.25 * var["nearest"]
    for f in ("trilinear", "anisotropic"):
        assert abs(float(renders[f][far].mean()) - GREY) < 0.01, f


def test_near_field_stays_sharp(renders):
    near = slice(90, 100)   # magnified squares: every filter shows them with the same contrast
    base = float(renders["nearest"][near].var())
    for f in ("bilinear", "trilinear", "anisotropic"):
        assert renders[f][near].var() > 0.7 * base, f


def test_mip_levels_are_area_averages():
    img = np.arange(4 * 6 * 3, dtype=float).reshape(4, 6, 3)
    levels = mip_levels(img)
    assert [lv.shape[:2] for lv in levels] == [(2, 3), (1, 1)]
    np.testing.assert_allclose(levels[0][0, 0], img[:2, :2].mean(axis=(0, 1)), rtol=1e-6)


def test_the_filter_leaves_the_material_its_name(checker):
    sc = raytrace.load_scene(floor_scene("trilinear"), base_dir=str(checker))
    assert [m.name for m in sc.materials] == ["floor"]
    assert "textured materials: floor" in plan(sc, 1, 1).decisions["textures"].reason


def test_bad_filter_names_the_key(checker):
    d = floor_scene("mipmap")
    with pytest.raises(raytrace.SceneError, match="materials.floor.texture_filter: 'mipmap' is not one of"):
        raytrace.load_scene(d, base_dir=str(checker))


def test_the_cone_carries_on_through_a_mirror(checker):
    # a camera at z = 0.5 looks at a mirror at z = 5 that shows the wall at z = 0: the wall's
    # footprint is that of the whole path (9.5), as seen directly from z = 9.5 (mirrored left-right)
    wall = {"name": "wall", "type": "quad", "material": "wall", "size": [20, 20]}
    mats = {"wall": {"kd_texture": "chk.png", "texture_scale": [8, 8], "texture_filter": "trilinear"},
            "mirror": {"kd": 0.0, "kr": 1.0}}
    via = {"camera": {"position": [0, 0, 0.5], "look_at": [0, 0, 5], "fov": 40}, "ambient": 1.0, "materials": mats,
           "objects": [wall, {"name": "mirror", "type": "quad", "material": "mirror", "size": [20, 20],
                              "transforms": [{"rotate": [0, 1, 0], "degrees": 180}, {"translate": [0, 0, 5]}]}]}
    direct = {"camera": {"position": [0, 0, 9.5], "look_at": [0, 0, 0], "fov": 40}, "ambient": 1.0,
              "materials": mats, "objects": [wall]}
    near = {**direct, "camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "fov": 40}}
    render = lambda d: raytrace.render(raytrace.load_scene(d, base_dir=str(checker)), width=64, height=64,  # noqa: E731
                                       spp=1, max_depth=1).image[..., 0]
    seen, ref = render(via)[:, ::-1], render(direct)
    assert 0.005 < ref.var() < 0.1          # partly filtered: the level depends on the distance
    np.testing.assert_allclose(seen, ref, atol=2e-3)
    assert abs(render(near).var() - ref.var()) > 0.01   # the mirror-to-wall distance alone would not do


@pytest.fixture(scope="module")
def bumps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bumps")
    x = np.arange(64) * 2 * np.pi / 8                                  # 8 bumps of 8 texels across
    h = 0.5 + 0.5 * np.outer(np.sin(x), np.sin(x))
    Image.fromarray(np.round(255 * h).astype(np.uint8)).save(folder / "h.png")
    return folder


@pytest.mark.parametrize("key", ["bump_texture", "normal_texture"])
def test_distant_bumps_average_out_when_mip_mapped(bumps, key, tmp_path):
    # the floor lit at a slant, its normals perturbed by 0.1 × a height map of bumps (or the map
    # read as normals): far away a pixel covers hundreds of bumps; read at one point (bilinear) each
    # pixel shows a random slope, read over the footprint (trilinear) the slopes average out
    if key == "normal_texture":
        px = np.asarray(Image.open(bumps / "h.png"), np.float64) / 255
        nx, ny = 0.4 * (px - 0.5), 0.4 * (px[::-1].T - 0.5)              # tilts of up to ±0.2
        rgb = np.stack([0.5 + nx / 2, 0.5 + ny / 2, np.full_like(px, 1.0)], -1)
        Image.fromarray(np.round(255 * rgb).astype(np.uint8)).save(tmp_path / "n.png")
        folder = tmp_path
    else:
        folder = bumps
    far, near = {}, {}
    for f in ("bilinear", "trilinear"):
        d = floor_scene(f)
        d["ambient"] = 0.0
        d["lights"] = [{"type": "directional", "direction": [1, -1, 0], "intensity": np.pi}]
        d["materials"]["floor"] = {"kd": 0.8, key: "h.png" if key == "bump_texture" else "n.png",
                                   "texture_scale": [50, 50], "texture_filter": f}
        if key == "bump_texture":
            d["materials"]["floor"]["bump_scale"] = 0.1
        img = raytrace.render(raytrace.load_scene(d, base_dir=str(folder)), width=160, height=100, spp=1).image
        far[f], near[f] = img[52:60, ..., 0], img[90:100, ..., 0]
    flat = 0.8 * np.cos(np.pi / 4)                                     # an unbumped floor's value
    assert far["bilinear"].var() > 0.001
    assert far["trilinear"].var() < 0.1 * far["bilinear"].var()
    assert abs(float(far["trilinear"].mean()) - flat) < 0.02
    assert near["trilinear"].var() > 0.5 * near["bilinear"].var() > 0    # near bumps stay


@pytest.fixture(scope="module")
def dot(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dot")
    px = np.zeros((256, 256, 3), np.uint8)
    px[127:129, 127:129] = 255              # white on the 2 × 2 texels at the centre: level L reads 4^−L there
    Image.fromarray(px).save(folder / "dot.png")
    return folder


def level_read(value: float) -> float:
    """The mip level (fractional: trilinear) whose blend reads ``value`` at the dot's centre."""
    lo = np.floor(-np.log(value) / np.log(4) + 1e-9)
    return float(lo + (1 - value * 4 ** lo) / 0.75)


@pytest.mark.parametrize("mirror, kind", [("sphere", "reflect"), ("flat", "reflect"), ("sphere", "refract")])
def test_a_curved_mirror_or_lens_turns_the_cone(dot, mirror, kind):
    # an orthographic pixel of width H looks down at the top of a mirror (z = 1); the reflected ray
    # goes back up to a textured wall at distance D = 3.5 of size 128·H (the dot texture, 256
    # texels): seen in a flat mirror the footprint there is H, level log2(H·256/(128·H)) = 1; in
    # a convex mirror of radius R = 1 the cone spreads by 2·W/R, W = H, to H·(1 + 2D/R) = 8H: level 4.
    # A glass ball (ior 1.5) seen through from below: the cone narrows by (1/1.5 − 1)·W/R where it
    # enters and again by (1.5 − 1)·(−1/R)·W' where it leaves: the ball focuses
    h, d_wall = 0.01, 3.5
    wall = {"name": "wall", "type": "quad", "material": "wall", "size": [128 * h, 128 * h],
            "transforms": [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1 + d_wall]}]}
    if mirror == "sphere":
        obj = {"type": "uv_sphere", "rings": 32, "segments": 62, "smooth": True,
               "transforms": [{"rotate": [1, 0, 0], "degrees": 90}]}
    else:
        obj = {"type": "quad", "size": [2, 2], "transforms": [{"translate": [0, 0, 1]}]}
    glass = kind == "refract"
    mats = {"wall": {"kd_texture": "dot.png", "texture_filter": "trilinear"},
            "m": {"kd": 0.0, "kt": 1.0, "ior": 1.5} if glass else {"kd": 0.0, "kr": 1.0}}
    cam = {"type": "orthographic", "position": [0, 0, -2] if glass else [0, 0, 2], "look_at": [0, 0, 0],
           "up": [0, 1, 0], "view_height": h}
    sc = raytrace.load_scene({"camera": cam, "ambient": 1.0, "materials": mats,
                              "objects": [wall, dict(obj, name="mirror", material="m")]}, base_dir=str(dot))
    value = float(raytrace.render(sc, width=1, height=1, spp=1, max_depth=3).image[0, 0, 0])
    if glass:
        value /= (1 - ((1.5 - 1) / (1.5 + 1)) ** 2) ** 2       # the two interfaces' Fresnel transmittance
        # entering at the bottom, W = H: spread (1/1.5 − 1)·H/R; at the top, 2 further on, W' =
        # H(1 − 2/3) = H/3, leaving (concave seen from inside): spread −H/3 + (1.5 − 1)(−1)(H/3) =
        # −H/2; at the wall, 3.5 on: H/3 − 1.75·H, |·| = 1.417·H
        w = abs(h / 3 - h / 2 * d_wall)
    else:
        w = h * (1 + 2 * d_wall) if mirror == "sphere" else h
    assert level_read(value) == pytest.approx(np.log2(w * 256 / (128 * h)), abs=0.05)
