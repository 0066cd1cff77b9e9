"""A bake written back into the node hierarchy of the glTF it came from.

When the scene was a glTF file read on its own (``Scene.nodes``, a
:class:`raytrace.scene.node_tree.NodeTree`), the bake keeps the file's scene: every node the scene
holds, by the same index when the scene holds them all, with its name, children, transform
(``matrix`` or TRS, as the file wrote it), camera and ``extras``. A node whose mesh was baked
gets a new mesh of its own (one per node, so two nodes that shared a mesh each carry their own
light), one primitive per baked primitive, in the node's **local** frame: the baked world-space
vertices times the inverse of the node's world matrix, the winding reversed back under a
mirroring matrix (glTF reverses it there itself). The primitives are what :mod:`radiosity.gltf`
writes (``COLOR_0``, ``NORMAL``, ``_RADIANCE``, the unlit material ``baked``); lights and other
extensions of the nodes are left out (their light is in the colours), and so are mirrors and
glass, which take no part in the bake (their nodes stay, without a mesh).

The vertices are written in the order a reader meets them (:func:`vertex_order`: the nodes depth
first from the roots, as :mod:`raytrace.scene.gltf` walks them, and a node's primitives in order);
the ``.npz`` beside the bake holds them in that order too, so that a ``baked = true`` object
matches the file's vertices with their radiance.

The file's cameras are kept on their nodes; ``scenes[0].extras.warplight.camera`` is the index of
the scene's camera among them (the viewer's first view). A file with no camera gets the bake's
``camera`` node (:func:`radiosity.gltf.camera`) as one more root.
"""
from __future__ import annotations

import copy

import numpy as np

from radiosity import gltf


def document(tree, vertices, faces, face_object, object_names, colors_linear, radiance, scale: float = 1.0,
             cam=None, aspect: float = 1.0, name: str = "bake", extras: dict | None = None) -> tuple[dict, bytes]:
    """The glTF JSON and binary buffer of a bake in ``tree``'s hierarchy, its vertices in the
    order :func:`vertex_order` gives (permute them with it first). ``vertices`` (V, 3) in
    scene units (times ``scale``: the file's units), ``faces`` (F, 3), ``face_object`` (F,) the
    index into ``object_names`` of each face's object; no vertex is shared by two objects (the
    vertex bake groups by object). Faces of an object ``tree`` does not know go to a root node
    ``bake`` in world space."""
    v = np.asarray(vertices, np.float64).reshape(-1, 3) * float(scale)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    face_object = np.asarray(face_object, np.int64).reshape(-1)
    cl = np.asarray(colors_linear, np.float64).reshape(-1, 3)
    rad = np.asarray(radiance, np.float64).reshape(-1, 3)
    buf = gltf.Buffer()
    nodes = [copy.deepcopy(n) for n in tree.nodes]
    roots = list(tree.roots)
    parts: dict = {}   # node index (None: unknown) → its primitives
    for _, ni, mine in _pieces(tree, face_object, object_names):
        used, local_f = np.unique(f[mine], return_inverse=True)
        local_f = local_f.reshape(-1, 3)
        pv = v[used]
        if ni is not None:
            m = np.asarray(tree.world[ni], np.float64)
            pv = (pv - m[:3, 3]) @ np.linalg.inv(m[:3, :3]).T
            if np.linalg.det(m[:3, :3]) < 0:
                local_f = local_f[:, ::-1]
        parts.setdefault(ni, []).append(gltf.primitive(buf, pv, local_f, None, cl[used], rad[used]))
    meshes, rank = [], _ranks(tree)
    for ni, prims in sorted(parts.items(), key=lambda kv: rank.get(kv[0], len(rank))):
        if ni is None:
            nodes.append({"name": "bake", "mesh": len(meshes)})
            roots.append(len(nodes) - 1)
            mesh_name = "bake"
        else:
            nodes[ni]["mesh"] = len(meshes)
            mesh_name = str(nodes[ni].get("name", f"node{ni}"))
        meshes.append({"name": mesh_name, "primitives": prims})
    ex = dict(extras or {})
    cams = [copy.deepcopy(c) for c in tree.cameras] if any("camera" in n for n in nodes) else []
    if cams:
        ex["camera"] = tree.camera if tree.camera is not None else 0
    elif cam is not None:
        c, node = gltf.camera(cam, aspect, scale, v)
        cams = [c]
        nodes.append(node)
        roots.append(len(nodes) - 1)
        ex["camera"] = 0
    for n in nodes:
        if "camera" in n and not cams:
            del n["camera"]
    doc = gltf.skeleton(tree.name or name, roots, nodes, meshes, buf, ex)
    if cams:
        doc["cameras"] = cams
    return doc, buf.bytes()


def _pieces(tree, face_object, object_names):
    """(object index, node index or None, its face indices) of each object with faces, in object order."""
    order = np.argsort(face_object, kind="stable")
    objects, starts = np.unique(face_object[order], return_index=True)
    for k, mine in zip(objects, np.split(order, starts[1:])):
        ni = tree.objects.get(object_names[k])
        if ni is not None and abs(np.linalg.det(np.asarray(tree.world[ni])[:3, :3])) < 1e-300:
            ni = None   # a node scaled to nothing has no local frame: its faces stay in world space
        yield int(k), ni, mine


def _ranks(tree) -> dict:
    """Node index → its place depth first from the roots, children in order (raytrace.scene.gltf's
    walk); the world-space ``bake`` node (None) is not in it and goes last."""
    out, stack = {}, list(reversed(tree.roots))
    while stack:
        ni = stack.pop()
        out[ni] = len(out)
        stack += list(reversed(tree.nodes[ni].get("children", [])))
    return out


def vertex_order(tree, faces, face_object, object_names) -> np.ndarray:
    """The vertex indices in the order :func:`document` writes them: its nodes depth first, a
    node's objects in object order, an object's vertices ascending (the vertex bake gives every
    object vertices of its own)."""
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    rank = _ranks(tree)
    pieces = sorted(_pieces(tree, np.asarray(face_object, np.int64).reshape(-1), object_names),
                    key=lambda p: (rank.get(p[1], len(rank)), p[0]))
    parts = [np.unique(f[mine]) for _, _, mine in pieces]
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)
