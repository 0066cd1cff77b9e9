"""Per-vertex and per-face colours multiply k_d: inline keys, PLY and OBJ files, and the radiosity
pass's patch reflectance."""
import struct

import numpy as np
import pytest
import trimesh

import radiosity
import raytrace
from conftest import pixel_camera
from raytrace.numerics import srgb_decode

TRI = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
LIGHT = [{"type": "directional", "direction": [0, 0, -1], "intensity": np.pi}]   # radiance = k_d × colour


def at(point, obj, kd=0.8):
    cam = pixel_camera()
    cam["position"] = [point[0], point[1], 5]
    cam["look_at"] = [point[0], point[1], 0]
    return {"camera": cam, "lights": LIGHT, "materials": {"m": {"kd": kd}}, "objects": [obj]}


def pixel(d):
    return raytrace.render(d, width=1, height=1, spp=1).image[0, 0]


def test_vertex_colours_interpolate_with_barycentrics():
    # at barycentrics (0.5, 0.25, 0.25) of red, green, blue corners: colour (0.5, 0.25, 0.25)
    obj = {"type": "mesh", "material": "m", "vertices": TRI, "faces": [[0, 1, 2]],
           "colors": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    np.testing.assert_allclose(pixel(at((0.25, 0.25), obj)), 0.8 * np.array([0.5, 0.25, 0.25]), rtol=1e-5)
    obj["colors"] = [[1, 1, 1]] * 3
    np.testing.assert_allclose(pixel(at((0.25, 0.25), obj)), 0.8, rtol=1e-6)


def test_face_colours_are_flat_per_face():
    quad = {"type": "mesh", "material": "m", "vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
            "faces": [[0, 1, 2], [0, 2, 3]], "face_colors": [[1, 0.5, 0], [0, 0.25, 1]]}
    np.testing.assert_allclose(pixel(at((0.8, 0.2), quad, kd=1.0)), [1, 0.5, 0], rtol=1e-6)
    np.testing.assert_allclose(pixel(at((0.2, 0.8), quad, kd=1.0)), [0, 0.25, 1], rtol=1e-6)


def test_ambient_follows_the_coloured_kd():
    obj = {"type": "mesh", "material": "m", "vertices": TRI, "faces": [[0, 1, 2]], "colors": [[0.5, 0.5, 0.5]] * 3}
    d = at((0.25, 0.25), obj)
    d["lights"], d["ambient"] = [], 1.0
    np.testing.assert_allclose(pixel(d), 0.4, rtol=1e-6)


def test_ply_vertex_colours_are_srgb_decoded(tmp_path):
    m = trimesh.Trimesh(TRI, [[0, 1, 2]], vertex_colors=[[255, 128, 0, 255]] * 3, process=False)
    m.export(tmp_path / "t.ply")
    obj = {"type": "mesh", "material": "m", "file": str(tmp_path / "t.ply")}
    expect = 0.8 * srgb_decode(np.array([255, 128, 0]) / 255.0)
    np.testing.assert_allclose(pixel(at((0.25, 0.25), obj)), expect, rtol=1e-5)


QUAD_V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
QUAD_F = [[0, 1, 2], [0, 2, 3]]
FACE_RGB = [[255, 128, 0], [0, 64, 255]]


def face_coloured_ply(encoding: str) -> bytes:
    """The unit quad's two triangles, each with its own uchar red, green, blue (written here, not by trimesh)."""
    head = (f"ply\nformat {encoding} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 2\nproperty list uchar int vertex_indices\nproperty uchar red\nproperty uchar green\n"
            "property uchar blue\nend_header\n").encode()
    if encoding == "ascii":
        return head + "".join(" ".join(map(str, v)) + "\n" for v in QUAD_V).encode() + "".join(
            f"3 {' '.join(map(str, f))} {' '.join(map(str, c))}\n" for f, c in zip(QUAD_F, FACE_RGB)).encode()
    body = b"".join(struct.pack("<3f", *v) for v in QUAD_V)
    return head + body + b"".join(struct.pack("<B3i3B", 3, *f, *c) for f, c in zip(QUAD_F, FACE_RGB))


@pytest.mark.parametrize("encoding", ["ascii", "binary_little_endian"])
def test_ply_face_colours_are_flat_per_face_and_srgb_decoded(tmp_path, encoding):
    # trimesh.load would need scipy for face colours; the PLY is read through trimesh's parser
    (tmp_path / "q.ply").write_bytes(face_coloured_ply(encoding))
    obj = {"type": "mesh", "material": "m", "file": str(tmp_path / "q.ply")}
    expect = srgb_decode(np.array(FACE_RGB) / 255.0)
    np.testing.assert_allclose(pixel(at((0.8, 0.2), obj, kd=1.0)), expect[0], rtol=1e-5)
    np.testing.assert_allclose(pixel(at((0.2, 0.8), obj, kd=1.0)), expect[1], rtol=1e-5)


def test_obj_vertex_colours(tmp_path):
    (tmp_path / "t.obj").write_text("v 0 0 0 1 0.5 0\nv 1 0 0 1 0.5 0\nv 0 1 0 1 0.5 0\nf 1 2 3\n")
    sc = raytrace.load_scene(str(tmp_path / "t.obj"))
    np.testing.assert_allclose(sc.objects[0].colors, [srgb_decode(np.array([1, 0.5, 0]))] * 3, rtol=1e-12)
    assert not any("colour" in w for w in sc.warnings)


def test_no_colours_no_effect():
    obj = {"type": "mesh", "material": "m", "vertices": TRI, "faces": [[0, 1, 2]]}
    from raytrace.render.effects import plan
    assert not plan(raytrace.load_scene(at((0.25, 0.25), obj)), 1, 1).decisions["vertex_colors"].on
    obj["colors"] = [[1, 1, 1]] * 3
    assert plan(raytrace.load_scene(at((0.25, 0.25), obj)), 1, 1).decisions["vertex_colors"].on


@pytest.mark.parametrize("extra,message", [
    ({"colors": [[1, 0, 0]] * 2}, r"objects\[0\].colors: 2 colours for 3 vertices"),
    ({"colors": [[1, 0, 2]] * 3}, r"objects\[0\].colors: colour 0 \[1.0, 0.0, 2.0\] is outside \[0, 1\]"),
    ({"colors": "red"}, r"objects\[0\].colors: expected a list of \[r, g, b\] colours"),
    ({"face_colors": [[1, 0, 0]] * 2}, r"objects\[0\].face_colors: 2 colours for 1 faces"),
    ({"colors": [[1, 0, 0]] * 3, "face_colors": [[1, 0, 0]]}, "give either colors"),
])
def test_bad_colours(extra, message):
    obj = {"type": "mesh", "material": "m", "vertices": TRI, "faces": [[0, 1, 2]], **extra}
    with pytest.raises(raytrace.SceneError, match=message):
        raytrace.load_scene(at((0.25, 0.25), obj))


def test_colours_only_on_meshes():
    with pytest.raises(raytrace.SceneError, match=r"objects\[0\].colors: only meaningful on a type = \"mesh\""):
        raytrace.load_scene(at((0, 0), {"type": "quad", "material": "m", "colors": [[1, 1, 1]] * 4}))


def test_radiosity_patches_take_the_mean_colour():
    # a floor coloured 0.5 everywhere with k_d 0.8 reflects as one of k_d 0.4: the same radiosity
    floor = [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]
    wall = {"name": "wall", "type": "quad", "material": "w", "size": [2, 2],
            "transforms": [{"translate": [0, 1, -1]}]}

    def scene(kd, colors):
        obj = {"name": "floor", "type": "mesh", "material": "f", "vertices": floor, "faces": [[0, 2, 1], [0, 3, 2]]}
        if colors is not None:
            obj["colors"] = colors
        return {"camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0]},
                "lights": [{"type": "point", "position": [0, 1.5, 0.5], "intensity": 3.0}],
                "materials": {"f": {"kd": kd}, "w": {"kd": 0.7}}, "objects": [obj, wall]}
    a = radiosity.solve(raytrace.load_scene(scene(0.8, [[0.5] * 3] * 4)), max_patch_area=0.1)
    b = radiosity.solve(raytrace.load_scene(scene(0.4, None)), max_patch_area=0.1)
    np.testing.assert_allclose(a.rho, b.rho, rtol=1e-12)
    np.testing.assert_allclose(a.B, b.B, rtol=1e-9)
    # a red-to-blue ramp: each patch's reflectance is k_d × the colour at its centroid
    ramp = [[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 0, 1]]   # z = -1 red, z = +1 blue
    c = radiosity.solve(raytrace.load_scene(scene(0.8, ramp)), max_patch_area=0.1)
    floor_patches = c.patches.object == 0
    z = c.patches.centroid[floor_patches, 2]
    np.testing.assert_allclose(c.rho[floor_patches, 0], 0.8 * (1 - z) / 2, atol=1e-9)
    np.testing.assert_allclose(c.rho[floor_patches, 2], 0.8 * (1 + z) / 2, atol=1e-9)


def test_trimesh_face_colours():
    # a trimesh with face colours in an object dict (8-bit sRGB, as trimesh holds them)
    quad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]],
                           face_colors=[[255, 0, 0, 255], [0, 0, 255, 255]], process=False)
    obj = {"type": "mesh", "material": "m", "mesh": quad}
    sc = raytrace.load_scene(at((0.8, 0.2), obj, kd=1.0))
    assert len(sc.objects[0].vertices) == 6          # each face on its own vertices
    np.testing.assert_allclose(pixel(at((0.8, 0.2), obj, kd=1.0)), [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(pixel(at((0.2, 0.8), obj, kd=1.0)), [0, 0, 1], atol=1e-6)


@pytest.mark.parametrize("per_face", [False, True])
def test_a_trimesh_loaded_whole_keeps_its_colours_srgb_decoded(per_face):
    # load_scene(Trimesh) reads it through a glTF export: its 8-bit sRGB colours are decoded as in
    # an object dict (not taken as glTF's linear COLOR_0), and face colours are not dropped
    quad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    if per_face:
        quad.visual.face_colors = [[200, 50, 0, 255], [0, 50, 200, 255]]
    else:
        quad.visual.vertex_colors = [[200, 50, 0, 255]] * 4
    sc = raytrace.load_scene(quad)
    assert not any("colour" in w for w in sc.warnings)
    o = sc.objects[0]
    first = srgb_decode(np.array([200, 50, 0]) / 255.0)
    np.testing.assert_allclose(o.colors[o.faces[0]], [first] * 3, rtol=1e-6)
    if per_face:
        np.testing.assert_allclose(o.colors[o.faces[1]], [srgb_decode(np.array([0, 50, 200]) / 255.0)] * 3, rtol=1e-6)
    assert quad.visual.kind == ("face" if per_face else "vertex")   # the caller's mesh is left as it was
