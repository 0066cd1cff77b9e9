"""Displacement mapping: an object's surface moved along its normals before the BVH is built.

A material with ``displacement_texture`` (a height map: its red channel, 0..1 as stored, or
"checker"), ``displacement_scale`` s (scene units of the object, before its transforms, per unit of
height; default 1) and ``displacement_resolution`` n (default 8) makes every object that uses it:

1. cut every triangle into n² (each edge into n parts; points on a shared edge are shared, so a
   closed mesh stays closed), positions, normals and UVs interpolated;
2. move every vertex p to p + s·h(uv)·n̂, h sampled as the kernels sample textures (the material's
   texture transform, wrap and bilinear filter: ``textures.sample``); the copies of one point with
   one normal (a split UV seam, a pole) take the mean of their heights, so they stay together;
3. recompute the vertex normals: area-weighted over the displaced faces that meet at a point with
   one normal before (a UV seam stays smooth, a crease stays a crease).

Shadows and silhouettes then show the displaced shape; the triangle count grows n²-fold (checked
against the budget before the cut, ``raytrace.limits``).
"""
from __future__ import annotations

import numpy as np

from raytrace.scene.primitives import face_normals, unique_rows
from raytrace.scene.textures import Texture, sample


def _grid(n: int):
    """Integer barycentric points (i, j) (weights (n − i − j, i, j)/n) and the n² sub-triangles
    over them, wound like the triangle."""
    ij = [(i, j) for i in range(n + 1) for j in range(n + 1 - i)]
    index = {p: k for k, p in enumerate(ij)}
    tris = []
    for i in range(n):
        for j in range(n - i):
            tris.append((index[i, j], index[i + 1, j], index[i, j + 1]))
            if i + j < n - 1:
                tris.append((index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]))
    ij = np.array(ij, np.int64)
    w = np.column_stack([n - ij[:, 0] - ij[:, 1], ij[:, 0], ij[:, 1]]) / float(n)   # each weight k/n exactly
    return w, np.array(tris, np.int64)


def subdivide(vertices, faces, normals, uvs, n: int, colors=None):
    """Every triangle cut into n²; vertices shared where they coincide in position, normal, UV and
    colour. Returns (vertices, faces, normals, uvs, colors); ``colors`` (V, 3) per-vertex colours, or
    None, are interpolated like the UVs."""
    if n <= 1:
        return vertices, faces, normals, uvs, colors
    w, tris = _grid(n)
    attrs = np.concatenate([vertices, normals, uvs] + ([] if colors is None else [colors]), 1)   # (V, 8 or 11)
    k = attrs.shape[1]
    corners = attrs[faces]                                         # (F, 3, k)
    # w·corners with each weight an exact k/n and the terms summed in a fixed order: a point on an
    # edge gets the same bits from both triangles that share the edge
    pts = (w[None, :, 0, None] * corners[:, None, 0] + w[None, :, 1, None] * corners[:, None, 1]
           + w[None, :, 2, None] * corners[:, None, 2])
    pts = pts.reshape(-1, k)
    new_faces = (tris[None] + (np.arange(len(faces)) * len(w))[:, None, None]).reshape(-1, 3)
    first, inv = unique_rows(pts)
    uniq = pts[first]
    n_hat = uniq[:, 3:6] / np.maximum(np.linalg.norm(uniq[:, 3:6], axis=1, keepdims=True), 1e-300)
    return uniq[:, :3], inv.reshape(-1)[new_faces], n_hat, uniq[:, 6:8], None if colors is None else uniq[:, 8:]


def displace(vertices, faces, normals, uvs, tex: Texture, scale: float, resolution: int, colors=None):
    """(vertices, faces, normals, uvs, colors) of the displaced, re-normalled surface (``colors``,
    per-vertex, or None, interpolated over the subdivision)."""
    v, f, n, uv, colors = subdivide(np.asarray(vertices, np.float64), np.asarray(faces, np.int64),
                                    np.asarray(normals, np.float64), np.asarray(uvs, np.float64), int(resolution),
                                    None if colors is None else np.asarray(colors, np.float64))
    # copies of one point with one normal (a split UV seam, a pole's copies) read different heights
    # where their UVs differ: each moves by their mean, so the surface stays closed
    point = unique_rows(np.concatenate([v, n], 1))[1]
    h = sample(tex, uv)[:, 0]
    mean = np.bincount(point, weights=h) / np.bincount(point)
    moved = v + (scale * mean[point])[:, None] * n
    fn = face_normals(moved, f)
    acc = np.zeros((int(point.max()) + 1, 3))
    for k in range(3):
        np.add.at(acc, point[f[:, k]], fn)
    new_n = acc[point]
    length = np.linalg.norm(new_n, axis=1, keepdims=True)
    new_n = np.where(length > 0, new_n / np.where(length > 0, length, 1.0), n)
    return moved, f, new_n, uv, colors
