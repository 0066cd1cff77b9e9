"""Texture coordinates on every primitive: orientation read back from renders, split seams, creases,
the texture transform (scale, rotation, offset), and the faceted primitives."""
import os

import numpy as np
import pytest
from PIL import Image

import raytrace
from raytrace import SceneError
from raytrace.scene import primitives, textures

LIGHT_FROM_X = [{"type": "directional", "direction": [-1, 0, 0], "intensity": np.pi}]
RED, GREEN, BLUE, WHITE = (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)


def quadrants(path, tl=RED, tr=GREEN, bl=BLUE, br=WHITE, n=16):
    """An n×n image: its top-left quarter `tl`, top-right `tr`, bottom-left `bl`, bottom-right `br`."""
    px = np.zeros((n, n, 3), np.uint8)
    h = n // 2
    px[:h, :h], px[:h, h:], px[h:, :h], px[h:, h:] = tl, tr, bl, br
    Image.fromarray(px).save(path)
    return path.name


def dominant(c):
    """The quadrant colour a linear RGB pixel shows."""
    c = np.asarray(c) / max(float(np.max(c)), 1e-9)
    if min(c) > 0.8:
        return "white"
    return ("red", "green", "blue")[int(np.argmax(c))]


def normalize_rows(a):
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def sphere_scene(obj, material, position=(5, 0, 0), lights=LIGHT_FROM_X):
    return {"camera": {"type": "orthographic", "position": list(position), "look_at": [0, 0, 0], "up": [0, 0, 1],
                       "view_height": 2.2},
            "lights": lights, "materials": {"m": material}, "objects": [dict(obj, material="m")]}


@pytest.mark.parametrize("kind", ["uv_sphere", "icosphere", "cylinder"])
def test_texture_reads_as_drawn_seen_from_outside(tmp_path, kind):
    # seen from +x with +z up, u = ½ faces the camera: the image's four quarters land where drawn
    name = quadrants(tmp_path / "q.png")
    obj = {"type": kind, "smooth": False}
    if kind == "cylinder":
        obj["height"] = 2.0
    img = raytrace.render(raytrace.load_scene(sphere_scene(obj, {"kd_texture": name}), base_dir=str(tmp_path)),
                          width=40, height=40, spp=1).image
    at = {"top-left": img[12, 15], "top-right": img[12, 25], "bottom-left": img[28, 15], "bottom-right": img[28, 25]}
    assert {k: dominant(v) for k, v in at.items()} == {"top-left": "red", "top-right": "green",
                                                        "bottom-left": "blue", "bottom-right": "white"}


@pytest.mark.parametrize("kind", ["uv_sphere", "icosphere"])
def test_no_seam_on_the_wrap_meridian(tmp_path, kind):
    # red everywhere but a green band around u = ½ (the side facing +x): from −x, where the meridian
    # u = 0 → 1 runs, a face interpolating across the whole texture would show the green band
    px = np.full((8, 64, 3), RED, np.uint8)
    px[:, 28:36] = GREEN
    Image.fromarray(px).save(tmp_path / "band.png")
    sc = raytrace.load_scene(sphere_scene({"type": kind}, {"kd_texture": "band.png"}, position=(-5, 0, 0),
                                          lights=[{"type": "directional", "direction": [1, 0, 0], "intensity": np.pi}]),
                             base_dir=str(tmp_path))
    img = raytrace.render(sc, width=64, height=64, spp=1).image
    lit = img.sum(-1) > 0.05
    assert lit.sum() > 1500
    assert np.all(img[lit][:, 1] < 0.02 * img[lit][:, 0])   # no green anywhere on the visible half
    o = sc.objects[0]
    assert np.ptp(o.uvs[o.faces][..., 0], axis=1).max() < 0.5   # no face spans the meridian


def test_every_primitive_has_uvs_and_takes_a_texture():
    objs = [{"type": k} for k in ("quad", "box", "uv_sphere", "icosphere", "cylinder", "cone", "torus",
                                  "tetrahedron", "octahedron", "pyramid")]
    objs.append({"type": "polygons", "polygons": [[[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]]]})
    objs.append({"type": "bezier", "file": os.path.join(os.path.dirname(raytrace.scenes.path("teapot")), "teapot.bpt"),
                 "resolution": 2})
    objs.append({"type": "bezier_curve", "points": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 1]], "radius": 0.1})
    sc = raytrace.load_scene({"camera": {"position": [0, 0, 9], "look_at": [0, 0, 0]},
                              "materials": {"m": {"kd_texture": "checker"}},
                              "objects": [dict(o, material="m", name=f"o{i}") for i, o in enumerate(objs)]})
    for o in sc.objects:
        assert o.uvs is not None and o.uvs.shape == (len(o.vertices), 2), o.kind
        assert np.all(np.isfinite(o.uvs)) and o.uvs.min() >= -1e-9 and o.uvs.max() <= 1.2, o.kind


