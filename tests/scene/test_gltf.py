"""glTF 2.0 import: each row of the mapping table in docs/scene-format.md, and one-line errors."""
import json
import math

import numpy as np
import pytest
import trimesh

import raytrace
from raytrace import SceneError
from gltf_files import QUAD_F, QUAD_UV, QUAD_V, USHORT, Gltf


def quad_file(tmp_path, name="q.glb", material=None, **mesh_kw):
    g = Gltf()
    mat = g.add("materials", material) if material is not None else None
    g.node(mesh=g.mesh(QUAD_V, QUAD_F, material=mat, **mesh_kw), name="quad")
    return g


def load(g, tmp_path, name="q.glb", **kw):
    return raytrace.load_scene(g.write(tmp_path / name), **kw)


def test_trimesh_export_loads_with_units_and_defaults(tmp_path, capsys):
    m = trimesh.creation.box(extents=[1, 2, 3])
    m.export(tmp_path / "box.glb")
    sc = raytrace.load_scene(tmp_path / "box.glb")
    assert sc.unit == "m" and sc.triangle_count == 12
    np.testing.assert_allclose(sc.bounds, [[-0.5, -1, -1.5], [0.5, 1, 1.5]], atol=1e-6)
    # no camera: one that frames the bounds, looking at their centre
    np.testing.assert_allclose(sc.camera.look_at, 0, atol=1e-9)
    assert np.linalg.norm(sc.camera.position) > np.linalg.norm([0.5, 1, 1.5]) / math.sin(math.radians(20))
    # no light, no emitter: a key light above the camera and one line on stderr
    assert [x.kind for x in sc.lights] == ["point"] and sc.lights[0].position[1] > sc.camera.position[1]
    err = capsys.readouterr().err
    assert "added a point key light" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["q.glb", "q.gltf"])
def test_glb_and_gltf_json(tmp_path, name):
    sc = load(quad_file(tmp_path), tmp_path, name)
    assert sc.triangle_count == 2 and sc.objects[0].name == "quad"


def test_node_hierarchy_trs_and_matrix(tmp_path):
    g = Gltf()
    mesh = g.mesh(QUAD_V, QUAD_F)
    child = g.node(root=False, mesh=mesh, name="child", scale=[2, 2, 2],
                   rotation=[0, math.sin(math.pi / 4), 0, math.cos(math.pi / 4)])  # 90° about y
    g.node(children=[child], translation=[10, 0, 0], name="parent")
    m = np.eye(4)
    m[:3, 3] = [0, 5, 0]
    g.node(mesh=mesh, name="mat", matrix=m.T.ravel().tolist())   # column-major
    sc = load(g, tmp_path)
    ch = next(o for o in sc.objects if o.name == "child")
    # x ↦ −z under +90° about y: the quad stands in the x = 10 plane, spanning ±2 in y and z
    np.testing.assert_allclose(ch.vertices[:, 0], 10, atol=1e-9)
    np.testing.assert_allclose(np.abs(ch.vertices[:, 1:]).max(axis=0), [2, 2], atol=1e-9)
    mt = next(o for o in sc.objects if o.name == "mat")
    np.testing.assert_allclose(mt.vertices, np.asarray(QUAD_V) + [0, 5, 0], atol=1e-9)


