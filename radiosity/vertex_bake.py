"""Baking a per-patch radiosity solution into a displayable vertex-coloured mesh.

Conventions
-----------
* ``values`` are radiometric exitance B per patch, linear RGB (W / m^2 per
  channel in scene units; any consistent linear unit works), float64.
* A patch's corners become mesh vertices.  Corners are merged into one vertex
  only when they are at the same position (quantised to 1e-9 of the bounding
  box diagonal), belong to the same ``group`` (caller encodes object and
  material) and their patch normals are within the crease angle; so colour
  never bleeds across objects, materials or creases.
* A vertex value is the area-weighted mean of its patches' values, clamped to
  be non-negative afterwards.
* Display colours are 8-bit sRGB, produced by :func:`to_display`; a glTF holds them linear
  (:func:`display_linear`, before the sRGB encoding) and in metres (:mod:`radiosity.gltf`).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import trimesh

from radiosity.solver import row_sums
from radiosity import gltf, gltf_nodes
from raytrace.numerics import srgb_decode, srgb_encode
from raytrace.render.film import atomic_write

_QUANT = 1e-9  # position quantum, relative to the bounding-box diagonal
MESH_EXTS = (".glb", ".gltf", ".ply")


def _corner_clusters(key: np.ndarray, normals: np.ndarray, cos_max: float) -> np.ndarray:
    """Greedy per-key clustering of unit normals; returns a label per item.

    Each round, the first unassigned item of every key becomes a leader and
    takes all unassigned items of its key whose normal is within the angle.
    Rounds = the largest number of clusters at one position (small).
    """
    n = len(key)
    label = np.full(n, -1, dtype=np.int64)
    leader_of = np.full(int(key.max()) + 1 if n else 0, -1, dtype=np.int64)
    while True:
        idx = np.flatnonzero(label < 0)
        if len(idx) == 0:
            return label
        ukeys, first = np.unique(key[idx], return_index=True)
        leader_of[ukeys] = idx[first]
        ld = leader_of[key[idx]]
        take = (np.einsum("ij,ij->i", normals[idx], normals[ld]) >= cos_max) | (idx == ld)
        label[idx[take]] = ld[take]


def bake_vertices(corners, values, groups, normals, areas, crease_angle_deg=30.0):
    """Turn patches into a mesh with per-vertex values.

    corners (P,3,3), values (P,C) (C channels, RGB or several fields side by side), groups (P,)
    int, normals (P,3), areas (P,).
    Returns ``(vertices (V,3) float64, faces (P,3) int64, vertex_values (V,C))``
    where ``faces[p]`` are the vertices of patch p (same winding as corners).
    """
    corners = np.asarray(corners, dtype=np.float64).reshape(-1, 3, 3)
    P = len(corners)
    values = np.asarray(values, dtype=np.float64).reshape(P, -1)
    groups = np.asarray(groups, dtype=np.int64).reshape(P)
    nrm = np.asarray(normals, dtype=np.float64).reshape(P, 3)
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    areas = np.asarray(areas, dtype=np.float64).reshape(P)
    if P == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3))

    pos = corners.reshape(-1, 3)  # corner c = 3 p + i
    lo = pos.min(axis=0)
    diag = float(np.linalg.norm(pos.max(axis=0) - lo)) or 1.0
    q = np.round((pos - lo) / (diag * _QUANT)).astype(np.int64)
    keys = np.column_stack([q, np.repeat(groups, 3)])
    _, key = np.unique(keys, axis=0, return_inverse=True)
    key = key.reshape(-1)

    cos_max = np.cos(np.radians(float(crease_angle_deg))) - 1e-12
    label = _corner_clusters(key, np.repeat(nrm, 3, axis=0), cos_max)
    leaders, vid = np.unique(label, return_inverse=True)
    vid = vid.reshape(-1)
    V = len(leaders)

    w = np.repeat(np.maximum(areas, 0.0), 3)
    cval = np.repeat(values, 3, axis=0)
    wsum = np.bincount(vid, weights=w, minlength=V)
    cnt = np.bincount(vid, minlength=V).astype(np.float64)
    out = np.empty((V, values.shape[1]))
    for ch in range(values.shape[1]):
        s_w = np.bincount(vid, weights=w * cval[:, ch], minlength=V)
        s_u = np.bincount(vid, weights=cval[:, ch], minlength=V)
        # fall back to a plain mean where all sharing patches have zero area
        out[:, ch] = np.where(wsum > 0, s_w / np.where(wsum > 0, wsum, 1.0), s_u / cnt)
    return pos[leaders].copy(), vid.reshape(P, 3).astype(np.int64), np.maximum(out, 0.0)


def vertex_weights(sol) -> np.ndarray:
    """Weights of a solution's patches in their vertices' averages: area × openness, where the
    openness is the patch's form-factor row sum over the median row sum (how much of its
    hemisphere is not blocked at once). A patch buried under another surface (the ceiling above
    a lamp that hangs just below it, the floor under a block) has B ≈ 0 and openness ≈ 0, so it
    no longer darkens the visible vertices it shares; one half covered counts half. Against a
    path tracer this took the classic box's split render from 3.6 % to 3.1 % relative RMSE at the
    default patch size (docs/performance.md).
    """
    rs = getattr(sol, "row_sums", None)
    rs = np.clip(row_sums(sol.F) if rs is None else rs, 0.0, None)
    med = float(np.median(rs)) or 1.0
    o = getattr(sol, "openness", None)
    area = sol.patches.area if o is None else sol.patches.area * o   # the visible part
    return np.maximum(area, 1e-300) * np.maximum(rs / med, 1e-9)


def display_linear(values, exposure=1.0, tonemap="reinhard") -> np.ndarray:
    """Steps 1 and 2 of :func:`to_display`: the linear display value in [0, 1] (float64), after
    the exposure and the tone map, before the sRGB encoding. This is what a glTF's ``COLOR_0``
    holds: a viewer that encodes its output as sRGB shows exactly our display colours.
    """
    x = np.asarray(values, dtype=np.float64) * 2.0 ** float(exposure)
    x = np.clip(np.nan_to_num(x, nan=0.0), 0.0, 1e300)  # keep +inf finite
    if tonemap == "reinhard":
        y = x / (1.0 + x)
    elif tonemap == "clamp":
        y = np.minimum(x, 1.0)
    else:
        raise ValueError(f"unknown tonemap {tonemap!r}; use 'reinhard' or 'clamp'")
    return y


def to_display(values, exposure=1.0, tonemap="reinhard") -> np.ndarray:
    """Map linear radiometric RGB to 8-bit sRGB, element-wise.

    1. exposure in stops:     x = values * 2**exposure   (NaN -> 0)
    2. tone map:              "reinhard": y = x / (1 + x) for x >= 0
                              "clamp":    y = clip(x, 0, 1)
       (negative x -> 0 in both)            (1 and 2: :func:`display_linear`)
    3. sRGB OETF:             s = 12.92 y                 if y <= 0.0031308
                              s = 1.055 y**(1/2.4) - 0.055 otherwise
    4. quantise:              round(255 s) as uint8.
    Monotone non-decreasing in ``values``; 0 maps to 0.
    """
    s = srgb_encode(display_linear(values, exposure, tonemap))
    return np.round(np.clip(s, 0.0, 1.0) * 255.0).astype(np.uint8)


def _atomic_write(path: Path, data: bytes) -> None:
    """Write bytes through the project's one atomic writer (temporary file, then rename)."""
    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(data)
    atomic_write(str(path), write)


