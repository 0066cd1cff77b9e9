"""The split of primitive corners into vertices (``corners.split_corners``) against the plain
de-duplication of every corner's (position, group, UV) by ``corners.unique_rows``, and the merge of
trimesh's revolved shapes (``primitives.revolved``) against trimesh's processing."""
import numpy as np
import pytest
import trimesh

from raytrace.scene import corners, primitives


def split_by_deduplication(vertices, faces, corner_uv, groups):
    """The reference: one vertex per distinct (position, group, UV bits) of the corners, in sorted order."""
    vid = np.asarray(faces, np.int64).ravel()
    g = np.repeat(groups, 3)
    uv = np.asarray(corner_uv, np.float64).reshape(-1, 2)
    first, inv = corners.unique_rows(np.column_stack([vid * (int(g.max()) + 1) + g, (uv + 0.0).view(np.int64)]))
    return np.asarray(vertices)[vid[first]], inv.reshape(-1, 3), uv[first]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_split_matches_the_deduplication_of_corners(seed):
    # random faces over few positions, UVs drawn from few values (so slots with one UV, with
    # several, and shared UVs across groups all occur) and three groups
    rng = np.random.default_rng(seed)
    vertices = rng.normal(size=(30, 3))
    faces = np.array([rng.choice(30, 3, replace=False) for _ in range(200)])
    uv = rng.choice([0.0, 0.25, 1.0], size=(200, 3, 2))
    uv[rng.random((200, 3)) < 0.7] = 0.5   # most corners agree
    groups = rng.integers(0, 3, 200)
    v, f, n, u = corners.split_corners(vertices, faces, uv, groups)
    rv, rf, ru = split_by_deduplication(vertices, faces, uv, groups)
    np.testing.assert_array_equal(f, rf)
    np.testing.assert_array_equal(v, rv)
    np.testing.assert_array_equal(u, ru)
    np.testing.assert_array_equal(v[f], vertices[faces])   # the faces keep their corners' positions
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)


@pytest.mark.parametrize("make", [lambda: primitives.uv_sphere(1.0, 9, 12), lambda: primitives.torus(1.0, 0.3, 12, 8),
                                  lambda: primitives.cylinder(1.0, 2.0, 10), lambda: primitives.icosphere(1.0, 1)])
def test_primitives_have_one_vertex_per_corner_key(make):
    v, f, n, uv = make()
    key = np.column_stack([v, n, uv])
    assert len(np.unique(key, axis=0)) == len(v)               # no two vertices alike
    assert len(np.unique(f)) == len(v)                         # every vertex used


@pytest.mark.parametrize("make, kw", [
    (trimesh.creation.uv_sphere, {"radius": 0.37, "count": [7, 9]}), (trimesh.creation.uv_sphere, {"count": [64, 128]}),
    (trimesh.creation.cylinder, {"radius": 2.5, "height": 0.3, "sections": 7}),
    (trimesh.creation.cone, {"radius": 1e-3, "height": 7.0, "sections": 1001}),
    (trimesh.creation.torus, {"major_radius": 3.0, "minor_radius": 1.1, "major_sections": 7, "minor_sections": 5})])
def test_revolved_shapes_are_trimeshs_processed_ones_bit_for_bit(make, kw):
    # the merge of the unprocessed shape by unique_rows against trimesh's own processing
    ref = make(**kw)
    v, f = primitives.revolved(make, **kw)
    assert v.tobytes() == np.asarray(ref.vertices, np.float64).tobytes()
    np.testing.assert_array_equal(f, ref.faces)
