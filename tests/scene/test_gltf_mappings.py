"""glTF mappings onto warplight's texture transform (KHR_texture_transform) and camera clip depths
(znear/zfar, perspective and orthographic), checked on mapped values and rendered pixels."""
import math

import numpy as np
import pytest

import raytrace
from gltf_files import QUAD_F, QUAD_UV, QUAD_V, Gltf
from raytrace.scene import textures

RED, GREEN, BLUE, WHITE = (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)


def textured_quad(transform=None, camera=None):
    """The quad facing +z (glTF UV (0, 0) at its top-left, seen from +z with +y up) with a 2 × 2
    image, red and green on its top row, blue and white below, sampled by nearest texel."""
    g = Gltf()
    tex = g.image(np.array([[RED, GREEN], [BLUE, WHITE]]))
    g.doc["samplers"] = [{"magFilter": 9728}]
    g.doc["textures"][tex]["sampler"] = 0
    info = {"index": tex}
    if transform is not None:
        info["extensions"] = {"KHR_texture_transform": transform}
        g.doc["extensionsUsed"] = ["KHR_texture_transform"]
    mat = g.add("materials", {"pbrMetallicRoughness": {"baseColorTexture": info, "metallicFactor": 0}})
    g.node(mesh=g.mesh(QUAD_V, QUAD_F, uvs=QUAD_UV, material=mat))
    g.add("cameras", camera or {"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0, "zfar": 10}})
    g.node(camera=0, translation=[0, 0, 5])
    return g


def dominant(c):
    c = np.asarray(c) / max(float(np.max(c)), 1e-9)
    if min(c) > 0.8:
        return "white"
    return ("red", "green", "blue")[int(np.argmax(c))]


def test_texture_transform_values_follow_the_gltf_formula(tmp_path):
    # glTF: uv' = offset + R(r)·(scale ⊙ uv) in its own UVs (v down), R(r) = [[cos r, sin r], [−sin r, cos r]];
    # here the mesh UV is (u, 1 − v) and the image row 0 is glTF's bottom, so the lookup read back
    # in glTF's UVs must be that uv'
    o, r, s = [0.3, -0.2], 0.7, [2.0, 0.5]
    sc = raytrace.load_scene(textured_quad({"offset": o, "rotation": r, "scale": s}).write(tmp_path / "q.glb"))
    tex = sc.textures[sc.materials[0].kd_tex]
    assert not any("KHR_texture_transform" in w for w in sc.warnings)
    uv_gltf = np.array([[0.1, 0.2], [0.9, 0.4], [0.5, 0.75]])
    want = np.asarray(o) + (np.array([[math.cos(r), math.sin(r)], [-math.sin(r), math.cos(r)]]) @ (s * uv_gltf).T).T
    uv_here = np.column_stack([uv_gltf[:, 0], 1 - uv_gltf[:, 1]])
    a = tex.uv_affine
    st = uv_here @ a[:, :2].T + a[:, 2]
    np.testing.assert_allclose(np.column_stack([st[:, 0], 1 - st[:, 1]]), want, atol=1e-12)
    np.testing.assert_allclose(tex.scale, s)
    assert tex.rotation == pytest.approx(-math.degrees(r))


@pytest.mark.parametrize("transform, quarters", [
    (None, ["red", "green", "blue", "white"]),
    ({"offset": [0.5, 0]}, ["green", "red", "white", "blue"]),
    ({"offset": [0, 0.5]}, ["blue", "white", "red", "green"]),
    ({"rotation": math.pi / 2}, ["blue", "red", "white", "green"]),      # (u, v) ↦ (v, −u)
    ({"scale": [1, -1]}, ["blue", "white", "red", "green"]),
    ({"offset": [0.5, 0], "rotation": math.pi / 2}, ["white", "green", "blue", "red"]),
    ({"rotation": math.pi / 2, "scale": [1, 0.5]}, ["blue", "red", "blue", "red"]),
])
def test_texture_transform_renders_as_gltf_draws_it(tmp_path, transform, quarters):
    sc = raytrace.load_scene(textured_quad(transform).write(tmp_path / "q.glb"))
    img = raytrace.render(sc, width=20, height=20, spp=1).image
    assert [dominant(img[y, x]) for y, x in ((5, 5), (5, 15), (15, 5), (15, 15))] == quarters   # TL, TR, BL, BR


def test_texture_transform_texcoord_is_warned(tmp_path):
    sc = raytrace.load_scene(textured_quad({"offset": [0.5, 0], "texCoord": 1}).write(tmp_path / "q.glb"))
    assert "texCoord other than 0" in sc.warnings[0]
    tex = sc.textures[sc.materials[0].kd_tex]
    uv = np.array([[0.25, 0.75]])                 # glTF (0.25, 0.25): the top-left quarter, moved by ½ in u
    np.testing.assert_allclose(textures.sample(tex, uv), [[0, 1, 0]])


@pytest.mark.parametrize("clip, seen", [({"znear": 1.0, "zfar": 10.0}, True), ({"znear": 6.0}, False),
                                        ({"znear": 1.0, "zfar": 4.0}, False)])
@pytest.mark.parametrize("kind, lens", [("perspective", {"yfov": 1.0, "aspectRatio": 1.0}),
                                        ("orthographic", {"xmag": 1.0, "ymag": 1.0})])
def test_znear_and_zfar_are_the_clip_depths(tmp_path, clip, seen, kind, lens):
    # the quad lies 5 in front of the camera: seen only between the clip depths
    cam = {"type": kind, kind: {**lens, **clip}}
    sc = raytrace.load_scene(textured_quad(camera=cam).write(tmp_path / "q.glb"))
    assert sc.camera.near == clip["znear"] and sc.camera.far == clip.get("zfar", math.inf)
    assert not any("znear" in w for w in sc.warnings)
    img = raytrace.render(sc, width=8, height=8, spp=1).image
    assert (img[4, 4].sum() > 0.05) == seen
