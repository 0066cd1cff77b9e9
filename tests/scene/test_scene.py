"""Scene loading: formats, primitives, transforms, colours, and one-line errors."""
import math

import numpy as np
import pytest
import trimesh

import raytrace
from raytrace import SceneError
from raytrace.scene.model import shipped_scene
from conftest import mesh_scene

BASE = {"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]}, "materials": {"m": {"kd": 0.5}}}


def scene_with(obj=None, **top):
    d = {k: (v.copy() if isinstance(v, dict) else v) for k, v in BASE.items()}
    d["objects"] = [obj or {"type": "box", "material": "m"}]
    d.update(top)
    return d


@pytest.mark.parametrize("name", ["cornell_box.toml", "cornell_box_classic.toml", "spheres.toml"])
def test_shipped_scenes_load(name):
    sc = raytrace.load_scene(shipped_scene(name))
    assert sc.triangle_count > 0 and sc.lights


def test_cornell_box_matches_the_measured_data():
    sc = raytrace.load_scene(shipped_scene("cornell_box_classic.toml"))
    names = {o.name for o in sc.objects}
    assert {"floor", "ceiling", "back_wall", "red_wall", "green_wall", "light_panel", "short_block", "tall_block"} <= names
    np.testing.assert_allclose(sc.bounds, [[0, 0, 0], [556, 548.8, 559.2]])
    floor = next(o for o in sc.objects if o.name == "floor")
    # counter-clockwise seen from inside: the floor faces up
    tri = floor.vertices[floor.faces[0]]
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    assert n[1] > 0


@pytest.mark.parametrize("kind,params", [
    ("quad", {"size": [2, 3]}), ("box", {"size": [1, 2, 3]}), ("uv_sphere", {"radius": 2}),
    ("icosphere", {"subdivisions": 2}), ("cylinder", {"sections": 12}), ("cone", {}),
    ("torus", {"major_radius": 2, "minor_radius": 0.5}),
])
def test_primitives(kind, params):
    sc = raytrace.load_scene(scene_with({"type": kind, "material": "m", **params}))
    o = sc.objects[0]
    assert len(o.faces) > 0 and np.all(np.isfinite(o.vertices))
    assert np.allclose(np.linalg.norm(o.normals, axis=1), 1.0)


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "glb"])
def test_mesh_files(tmp_path, ext):
    m = trimesh.creation.icosphere(1)
    path = tmp_path / f"ball.{ext}"
    m.export(path)
    sc = raytrace.load_scene(scene_with({"type": "mesh", "file": path.name, "material": "m"}), base_dir=str(tmp_path))
    assert len(sc.objects[0].faces) == len(m.faces)
    assert abs(np.linalg.norm(sc.objects[0].vertices, axis=1).mean() - 1) < 1e-5


def test_transforms_apply_in_written_order():
    obj = {"type": "mesh", "material": "m", "vertices": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "faces": [[0, 1, 2]],
           "transforms": [{"translate": [1, 0, 0]}, {"rotate": [0, 0, 1], "degrees": 90}]}
    v = raytrace.load_scene(scene_with(obj)).objects[0].vertices
    np.testing.assert_allclose(v[0], [0, 2, 0], atol=1e-12)   # translate first, then rotate
    obj["transforms"] = obj["transforms"][::-1]
    v = raytrace.load_scene(scene_with(obj)).objects[0].vertices
    np.testing.assert_allclose(v[0], [1, 1, 0], atol=1e-12)


def test_scale_and_rotate_about_a_pivot():
    obj = {"type": "mesh", "material": "m", "vertices": [[2, 0, 0], [0, 1, 0], [0, 0, 1]], "faces": [[0, 1, 2]],
           "transforms": [{"scale": 2, "pivot": [1, 0, 0]}, {"rotate": [0, 0, 1], "degrees": 180, "pivot": [1, 0, 0]}]}
    v = raytrace.load_scene(scene_with(obj)).objects[0].vertices
    np.testing.assert_allclose(v[0], [-1, 0, 0], atol=1e-12)


