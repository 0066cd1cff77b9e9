"""Bicubic Bézier patches: reading, tessellating, and exact normals.

A patch has 16 control points P (4 × 4). Its surface is Q(u, v) = U·B·P·Bᵀ·Vᵀ with
U = [u³ u² u 1], V = [v³ v² v 1] and B the Bézier basis matrix; equivalently
Q = Σ_ij b_i(u)·b_j(v)·P_ij with the cubic Bernstein polynomials b. Normals come from the exact
partial derivatives ∂Q/∂u × ∂Q/∂v; where that vanishes (a patch edge collapsed to a point, as at
the teapot's lid and bottom) the derivative is taken a small step inside the patch instead.

The ``.bpt`` text format: the patch count, one line of 16 zero-based control-point indices per
patch (row-major), the point count, one ``x y z`` per point. ``scenes/teapot.bpt`` is the Utah
teapot.
"""
from __future__ import annotations

import numpy as np

#: Bézier basis: U·B gives the Bernstein weights [b0 b1 b2 b3] for U = [u³ u² u 1].
BASIS = np.array([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 3, 0, 0], [1, 0, 0, 0]], np.float64)

#: Step into the patch (in parameter space) for the normal at a degenerate point.
DEGENERATE_STEP = 1e-4


def read_bpt(path: str):
    """(control points (P, 4, 4, 3) float64) of the patches in a .bpt file."""
    with open(path) as fh:
        tokens = [ln for ln in (line.split("#", 1)[0].strip() for line in fh) if ln]
    n = int(tokens[0])
    idx = np.array([[int(x) for x in tokens[1 + k].split()] for k in range(n)], np.int64)
    m = int(tokens[1 + n])
    pts = np.array([[float(x) for x in tokens[2 + n + k].split()] for k in range(m)], np.float64)
    if idx.shape != (n, 16) or pts.shape != (m, 3) or idx.min() < 0 or idx.max() >= m:
        raise ValueError("malformed .bpt data")
    return pts[idx].reshape(n, 4, 4, 3)


def _powers(t):
    t = np.asarray(t, np.float64)
    return np.stack([t ** 3, t ** 2, t, np.ones_like(t)], -1)


def _dpowers(t):
    t = np.asarray(t, np.float64)
    return np.stack([3 * t ** 2, 2 * t, np.ones_like(t), np.zeros_like(t)], -1)


def evaluate(control: np.ndarray, u, v):
    """Q, ∂Q/∂u, ∂Q/∂v at parameters u, v (arrays of one shape) of one patch (4, 4, 3)."""
    bu, bv = _powers(u) @ BASIS, _powers(v) @ BASIS
    du, dv = _dpowers(u) @ BASIS, _dpowers(v) @ BASIS
    q = np.einsum("...i,...j,ijk->...k", bu, bv, control)
    qu = np.einsum("...i,...j,ijk->...k", du, bv, control)
    qv = np.einsum("...i,...j,ijk->...k", bu, dv, control)
    return q, qu, qv


def normals_at(control, u, v):
    """Unit normals ∂Q/∂u × ∂Q/∂v, stepping inside the patch where the cross product vanishes."""
    q, qu, qv = evaluate(control, u, v)
    n = np.cross(qu, qv)
    length = np.linalg.norm(n, axis=-1)
    scale = max(float(np.ptp(control.reshape(-1, 3), axis=0).max()), 1e-300)
    bad = length <= 1e-9 * scale * scale
    if bad.any():
        uu = np.where(u < 0.5, u + DEGENERATE_STEP, u - DEGENERATE_STEP)
        vv = np.where(v < 0.5, v + DEGENERATE_STEP, v - DEGENERATE_STEP)
        _, qu2, qv2 = evaluate(control, uu[bad], vv[bad])
        n[bad] = np.cross(qu2, qv2)
        length = np.linalg.norm(n, axis=-1)
    return n / np.where(length > 0, length, 1.0)[..., None]


def tessellate(patches: np.ndarray, resolution: int = 8):
    """Vertices (V, 3), faces (F, 3) and exact unit normals (V, 3) of patches (P, 4, 4, 3).

    Each patch becomes a (resolution + 1)² grid of vertices, two triangles per cell, wound so
    that the face normals follow ∂Q/∂u × ∂Q/∂v. Triangles of zero area (at collapsed edges) are
    kept; the ray tracer leaves them out of its BVH.
    """
    r = int(resolution)
    t = np.linspace(0.0, 1.0, r + 1)
    uu, vv = np.meshgrid(t, t, indexing="ij")
    verts, norms, faces = [], [], []
    i, j = np.meshgrid(np.arange(r), np.arange(r), indexing="ij")
    a = (i * (r + 1) + j).ravel()
    cell = np.stack([a, a + (r + 1), a + (r + 2), a + 1], 1)  # (u, v), (u+1, v), (u+1, v+1), (u, v+1)
    for k, ctrl in enumerate(patches):
        q, _, _ = evaluate(ctrl, uu, vv)
        verts.append(q.reshape(-1, 3))
        norms.append(normals_at(ctrl, uu, vv).reshape(-1, 3))
        base = k * (r + 1) ** 2
        faces.append(np.concatenate([cell[:, [0, 1, 2]], cell[:, [0, 2, 3]]]) + base)
    return np.concatenate(verts), np.concatenate(faces), np.concatenate(norms)


def grid_uvs(n_patches: int, resolution: int = 8) -> np.ndarray:
    """(V, 2) texture coordinates of :func:`tessellate`'s vertices: each patch's own (u, v)."""
    t = np.linspace(0.0, 1.0, int(resolution) + 1)
    uu, vv = np.meshgrid(t, t, indexing="ij")
    return np.tile(np.stack([uu.ravel(), vv.ravel()], 1), (n_patches, 1))
