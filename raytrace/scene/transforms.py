"""Object transforms: a list of steps applied in the written order, composed into one 4×4 matrix.

Each step is a table with one of

- ``translate = [x, y, z]``;
- ``rotate = [ax, ay, az]`` with ``degrees = a`` (optional ``pivot = [x, y, z]``);
- ``scale = s | [sx, sy, sz]`` (optional ``pivot``);
- ``shear = [xy, xz, yx, yz, zx, zy]``: x += xy·y + xz·z, y += yx·x + yz·z, z += zx·x + zy·y;
- ``matrix = [[…4…], …4 rows…]``: a 4×4 matrix, row-major, acting on column vectors (points
  [x, y, z, 1]); its last row must be [0, 0, 0, 1].

A step that flattens the object (a zero scale, a singular shear or matrix) or is not finite is a
one-line error naming its key. Points map by the matrix M; normals by the inverse transpose of its
3×3 part; a mirroring M (negative determinant) reverses the winding so faces keep facing out.
"""
from __future__ import annotations

import numpy as np
import trimesh

from raytrace.scene.schema import Table

STEPS = ("translate", "rotate", "scale", "shear", "matrix")

#: A step's 3×3 part is singular when its condition number reaches this (float64 cannot invert it).
MAX_CONDITION = 1e15


def _nonsingular(step: Table, key: str, m: np.ndarray):
    lin = m[:3, :3]
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(lin) if np.all(np.isfinite(lin)) else np.inf
    if not cond < MAX_CONDITION:
        step.fail("the matrix is singular (it flattens the object)", key)


def _matrix(step: Table) -> np.ndarray:
    rows = step.raw("matrix")
    if not isinstance(rows, list) or len(rows) != 4:
        step.fail("expected 4 rows of 4 numbers", "matrix")
    m = np.array([step.check_vector(r, 4, "matrix") for r in rows])
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        step.fail(f"the last row must be [0, 0, 0, 1] (an affine transform), got {m[3].tolist()}", "matrix")
    _nonsingular(step, "matrix", m)
    return m


def _shear(step: Table) -> np.ndarray:
    xy, xz, yx, yz, zx, zy = step.vector("shear", 6)
    m = np.eye(4)
    m[:3, :3] = [[1.0, xy, xz], [yx, 1.0, yz], [zx, zy, 1.0]]
    _nonsingular(step, "shear", m)
    return m


def step_matrix(step: Table) -> np.ndarray:
    """The 4×4 matrix of one transform step."""
    ops = [k for k in STEPS if step.has(k)]
    if len(ops) != 1:
        step.fail(f"each transform needs exactly one of {', '.join(STEPS)}")
    op = ops[0]
    if op == "translate":
        return trimesh.transformations.translation_matrix(step.vector("translate"))
    if op == "rotate":
        axis = step.vector("rotate")
        if np.linalg.norm(axis) == 0:
            step.fail("rotation axis is zero", "rotate")
        return trimesh.transformations.rotation_matrix(np.radians(step.number("degrees", required=True)),
                                                       axis, step.vector("pivot", default=[0, 0, 0]))
    if op == "scale":
        raw = step.raw("scale")
        factors = np.full(3, step.number("scale")) if not isinstance(raw, list) else step.vector("scale")
        if np.any(factors == 0):
            step.fail("a scale factor of 0 flattens the object", "scale")
        pivot = step.vector("pivot", default=[0, 0, 0])
        return (trimesh.transformations.translation_matrix(pivot) @ np.diag([*factors, 1.0])
                @ trimesh.transformations.translation_matrix(-pivot))
    if op == "shear":
        return _shear(step)
    return _matrix(step)


def transform_matrix(t: Table) -> np.ndarray:
    """The 4×4 matrix of an object's ``transforms`` list, applied in the written order."""
    m = np.eye(4)
    for step in t.tables("transforms"):
        s = step_matrix(step)
        step.finish()
        m = s @ m
    return m


def _normalize(n: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)


def apply_transform(m: np.ndarray, vertices, faces, normals):
    """Transform points by M and normals by the inverse transpose; mirror transforms keep winding."""
    v = vertices @ m[:3, :3].T + m[:3, 3]
    n = _normalize(normals @ np.linalg.inv(m[:3, :3]))  # (M^-T n) for row vectors
    if np.linalg.det(m[:3, :3]) < 0:
        faces = faces[:, ::-1].copy()
    return v, faces, n
