import numpy as np
import pytest
import trimesh

from radiosity.vertex_bake import bake_vertices, load_baked_npz, to_display, write_baked_mesh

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
def test_write_read_round_trip(tmp_path, ext):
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
    colors = np.asarray(m.visual.vertex_colors)
    assert len(m.vertices) == len(v) == len(colors) == 6
    # colours survive (order may differ: match by position)
    for i, p in enumerate(v):
        j = np.flatnonzero(np.all(np.isclose(m.vertices, p), axis=1))
        assert any(np.array_equal(colors[jj, :3], cols[i]) for jj in j)
    if ext == ".ply":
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
