"""A glTF and a TOML that describe the same scene bake to the same radiosity: the same patches,
and per-vertex values within 1e-7 of the brightest (float32 form factors from float64 inputs that
differ by the rounding of two ways of composing the transforms)."""
import math

import numpy as np
import pytest
import trimesh

import radiosity
import raytrace
from scene.gltf_files import QUAD_F, QUAD_V, Gltf

TOL = 1e-7       # per-vertex values and patch radiance, relative to the largest (measured: 2e-9)
AREA = 0.08      # max_patch_area, m²: a few hundred patches


def _q(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return (a * math.sin(h)).tolist() + [math.cos(h)]


def _trs(t=(0, 0, 0), q=(0, 0, 0, 1), s=(1, 1, 1)) -> np.ndarray:
    x, y, z, w = q
    m = trimesh.transformations.quaternion_matrix([w, x, y, z])
    m[:3, :3] = m[:3, :3] * np.asarray(s, float)
    m[:3, 3] = t
    return m


# name, material, vertices, faces, (translation, rotation, scale) of the node, parent node or None
BOX = trimesh.creation.box(extents=[0.6, 0.6, 0.6])
PARTS = [
    ("floor", "white", QUAD_V, QUAD_F, ([0, 0, 0], _q([1, 0, 0], -90), [1.5, 1.5, 1]), None),
    ("back", "red", QUAD_V, QUAD_F, ([0, 1.5, -1.5], _q([0, 0, 1], 0), [1.5, 1.5, 1]), None),
    ("side", "green", QUAD_V, QUAD_F, ([-1.5, 1.5, 0], _q([0, 1, 0], 90), [1.5, 1.5, 1]), None),
    ("stand", None, None, None, ([0.3, 0.0, 0.2], _q([0, 1, 0], 25), [1, 1, 1]), None),
    ("block", "white", BOX.vertices, BOX.faces, ([0, 0.3, 0], _q([0, 0, 1], 0), [1, 1.5, 1]), "stand"),
    ("lamp", "lamp", QUAD_V, QUAD_F, ([0, 2.9, 0], _q([1, 0, 0], 90), [0.4, 0.4, 1]), None),
]
COLOURS = {"white": [0.75, 0.75, 0.75], "red": [0.7, 0.1, 0.1], "green": [0.1, 0.6, 0.15]}


def gltf_file(path) -> str:
    g = Gltf()
    mats = {k: g.add("materials", {"name": k, "pbrMetallicRoughness": {"baseColorFactor": c + [1],
                                                                       "metallicFactor": 0, "roughnessFactor": 1}})
            for k, c in COLOURS.items()}
    mats["lamp"] = g.add("materials", {"name": "lamp", "emissiveFactor": [1, 0.9, 0.8],
                                       "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}})
    ids = {}
    for name, mat, v, f, (t, q, s), parent in PARTS:
        kw = dict(name=name, translation=t, rotation=q, scale=s)
        if v is not None:
            kw["mesh"] = g.mesh(v, f, material=mats[mat])
        ids[name] = g.node(root=parent is None, **kw)
        if parent is not None:
            g.doc["nodes"][ids[parent]].setdefault("children", []).append(ids[name])
    g.add("cameras", {"type": "perspective", "perspective": {"yfov": math.radians(50), "aspectRatio": 1.0}})
    g.node(name="eye", camera=0, translation=[0, 1.5, 5])
    g.node(name="bulb", extensions={"KHR_lights_punctual": {"light": g.light(type="point", intensity=2.0)}},
           translation=[0.8, 2.0, 1.0])
    return g.write(path)


def toml_file(path) -> str:
    """The same scene as TOML: world-space vertices (the node matrices composed here), the
    materials glTF's mapping gives (k_s 0.04 for a rough dielectric: docs/scene-format.md)."""
    world = {}
    lines = ['unit = "m"', "[camera]", "position = [0, 1.5, 5]", "look_at = [0, 1.5, 4]", "fov = 50",
             "[render]", "width = 512", "height = 512"]
    for k, c in COLOURS.items():
        lines += [f"[materials.{k}]", f"kd = {c}", "ks = 0.04", "shininess = 1.0"]
    lines += ["[materials.lamp]", "kd = 0", "ks = 0.04", "shininess = 1.0", "emission = [1, 0.9, 0.8]",
              "[[lights]]", 'type = "point"', "position = [0.8, 2.0, 1.0]", "intensity = 2.0"]
    for name, mat, v, f, (t, q, s), parent in PARTS:
        world[name] = (world[parent] if parent else np.eye(4)) @ _trs(t, q, s)
        if v is None:
            continue
        w = np.asarray(v, np.float32).astype(float) @ world[name][:3, :3].T + world[name][:3, 3]  # as the buffer holds them
        lines += ["[[objects]]", f'name = "{name}"', 'type = "mesh"', f'material = "{mat}"',
                  f"vertices = {w.tolist()}", f"faces = {np.asarray(f).tolist()}"]
    lines += ["[[lights]]", 'type = "area"', 'object = "lamp"']
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return str(path)


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    d = tmp_path_factory.mktemp("same")
    return d, raytrace.load_scene(gltf_file(d / "room.glb")), raytrace.load_scene(toml_file(d / "room.toml"))


def test_the_two_files_are_the_same_scene(scenes):
    _, g, t = scenes
    assert [o.name for o in g.objects] == [o.name for o in t.objects]
    for a, b in zip(g.objects, t.objects):
        np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-12)
        assert np.array_equal(a.faces, b.faces)
    for a, b in zip(g.materials, t.materials):
        np.testing.assert_allclose([a.kd, a.ks, a.emission], [b.kd, b.ks, b.emission], atol=1e-12)
    assert sorted(x.kind for x in g.lights) == sorted(x.kind for x in t.lights) == ["area", "point"]


def test_the_same_patches_and_radiosity(scenes):
    _, g, t = scenes
    a = radiosity.solve(g, max_patch_area=AREA, tol=1e-8)
    b = radiosity.solve(t, max_patch_area=AREA, tol=1e-8)
    assert a.patches.count == b.patches.count > 100
    np.testing.assert_allclose(a.patches.corners, b.patches.corners, atol=1e-9)
    np.testing.assert_array_equal(a.patches.object, b.patches.object)
    peak = float(np.max(b.radiance))
    assert peak > 0.1 and np.max(b.radiance[:, 0] - b.radiance[:, 1]) > 0.01   # lit, with colour
    np.testing.assert_allclose(a.radiance, b.radiance, atol=TOL * peak)


def test_the_bakes_have_the_same_vertices_and_values(scenes):
    d, g, t = scenes
    sa = radiosity.bake(g, out=str(d / "from_gltf.glb"), max_patch_area=AREA)
    sb = radiosity.bake(t, out=str(d / "from_toml.glb"), max_patch_area=AREA)
    assert sa["patches"] == sb["patches"] and sa["baked_vertices"] == sb["baked_vertices"]
    za, zb = np.load(d / "from_gltf.npz"), np.load(d / "from_toml.npz")
    np.testing.assert_allclose(za["vertices"], zb["vertices"], atol=1e-9)
    peak = float(zb["vertex_values"].max())
    np.testing.assert_allclose(za["vertex_values"], zb["vertex_values"], atol=TOL * peak)