def test_box_uvs_per_face():
    v, f, n, uv = primitives.box([2.0, 3.0, 4.0])
    assert len(v) == 24   # four corners per face: no face shares a vertex with another
    for axis in range(3):
        for sign in (-1, 1):
            corners = np.flatnonzero(np.abs(n[:, axis] - sign) < 1e-12)
            assert len(corners) == 4   # each face's own four corners span the texture
            np.testing.assert_allclose(np.sort(uv[corners], axis=0), [[0, 0], [0, 0], [1, 1], [1, 1]])
    # the face facing +z, seen from +z with +y up: u along +x, v along +y
    front = np.abs(n[:, 2] - 1) < 1e-12
    np.testing.assert_allclose(uv[front], (v[front][:, :2] + [1.0, 1.5]) / [2.0, 3.0])


def test_polygon_uv_axes_are_a_planar_projection():
    sc = raytrace.load_scene({"camera": {"position": [0, 0, 9], "look_at": [0, 0, 0]},
                              "materials": {"m": {"kd_texture": "checker"}},
                              "objects": [{"type": "polygons", "material": "m", "uv_axes": [[0.5, 0, 0], [0, 0, -0.25]],
                                           "polygons": [[[0, 0, 0], [4, 0, 0], [4, 0, -8], [0, 0, -8]]]}]})
    o = sc.objects[0]
    np.testing.assert_allclose(o.uvs, [[0, 0], [2, 0], [2, 2], [0, 2]])
    with pytest.raises(SceneError, match=r"objects\[0\]\.uv_axes: the two axes are parallel"):
        raytrace.load_scene({"camera": {"position": [0, 0, 9], "look_at": [0, 0, 0]}, "materials": {"m": {}},
                             "objects": [{"type": "polygons", "material": "m", "uv_axes": [[1, 0, 0], [2, 0, 0]],
                                          "polygons": [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]}]})


@pytest.mark.parametrize("kind", ["cylinder", "cone"])
def test_smooth_cylinder_and_cone_keep_the_rim_crease(kind):
    v, f, n, uv = getattr(primitives, kind)(1.0, 2.0, 32)
    fn = primitives.face_normals(v, f)
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    # every corner's normal is within half a section of its face's: no cap normal averaged with the
    # side's (the old shared rim vertices had normals 45° off both)
    cos = np.einsum("fkc,fc->fk", n[f], fn)
    assert cos.min() > np.cos(np.radians(360 / 32 / 2 + 0.5))
    caps = np.abs(fn[:, 2]) > 0.999
    assert not set(f[caps].ravel()) & set(f[~caps].ravel())


def test_texture_rotation_and_offset(tmp_path):
    # a quad (u along x, v along y) with the quarters image: rotated 90° counter-clockwise the
    # top-left (red) quarter goes to the bottom-left; offset by ½ in u the left half shows the right
    name = quadrants(tmp_path / "q.png")
    light = [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}]

    def look(**mat):
        sc = {"camera": {"type": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0], "view_height": 1.0},
              "lights": light, "materials": {"m": {"kd_texture": name, **mat}}, "objects": [{"type": "quad", "material": "m"}]}
        img = raytrace.render(raytrace.load_scene(sc, base_dir=str(tmp_path)), width=20, height=20, spp=1).image
        return [dominant(img[y, x]) for y, x in ((5, 5), (5, 15), (15, 5), (15, 15))]   # TL, TR, BL, BR
    assert look() == ["red", "green", "blue", "white"]
    assert look(texture_rotation=90) == ["green", "white", "red", "blue"]
    assert look(texture_offset=[0.5, 0]) == ["green", "red", "white", "blue"]
    assert look(texture_scale=[-1, 1]) == ["green", "red", "white", "blue"]   # mirrored in u


def test_host_sampling_matches_the_uv_transform():
    tex = textures.Texture(np.arange(12.0).reshape(2, 6, 1).repeat(3, -1), textures.WRAP_REPEAT, True,
                           np.array([2.0, 1.0]), "t", np.array([0.25, 0.0]), 90.0)
    # lookup = R(−90°)·(2u, v) + (¼, 0) = (v + ¼, −2u)
    uv = np.array([[0.1, 0.3], [0.2, 0.7]])
    st = np.stack([uv[:, 1] + 0.25, -2 * uv[:, 0]], 1)
    want = tex.texels[(np.floor(st[:, 1] * 2).astype(int)) % 2, np.floor(st[:, 0] * 6).astype(int) % 6]
    np.testing.assert_allclose(textures.sample(tex, uv), want)


