"""The glTF 2.0 container: GLB chunks or JSON, buffers (GLB binary chunk, files, data: URIs),
buffer views and accessors (strided, normalized, sparse) as numpy arrays.

Every problem is one :class:`SceneError` naming the file and the element
(``model.gltf: buffers[0]: no such file 'model.bin'``). The mapping onto a scene is
:mod:`raytrace.scene.gltf`.
"""
from __future__ import annotations

import base64
import json
import math
import os
import struct
import urllib.parse

import numpy as np

from raytrace.scene.schema import SceneError

COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


class Container:
    """One glTF document and its binary data; ``unmapped`` collects what the mapping skips."""

    def __init__(self, path: str, data: bytes | None, label: str):
        self.label, self.dir = label, os.path.dirname(os.path.abspath(path)) if path else "."
        if data is None:
            if not os.path.isfile(path):
                raise SceneError(f"{label}: no such scene file")
            with open(path, "rb") as fh:
                data = fh.read()
        self.bin = None
        if data[:4] == b"glTF":
            self.doc = self._glb(data)
        else:
            try:
                self.doc = json.loads(data.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                self.fail("(top level)", f"neither a GLB nor glTF JSON: {e}")
        if not isinstance(self.doc, dict):
            self.fail("(top level)", "the glTF JSON is not an object")
        self.buffers, self.textures, self.unmapped = {}, {}, []

    # -- errors, warnings and JSON access --------------------------------------------------------
    def fail(self, where: str, msg: str):
        raise SceneError(f"{self.label}: {where}: {msg}")

    def note(self, what: str):
        if what not in self.unmapped:
            self.unmapped.append(what)

    def get(self, kind: str, i, where: str) -> dict:
        items = self.doc.get(kind, [])
        if not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < len(items) or not isinstance(items[i], dict):
            self.fail(where, f"{kind}[{i}] does not exist ({len(items)} {kind})")
        return items[i]

    def numbers(self, obj: dict, key: str, n: int, default, where: str, lo=-math.inf, hi=math.inf) -> np.ndarray:
        v = obj.get(key, default)
        if v is None:
            self.fail(f"{where}.{key}", "missing required property")
        try:
            a = np.asarray(v, np.float64).reshape(n) if n else np.float64(v)
        except (TypeError, ValueError):
            self.fail(f"{where}.{key}", f"expected {n or 1} numbers, got {v!r}")
        if not np.all(np.isfinite(a)) or np.any(a < lo) or np.any(a > hi):
            self.fail(f"{where}.{key}", f"{v!r} is outside [{lo:g}, {hi:g}]")
        return a

    # -- containers and buffers --------------------------------------------------------------------
    def _glb(self, data: bytes) -> dict:
        if len(data) < 20:
            self.fail("(top level)", "truncated GLB header")
        _, version, length = struct.unpack_from("<4sII", data)
        if version != 2:
            self.fail("(top level)", f"GLB version {version}, not 2")
        pos, doc = 12, None
        while pos + 8 <= min(length, len(data)):
            size, kind = struct.unpack_from("<II", data, pos)
            chunk = data[pos + 8: pos + 8 + size]
            if len(chunk) != size:
                self.fail("(top level)", f"GLB chunk at byte {pos} is truncated")
            if kind == 0x4E4F534A:
                try:
                    doc = json.loads(chunk.decode("utf-8"))
                except (UnicodeDecodeError, json.JSONDecodeError) as e:
                    self.fail("(top level)", f"the GLB JSON chunk is not valid JSON: {e}")
            elif kind == 0x004E4942 and self.bin is None:
                self.bin = chunk
            pos += 8 + size
        if doc is None:
            self.fail("(top level)", "the GLB has no JSON chunk")
        return doc

    def _uri(self, uri: str, where: str) -> bytes:
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1])
            except (IndexError, ValueError):
                self.fail(where, "broken data: URI")
        path = os.path.join(self.dir, urllib.parse.unquote(uri))
        if not os.path.isfile(path):
            self.fail(where, f"no such file '{path}'")
        with open(path, "rb") as fh:
            return fh.read()

    def buffer(self, i, where: str) -> bytes:
        if i not in self.buffers:
            b = self.get("buffers", i, where)
            w = f"buffers[{i}]"
            if "uri" in b:
                data = self._uri(b["uri"], w)
            elif i == 0 and self.bin is not None:
                data = self.bin
            else:
                self.fail(w, "no uri and no GLB binary chunk")
            if len(data) < b.get("byteLength", 0):
                self.fail(w, f"{len(data)} bytes, but byteLength is {b.get('byteLength')}")
            self.buffers[i] = data
        return self.buffers[i]

    def view(self, j, where: str) -> tuple[bytes, int, int, int | None]:
        """(buffer, offset, length, byteStride) of bufferViews[j]."""
        bv = self.get("bufferViews", j, where)
        buf = self.buffer(bv.get("buffer"), f"bufferViews[{j}]")
        off, n = bv.get("byteOffset", 0), bv.get("byteLength", 0)
        if off + n > len(buf):
            self.fail(f"bufferViews[{j}]", f"bytes {off}..{off + n} lie beyond buffers[{bv.get('buffer')}] ({len(buf)} bytes)")
        return buf, off, n, bv.get("byteStride")

    def _array(self, view, offset: int, ctype, count: int, width: int, where: str, stride=None) -> np.ndarray:
        if ctype not in COMPONENTS:
            self.fail(where, f"componentType {ctype} is not a glTF component type")
        buf, voff, vlen, vstride = self.view(view, where)
        dt = np.dtype(COMPONENTS[ctype]).newbyteorder("<")
        elem = dt.itemsize * width
        stride = stride or vstride or elem
        need = offset + stride * (count - 1) + elem if count else 0
        if need > vlen:
            self.fail(where, f"needs {need} bytes but bufferViews[{view}] has {vlen}")
        return np.ndarray((count, width), dt, buffer=buf, offset=voff + offset, strides=(stride, dt.itemsize)).copy()

    def accessor(self, i, where: str) -> np.ndarray:
        """(count, width) float64 values of accessors[i] (normalized integers scaled to [−1, 1])."""
        acc = self.get("accessors", i, where)
        w = f"accessors[{i}]"
        ctype, typ, count = acc.get("componentType"), acc.get("type"), acc.get("count")
        if typ not in WIDTHS or not isinstance(count, int) or count < 0:
            self.fail(w, f"type {typ!r} / count {count!r} is not a valid accessor")
        width = WIDTHS[typ]
        if "bufferView" in acc:
            a = self._array(acc["bufferView"], acc.get("byteOffset", 0), ctype, count, width, w).astype(np.float64)
        else:
            a = np.zeros((count, width))
        if "sparse" in acc:
            sp = acc["sparse"]
            idx, vals = sp.get("indices", {}), sp.get("values", {})
            k = self._array(idx.get("bufferView"), idx.get("byteOffset", 0), idx.get("componentType"),
                            sp.get("count", 0), 1, f"{w}.sparse.indices").ravel().astype(np.int64)
            if k.size and (k.min() < 0 or k.max() >= count):
                self.fail(f"{w}.sparse.indices", f"index {int(k.max())} out of range for {count} elements")
            a[k] = self._array(vals.get("bufferView"), vals.get("byteOffset", 0), ctype, sp.get("count", 0),
                               width, f"{w}.sparse.values")
        if acc.get("normalized") and ctype in NORMALIZE:
            a = np.maximum(a / NORMALIZE[ctype], -1.0)
        return a

    def image_bytes(self, src, where: str) -> tuple[bytes, dict]:
        img = self.get("images", src, where)
        iw = f"images[{src}]"
        if "uri" in img:
            return self._uri(img["uri"], iw), img
        if "bufferView" in img:
            buf, off, n, _ = self.view(img["bufferView"], iw)
            return buf[off: off + n], img
        self.fail(iw, "no uri and no bufferView")
