"""A baked mesh as glTF 2.0 (``.glb`` or ``.gltf``), written directly from numpy buffers.

What the file holds (``docs/guide.md``, "The baked mesh in other viewers"):

* one mesh, one triangle primitive, in **metres** (glTF's unit): positions are the scene's
  coordinates times the metres per scene unit (:data:`UNIT_METRES`, from ``Scene.unit``; a scene
  that does not say is taken to be in metres);
* ``COLOR_0`` (float32 RGB, linear, in [0, 1]): the display colour **before** the sRGB
  encoding, i.e. the radiance after the bake's exposure and tone map
  (:func:`radiosity.vertex_bake.display_linear`). A viewer that writes sRGB output shows exactly
  our display colours;
* ``NORMAL``: unit vertex normals (area-weighted face normals of the patches at the vertex);
* ``_RADIANCE`` (float32 RGB, a custom attribute): the radiometric values B per vertex, linear,
  unscaled: what the solver computed, with no exposure or tone map;
* the material ``baked``: white base colour, no metal, ``KHR_materials_unlit``: viewers show the
  vertex colours as they are, with no lighting of their own;
* a camera node ``camera``: the scene's camera (vertical field of view, the render's aspect);
* ``scenes[0].extras.warplight``: the bake's settings and statistics (patches, solver, timings,
  exposure, tone map, unit).

Nodes: ``<scene name>`` (the root) with the children ``bake`` (the mesh) and ``camera``.
"""
from __future__ import annotations

import base64
import json
import struct

import numpy as np

from raytrace.scene.formats import UNITS

#: metres per scene unit, for ``Scene.unit`` (the scene format's one table)
UNIT_METRES = UNITS
RADIANCE_ATTRIBUTE = "_RADIANCE"
_FLOAT, _UINT16, _UINT32 = 5126, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def metres_per_unit(unit: str | None) -> float:
    """Metres in one scene unit (``"mm"`` → 0.001; None or ``""``, a scene that does not say: 1);
    ValueError for a unit not in :data:`UNIT_METRES`."""
    key = str(unit or "m").strip().lower()
    if key not in UNIT_METRES:
        raise ValueError(f"unknown length unit {unit!r}; use one of {', '.join(UNIT_METRES)}")
    return UNIT_METRES[key]


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals (faces wound counter-clockwise seen from the front);
    a vertex with no area gets +y."""
    n = np.zeros_like(vertices, dtype=np.float64)
    if len(faces):
        tri = vertices[faces]
        fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        for k in range(3):
            np.add.at(n, faces[:, k], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), [0.0, 1.0, 0.0])


def _quaternion(m: np.ndarray) -> list:
    """Unit quaternion [x, y, z, w] of a 3×3 rotation matrix."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    q = np.asarray(q, np.float64)
    return (q / np.linalg.norm(q)).tolist()


def camera(cam, aspect: float, scale: float, vertices: np.ndarray) -> tuple[dict, dict]:
    """The glTF camera and its node for a :class:`raytrace.scene.model.Camera` (``kind``,
    ``position``, ``look_at``, ``up``, ``fov_deg`` or ``view_height``) with lengths times
    ``scale``; the clip planes enclose ``vertices`` (already scaled)."""
    pos = np.asarray(cam.position, np.float64) * scale
    f = np.asarray(cam.look_at, np.float64) * scale - pos
    f /= np.linalg.norm(f)
    r = np.cross(f, np.asarray(cam.up, np.float64))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    rot = np.column_stack([r, u, -f])  # glTF cameras look down -z with +y up
    far = float(np.max(np.linalg.norm(vertices - pos, axis=1))) * 2.0 if len(vertices) else 100.0 * scale
    far = max(far, 1e-6)
    if cam.kind == "perspective":
        c = {"type": "perspective", "name": "camera",
             "perspective": {"yfov": float(np.radians(cam.fov_deg)), "aspectRatio": float(aspect),
                             "znear": far * 1e-4, "zfar": far}}
    else:
        half = float(cam.view_height) * scale / 2.0
        c = {"type": "orthographic", "name": "camera",
             "orthographic": {"xmag": half * float(aspect), "ymag": half, "znear": 0.0, "zfar": far}}
    node = {"name": "camera", "camera": 0, "translation": pos.tolist(), "rotation": _quaternion(rot)}
    return c, node


class Buffer:
    """One binary buffer of 4-byte-aligned views and their accessors."""

    def __init__(self):
        self.chunks, self.length, self.views, self.accessors = [], 0, [], []

    def add(self, array: np.ndarray, component: int, kind: str, target: int, minmax: bool = False) -> int:
        data = np.ascontiguousarray(array).tobytes()
        self.views.append({"buffer": 0, "byteOffset": self.length, "byteLength": len(data), "target": target})
        self.chunks.append(data + b"\0" * (-len(data) % 4))
        self.length += len(data) + (-len(data) % 4)
        acc = {"bufferView": len(self.views) - 1, "componentType": component, "count": int(len(array)),
               "type": kind}
        if minmax:
            acc["min"] = np.min(array, axis=0).astype(float).tolist()
            acc["max"] = np.max(array, axis=0).astype(float).tolist()
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def bytes(self) -> bytes:
        return b"".join(self.chunks)


