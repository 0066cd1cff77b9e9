"""Shear and matrix transforms: points against hand-computed values, normals by the inverse
transpose, and one-line errors naming the key."""
import numpy as np
import pytest

import raytrace
from raytrace import SceneError


def triangle(transforms, **extra):
    return {"camera": {"position": [0, 0, 9], "look_at": [0, 0, 0]}, "materials": {"m": {}},
            "objects": [dict({"type": "mesh", "material": "m", "vertices": [[1, 0, 0], [0, 2, 0], [0, 0, 3]],
                              "faces": [[0, 1, 2]], "transforms": transforms}, **extra)]}


def test_shear_moves_points_by_hand():
    # x += xy·y + xz·z, y += yx·x + yz·z, z += zx·x + zy·y with (xy, xz, yx, yz, zx, zy) = (1, 2, 3, 4, 5, 6)
    o = raytrace.load_scene(triangle([{"shear": [1, 2, 3, 4, 5, 6]}])).objects[0]
    # (1, 0, 0) → (1, 3, 5); (0, 2, 0) → (2, 2, 12); (0, 0, 3) → (6, 12, 3)
    np.testing.assert_allclose(o.vertices, [[1, 3, 5], [2, 2, 12], [6, 12, 3]])


def test_matrix_is_row_major_on_column_vectors_and_composes_in_order():
    m = [[0, -1, 0, 10], [1, 0, 0, 20], [0, 0, 2, 30], [0, 0, 0, 1]]   # 90° about z, z doubled, then moved
    o = raytrace.load_scene(triangle([{"matrix": m}, {"translate": [1, 1, 1]}])).objects[0]
    # (1, 0, 0) → (10, 21, 30) → (11, 22, 31); (0, 2, 0) → (8, 20, 30) → (9, 21, 31); (0, 0, 3) → (10, 20, 36) → (11, 21, 37)
    np.testing.assert_allclose(o.vertices, [[11, 22, 31], [9, 21, 31], [11, 21, 37]])


def test_normals_by_the_inverse_transpose():
    # the plane x + y = 1 (normal (1, 1, 0)/√2) under the shear x += 1·y: points (1 − t, t, z) go to
    # (1, t, z), the plane x = 1: its normal is (1, 0, 0), not the sheared (1, 1, 0) + (1, 0, 0)·1
    sc = {"camera": {"position": [0, 0, 9], "look_at": [0, 0, 0]}, "materials": {"m": {}},
          "objects": [{"type": "mesh", "material": "m", "smooth": True,
                       "vertices": [[1, 0, 0], [0, 1, 0], [0, 1, 1]], "faces": [[0, 1, 2]],
                       "transforms": [{"shear": [1, 0, 0, 0, 0, 0]}]}]}
    o = raytrace.load_scene(sc).objects[0]
    np.testing.assert_allclose(o.vertices[:, 0], 1.0)
    np.testing.assert_allclose(o.normals, [[1, 0, 0]] * 3, atol=1e-12)


@pytest.mark.parametrize("step, message", [
    ({"shear": [1, 0, 1, 0, 0, 0]}, r"transforms\[0\]\.shear: the matrix is singular"),       # x + y columns equal
    ({"shear": [1, 2]}, r"transforms\[0\]\.shear: expected 6 numbers"),
    ({"shear": [float("nan"), 0, 0, 0, 0, 0]}, r"transforms\[0\]\.shear: .* not finite"),
    ({"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]}, r"transforms\[0\]\.matrix: the matrix is singular"),
    ({"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}, r"transforms\[0\]\.matrix: the last row must be"),
    ({"matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, r"transforms\[0\]\.matrix: expected 4 rows"),
    ({"matrix": [[1, 0, 0, float("inf")], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, r"transforms\[0\]\.matrix: .* not finite"),
    ({"matrix": [[1, 0, 0, 0]] * 4, "shear": [0] * 6}, r"transforms\[0\]: each transform needs exactly one of"),
])
def test_bad_shear_and_matrix_are_one_line_errors(step, message):
    with pytest.raises(SceneError, match=r"objects\[0\]\." + message) as e:
        raytrace.load_scene(triangle([step]))
    assert "\n" not in str(e.value)


def test_mirroring_matrix_keeps_faces_facing_out():
    sc = triangle([{"matrix": [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}])
    o = raytrace.load_scene(sc).objects[0]
    t = o.vertices[o.faces[0]]
    n = np.cross(t[1] - t[0], t[2] - t[0])
    assert n @ np.array([-1, 1, 1]) > 0   # the original faced (1, 1, 1)·(6, 3, 2) > 0; mirrored in x
