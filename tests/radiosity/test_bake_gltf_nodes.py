"""A glTF scene's bake goes back into its node hierarchy (radiosity.gltf_nodes): the same nodes,
names, children and transforms, each baked mesh in its node's local frame, valid glTF."""
import math
from dataclasses import replace
from dataclasses import replace

import numpy as np
import pytest
import trimesh

import radiosity
import raytrace
import raytrace
from radiosity import gltf
from scene.gltf_files import QUAD_F, QUAD_V, Gltf

BIG = 1e6   # max_patch_area: one patch per triangle, so the baked vertices are the file's


def _q(axis, deg):
    """Unit quaternion [x, y, z, w] of a rotation by ``deg`` about ``axis``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return (a * math.sin(h)).tolist() + [math.cos(h)]


def local_matrix(node: dict) -> np.ndarray:
    """A glTF node's local matrix, computed here with trimesh's transformations (not the reader's)."""
    if "matrix" in node:
        return np.asarray(node["matrix"], float).reshape(4, 4).T
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    m = trimesh.transformations.quaternion_matrix([w, x, y, z])
    m[:3, :3] = m[:3, :3] * np.asarray(node.get("scale", [1, 1, 1]), float)
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def worlds(doc: dict) -> dict:
    out, stack = {}, [(r, np.eye(4)) for r in doc["scenes"][doc.get("scene", 0)]["nodes"]]
    while stack:
        i, parent = stack.pop()
        out[i] = parent @ local_matrix(doc["nodes"][i])
        stack += [(c, out[i]) for c in doc["nodes"][i].get("children", [])]
    return out


def mesh_positions(doc, binary, mi, accessor):
    return [np.asarray(accessor(doc, binary, p["attributes"]["POSITION"]), float)
            for p in doc["meshes"][mi]["primitives"]]


def two_level_file(path) -> tuple[Gltf, dict]:
    """A room under a group node (TRS: translation, rotation, non-uniform scale), a block under a
    matrix node inside it, a mirrored (negative scale) panel, two nodes sharing one mesh, a light
    and a mirror in the hierarchy, a camera."""
    g = Gltf()
    grey = g.add("materials", {"name": "grey", "pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.6, 0.5, 1],
                                                                         "metallicFactor": 0}})
    lamp = g.add("materials", {"name": "lamp", "emissiveFactor": [1, 1, 1],
                               "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}})
    chrome = g.add("materials", {"name": "chrome", "pbrMetallicRoughness": {"metallicFactor": 1, "roughnessFactor": 0}})
    quad = g.mesh(QUAD_V, QUAD_F, material=grey)
    box = trimesh.creation.box(extents=[1, 1, 1])
    cube = g.mesh(box.vertices, box.faces, material=grey)
    light = g.mesh(QUAD_V, QUAD_F, material=lamp)
    mirror = g.mesh(QUAD_V, QUAD_F, material=chrome)
    floor = g.node(root=False, name="floor", mesh=quad, rotation=_q([1, 0, 0], -90), scale=[3, 3, 1])
    wall = g.node(root=False, name="wall", mesh=quad, translation=[0, 1, -2], scale=[3, 1.5, 1])
    back = g.node(root=False, name="flipped", mesh=quad, translation=[-2.5, 1, 0],
                  rotation=_q([0, 1, 0], 90), scale=[-2, 1, 1])             # mirroring: det < 0
    m = np.eye(4)
    m[:3, :3] = trimesh.transformations.rotation_matrix(math.radians(30), [0, 1, 0])[:3, :3] * 0.8
    m[:3, 3] = [0.5, 0.4, 0.3]
    block = g.node(root=False, name="block", mesh=cube, matrix=m.T.ravel().tolist())
    shelf = g.node(root=False, name="shelf", matrix=np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                                              [-1, 0.2, 0.5, 1]], float).ravel().tolist(),
                   children=[block])
    panel = g.node(root=False, name="panel", mesh=light, translation=[0, 2.9, 0], rotation=_q([1, 0, 0], 90),
                   scale=[0.5, 0.5, 1])
    glass = g.node(root=False, name="chrome", mesh=mirror, translation=[1.5, 1, 0], rotation=_q([0, 1, 0], -60))
    lid = g.node(root=False, name="lid", mesh=quad, translation=[0, 3, 0], rotation=_q([1, 0, 0], 90), scale=[3, 3, 1])
    g.node(name="room", translation=[0.3, -0.2, 0.1], rotation=_q([0, 1, 1], 20), scale=[1, 1.2, 0.9],
           children=[floor, wall, back, shelf, panel, glass, lid])
    cam = g.add("cameras", {"type": "perspective", "name": "view",
                            "perspective": {"yfov": 0.9, "aspectRatio": 1.0, "znear": 0.01}})
    g.node(name="eye", camera=cam, translation=[0, 1.5, 6])
    g.write(path)
    return g, g.doc


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    d = tmp_path_factory.mktemp("nodes")
    _, src = two_level_file(d / "room.glb")
    st = radiosity.bake(str(d / "room.glb"), out=str(d / "room_baked.glb"), max_patch_area=BIG)
    return d, src, st


