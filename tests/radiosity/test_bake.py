import numpy as np
import pytest
import trimesh

from radiosity import gltf
from radiosity.vertex_bake import bake_vertices, display_linear, load_baked_npz, to_display, write_baked_mesh
from raytrace.numerics import srgb_encode

# two coplanar triangles sharing the edge (1,0,0)-(0,1,0); equal areas 0.5
QUAD = np.array(
    [
        [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
        [[1, 0, 0], [1, 1, 0], [0, 1, 0]],
    ],
    dtype=float,
)
UP = np.array([[0, 0, 1], [0, 0, 1]], float)
AREAS = np.array([0.5, 0.5])
VALS = np.array([[1.0, 1.0, 1.0], [3.0, 3.0, 3.0]])


def _value_at(verts, vvals, point):
    hits = np.flatnonzero(np.all(np.isclose(verts, point), axis=1))
    return vvals[hits]


def test_shared_edge_is_averaged():
    # tiny noise on a shared corner must still match (quantised positions)
    corners = QUAD.copy()
    corners[1, 0] += 1e-13
    v, f, vv = bake_vertices(corners, VALS, [0, 0], UP, AREAS)
    assert len(v) == 4 and f.shape == (2, 3)
    assert np.allclose(_value_at(v, vv, [1, 0, 0]), 2.0)
    assert np.allclose(_value_at(v, vv, [0, 1, 0]), 2.0)
    assert np.allclose(_value_at(v, vv, [0, 0, 0]), 1.0)
    assert np.allclose(_value_at(v, vv, [1, 1, 0]), 3.0)
    assert np.allclose(v[f], corners, atol=1e-12)


def test_area_weighting():
    v, f, vv = bake_vertices(QUAD, VALS, [0, 0], UP, [1.0, 3.0])
    assert np.allclose(_value_at(v, vv, [1, 0, 0]), (1 * 1 + 3 * 3) / 4)


def test_different_groups_do_not_blend():
    v, f, vv = bake_vertices(QUAD, VALS, [0, 1], UP, AREAS)
    assert len(v) == 6
    assert np.allclose(vv[f[0]], 1.0) and np.allclose(vv[f[1]], 3.0)


def test_crease_splits_and_small_angle_merges():
    # second triangle folded 90 degrees about the shared edge x=0 ... use the y axis
    a = np.array([[0, 0, 0], [0, 1, 0], [-1, 0, 0]], float)  # z=0 plane
    b = np.array([[0, 1, 0], [0, 0, 0], [0, 0, 1]], float)  # x=0 plane
    na = np.cross(a[1] - a[0], a[2] - a[0])
    nb = np.cross(b[1] - b[0], b[2] - b[0])
    assert abs(np.dot(na, nb)) < 1e-12  # 90 degree crease
    corners = np.stack([a, b])
    v, f, vv = bake_vertices(corners, VALS, [0, 0], np.stack([na, nb]), AREAS)
    assert len(v) == 6
    assert np.allclose(vv[f[0]], 1.0) and np.allclose(vv[f[1]], 3.0)
    # with a crease angle above 90 degrees the edge is shared again
    v, f, vv = bake_vertices(corners, VALS, [0, 0], np.stack([na, nb]), AREAS, 95.0)
    assert len(v) == 4
    assert np.allclose(_value_at(v, vv, [0, 0, 0]), 2.0)


def test_negative_values_clamped():
    vals = np.array([[-1.0, 0.5, -2.0], [-5.0, 0.5, 1.0]])
    v, f, vv = bake_vertices(QUAD, vals, [0, 1], UP, AREAS)
    assert np.all(vv >= 0)
    assert np.allclose(vv[f[0]], [0.0, 0.5, 0.0])


def test_to_display():
    assert np.all(to_display(np.zeros(3)) == 0)
    x = np.concatenate([[0.0], np.logspace(-6, 12, 400)])
    for tm in ("reinhard", "clamp"):
        out = to_display(x, exposure=0.0, tonemap=tm)
        assert out.dtype == np.uint8
        assert np.all(np.diff(out.astype(int)) >= 0)
    assert to_display(np.array([1e12]), tonemap="reinhard")[0] == 255
    assert to_display(np.array([100.0]), exposure=0.0)[0] >= 250
    # clamp + sRGB: 1 -> 255, 0.5 -> 188 (standard sRGB value)
    assert to_display(np.array([1.0, 0.5, -1.0]), exposure=0.0, tonemap="clamp").tolist() == [255, 188, 0]
    # exposure is in stops
    assert to_display(np.array([0.25]), 1.0, "clamp") == to_display(np.array([0.5]), 0.0, "clamp")
    with pytest.raises(ValueError):
        to_display(np.ones(3), tonemap="aces")


@pytest.mark.parametrize("ext", [".glb", ".gltf", ".ply", ".npz"])
def test_write_read_round_trip(tmp_path, ext, valid_gltf):
    v, f, vv = bake_vertices(QUAD, VALS, [0, 1], UP, AREAS)
    cols = to_display(vv)
    written = write_baked_mesh(tmp_path / f"baked{ext}", v, f, vv, cols)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted({f"baked{ext}", "baked.npz"})
    assert all(p.exists() for p in written)
    rv, rf, rvv = load_baked_npz(tmp_path / f"baked{ext}")
    assert np.array_equal(rv, v) and np.array_equal(rf, f)
    assert rvv.dtype == np.float32 and np.array_equal(rvv, vv.astype(np.float32))
    if ext == ".npz":
        return
    m = trimesh.load(tmp_path / f"baked{ext}", force="mesh", process=False)
    assert len(m.vertices) == len(v) == 6
    if ext == ".ply":
        colors = np.asarray(m.visual.vertex_colors)
        # the sRGB display colours survive (order may differ: match by position)
        for i, p in enumerate(v):
            j = np.flatnonzero(np.all(np.isclose(m.vertices, p), axis=1))
            assert any(np.array_equal(colors[jj, :3], cols[i]) for jj in j)
    else:
        # glTF: the file's order; COLOR_0 linear (its sRGB encoding is the display colour), NORMAL,
        # the radiance as _RADIANCE, an unlit white material
        assert np.allclose(m.vertices, v)
        doc, binary = gltf.read(tmp_path / f"baked{ext}")
        attrs = doc["meshes"][0]["primitives"][0]["attributes"]
        lin = gltf.accessor(doc, binary, attrs["COLOR_0"])
        assert lin.dtype == np.float32 and np.array_equal(np.round(srgb_encode(lin) * 255).astype(np.uint8), cols)
        assert np.allclose(gltf.accessor(doc, binary, attrs["NORMAL"]), [0, 0, 1])
        assert np.array_equal(gltf.accessor(doc, binary, attrs["_RADIANCE"]), vv.astype(np.float32))
        mat = doc["materials"][0]
        assert "KHR_materials_unlit" in mat["extensions"] and "KHR_materials_unlit" in doc["extensionsUsed"]
        assert mat["pbrMetallicRoughness"]["baseColorFactor"] == [1, 1, 1, 1]
        valid_gltf(tmp_path / f"baked{ext}")
    if ext == ".ply":
        header = (tmp_path / "baked.ply").read_bytes().split(b"end_header")[0].decode()
        assert "sRGB" in header and "comment B_r B_g B_b: linear radiance" in header
        # float radiometric values travel as extra vertex properties
        raw = m.metadata["_ply_raw"]["vertex"]["data"]
        for ch, name in enumerate("rgb"):
            assert np.array_equal(raw[f"B_{name}"], vv[:, ch].astype(np.float32))


def test_unknown_extension(tmp_path):
    with pytest.raises(ValueError, match="extension"):
        write_baked_mesh(tmp_path / "x.obj", np.zeros((3, 3)), [[0, 1, 2]], np.zeros((3, 3)), np.zeros((3, 3)))
    assert list(tmp_path.iterdir()) == []


def test_buried_patches_do_not_darken_the_vertices_they_share():
    """A patch that sees nothing (row sum 0: buried under another surface) gets no weight in its
    vertices' averages, a half-open one half."""
    import types

    from radiosity.vertex_bake import vertex_weights
    F = np.array([[0.0, 0.8, 0.0], [0.8, 0.0, 0.0], [0.0, 0.0, 0.0], ])
    F[2, 0] = 0.4
    sol = types.SimpleNamespace(F=F, patches=types.SimpleNamespace(area=np.array([1.0, 2.0, 1.0])))
    w = vertex_weights(sol)
    np.testing.assert_allclose(w, [1.0, 2.0, 0.5])
    sol.F = np.array([[0.0, 0.8], [0.0, 0.0]])
    sol.patches.area = np.array([1.0, 1.0])
    w = vertex_weights(sol)
    assert w[1] < 1e-8 < w[0]


def test_display_linear_is_the_display_colour_before_srgb():
    vals = np.array([[0.0, 0.01, 0.3], [0.7, 2.0, 50.0]])
    for tm in ("clamp", "reinhard"):
        lin = display_linear(vals, -1.0, tm)
        assert lin.min() >= 0 and lin.max() <= 1
        assert np.array_equal(np.round(srgb_encode(lin) * 255).astype(np.uint8), to_display(vals, -1.0, tm))


def test_gltf_is_in_metres_and_the_npz_in_scene_units(tmp_path, valid_gltf):
    """A bake in millimetres: the glTF holds metres, the .npz the scene's millimetres and the scale."""
    import types
    v, f, vv = bake_vertices(QUAD * 500.0, VALS, [0, 1], UP, AREAS)
    cam = types.SimpleNamespace(kind="perspective", position=[250.0, 250.0, 1000.0], look_at=[250.0, 250.0, 0.0],
                                up=[0.0, 1.0, 0.0], fov_deg=40.0)
    write_baked_mesh(tmp_path / "mm.glb", v, f, vv, to_display(vv), unit="mm", camera=cam, aspect=1.5,
                     name="quad", extras={"patches": 2})
    valid_gltf(tmp_path / "mm.glb")
    doc, binary = gltf.read(tmp_path / "mm.glb")
    pos = gltf.accessor(doc, binary, doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"])
    assert np.allclose(pos, v * 1e-3) and np.isclose(doc["accessors"][0]["max"][0], 0.5)
    cam_node = next(n for n in doc["nodes"] if "camera" in n)
    assert np.allclose(cam_node["translation"], [0.25, 0.25, 1.0])
    assert np.allclose(cam_node["rotation"], [0, 0, 0, 1])  # looking down -z already
    c = doc["cameras"][0]["perspective"]
    assert np.isclose(c["yfov"], np.radians(40.0)) and c["aspectRatio"] == 1.5 and 0 < c["znear"] < c["zfar"]
    assert doc["nodes"][0]["name"] == "quad" and {n["name"] for n in doc["nodes"]} == {"quad", "bake", "camera"}
    extras = doc["scenes"][0]["extras"]["warplight"]
    assert extras["patches"] == 2 and extras["unit"] == "mm" and extras["metres_per_unit"] == 1e-3
    with np.load(tmp_path / "mm.npz") as z:
        assert np.array_equal(z["vertices"], v) and str(z["unit"]) == "mm" and float(z["mesh_scale"]) == 1e-3
    with pytest.raises(ValueError, match="unit"):
        write_baked_mesh(tmp_path / "x.glb", v, f, vv, to_display(vv), unit="furlong")


def test_camera_rotation_quaternions_are_exact():
    """The camera node's quaternion turns glTF's camera axes (-z forward, +y up) onto ours."""
    import types
    rng = np.random.default_rng(1)
    for _ in range(200):
        pos, at, up = rng.normal(size=(3, 3))
        cam = types.SimpleNamespace(kind="perspective", position=pos, look_at=at, up=up, fov_deg=30.0)
        _, node = gltf.camera(cam, 1.0, 1.0, np.zeros((1, 3)))
        x, y, z, w = node["rotation"]
        assert np.isclose(x * x + y * y + z * z + w * w, 1.0)
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        f = (at - pos) / np.linalg.norm(at - pos)
        assert np.allclose(rot @ [0, 0, -1], f, atol=1e-9)
        r = np.cross(f, up) / np.linalg.norm(np.cross(f, up))
        assert np.allclose(rot @ [1, 0, 0], r, atol=1e-9)
