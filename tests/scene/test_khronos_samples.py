"""glTF files the team did not write: two CC0 samples of the Khronos Group's glTF-Sample-Assets
(tests/scene/data/khronos, README and licence files there) load as their READMEs describe,
render, and bake back into their own node hierarchy as valid glTF."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

import radiosity
import raytrace
from radiosity import gltf

DATA = Path(__file__).resolve().parent / "data" / "khronos"


def test_cameras_loads_its_square_and_both_cameras():
    sc = raytrace.load_scene(DATA / "Cameras.gltf")
    (sq,) = sc.objects
    # the unit square in z = 0, under the node's rotation of −45° about x (quaternion [−0.383, 0, 0, 0.92375])
    angle = 2 * math.degrees(math.asin(0.383 / math.hypot(0.383, 0.92375)))
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    local = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    np.testing.assert_allclose(sq.vertices, local @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), atol=1e-6)
    assert [n for n, _ in sc.cameras] == ["camera0", "camera1"]
    persp, ortho = (cam for _, cam in sc.cameras)
    assert persp.kind == "perspective" and math.isclose(persp.fov_deg, math.degrees(0.7))
    assert ortho.kind == "orthographic" and math.isclose(ortho.view_height, 2.0)
    np.testing.assert_allclose(persp.position, [0.5, 0.5, 3.0])
    assert sc.render["width"] == sc.render["height"]          # aspectRatio 1
    assert [x.kind for x in sc.lights] == ["point"]           # no light in the file: the key light


def test_simple_meshes_loads_one_triangle_twice():
    sc = raytrace.load_scene(DATA / "SimpleMeshes.gltf")
    a, b = sc.objects
    np.testing.assert_allclose(a.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_allclose(b.vertices, a.vertices + [1, 0, 0])
    np.testing.assert_allclose(a.normals, [[0, 0, 1]] * 3)


@pytest.mark.parametrize("asset", ["Cameras.gltf", "SimpleMeshes.gltf"])
def test_the_samples_render_and_bake(tmp_path, asset, valid_gltf):
    sc = raytrace.load_scene(DATA / asset)
    img = raytrace.render(sc, width=48, height=48, spp=1, device="cpu").image
    assert np.all(np.isfinite(img)) and img.max() > 0.05        # the key light shows the surface
    st = radiosity.bake(DATA / asset, out=tmp_path / "b.glb", max_patch_area=0.02, preview=tmp_path / "p.npy",
                        preview_size=32)
    assert st["converged"] and st["patches"] > len(sc.objects)
    valid_gltf(tmp_path / "b.glb")
    doc, _ = gltf.read(tmp_path / "b.glb")
    src = json.loads((DATA / asset).read_text())
    # the file's nodes and their transforms, one baked mesh per mesh node
    for a, b in zip(src["nodes"], doc["nodes"]):
        assert {k: a[k] for k in ("translation", "rotation", "camera") if k in a} == \
            {k: b[k] for k in ("translation", "rotation", "camera") if k in b}
        assert ("mesh" in a) == ("mesh" in b)
    assert len(doc["meshes"]) == sum("mesh" in n for n in src["nodes"])
    assert np.load(tmp_path / "p.npy").max() > 0.05