def test_non_indexed_strips_and_fans(tmp_path):
    g = Gltf()
    v = np.asarray(QUAD_V, float)
    g.node(mesh=g.mesh(v[[0, 1, 2, 0, 2, 3]]), name="soup")
    g.node(mesh=g.mesh(v, [0, 1, 3, 2], mode=5), name="strip")
    g.node(mesh=g.mesh(v, [0, 1, 2, 3], mode=6), name="fan")
    sc = load(g, tmp_path)
    for o in sc.objects:
        assert len(o.faces) == 2
        tri = o.vertices[o.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert np.all(n[:, 2] > 0), o.name   # counter-clockwise kept, strip winding alternates


def test_normals_uvs_and_vertex_colours(tmp_path):
    g = quad_file(tmp_path, normals=[[0, 0, 1]] * 4, uvs=QUAD_UV, colors=[[1, 0, 0]] * 4)
    sc = load(g, tmp_path)
    o = sc.objects[0]
    assert o.smooth and np.allclose(o.normals, [0, 0, 1])
    np.testing.assert_allclose(o.uvs, [[0, 0], [1, 0], [1, 1], [0, 1]])   # v flipped: bottom-left = (0, 0)
    np.testing.assert_allclose(o.colors, [[1, 0, 0]] * 4)   # COLOR_0 is linear: it multiplies k_d as it is
    assert not any("COLOR_0" in w for w in sc.warnings)


def test_no_normals_means_flat(tmp_path):
    assert not load(quad_file(tmp_path), tmp_path).objects[0].smooth


def material_of(tmp_path, **pbr_and_more):
    mat = {"pbrMetallicRoughness": {k: v for k, v in pbr_and_more.items() if k in
                                    ("baseColorFactor", "metallicFactor", "roughnessFactor")}}
    mat.update({k: v for k, v in pbr_and_more.items() if k not in mat["pbrMetallicRoughness"]})
    sc = load(quad_file(tmp_path, material={"name": "M", **mat}), tmp_path)
    return sc, sc.materials[sc.objects[0].material]


def test_rough_dielectric_is_diffuse(tmp_path):
    _, m = material_of(tmp_path, baseColorFactor=[0.8, 0.4, 0.2, 1], metallicFactor=0, roughnessFactor=1)
    np.testing.assert_allclose(m.kd, [0.8, 0.4, 0.2])
    np.testing.assert_allclose(m.ks, 0.04)
    np.testing.assert_allclose(m.kr, 0)
    assert m.shininess == 1 and m.name == "M"


def test_smooth_metal_is_a_tinted_mirror(tmp_path):
    _, m = material_of(tmp_path, baseColorFactor=[0.9, 0.6, 0.3, 1], metallicFactor=1, roughnessFactor=0)
    np.testing.assert_allclose(m.kr, [0.9, 0.6, 0.3])
    np.testing.assert_allclose(m.kd, 0)
    np.testing.assert_allclose(m.ks, 0)


def test_roughness_sets_shininess_and_splits_the_specular(tmp_path):
    _, m = material_of(tmp_path, baseColorFactor=[1, 1, 1, 1], metallicFactor=1, roughnessFactor=0.5)
    assert m.shininess == pytest.approx(2 / 0.25 ** 2 - 2)
    np.testing.assert_allclose(m.kr, 0.25)
    np.testing.assert_allclose(m.ks, 0.75)


def test_transmission_and_ior(tmp_path):
    _, m = material_of(tmp_path, baseColorFactor=[1, 1, 1, 1], metallicFactor=0, roughnessFactor=0,
                       extensions={"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                   "KHR_materials_ior": {"ior": 1.33}})
    np.testing.assert_allclose(m.kt, 1)
    np.testing.assert_allclose(m.kd, 0)
    assert m.ior == pytest.approx(1.33)


def test_emissive_meshes_become_area_lights(tmp_path):
    sc, m = material_of(tmp_path, emissiveFactor=[1, 0.5, 0.25],
                        extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 4}})
    np.testing.assert_allclose(m.emission, [4, 2, 1])
    assert [(x.kind, x.object) for x in sc.lights] == [("area", "quad")]
    assert not any("key light" in w for w in sc.warnings)


def test_textures_normal_map_and_alpha_mask(tmp_path):
    g = Gltf()
    tex = g.image(np.full((2, 2, 3), 255))
    nrm = g.image(np.full((2, 2, 3), [128, 128, 255]))
    mat = g.add("materials", {"pbrMetallicRoughness": {"baseColorTexture": {"index": tex}, "metallicFactor": 0},
                              "normalTexture": {"index": nrm}, "alphaMode": "MASK"})
    g.node(mesh=g.mesh(QUAD_V, QUAD_F, uvs=QUAD_UV, material=mat))
    sc = load(g, tmp_path)
    m = sc.materials[sc.objects[0].material]
    assert m.kd_tex >= 0 and m.normal_tex >= 0
    np.testing.assert_allclose(sc.textures[m.kd_tex].texels, 1.0)              # sRGB-decoded white
    np.testing.assert_allclose(sc.textures[m.normal_tex].texels[0, 0], [128 / 255, 128 / 255, 1])  # as stored
    assert len(sc.warnings) == 2 and "alphaMode MASK" in sc.warnings[0]


def test_perspective_and_orthographic_cameras(tmp_path):
    g = quad_file(tmp_path)
    g.add("cameras", {"name": "wide", "type": "perspective",
                      "perspective": {"yfov": math.radians(60), "aspectRatio": 2.0, "znear": 0.01}})
    g.add("cameras", {"name": "plan", "type": "orthographic",
                      "orthographic": {"xmag": 3, "ymag": 1.5, "znear": 0, "zfar": 100}})
    g.node(camera=0, translation=[0, 0, 5])
    g.node(camera=1, translation=[0, 10, 0], rotation=[-math.sin(math.pi / 4), 0, 0, math.cos(math.pi / 4)])
    sc = load(g, tmp_path)
    assert sc.camera.kind == "perspective" and sc.camera.fov_deg == pytest.approx(60)
    np.testing.assert_allclose(sc.camera.position, [0, 0, 5])
    np.testing.assert_allclose(sc.camera.look_at - sc.camera.position, [0, 0, -1], atol=1e-12)
    assert (sc.render["width"], sc.render["height"]) == (512, 256)
    assert [n for n, _ in sc.cameras] == ["wide", "plan"]
    for which in ("plan", 1, "1"):
        o = load(g, tmp_path, camera=which).camera
        assert o.kind == "orthographic" and o.view_height == pytest.approx(3)
        np.testing.assert_allclose(o.look_at - o.position, [0, -1, 0], atol=1e-12)   # looks down
    with pytest.raises(SceneError, match=r"q.glb: cameras: no camera named 'nope' \(cameras: wide, plan\)"):
        load(g, tmp_path, camera="nope")


def test_camera_flag_picks_the_files_camera(tmp_path, capsys):
    from radiosity.tools.cli import main as radiosity_main
    from raytrace.tools.cli import main
    g = quad_file(tmp_path)
    g.add("cameras", {"name": "wide", "type": "perspective", "perspective": {"yfov": math.radians(60), "znear": 0.01}})
    g.add("cameras", {"name": "plan", "type": "orthographic", "orthographic": {"xmag": 3, "ymag": 1.5, "znear": 0}})
    g.node(camera=0, translation=[0, 0, 5])
    g.node(camera=1, translation=[0, 0, 10])
    path = str(g.write(tmp_path / "q.glb"))
    assert main(["info", path, "--camera", "plan"]) == 0 and "orthographic" in capsys.readouterr().out
    images = {}
    for which in ("wide", "1"):
        out = tmp_path / f"{which}.npy"
        assert main(["render", path, "--camera", which, "-o", str(out), "--width", "16", "--height", "16",
                     "--spp", "1", "-q"]) == 0
        images[which] = np.load(out)
    assert not np.array_equal(images["wide"], images["1"])   # two cameras, two views
    assert main(["info", path, "--camera", "nope"]) == 2
    assert "no camera named 'nope'" in capsys.readouterr().err
    emissive = quad_file(tmp_path, material={"emissiveFactor": [1, 1, 1]})
    emissive.add("cameras", {"name": "top", "type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.01}})
    emissive.node(camera=0, translation=[0, 0, 3])
    p2 = str(emissive.write(tmp_path / "e.glb"))
    assert radiosity_main(["bake", p2, "--camera", "top", "-o", str(tmp_path / "e_bake.ply"), "-q"]) == 0


def test_punctual_lights_convert_photometric_units(tmp_path):
    g = quad_file(tmp_path)
    g.node(extensions={"KHR_lights_punctual": {"light": g.light(type="point", intensity=10 * math.pi, color=[1, 0.5, 0.5])}},
           translation=[0, 0, 3])
    g.node(extensions={"KHR_lights_punctual": {"light": g.light(type="directional", intensity=math.pi)}},
           rotation=[-math.sin(math.pi / 4), 0, 0, math.cos(math.pi / 4)])
    g.node(extensions={"KHR_lights_punctual": {"light": g.light(
        type="spot", intensity=math.pi, range=5, spot={"innerConeAngle": 0.2, "outerConeAngle": 0.4})}},
        translation=[0, 2, 0])
    sc = load(g, tmp_path)
    point, sun, spot = sc.lights
    # candela → W/sr and lux → irradiance as they are: k_d/π × irradiance is glTF's Lambertian term
    np.testing.assert_allclose(point.intensity, [10 * math.pi, 5 * math.pi, 5 * math.pi])
    np.testing.assert_allclose(point.position, [0, 0, 3])
    np.testing.assert_allclose(sun.intensity, math.pi)                      # lux as it is
    np.testing.assert_allclose(sun.direction, [0, -1, 0], atol=1e-12)       # −z of the node
    assert spot.kind == "spot" and spot.outer_deg == pytest.approx(math.degrees(0.4))
    assert spot.inner_deg == pytest.approx(math.degrees(0.2))
    np.testing.assert_allclose(spot.direction, [0, 0, -1])
    assert any("light range" in w for w in sc.warnings)


def test_unmapped_extensions_are_named_in_one_warning(tmp_path, capsys):
    g = quad_file(tmp_path, material={"extensions": {"KHR_materials_clearcoat": {"clearcoatFactor": 1}}})
    g.doc["extensionsUsed"] = ["KHR_materials_clearcoat", "KHR_materials_sheen"]
    g.doc["animations"] = [{"channels": [], "samplers": []}]
    sc = load(g, tmp_path)
    line = next(w for w in sc.warnings if w.startswith("not mapped"))
    for what in ("KHR_materials_clearcoat", "KHR_materials_sheen", "animations"):
        assert what in line
    assert sum("not mapped" in x for x in capsys.readouterr().err.splitlines()) == 1


# -- bad files ----------------------------------------------------------------------------------
def broken(tmp_path, edit, name="model.glb"):
    g = Gltf()
    g.node(mesh=g.mesh(QUAD_V, QUAD_F))
    g.node(mesh=g.mesh(QUAD_V, QUAD_F))
    g.node(mesh=g.mesh(QUAD_V, QUAD_F))
    edit(g)
    with pytest.raises(SceneError) as e:
        raytrace.load_scene(g.write(tmp_path / name))
    assert "\n" not in str(e.value)
    return str(e.value)


def test_index_out_of_range(tmp_path):
    def edit(g):
        g.doc["meshes"][2]["primitives"][0]["indices"] = g.accessor(np.array([0, 1, 913]), 5125)
    assert broken(tmp_path, edit).endswith("model.glb: meshes[2].primitives[0]: index 913 out of range for 4 vertices")


def test_broken_accessor(tmp_path):
    def edit(g):
        g.doc["accessors"][0]["count"] = 600
    assert "model.glb: accessors[0]: needs 7200 bytes but bufferViews[0] has 48" in broken(tmp_path, edit)


def test_nan_position(tmp_path):
    def edit(g):
        g.doc["meshes"][1]["primitives"][0]["attributes"]["POSITION"] = g.accessor([[0, 0, 0], [np.nan, 0, 0], [1, 1, 0]])
    assert "model.glb: meshes[1].primitives[0].attributes.POSITION: vertex 1 is not finite" in broken(tmp_path, edit)


def test_missing_buffer_file(tmp_path):
    g = quad_file(tmp_path)
    g.write(tmp_path / "m.gltf")
    doc = json.loads((tmp_path / "m.gltf").read_text())
    doc["buffers"][0]["uri"] = "m.bin"
    (tmp_path / "m.gltf").write_text(json.dumps(doc))
    with pytest.raises(SceneError, match=r"m.gltf: buffers\[0\]: no such file '.*m.bin'"):
        raytrace.load_scene(tmp_path / "m.gltf")


def test_missing_texture_file(tmp_path):
    def edit(g):
        g.add("images", {"uri": "wood.png"})
        g.add("textures", {"source": 0})
        g.doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        g.doc["meshes"][0]["primitives"][0]["material"] = 0
    assert "model.glb: images[0]: no such file" in broken(tmp_path, edit)


def test_required_unknown_extension(tmp_path):
    def edit(g):
        g.doc["extensionsRequired"] = g.doc["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    assert "model.glb: extensionsRequired: extension 'KHR_draco_mesh_compression' is required but not supported" \
        in broken(tmp_path, edit)


def test_not_gltf(tmp_path):
    (tmp_path / "x.gltf").write_text("{nope")
    with pytest.raises(SceneError, match=r"x.gltf: \(top level\): neither a GLB nor glTF JSON"):
        raytrace.load_scene(tmp_path / "x.gltf")


def test_sparse_and_normalized_accessors(tmp_path):
    g = Gltf()
    pos = g.accessor(np.asarray(QUAD_V, float))
    # sparse: vertex 2 moved to (2, 2, 0) by a sparse substitution
    idx_view = g.accessor(np.array([2]), 5125)
    val_view = g.accessor(np.array([[2.0, 2.0, 0.0]]))
    g.doc["accessors"][pos]["sparse"] = {
        "count": 1, "indices": {"bufferView": g.doc["accessors"][idx_view]["bufferView"], "componentType": 5125},
        "values": {"bufferView": g.doc["accessors"][val_view]["bufferView"]}}
    uv = g.accessor(np.array([[0, 65535], [65535, 65535], [65535, 0], [0, 0]]), USHORT, normalized=True)
    ind = g.accessor(np.asarray(QUAD_F).ravel(), 5125)
    g.doc["meshes"].append({"primitives": [{"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": ind}]})
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    g.node(mesh=0)
    sc = load(g, tmp_path)
    np.testing.assert_allclose(sc.objects[0].vertices[2], [2, 2, 0])
    np.testing.assert_allclose(sc.objects[0].uvs, [[0, 0], [1, 0], [1, 1], [0, 1]])
    assert not any(w.startswith("not mapped") for w in sc.warnings)   # the quantized file maps fully


def test_sampler_wrap(tmp_path):
    g = Gltf()
    tex = g.image(np.full((2, 2, 3), 128))
    g.doc["samplers"] = [{"wrapS": 33071, "wrapT": 33071, "magFilter": 9728}]
    g.doc["textures"][tex]["sampler"] = 0
    mat = g.add("materials", {"pbrMetallicRoughness": {"baseColorTexture": {"index": tex}}})
    g.node(mesh=g.mesh(QUAD_V, QUAD_F, uvs=QUAD_UV, material=mat))
    sc = load(g, tmp_path)
    t = sc.textures[sc.materials[0].kd_tex]
    assert t.wrap == 1 and t.nearest


def test_json_of_the_wrong_shape_is_one_line(tmp_path):
    def edit(g):
        g.doc["nodes"][0]["children"] = 3
    assert "model.glb: malformed glTF" in broken(tmp_path, edit)