def primitive(buf: Buffer, v, f, n, colors_linear, radiance) -> dict:
    """The triangle primitive (material 0) of vertices ``v`` (V, 3) as written, faces ``f``,
    normals ``n`` (None: computed), ``COLOR_0`` and ``_RADIANCE``, its arrays added to ``buf``."""
    v = np.asarray(v, np.float64).reshape(-1, 3)
    f = np.asarray(f, np.int64).reshape(-1, 3)
    n = vertex_normals(v, f) if n is None else np.asarray(n, np.float64).reshape(-1, 3)
    index_type = (np.uint16, _UINT16) if len(v) < 65535 else (np.uint32, _UINT32)
    return {
        "attributes": {
            "POSITION": buf.add(v.astype(np.float32), _FLOAT, "VEC3", _ARRAY_BUFFER, minmax=True),
            "NORMAL": buf.add(n.astype(np.float32), _FLOAT, "VEC3", _ARRAY_BUFFER),
            "COLOR_0": buf.add(np.clip(np.asarray(colors_linear, np.float64).reshape(-1, 3), 0.0, 1.0)
                               .astype(np.float32), _FLOAT, "VEC3", _ARRAY_BUFFER),
            RADIANCE_ATTRIBUTE: buf.add(np.asarray(radiance, np.float32).reshape(-1, 3), _FLOAT, "VEC3",
                                        _ARRAY_BUFFER),
        },
        "indices": buf.add(f.reshape(-1).astype(index_type[0]), index_type[1], "SCALAR", _ELEMENT_ARRAY_BUFFER),
        "material": 0,
        "mode": 4,
    }


def skeleton(name: str, roots: list, nodes: list, meshes: list, buf: Buffer, extras: dict | None) -> dict:
    """A glTF document around ``nodes`` and ``meshes``: the unlit white material ``baked``, one
    scene ``name`` with the root nodes ``roots`` and the bake's ``extras``, ``buf``'s views."""
    return {
        "asset": {"version": "2.0", "generator": "warplight radiosity bake"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"name": str(name), "nodes": list(roots), "extras": {"warplight": dict(extras or {})}}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": [{"name": "baked", "extensions": {"KHR_materials_unlit": {}},
                       "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                                                "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{"byteLength": buf.length}],
    }


def document(vertices, faces, colors_linear, radiance, normals=None, scale: float = 1.0, cam=None,
             aspect: float = 1.0, name: str = "bake", extras: dict | None = None) -> tuple[dict, bytes]:
    """The glTF JSON and its binary buffer (see the module's docstring). ``vertices`` in scene
    units (written times ``scale``), ``faces`` (F, 3), ``colors_linear`` and ``radiance`` (V, 3),
    ``normals`` (V, 3) or None (computed), ``cam`` a scene camera or None."""
    v = np.asarray(vertices, np.float64).reshape(-1, 3) * float(scale)
    buf = Buffer()
    prim = primitive(buf, v, faces, normals, colors_linear, radiance)
    nodes = [{"name": str(name), "children": [1]}, {"name": "bake", "mesh": 0}]
    doc = skeleton(name, [0], nodes, [{"name": "bake", "primitives": [prim]}], buf, extras)
    if cam is not None:
        c, node = camera(cam, aspect, scale, v)
        doc["cameras"] = [c]
        nodes.append(node)
        nodes[0]["children"].append(2)
    return doc, buf.bytes()


def glb_bytes(doc: dict, binary: bytes) -> bytes:
    """A binary glTF: header, the JSON chunk (space-padded) and the BIN chunk (zero-padded)."""
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js
            + struct.pack("<I4s", len(binary), b"BIN\0") + binary)


def gltf_bytes(doc: dict, binary: bytes) -> bytes:
    """A text glTF with its buffer embedded as a base64 data URI."""
    doc = dict(doc, buffers=[{"byteLength": len(binary),
                              "uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode()}])
    return json.dumps(doc, indent=1).encode()


def read(path) -> tuple[dict, bytes]:
    """The JSON and the first buffer of a ``.glb`` or a ``.gltf`` with an embedded buffer (what
    :func:`document` writes), for tests and the viewer."""
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        jlen = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + jlen])
        off = 20 + jlen
        blen = struct.unpack_from("<I", data, off)[0]
        return doc, data[off + 8: off + 8 + blen]
    doc = json.loads(data)
    uri = doc["buffers"][0]["uri"]
    return doc, base64.b64decode(uri.split(",", 1)[1])


def accessor(doc: dict, binary: bytes, index: int) -> np.ndarray:
    """An accessor of a document :func:`read` returned, as a numpy array."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {_FLOAT: np.float32, _UINT16: np.uint16, _UINT32: np.uint32}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[acc["type"]]
    a = np.frombuffer(binary, dtype, acc["count"] * width, view["byteOffset"] + acc.get("byteOffset", 0))
    return a.reshape(-1, width) if width > 1 else a