def test_normals_use_the_inverse_transpose():
    # a sphere squashed along y: normals of the ellipsoid x²+(y/0.25)²+z² follow (x, 16y, z)
    obj = {"type": "uv_sphere", "material": "m", "transforms": [{"scale": [1, 0.25, 1]}]}
    o = raytrace.load_scene(scene_with(obj)).objects[0]
    v = o.vertices
    expect = v * [1, 16, 1]
    expect /= np.linalg.norm(expect, axis=1, keepdims=True)
    cos = (expect * o.normals).sum(1)
    assert np.median(cos) > 0.999


def test_hex_colours_are_srgb_and_grey_numbers():
    d = scene_with()
    d["materials"] = {"m": {"kd": "#ff8000", "ks": 0.25}}
    m = raytrace.load_scene(d).materials[0]
    np.testing.assert_allclose(m.kd, [1.0, ((128 / 255 + 0.055) / 1.055) ** 2.4, 0.0])
    np.testing.assert_allclose(m.ks, [0.25] * 3)


BAD = [
    (lambda d: d.update(cameraa={}), "cameraa", "unknown key"),
    (lambda d: d["materials"]["m"].update(kd=1.5), "materials.m.kd", "outside"),
    (lambda d: d["materials"]["m"].update(kd=-0.1), "materials.m.kd", "outside"),
    (lambda d: d["materials"]["m"].update(shiny=3), "materials.m.shiny", "unknown key"),
    (lambda d: d["objects"][0].update(material="nope"), "objects[0].material", "unknown material"),
    (lambda d: d["objects"][0].update(type="blob"), "objects[0].type", "not one of"),
    (lambda d: d["objects"][0].update(size="big"), "objects[0].size", "expected 2 numbers"),
    (lambda d: d["objects"][0].update(transforms=[{"spin": 3}]), "objects[0].transforms[0]", "exactly one"),
    (lambda d: d["objects"][0].update(vertices=[[0, 0, math.nan], [1, 0, 0], [0, 1, 0]], type="mesh", faces=[[0, 1, 2]]),
     "objects[0].vertices", "not finite"),
    (lambda d: d["objects"][0].update(type="mesh", file="missing.obj"), "objects[0].file", "no such file"),
    (lambda d: d.update(lights=[{"type": "point", "position": [0, 0, 0], "intensity": -1}]), "lights[0].intensity", "outside"),
    (lambda d: d["camera"].update(fov=float("inf")), "camera.fov", "not finite"),
]


@pytest.mark.parametrize("edit,key,words", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_scenes_give_one_line_naming_the_key(edit, key, words):
    d = scene_with({"type": "quad", "material": "m"})
    d["camera"] = dict(d["camera"])
    d["materials"] = {"m": {"kd": 0.5}}
    edit(d)
    with pytest.raises(SceneError) as e:
        raytrace.load_scene(d)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("<dict>: ") and key in msg and words in msg, msg


def test_bad_toml_names_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[camera\nposition = 1")
    with pytest.raises(SceneError, match="broken.toml: not valid TOML"):
        raytrace.load_scene(str(p))


def test_nan_in_mesh_file_is_rejected(tmp_path):
    p = tmp_path / "bad.obj"
    p.write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(SceneError, match="objects\\[0\\].file: vertex 1 is not finite"):
        raytrace.load_scene(scene_with({"type": "mesh", "file": str(p), "material": "m"}))


def test_trace_reports_object_ids():
    d = mesh_scene([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    d["objects"].append({"name": "second", "type": "quad", "material": "m", "transforms": [{"translate": [5, 5, -1]}]})
    res = raytrace.trace(d, [[0.2, 0.2, 1], [5, 5, 1], [9, 9, 1]], [[0, 0, -1]] * 3)
    assert res["object"].tolist() == [0, 1, -1]
    assert res["triangle"][2] == -1 and np.isinf(res["t"][2])
    np.testing.assert_allclose(res["t"][:2], [1, 2], rtol=1e-6)
