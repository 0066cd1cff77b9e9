"""Hand-built glTF 2.0 files for the import tests: every accessor, node, camera and light spelled out."""
from __future__ import annotations

import base64
import io
import json
import struct

import numpy as np

FLOAT, UINT, USHORT = 5126, 5125, 5123


class Gltf:
    def __init__(self):
        self.doc = {"asset": {"version": "2.0"}, "buffers": [], "bufferViews": [], "accessors": [],
                    "meshes": [], "nodes": [], "scenes": [{"nodes": []}], "scene": 0}
        self.bin = bytearray()

    def accessor(self, values, ctype=FLOAT, typ=None, **extra) -> int:
        a = np.asarray(values)
        width = 1 if a.ndim == 1 else a.shape[1]
        dt = {FLOAT: "<f4", UINT: "<u4", USHORT: "<u2", 5121: "u1"}[ctype]
        raw = a.astype(dt).tobytes()
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(raw)})
        self.bin += raw
        acc = {"bufferView": len(self.doc["bufferViews"]) - 1, "componentType": ctype, "count": len(a),
               "type": typ or {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}[width], **extra}
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def mesh(self, positions, indices=None, normals=None, uvs=None, material=None, mode=None, colors=None) -> int:
        p = np.asarray(positions, np.float64)
        attrs = {"POSITION": self.accessor(p, min=p.min(0).tolist(), max=p.max(0).tolist())}
        if normals is not None:
            attrs["NORMAL"] = self.accessor(normals)
        if uvs is not None:
            attrs["TEXCOORD_0"] = self.accessor(uvs)
        if colors is not None:
            attrs["COLOR_0"] = self.accessor(colors)
        prim = {"attributes": attrs}
        if indices is not None:
            prim["indices"] = self.accessor(np.asarray(indices).ravel(), UINT)
        if material is not None:
            prim["material"] = material
        if mode is not None:
            prim["mode"] = mode
        self.doc["meshes"].append({"primitives": [prim]})
        return len(self.doc["meshes"]) - 1

    def node(self, root=True, **kw) -> int:
        self.doc["nodes"].append(kw)
        i = len(self.doc["nodes"]) - 1
        if root:
            self.doc["scenes"][0]["nodes"].append(i)
        return i

    def add(self, kind: str, item: dict) -> int:
        self.doc.setdefault(kind, []).append(item)
        return len(self.doc[kind]) - 1

    def light(self, **kw) -> int:
        ext = self.doc.setdefault("extensions", {}).setdefault("KHR_lights_punctual", {"lights": []})
        ext["lights"].append(kw)
        self.doc.setdefault("extensionsUsed", []).append("KHR_lights_punctual")
        return len(ext["lights"]) - 1

    def image(self, rgb: np.ndarray) -> int:
        """An embedded PNG (through a buffer view) and a texture of it."""
        from PIL import Image
        out = io.BytesIO()
        Image.fromarray(np.asarray(rgb, np.uint8)).save(out, format="PNG")
        raw = out.getvalue()
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(raw)})
        self.bin += raw
        img = self.add("images", {"bufferView": len(self.doc["bufferViews"]) - 1, "mimeType": "image/png"})
        return self.add("textures", {"source": img})

    def write(self, path, glb: bool | None = None) -> str:
        path = str(path)
        glb = path.endswith(".glb") if glb is None else glb
        doc = json.loads(json.dumps(self.doc))
        doc["buffers"] = [{"byteLength": len(self.bin)}]
        if glb:
            js = json.dumps(doc).encode()
            js += b" " * (-len(js) % 4)
            b = bytes(self.bin) + b"\0" * (-len(self.bin) % 4)
            body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(b), 0x004E4942) + b
            with open(path, "wb") as fh:
                fh.write(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)
        else:
            doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.bin)).decode()
            with open(path, "w") as fh:
                json.dump(doc, fh)
        return path


#: a unit quad in z = 0 facing +z, two triangles
QUAD_V = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
QUAD_F = [[0, 1, 2], [0, 2, 3]]
QUAD_UV = [[0, 1], [1, 1], [1, 0], [0, 0]]   # glTF: v down the image