def test_the_nodes_names_children_and_transforms_are_the_files(baked, valid_gltf):
    d, src, _ = baked
    valid_gltf(d / "room_baked.glb")
    doc, _ = gltf.read(d / "room_baked.glb")
    assert len(doc["nodes"]) == len(src["nodes"])           # the file has a camera: none added
    assert doc["scenes"][0]["nodes"] == src["scenes"][0]["nodes"]
    for a, b in zip(src["nodes"], doc["nodes"]):
        for key in ("name", "children", "translation", "rotation", "scale", "matrix", "camera"):
            assert a.get(key) == b.get(key), (a.get("name"), key)
    assert doc["cameras"] == src["cameras"] and doc["scenes"][0]["extras"]["warplight"]["camera"] == 0
    with_mesh = {b["name"] for b in doc["nodes"] if "mesh" in b}
    # every diffuse mesh node is baked, each with a mesh of its own; the mirror keeps no mesh
    assert with_mesh == {"floor", "wall", "flipped", "block", "panel", "lid"}
    assert len({b["mesh"] for b in doc["nodes"] if "mesh" in b}) == len(with_mesh) == len(doc["meshes"])
    for p in (p for m in doc["meshes"] for p in m["primitives"]):
        assert {"POSITION", "NORMAL", "COLOR_0", "_RADIANCE"} <= set(p["attributes"]) and p["material"] == 0
    assert doc["materials"][0]["extensions"] == {"KHR_materials_unlit": {}}


def test_each_baked_mesh_is_in_its_nodes_local_frame_and_lands_where_the_files_did(baked):
    d, src, _ = baked
    doc, binary = gltf.read(d / "room_baked.glb")
    inp, ibin = gltf.read(d / "room.glb")
    w_in, w_out = worlds(inp), worlds(doc)
    for i, node in enumerate(doc["nodes"]):
        if "mesh" not in node:
            continue
        mine = np.concatenate(mesh_positions(doc, binary, node["mesh"], gltf.accessor))
        theirs = np.concatenate(mesh_positions(inp, ibin, src["nodes"][i]["mesh"], gltf.accessor))
        # local frame: the file's own vertex positions (as a set: creases may split a vertex)
        dist = np.linalg.norm(mine[:, None] - theirs[None], axis=2)
        assert dist.min(axis=1).max() < 1e-5 and dist.min(axis=0).max() < 1e-5, node["name"]
        # world space through the baked file's own hierarchy equals the input's
        wm = (mine @ w_out[i][:3, :3].T) + w_out[i][:3, 3]
        wt = (theirs @ w_in[i][:3, :3].T) + w_in[i][:3, 3]
        dist = np.linalg.norm(wm[:, None] - wt[None], axis=2)
        assert dist.min(axis=1).max() < 1e-5 and dist.min(axis=0).max() < 1e-5, node["name"]


def test_the_winding_and_normals_face_as_the_files(baked):
    d, src, _ = baked
    doc, binary = gltf.read(d / "room_baked.glb")
    inp, ibin = gltf.read(d / "room.glb")
    for node in doc["nodes"]:
        if "mesh" not in node:
            continue
        j = src["nodes"][doc["nodes"].index(node)]["mesh"]
        tv = gltf.accessor(inp, ibin, inp["meshes"][j]["primitives"][0]["attributes"]["POSITION"])
        tf = gltf.accessor(inp, ibin, inp["meshes"][j]["primitives"][0]["indices"]).reshape(-1, 3)
        tn = np.cross(tv[tf[:, 1]] - tv[tf[:, 0]], tv[tf[:, 2]] - tv[tf[:, 0]])
        tc = tv[tf].mean(axis=1)
        p = doc["meshes"][node["mesh"]]["primitives"][0]
        v = gltf.accessor(doc, binary, p["attributes"]["POSITION"])
        f = gltf.accessor(doc, binary, p["indices"]).reshape(-1, 3)
        n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        c = v[f].mean(axis=1)
        match = np.linalg.norm(c[:, None] - tc[None], axis=2).argmin(axis=1)
        cos = np.einsum("ij,ij->i", n, tn[match]) / np.linalg.norm(n, axis=1) / np.linalg.norm(tn[match], axis=1)
        assert np.all(cos > 0.9999), node["name"]     # same triangles, same side out (the flipped node too)
        vn = gltf.accessor(doc, binary, p["attributes"]["NORMAL"])
        assert np.all(np.einsum("ij,ij->i", vn[f[:, 0]], n) > 0), node["name"]