def write_baked_mesh(path, vertices, faces, vertex_values, colors_u8, colors_linear=None, unit: str = "m",
                     camera=None, aspect: float = 1.0, name: str = "bake", extras: dict | None = None,
                     nodes=None, face_object=None, object_names=None) -> list:
    """Write the baked mesh; returns the list of written paths.

    ``.glb`` / ``.gltf`` (buffer embedded; :mod:`radiosity.gltf`): positions in metres (the
    scene's coordinates times the metres in one ``unit``), ``COLOR_0`` linear float RGB
    (``colors_linear``, the display colour before its sRGB encoding; default: ``colors_u8``
    decoded), ``NORMAL``, the radiometric values as the custom attribute ``_RADIANCE``, an unlit
    white material, ``camera`` (a scene camera, optional) as a camera node with ``aspect``, and
    ``extras`` (the bake's statistics) in ``scenes[0].extras.warplight``. With ``nodes`` (the
    scene's :class:`~raytrace.scene.node_tree.NodeTree`: it was a glTF file), ``face_object`` (F,)
    (each face's object, an index into ``object_names``) the glTF keeps the file's node hierarchy,
    each baked object in its node's local frame (:mod:`radiosity.gltf_nodes`).
    ``.ply`` (scene units, as the scene): ``red, green, blue, alpha`` are the 8-bit **sRGB**
    display colours ``colors_u8``; the float32 vertex properties ``B_r, B_g, B_b`` are the
    linear radiometric values; header comments say so (with ``extras``' exposure and tone map).
    Always also writes ``<stem>.npz`` beside it, in scene units: ``vertices`` float64, ``faces``
    int64, ``vertex_values`` float32 (linear radiance), ``colors`` uint8 (sRGB), ``unit`` and
    ``mesh_scale`` (mesh-file lengths per scene length: metres per unit for glTF, 1 for PLY, so
    the preview and ``baked = true`` scenes scale the file back); ``path`` may itself be ``.npz``
    to write only that. Every file is written atomically (temp file in the same folder, then
    ``os.replace``).
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in MESH_EXTS + (".npz",):
        raise ValueError(
            f"unsupported baked-mesh extension {path.suffix!r} for {path}; "
            f"use one of {', '.join(MESH_EXTS + ('.npz',))}"
        )
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    vals = np.asarray(vertex_values, dtype=np.float32).reshape(-1, 3)
    cols = np.asarray(colors_u8, dtype=np.uint8).reshape(len(vertices), -1)
    if cols.shape[1] == 3:
        cols = np.column_stack([cols, np.full(len(cols), 255, np.uint8)])
    if colors_linear is None:
        colors_linear = srgb_decode(cols[:, :3] / 255.0)
    metres = gltf.metres_per_unit(unit)
    mesh_scale = metres if ext in (".glb", ".gltf") else 1.0
    hierarchy = nodes is not None and face_object is not None and ext in (".glb", ".gltf")
    if hierarchy:   # the vertices in the order the file's nodes hold them (radiosity.gltf_nodes)
        order = gltf_nodes.vertex_order(nodes, faces, face_object, object_names)
        if len(order) == len(vertices):
            inverse = np.empty(len(order), np.int64)
            inverse[order] = np.arange(len(order))
            vertices, vals, cols, faces = vertices[order], vals[order], cols[order], inverse[faces]
            colors_linear = np.asarray(colors_linear).reshape(-1, 3)[order]
        else:
            hierarchy = False   # some vertex belongs to no face: the flat file

    written = []
    if ext == ".ply":
        mesh = trimesh.Trimesh(vertices, faces, vertex_colors=cols, process=False)
        for ch, name_ in enumerate("rgb"):
            mesh.vertex_attributes[f"B_{name_}"] = vals[:, ch]
        _atomic_write(path, _ply_with_comments(mesh.export(file_type="ply"), unit, extras or {}))
        written.append(path)
    elif ext in (".glb", ".gltf"):
        ex = dict(extras or {}, unit=str(unit), metres_per_unit=metres)
        if hierarchy:
            doc, binary = gltf_nodes.document(nodes, vertices, faces, face_object, object_names, colors_linear, vals,
                                              scale=metres, cam=camera, aspect=aspect, name=name, extras=ex)
        else:
            doc, binary = gltf.document(vertices, faces, colors_linear, vals, scale=metres, cam=camera,
                                        aspect=aspect, name=name, extras=ex)
        _atomic_write(path, (gltf.glb_bytes if ext == ".glb" else gltf.gltf_bytes)(doc, binary))
        written.append(path)

    npz_path = path.with_suffix(".npz")
    buf = io.BytesIO()
    np.savez(buf, vertices=vertices, faces=faces, vertex_values=vals, colors=cols, unit=np.str_(unit),
             mesh_scale=np.float64(mesh_scale))
    _atomic_write(npz_path, buf.getvalue())
    written.append(npz_path)
    return written


def _ply_with_comments(data: bytes, unit: str, extras: dict) -> bytes:
    """The PLY with header comments that say what its colours and properties are."""
    how = ""
    if "exposure" in extras or "tonemap" in extras:
        how = f" (exposure {extras.get('exposure', 0):g} stops, {extras.get('tonemap', 'clamp')} tone map)"
    lines = [f"comment warplight radiosity bake; lengths in scene units ({unit or 'unit not given'})",
             f"comment red green blue alpha: 8-bit sRGB-encoded display colours{how}",
             "comment B_r B_g B_b: linear radiance per vertex (float32; no exposure, no tone map)"]
    magic, fmt, rest = data.split(b"\n", 2)   # 'ply', 'format ...', the rest of the header and the data
    return b"\n".join([magic, fmt, "\n".join(lines).encode(), rest])


def baked_mesh_scale(path) -> float:
    """Mesh-file lengths per scene length of a bake (its ``.npz``'s ``mesh_scale``; 1 for a bake
    written before it was recorded)."""
    with np.load(Path(path).with_suffix(".npz")) as z:
        return float(z["mesh_scale"]) if "mesh_scale" in z.files else 1.0


def load_baked_npz(path):
    """Read ``(vertices, faces, vertex_values)`` from a baked ``.npz``
    (given the ``.npz`` itself or the mesh path beside it)."""
    with np.load(Path(path).with_suffix(".npz")) as z:
        return z["vertices"], z["faces"], z["vertex_values"]
