"""Per-vertex and per-face colours that multiply a mesh's k_d.

Where they come from (docs/scene-format.md "Vertex colours"):

* inline on a ``type = "mesh"`` object: ``colors`` (one linear [r, g, b] in [0, 1] per vertex) or
  ``face_colors`` (one per face);
* a mesh file trimesh reads with colours (PLY vertex or face colours, OBJ ``v x y z r g b``, ...) or an in-memory
  ``trimesh.Trimesh`` with vertex or face colours: trimesh holds them as 8-bit sRGB, decoded to
  linear here;
* the glTF and OBJ importers (:mod:`raytrace.scene.gltf`'s ``COLOR_0``, linear by the glTF spec;
  :mod:`raytrace.scene.obj`'s ``v x y z r g b``, sRGB-decoded), which hand them over as ``colors``.

Face colours become vertex colours by giving every face its own three vertices
(:func:`split_faces`), so the kernel knows only one kind: colours at the vertices, interpolated
with the hit's barycentrics. A baked mesh (``baked = true``) ignores its file's colours: those are
the bake's own display colours.
"""
from __future__ import annotations

import numpy as np

from raytrace.numerics import srgb_decode
from raytrace.scene.schema import Table, short


def object_colors(t: Table, kind: str, mesh, n_vertices: int, n_faces: int, baked: bool):
    """(colours (N, 3) linear or None, per_face): an object's inline ``colors`` / ``face_colors``,
    else its mesh's colours (``mesh``: the trimesh it was read from, or None)."""
    inline = [k for k in ("colors", "face_colors") if t.has(k)]
    if len(inline) > 1:
        t.fail("give either colors (per vertex) or face_colors (per face), not both", "face_colors")
    if inline:
        key = inline[0]
        if kind != "mesh":
            t.fail(f"only meaningful on a type = \"mesh\" object (this one is a {kind})", key)
        n = n_vertices if key == "colors" else n_faces
        return _inline(t, key, n, "vertices" if key == "colors" else "faces"), key == "face_colors"
    if baked or mesh is None:
        return None, False
    c, per_face = trimesh_colors(mesh)
    if c is None or len(c) != (n_faces if per_face else n_vertices):
        return None, False
    return c, per_face


def trimesh_colors(mesh):
    """(colours (N, 3) linear or None, per_face) of a trimesh's colour visual: 8-bit sRGB, decoded."""
    visual = getattr(mesh, "visual", None)
    vkind = getattr(visual, "kind", None)
    if vkind not in ("vertex", "face"):
        return None, False
    c = np.asarray(visual.vertex_colors if vkind == "vertex" else visual.face_colors)
    return srgb_decode(c[:, :3].astype(np.float64) / 255.0), vkind == "face"


def _inline(t: Table, key: str, n: int, what: str) -> np.ndarray:
    raw = t.raw(key)
    try:
        a = np.asarray(raw, dtype=np.float64)
    except (ValueError, TypeError, OverflowError, RecursionError):
        a = None
    if a is None or a.ndim != 2 or a.shape[1] != 3:
        t.fail(f"expected a list of [r, g, b] colours, got {short(raw)}", key)
    if len(a) != n:
        t.fail(f"{len(a)} colours for {n} {what}", key)
    if not np.all(np.isfinite(a)) or np.any(a < 0) or np.any(a > 1):
        bad = int(np.argwhere(~((a >= 0) & (a <= 1)))[0, 0])
        t.fail(f"colour {bad} {short(a[bad].tolist())} is outside [0, 1]", key)
    return a


def split_faces(vertices, faces, normals, uvs, face_colors):
    """Every face on its own three vertices, carrying its face colour: (vertices, faces, normals,
    uvs, per-vertex colours)."""
    idx = faces.reshape(-1)
    return (vertices[idx], np.arange(len(idx), dtype=np.int64).reshape(-1, 3), normals[idx],
            None if uvs is None else uvs[idx], np.repeat(face_colors, 3, axis=0))
