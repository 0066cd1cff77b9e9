"""Imported scenes in TOML (type = "scene"), units, Python objects, and glTF ≡ TOML renders."""
import math

import numpy as np
import pytest
import trimesh

import raytrace
from raytrace import SceneError
from raytrace.scene.model import shipped_scene
from gltf_files import QUAD_F, QUAD_V, Gltf

TOML_HEAD = """
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]

[materials.mine]
kd = [0.1, 0.2, 0.3]
"""


def room(tmp_path, emissive=False):
    g = Gltf()
    red = g.add("materials", {"name": "Red", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0, 0, 1],
                                                                      "metallicFactor": 0}})
    glow = g.add("materials", {"name": "Glow", "emissiveFactor": [1, 1, 1]})
    g.node(mesh=g.mesh(QUAD_V, QUAD_F, material=red), name="wall")
    g.node(mesh=g.mesh(QUAD_V, QUAD_F, material=glow), name="lamp", translation=[0, 0, 1])
    g.node(extensions={"KHR_lights_punctual": {"light": g.light(type="point", intensity=math.pi)}},
           translation=[0, 0, 2])
    return g.write(tmp_path / "room.glb")


def test_toml_includes_a_gltf_with_transforms_and_overrides(tmp_path):
    room(tmp_path)
    (tmp_path / "s.toml").write_text(TOML_HEAD + """
[[objects]]
name = "room"
type = "scene"
file = "room.glb"
transforms = [{ translate = [10, 0, 0] }]
materials = { "Red" = "mine" }

[[objects]]
type = "box"
material = "mine"
""")
    sc = raytrace.load_scene(tmp_path / "s.toml")
    names = [o.name for o in sc.objects]
    assert names == ["room/wall", "room/lamp", "object1"]
    wall = sc.objects[0]
    assert sc.materials[wall.material].name == "mine"
    np.testing.assert_allclose(wall.vertices, np.asarray(QUAD_V) + [10, 0, 0])
    lamp = sc.objects[1]
    assert sc.materials[lamp.material].name == "room/Glow"
    kinds = sorted((x.kind, x.object) for x in sc.lights)
    assert kinds == [("area", "room/lamp"), ("point", None)]
    point = next(x for x in sc.lights if x.kind == "point")
    np.testing.assert_allclose(point.position, [10, 0, 2])
    np.testing.assert_allclose(point.intensity, math.pi)   # candela → W/sr as it is
    assert sc.unit == ""


def test_units_convert_included_files(tmp_path):
    room(tmp_path)
    (tmp_path / "s.toml").write_text('unit = "mm"\n' + TOML_HEAD + """
[[objects]]
type = "scene"
file = "room.glb"
""")
    sc = raytrace.load_scene(tmp_path / "s.toml")
    assert sc.unit == "mm"
    np.testing.assert_allclose(np.abs(sc.objects[0].vertices).max(), 1000)
    point = next(x for x in sc.lights if x.kind == "point")
    np.testing.assert_allclose(point.position, [0, 0, 2000])
    np.testing.assert_allclose(point.intensity, math.pi * 1e6)   # lit as in the file: I/d² unchanged


@pytest.mark.parametrize("extra,match", [
    ('unit = "furlong"\n', r"unit: 'furlong' is not one of m, cm, mm"),
])
def test_unit_is_checked(tmp_path, extra, match):
    (tmp_path / "s.toml").write_text(extra + TOML_HEAD + '[[objects]]\ntype = "box"\nmaterial = "mine"\n')
    with pytest.raises(SceneError, match=match):
        raytrace.load_scene(tmp_path / "s.toml")


@pytest.mark.parametrize("obj,match", [
    ('file = "room.glb"\ncolour = 1', r"objects\[0\].colour: unknown key 'colour'"),
    ('file = "nope.glb"', r"objects\[0\].file: no such file"),
    ('file = "room.glb"\nmaterials = { "Blue" = "mine" }', r"objects\[0\].materials.Blue: '.*room.glb' has no material 'Blue' \(it has: Red, Glow\)|has no material 'Blue'"),
    ('file = "room.glb"\nmaterials = { "Red" = "nope" }', r"objects\[0\].materials.Red: unknown material 'nope'"),
])
def test_include_errors(tmp_path, obj, match):
    room(tmp_path)
    (tmp_path / "s.toml").write_text(TOML_HEAD + '[[objects]]\ntype = "scene"\n' + obj + "\n")
    with pytest.raises(SceneError, match=match):
        raytrace.load_scene(tmp_path / "s.toml")


def test_trimesh_objects_in_python(tmp_path):
    box = trimesh.creation.box()
    sc = raytrace.load_scene(box)
    assert sc.triangle_count == 12 and sc.source == "<trimesh.Trimesh>"
    two = trimesh.Scene()
    two.add_geometry(box, node_name="a")
    two.add_geometry(trimesh.creation.icosphere(1), node_name="b", transform=trimesh.transformations.translation_matrix([3, 0, 0]))
    sc = raytrace.load_scene(two)
    assert sc.triangle_count == 12 + 80 and sc.bounds[1][0] == pytest.approx(4)
    d = {"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]}, "materials": {"m": {"kd": 0.5}},
         "objects": [{"type": "mesh", "mesh": box, "material": "m"}]}
    assert raytrace.load_scene(d).triangle_count == 12
    d["objects"][0]["mesh"] = "box"
    with pytest.raises(SceneError, match=r"objects\[0\].mesh: expected a trimesh.Trimesh"):
        raytrace.load_scene(d)