def test_the_radiance_is_the_flat_bakes(baked):
    """The hierarchy changes where the vertices are written, not their light: the .npz beside the
    bake (world space) holds the same vertices and values."""
    d, src, st = baked
    doc, binary = gltf.read(d / "room_baked.glb")
    z = np.load(d / "room_baked.npz")
    rad = np.concatenate([gltf.accessor(doc, binary, p["attributes"]["_RADIANCE"])
                          for m in doc["meshes"] for p in m["primitives"]])
    assert len(rad) == len(z["vertices"]) == st["baked_vertices"]
    np.testing.assert_allclose(np.sort(rad, axis=0), np.sort(z["vertex_values"], axis=0), rtol=1e-6)
    assert rad.max() > 0.1        # the lamp lit the room


def test_a_file_without_a_camera_gets_the_bakes_camera_node(tmp_path, valid_gltf):
    g = Gltf()
    lamp = g.add("materials", {"emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}})
    g.node(name="floor", mesh=g.mesh(QUAD_V, QUAD_F), rotation=_q([1, 0, 0], -90), translation=[0, -1, 0])
    g.node(name="sky", mesh=g.mesh(QUAD_V, QUAD_F, material=lamp), rotation=_q([1, 0, 0], 90), translation=[0, 1, 0])
    g.write(tmp_path / "two.gltf")
    radiosity.bake(str(tmp_path / "two.gltf"), out=str(tmp_path / "two_baked.gltf"), max_patch_area=BIG)
    valid_gltf(tmp_path / "two_baked.gltf")
    doc, _ = gltf.read(tmp_path / "two_baked.gltf")
    assert [n["name"] for n in doc["nodes"]] == ["floor", "sky", "camera"]
    assert doc["scenes"][0]["nodes"] == [0, 1, 2] and len(doc["cameras"]) == 1


def test_a_baked_object_of_the_file_matches_each_vertex_with_its_radiance(baked):
    """``baked = true`` reads the bake's glTF node by node, depth first: the order of the .npz."""
    d, _, _ = baked
    sc = raytrace.load_scene({"camera": {"position": [0, 1.5, 6], "look_at": [0, 1, 0]},
                              "materials": {"b": {"kd": 0.0}},
                              "objects": [{"name": "bake", "type": "mesh", "file": str(d / "room_baked.glb"),
                                           "material": "b", "baked": True}]})
    z = np.load(d / "room_baked.npz")
    np.testing.assert_allclose(sc.objects[0].vertices, z["vertices"], atol=1e-5)
    np.testing.assert_array_equal(sc.objects[0].vertex_emission, z["vertex_values"].astype(np.float64))


def test_the_preview_of_the_hierarchy_bake_is_the_flat_bakes(tmp_path):
    two_level_file(tmp_path / "room.glb")
    sc = raytrace.load_scene(str(tmp_path / "room.glb"))
    kw = dict(max_patch_area=0.5, preview_size=48)
    radiosity.bake(sc, out=str(tmp_path / "tree.glb"), preview=str(tmp_path / "tree.npy"), **kw)
    radiosity.bake(replace(sc, nodes=None), out=str(tmp_path / "flat.glb"), preview=str(tmp_path / "flat.npy"), **kw)
    assert len(gltf.read(tmp_path / "flat.glb")[0]["meshes"]) == 1
    a, b = np.load(tmp_path / "tree.npy"), np.load(tmp_path / "flat.npy")
    assert a.max() > 0.05
    np.testing.assert_allclose(a, b, atol=1e-4)


def test_an_identity_matrix_is_left_out_and_the_bake_stays_valid(tmp_path, valid_gltf):
    g = Gltf()
    lamp = g.add("materials", {"emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}})
    inner = g.node(root=False, name="floor", mesh=g.mesh(QUAD_V, QUAD_F), rotation=_q([1, 0, 0], -90))
    g.node(name="group", matrix=np.eye(4).ravel().tolist(), children=[inner])
    g.node(name="sky", mesh=g.mesh(QUAD_V, QUAD_F, material=lamp), rotation=_q([1, 0, 0], 90), translation=[0, 1, 0])
    g.write(tmp_path / "m.glb")
    radiosity.bake(str(tmp_path / "m.glb"), out=str(tmp_path / "m_baked.glb"), max_patch_area=BIG)
    valid_gltf(tmp_path / "m_baked.glb")     # NODE_MATRIX_DEFAULT would be a warning
    doc, _ = gltf.read(tmp_path / "m_baked.glb")
    assert doc["nodes"][1] == {"name": "group", "children": [0]}