def test_faceted_primitives():
    v, f, n, uv = primitives.tetrahedron(2.0)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 2.0)
    assert len(f) == 4 and len(v) == 12
    v, f, n, uv = primitives.octahedron(1.5)
    assert len(f) == 8 and np.allclose(np.abs(v).max(0), 1.5)
    v, f, n, uv = primitives.pyramid([2.0, 4.0], 3.0)
    assert len(f) == 6
    np.testing.assert_allclose([v.min(0), v.max(0)], [[-1, -2, 0], [1, 2, 3]])
    for make in (lambda: primitives.tetrahedron(1.0), lambda: primitives.octahedron(1.0),
                 lambda: primitives.pyramid([1.0, 1.0], 1.0)):
        v, f, n, uv = make()
        fn = primitives.face_normals(v, f)
        centroid = v[f].mean(1) - v.mean(0)
        assert np.all(np.einsum("fc,fc->f", fn, centroid) > 0)            # faces point out
        assert np.allclose(np.einsum("fkc,fc->fk", n[f], fn / np.linalg.norm(fn, axis=1, keepdims=True)), 1)  # flat
    with pytest.raises(SceneError, match=r"objects\[0\]\.base: a pyramid needs"):
        raytrace.load_scene({"camera": {"position": [0, 0, 9], "look_at": [0, 0, 0]}, "materials": {"m": {}},
                             "objects": [{"type": "pyramid", "material": "m", "base": [1, 0]}]})


def test_the_gallery_scene_of_the_docs_loads():
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                        "docs", "img", "primitives.toml")
    sc = raytrace.load_scene(path)
    kinds = {o.kind for o in sc.objects}
    assert {"box", "cylinder", "cone", "torus", "uv_sphere", "icosphere", "tetrahedron",
                "octahedron", "pyramid", "bezier_curve", "quad", "polygons"} == kinds
    displaced = next(o for o in sc.objects if o.name == "displaced")
    assert len(displaced.faces) == 2 * 64 * 64 and np.ptp(displaced.vertices[:, 1]) == pytest.approx(0.15)


@pytest.mark.parametrize("make", [lambda: primitives.icosphere(1.0, 0), lambda: primitives.icosphere(1.0, 1),
                                  lambda: primitives.icosphere(1.0, 3), lambda: primitives.torus(1.0, 0.3, 7, 5),
                                  lambda: primitives.cylinder(1.0, 2.0, 7), lambda: primitives.cone(1.0, 2.0, 9)])
def test_seam_cut_keeps_uvs_in_zero_one(make):
    # faces the meridian crosses inside (no vertex on it: an icosphere's, those of odd sections)
    # are cut where u = 1: every corner in [0, 1], no side face spanning the meridian (the caps'
    # disks span 0..1), the surface unchanged and closed (a cap's rim edge split where the side's is)
    v, f, n, uv = make()
    assert uv.min() >= 0.0 and uv.max() <= 1.0
    side = np.abs(normalize_rows(primitives.face_normals(v, f))[:, 2]) < 0.999
    assert np.ptp(uv[f[side]][..., 0], axis=1).max() < 0.5
    area = np.linalg.norm(primitives.face_normals(v, f), axis=1) / 2
    assert area.min() > 0
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, pos = primitives.unique_rows(v)            # edges between positions, not vertices
    _, count = np.unique(np.sort(pos[edges], axis=1), axis=0, return_counts=True)
    assert np.all(count == 2)                     # closed, no T-junction where a face was cut
    # u ∈ {0, 1} only near the meridian (the cut follows the interpolated u, not the exact longitude)
    on_side = np.zeros(len(v), bool)
    on_side[f[side]] = True
    seam = on_side & ((uv[:, 0] == 0) | (uv[:, 0] == 1)) & (np.hypot(v[:, 0], v[:, 1]) > 1e-9)
    lon = 0.5 + np.arctan2(v[seam, 1], v[seam, 0]) / (2 * np.pi)
    assert seam.sum() >= 2 and np.all(np.minimum(lon, 1 - lon) < 0.03)


def test_icosphere_seam_reads_a_clamped_texture_across_the_meridian(tmp_path):
    # u < ⅛ blue, u > ⅞ green, red between, clamped; seen from −x, where the meridian runs down the
    # middle: east of it (image right, y < 0) u is just above 0, west just below 1. A face running
    # past u = 1 reads the clamped edge (green) on the east side
    px = np.full((8, 64, 3), RED, np.uint8)
    px[:, :8], px[:, 56:] = BLUE, GREEN
    Image.fromarray(px).save(tmp_path / "edges.png")
    sc = raytrace.load_scene(sphere_scene({"type": "icosphere", "subdivisions": 1}, {"kd_texture": "edges.png",
                                          "texture_wrap": "clamp"}, position=(-5, 0, 0),
                                          lights=[{"type": "directional", "direction": [1, 0, 0], "intensity": np.pi}]),
                             base_dir=str(tmp_path))
    img = raytrace.render(sc, width=64, height=64, spp=1).image
    band = img[np.r_[7:13, 51:57]]                # 0.64 < |z| < 0.85: the faces (at subdivisions 1) the meridian cuts
    west, east = band[:, 23:30].reshape(-1, 3), band[:, 34:41].reshape(-1, 3)
    assert {dominant(c) for c in west} == {"green"} and {dominant(c) for c in east} == {"blue"}