def test_trimesh_face_colours_need_no_scipy():
    b = trimesh.creation.box()
    b.visual.face_colors = [200, 50, 50, 255]
    sc = raytrace.load_scene(b)
    assert sc.triangle_count == 12 and sc.objects[0].colors is not None


def test_shipped_scene_names():
    from raytrace import scenes
    assert scenes.path("spheres") == shipped_scene("spheres.toml")
    assert "cornell_box" in scenes.names()
    with pytest.raises(SceneError, match="no shipped scene 'nope'"):
        scenes.path("nope")


def test_gltf_and_toml_render_the_same(tmp_path):
    """The same quad, material, camera and light written both ways give the same image."""
    g = Gltf()
    mat = g.add("materials", {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 0.25, 1],
                                                       "metallicFactor": 0, "roughnessFactor": 0.5}})
    v = np.asarray(QUAD_V, float) * 2
    g.node(mesh=g.mesh(v, QUAD_F, material=mat), name="quad")
    g.add("cameras", {"type": "perspective", "perspective": {"yfov": math.radians(40), "aspectRatio": 4 / 3, "znear": 0.1}})
    g.node(camera=0, translation=[0, 0, 6])
    g.node(extensions={"KHR_lights_punctual": {"light": g.light(type="point", intensity=20)}},
           translation=[1, 2, 3])
    metal = g.add("materials", {"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.8, 0.7, 1], "roughnessFactor": 0}})
    g.node(mesh=g.mesh(np.asarray(QUAD_V, float) * 0.5, QUAD_F, material=metal), name="mirror", translation=[0, 0, 1])
    g.node(extensions={"KHR_lights_punctual": {"light": g.light(
        type="spot", intensity=30, spot={"innerConeAngle": math.radians(10), "outerConeAngle": math.radians(20)})}},
        translation=[-1, 0, 4])
    sg = raytrace.load_scene(g.write(tmp_path / "quad.glb"))
    m = sg.materials[0]
    toml = f"""
[camera]
position = [0, 0, 6]
look_at = [0, 0, 5]
fov = 40
[materials.m]
kd = [0.8, 0.5, 0.25]
ks = {float(m.ks[0])!r}
shininess = {float(m.shininess)!r}
kr = {float(m.kr[0])!r}
[[lights]]
type = "point"
position = [1, 2, 3]
intensity = 20
[materials.metal]
kd = 0
kr = [0.9, 0.8, 0.7]
[[lights]]
type = "spot"
position = [-1, 0, 4]
direction = [0, 0, -1]
inner_angle = 10
outer_angle = 20
intensity = 30
[[objects]]
type = "polygons"
material = "m"
polygons = [[[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]]]
[[objects]]
type = "polygons"
material = "metal"
polygons = [[[-0.5, -0.5, 1], [0.5, -0.5, 1], [0.5, 0.5, 1], [-0.5, 0.5, 1]]]
"""
    (tmp_path / "quad.toml").write_text(toml)
    st = raytrace.load_scene(tmp_path / "quad.toml")
    np.testing.assert_allclose(m.ks, 0.04 * 0.75) and np.testing.assert_allclose(m.kr, 0.04 * 0.25)
    a = raytrace.render(sg, width=32, height=24, spp=1, device="cpu").image
    b = raytrace.render(st, width=32, height=24, spp=1, device="cpu").image
    assert a.max() > 0.05
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_command_lines_take_gltf_and_obj(tmp_path, capsys, valid_gltf):
    """raytrace render/info and radiosity bake load a .glb (and an .obj) as the whole scene."""
    from radiosity.tools.cli import main as radiosity_main
    from raytrace.tools.cli import main as raytrace_main
    path = room(tmp_path)
    assert raytrace_main(["info", path]) == 0
    assert "room" not in capsys.readouterr().err   # the scene has a light: no default-light note
    assert raytrace_main(["render", path, "-o", str(tmp_path / "r.png"), "--width", "16", "--height", "12",
                          "--spp", "1", "--device", "cpu", "-q"]) == 0
    assert (tmp_path / "r.png").is_file()
    assert radiosity_main(["bake", path, "-o", str(tmp_path / "b.glb"), "--max-patch-area", "4",
                           "--device", "cpu", "-q"]) == 0
    assert (tmp_path / "b.npz").is_file()
    valid_gltf(tmp_path / "b.glb")   # a bake of a glTF scene is itself valid glTF
    trimesh.creation.box().export(tmp_path / "box.obj")
    assert raytrace_main(["info", str(tmp_path / "box.obj")]) == 0
    assert raytrace_main(["info", str(tmp_path / "missing.glb")]) == 2


def test_toml_includes_an_obj(tmp_path):
    (tmp_path / "t.mtl").write_text("newmtl Glass\nKd 1 1 1\nNi 1.5\nillum 4\nnewmtl Clay\nKd 0.5 0.5 0.5\n")
    (tmp_path / "t.obj").write_text("mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                                    "usemtl Glass\nf 1 2 3\nusemtl Clay\nf 2 4 3\n")
    (tmp_path / "s.toml").write_text('unit = "mm"\n' + TOML_HEAD + """
[[objects]]
name = "t"
type = "scene"
file = "t.obj"
transforms = [{ scale = 2 }]
materials = { "Glass" = "mine" }
""")
    sc = raytrace.load_scene(tmp_path / "s.toml")
    assert [(o.name, sc.materials[o.material].name) for o in sc.objects] == [("t/Glass", "mine"), ("t/Clay", "t/Clay")]
    np.testing.assert_allclose(sc.bounds, [[0, 0, 0], [2, 2, 0]])   # OBJ has no unit: not converted
