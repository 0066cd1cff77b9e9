"""glTF 2.0 (``.gltf`` with its buffers, or ``.glb``) → a scene dict (:class:`~raytrace.scene.imported.Imported`).

The reader is our own, over the raw JSON and numpy: trimesh's glTF loader drops cameras,
``KHR_lights_punctual`` and the material extensions, and neither it nor pygltflib (a dataclass
view of the JSON; decoding accessors is still the caller's work) says which accessor or element of
a broken file is wrong. Here every problem is one :class:`SceneError` naming the file and the
element, ``model.glb: meshes[2].primitives[0]: index 913 out of range for 600 vertices``.

The mapping glTF → warplight is the table in ``docs/scene-format.md`` ("glTF 2.0 and OBJ/MTL
files"); whatever the file uses that is not mapped is named in one warning line.
"""
from __future__ import annotations

import io
import math

import numpy as np
from PIL import Image

from raytrace.scene import node_tree
from raytrace.scene.gltf_data import Container
from raytrace.scene.gltf_texture_transform import EXTENSION as TEXTURE_TRANSFORM, flipped_v
from raytrace.scene.imported import DEFAULT_MATERIAL, DEFAULT_WIDTH, Imported, finish_standalone, make_mesh
from raytrace.scene.schema import SceneError
from raytrace.scene.textures import WRAP_CLAMP, WRAP_REPEAT, Texture

#: extensions this reader maps (a file may require these)
SUPPORTED = ("KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_transmission",
             "KHR_materials_ior", "KHR_mesh_quantization", TEXTURE_TRANSFORM)
#: attributes read, or not needed (tangents are rebuilt from the UVs)
ATTRIBUTES = {"POSITION", "NORMAL", "TEXCOORD_0", "TANGENT"}
UNIT = "m"


def read(path: str, camera=None, standalone: bool = True, data: bytes | None = None, label: str | None = None) -> Imported:
    """Read a glTF file (or its bytes, ``data``) into a scene dict.

    ``camera`` picks a camera by name or index (default: the first in node order); ``standalone``
    adds what a scene on its own needs (a camera, a light: :func:`~raytrace.scene.imported.finish_standalone`).
    """
    try:
        return _Reader(path, data, label or path).scene(camera, standalone)
    except SceneError:
        raise
    except (TypeError, AttributeError, KeyError, IndexError, ValueError) as e:  # JSON of the wrong shape
        raise SceneError(f"{label or path}: malformed glTF ({type(e).__name__}: {e})".splitlines()[0]) from None


class _Reader(Container):
    """The mapping of one glTF document onto a scene dict (docs/scene-format.md)."""

    # -- textures and materials --------------------------------------------------------------------
    def texture(self, info: dict, where: str, srgb: bool) -> Texture:
        if not isinstance(info, dict) or "index" not in info:
            self.fail(where, "a texture reference needs an index")
        ext = info.get("extensions", {})
        tt = ext.get(TEXTURE_TRANSFORM, {})
        tw = f"{where}.extensions.{TEXTURE_TRANSFORM}"
        scale, rotation, offset = flipped_v(self.numbers(tt, "offset", 2, [0, 0], tw), float(
            self.numbers(tt, "rotation", 0, 0.0, tw)), self.numbers(tt, "scale", 2, [1, 1], tw))
        if tt.get("texCoord", info.get("texCoord", 0)) != 0:
            self.note("texCoord other than 0 (TEXCOORD_0 used)")
        for e in ext:
            if e != TEXTURE_TRANSFORM:
                self.note(e)
        key = (info["index"], srgb, *scale, rotation, *offset)
        if key not in self.textures:
            tex = self.get("textures", info["index"], where)
            src = tex.get("source")
            for e in tex.get("extensions", {}):
                self.note(e)
            data, img = self.image_bytes(src, f"textures[{info['index']}].source")
            iw = f"images[{src}]"
            try:
                c = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), np.float64) / 255.0
            except Exception as e:  # a broken image is one line for the user
                self.fail(iw, f"cannot decode the image: {e}".splitlines()[0])
            lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4) if srgb else c
            sampler = self.get("samplers", tex["sampler"], where) if "sampler" in tex else {}
            wraps = {sampler.get("wrapS", 10497), sampler.get("wrapT", 10497)}
            if 33648 in wraps:
                self.note("MIRRORED_REPEAT wrapping (repeat used)")
            if len(wraps) > 1:
                self.note("different wrapS and wrapT (clamp used)")
            self.textures[key] = Texture(lin[::-1].copy(), WRAP_CLAMP if 33071 in wraps else WRAP_REPEAT,
                                         sampler.get("magFilter") == 9728, scale, img.get("name", iw), offset, rotation)
        return self.textures[key]

    def material(self, i: int) -> dict:
        m, w = self.get("materials", i, "materials"), f"materials[{i}]"
        pbr = m.get("pbrMetallicRoughness", {})
        pw = f"{w}.pbrMetallicRoughness"
        base = self.numbers(pbr, "baseColorFactor", 4, [1, 1, 1, 1], pw, 0, 1)
        metal = float(self.numbers(pbr, "metallicFactor", 0, 1.0, pw, 0, 1))
        rough = float(self.numbers(pbr, "roughnessFactor", 0, 1.0, pw, 0, 1))
        ext = m.get("extensions", {})
        trans = float(self.numbers(ext.get("KHR_materials_transmission", {}), "transmissionFactor", 0, 0.0,
                                   f"{w}.extensions.KHR_materials_transmission", 0, 1))
        ior = float(self.numbers(ext.get("KHR_materials_ior", {}), "ior", 0, 1.5, f"{w}.extensions.KHR_materials_ior", 1, 10))
        strength = float(self.numbers(ext.get("KHR_materials_emissive_strength", {}), "emissiveStrength", 0, 1.0,
                                      f"{w}.extensions.KHR_materials_emissive_strength", 0))
        for e in ext:
            if e not in SUPPORTED:
                self.note(e)
        b = base[:3]
        f0 = ((ior - 1) / (ior + 1)) ** 2   # 0.04 at ior 1.5
        specular = metal * b + (1 - metal) * (1 - trans) * f0
        sharp = (1 - rough) ** 2
        alpha = rough * rough
        out = {"kd": (b * (1 - metal) * (1 - trans)).tolist(), "ks": (specular * (1 - sharp)).tolist(),
               "shininess": float(min(max(2 / max(alpha * alpha, 1e-12) - 2, 1.0), 10000.0)),
               "kr": (specular * sharp).tolist(), "kt": (b * (1 - metal) * trans).tolist(), "ior": ior,
               "emission": (self.numbers(m, "emissiveFactor", 3, [0, 0, 0], w, 0, 1) * strength).tolist()}
        if "baseColorTexture" in pbr:
            out["kd_texture"] = self.texture(pbr["baseColorTexture"], f"{pw}.baseColorTexture", True)
        if "normalTexture" in m:
            out["normal_texture"] = self.texture(m["normalTexture"], f"{w}.normalTexture", False)
            if m["normalTexture"].get("scale", 1.0) != 1.0:
                self.note("normalTexture.scale")
        if "metallicRoughnessTexture" in pbr:
            self.note("metallicRoughnessTexture")
        for key in ("occlusionTexture", "emissiveTexture"):
            if key in m:
                self.note(key)
        if "transmissionTexture" in ext.get("KHR_materials_transmission", {}):
            self.note("transmissionTexture")
        mode = m.get("alphaMode", "OPAQUE")
        if mode == "MASK":
            self.note("alphaMode MASK (drawn opaque)")
        elif mode == "BLEND" and base[3] < 1:
            self.note("alphaMode BLEND (drawn opaque)")
        return out  # doubleSided: every warplight surface is two-sided (docs/scene-format.md)

    # -- geometry ---------------------------------------------------------------------------------
    def primitive(self, mi: int, pi: int, p: dict):
        """(vertices, faces, normals or None, uvs or None, material index or None) or None."""
        w = f"meshes[{mi}].primitives[{pi}]"
        mode = p.get("mode", 4)
        if mode not in (4, 5, 6):
            self.note("points and lines primitives")
            return None
        attrs = p.get("attributes", {})
        if "POSITION" not in attrs:
            self.fail(w, "no POSITION attribute")
        pos = self.accessor(attrs["POSITION"], f"{w}.attributes.POSITION")
        if pos.shape[1] != 3:
            self.fail(f"{w}.attributes.POSITION", "positions must be VEC3")
        bad = np.argwhere(~np.isfinite(pos))
        if len(bad):
            self.fail(f"{w}.attributes.POSITION", f"vertex {int(bad[0, 0])} is not finite ({pos[bad[0, 0]].tolist()})")
        n = len(pos)
        if "indices" in p:
            idx = self.accessor(p["indices"], f"{w}.indices").ravel()
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                b = idx[(idx < 0) | (idx >= n)][0]
                self.fail(w, f"index {int(b)} out of range for {n} vertices")
            idx = idx.astype(np.int64)
        else:
            idx = np.arange(n)
        if mode == 4:
            faces = idx[: len(idx) // 3 * 3].reshape(-1, 3)
        elif mode == 5:
            k = np.arange(max(len(idx) - 2, 0))
            faces = np.stack([idx[k + k % 2], idx[k + 1 - k % 2], idx[k + 2]], 1)
        else:
            k = np.arange(1, max(len(idx) - 1, 1))
            faces = np.stack([np.full(len(k), idx[0]), idx[k], idx[k + 1]], 1) if len(idx) >= 3 else np.zeros((0, 3), np.int64)
        normals = uvs = None
        if "NORMAL" in attrs:
            normals = self.accessor(attrs["NORMAL"], f"{w}.attributes.NORMAL")
            if normals.shape != (n, 3) or not np.all(np.isfinite(normals)):
                self.fail(f"{w}.attributes.NORMAL", f"expected {n} finite VEC3 normals")
        if "TEXCOORD_0" in attrs:
            uvs = self.accessor(attrs["TEXCOORD_0"], f"{w}.attributes.TEXCOORD_0")
            if uvs.shape != (n, 2) or not np.all(np.isfinite(uvs)):
                self.fail(f"{w}.attributes.TEXCOORD_0", f"expected {n} finite VEC2 coordinates")
            uvs = np.stack([uvs[:, 0], 1.0 - uvs[:, 1]], 1)  # glTF's v runs down the image
        if "COLOR_0" in attrs:   # linear RGB(A) by the glTF spec; multiplies k_d (alpha dropped)
            col = self.accessor(attrs["COLOR_0"], f"{w}.attributes.COLOR_0")
            if len(col) != n or col.shape[1] not in (3, 4) or not np.all(np.isfinite(col)):
                self.fail(f"{w}.attributes.COLOR_0", f"expected {n} finite VEC3 or VEC4 colours")
            if col.shape[1] == 4 and np.any(col[:, 3] < 1):
                self.note("COLOR_0 alpha")
            if not hasattr(self, "colors"):
                self.colors = {}
            self.colors[mi, pi] = np.clip(col[:, :3], 0.0, 1.0)
        for a in attrs:
            if a not in ATTRIBUTES and a != "COLOR_0":
                self.note(f"attribute {a.split('_')[0] if a[-1].isdigit() else a}")
        if p.get("targets"):
            self.note("morph targets")
        for e in p.get("extensions", {}):
            self.note(e)
        return pos, faces, normals, uvs, p.get("material")

    # -- the scene --------------------------------------------------------------------------------
    def scene(self, camera, standalone: bool) -> Imported:
        doc = self.doc
        version = str(doc.get("asset", {}).get("version", ""))
        if not version.startswith("2"):
            self.fail("asset.version", f"'{version}' is not glTF 2.x")
        for e in doc.get("extensionsRequired", []):
            if e not in SUPPORTED:
                self.fail("extensionsRequired", f"extension '{e}' is required but not supported "
                                                f"(supported: {', '.join(SUPPORTED)})")
        for e in doc.get("extensionsUsed", []):
            if e not in SUPPORTED:
                self.note(e)
        for key in ("animations", "skins"):
            if doc.get(key):
                self.note(key)
        lights_ext = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
        names, mat_names = set(), []
        for i, m in enumerate(doc.get("materials", [])):
            nm = str(m.get("name") or f"material{i}") if isinstance(m, dict) else f"material{i}"
            mat_names.append(_unique(nm, names))
        data = {"unit": UNIT, "materials": {}, "lights": [], "objects": []}
        imp = Imported(data, materials=list(mat_names))
        used_mats, prims, obj_names = {}, {}, set()
        scenes = doc.get("scenes", [])
        if scenes:
            s = self.get("scenes", doc.get("scene", 0), "scene")
            roots = s.get("nodes", [])
        else:
            children = {c for nd in doc.get("nodes", []) for c in nd.get("children", [])}
            roots = [i for i in range(len(doc.get("nodes", []))) if i not in children]
        stack, worlds, obj_nodes, cam_nodes = [(r, np.eye(4)) for r in reversed(roots)], {}, {}, []
        while stack:
            ni, parent = stack.pop()
            node = self.get("nodes", ni, "scenes")
            if ni in worlds:
                self.fail(f"nodes[{ni}]", "the node appears twice in the hierarchy (a cycle or a shared child)")
            worlds[ni] = world = parent @ self.local(node, ni)
            stack += [(c, world) for c in reversed(node.get("children", []))]
            label = str(node.get("name") or f"node{ni}")
            if "mesh" in node:
                mi = node["mesh"]
                mesh = self.get("meshes", mi, f"nodes[{ni}].mesh")
                if "weights" in node or "weights" in mesh:
                    self.note("morph target weights")
                for pi, p in enumerate(mesh.get("primitives", [])):
                    if (mi, pi) not in prims:
                        prims[mi, pi] = self.primitive(mi, pi, p)
                    if prims[mi, pi] is None or len(prims[mi, pi][1]) == 0:
                        continue
                    pos, faces, normals, uvs, mat = prims[mi, pi]
                    v, f, nrm = _moved(world, pos, faces, normals)
                    if mat is None:
                        mname = "default"
                        data["materials"].setdefault(mname, dict(DEFAULT_MATERIAL))
                    else:
                        self.get("materials", mat, f"meshes[{mi}].primitives[{pi}].material")
                        if mat not in used_mats:
                            used_mats[mat] = self.material(mat)
                            data["materials"][mat_names[mat]] = used_mats[mat]
                        mname = mat_names[mat]
                    base = label if len(mesh["primitives"]) == 1 else f"{label}.{pi}"
                    name = _unique(base, obj_names)
                    data["objects"].append({"name": name, "type": "mesh", "material": mname,
                                            "mesh": make_mesh(v, f, nrm, uvs), "smooth": normals is not None})
                    obj_nodes[name] = ni
                    if (mi, pi) in getattr(self, "colors", {}):
                        data["objects"][-1]["colors"] = self.colors[mi, pi]
                    if np.any(np.asarray(data["materials"][mname].get("emission", 0)) > 0):
                        data["lights"].append({"type": "area", "object": name})
            if "camera" in node:
                ci = node["camera"]
                imp.cameras.append(self.camera(self.get("cameras", ci, f"nodes[{ni}].camera"), ci, world))
                cam_nodes.append(ni)
            light = node.get("extensions", {}).get("KHR_lights_punctual")
            if light is not None:
                li = light.get("light")
                if not isinstance(li, int) or not 0 <= li < len(lights_ext):
                    self.fail(f"nodes[{ni}].extensions.KHR_lights_punctual", f"no light {li!r}")
                data["lights"].append(self.light(lights_ext[li], li, world))
        if not data["objects"]:
            self.fail("meshes", "the file has no triangles")
        chosen, render = self.pick(imp.cameras, camera)
        imp.nodes = node_tree.from_gltf(doc, roots, worlds, obj_nodes, cam_nodes[self.picked] if cam_nodes else None)
        if standalone:
            finish_standalone(imp, chosen, render, "file")
        if self.unmapped:
            imp.warnings.insert(0, "not mapped: " + ", ".join(self.unmapped))
        return imp

    def local(self, node: dict, ni: int) -> np.ndarray:
        w = f"nodes[{ni}]"
        if "matrix" in node:
            return self.numbers(node, "matrix", 16, None, w).reshape(4, 4).T  # column-major
        t = self.numbers(node, "translation", 3, [0, 0, 0], w)
        x, y, z, q = self.numbers(node, "rotation", 4, [0, 0, 0, 1], w)
        s = self.numbers(node, "scale", 3, [1, 1, 1], w)
        norm = math.sqrt(x * x + y * y + z * z + q * q)
        if norm == 0:
            self.fail(f"{w}.rotation", "the quaternion is zero")
        x, y, z, q = x / norm, y / norm, z / norm, q / norm
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * q), 2 * (x * z + y * q)],
                      [2 * (x * y + z * q), 1 - 2 * (x * x + z * z), 2 * (y * z - x * q)],
                      [2 * (x * z - y * q), 2 * (y * z + x * q), 1 - 2 * (x * x + y * y)]])
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = r * s, t
        return m

    def camera(self, cam: dict, ci: int, world: np.ndarray):
        w = f"cameras[{ci}]"
        pos = world[:3, 3]
        fwd = world[:3, :3] @ [0.0, 0.0, -1.0]
        up = world[:3, :3] @ [0.0, 1.0, 0.0]
        d = {"position": pos.tolist(), "look_at": (pos + fwd / np.linalg.norm(fwd)).tolist(),
             "up": (up / np.linalg.norm(up)).tolist()}
        aspect = None
        if cam.get("type") == "perspective":
            p = cam.get("perspective", {})
            d.update(type="perspective", fov=math.degrees(float(self.numbers(p, "yfov", 0, None, f"{w}.perspective", 1e-6, math.pi - 1e-6))))
            if "aspectRatio" in p:
                aspect = float(self.numbers(p, "aspectRatio", 0, None, f"{w}.perspective", 1e-6))
            self.clip_depths(p, d, f"{w}.perspective")
        elif cam.get("type") == "orthographic":
            o = cam.get("orthographic", {})
            xmag = float(self.numbers(o, "xmag", 0, None, f"{w}.orthographic", 1e-12))
            ymag = float(self.numbers(o, "ymag", 0, None, f"{w}.orthographic", 1e-12))
            d.update(type="orthographic", view_height=2 * ymag)
            aspect = xmag / ymag
            self.clip_depths(o, d, f"{w}.orthographic")
        else:
            self.fail(f"{w}.type", f"{cam.get('type')!r} is not perspective or orthographic")
        d["_aspect"] = aspect
        return str(cam.get("name") or f"camera{ci}"), d

    def clip_depths(self, p: dict, d: dict, where: str):
        """``znear``/``zfar`` of a camera's projection as its ``near``/``far`` (no zfar: none)."""
        d["near"] = float(self.numbers(p, "znear", 0, 0.0, where, 0))
        if "zfar" in p:
            d["far"] = float(self.numbers(p, "zfar", 0, None, where, d["near"] + 1e-12))

    def pick(self, cameras: list, which):
        """The chosen camera dict (None: none in the file) and the render size its aspect gives."""
        if not cameras:
            if which is not None:
                self.fail("cameras", f"no camera {which!r}: the file has none")
            return None, None
        names = [n for n, _ in cameras]
        if which is None:
            k = 0
        elif isinstance(which, int) or (isinstance(which, str) and which.isdigit() and which not in names):
            k = int(which)
            if not 0 <= k < len(cameras):
                self.fail("cameras", f"no camera {k} (the file has {len(cameras)})")
        elif which in names:
            k = names.index(which)
        else:
            self.fail("cameras", f"no camera named '{which}' (cameras: {', '.join(names)})")
        cam, self.picked = dict(cameras[k][1]), k
        aspect = cam.pop("_aspect", None)
        for _, c in cameras:
            c.pop("_aspect", None)
        if aspect is None:
            return cam, None
        return cam, {"width": DEFAULT_WIDTH, "height": max(1, round(DEFAULT_WIDTH / aspect))}

    def light(self, lt: dict, li: int, world: np.ndarray) -> dict:
        w = f"extensions.KHR_lights_punctual.lights[{li}]"
        colour = self.numbers(lt, "color", 3, [1, 1, 1], w, 0, 1)
        # candela (point, spot) → radiant intensity, lux (directional) → irradiance, as they are:
        # warplight's diffuse term is k_d/π × irradiance, a Lambertian BRDF as glTF's
        # (docs/scene-format.md "Units of light")
        intensity = colour * float(self.numbers(lt, "intensity", 0, 1.0, w, 0))
        if "range" in lt:
            self.note("light range (inverse-square falloff kept)")
        fwd = world[:3, :3] @ [0.0, 0.0, -1.0]
        fwd = (fwd / np.linalg.norm(fwd)).tolist()
        kind = lt.get("type")
        if kind == "directional":
            return {"type": "directional", "direction": fwd, "intensity": intensity.tolist()}
        d = {"type": kind, "position": world[:3, 3].tolist(), "intensity": intensity.tolist()}
        if kind == "spot":
            s = lt.get("spot", {})
            outer = float(self.numbers(s, "outerConeAngle", 0, math.pi / 4, f"{w}.spot", 1e-6, math.pi / 2))
            inner = float(self.numbers(s, "innerConeAngle", 0, 0.0, f"{w}.spot", 0, outer))
            d.update(direction=fwd, outer_angle=math.degrees(outer), inner_angle=math.degrees(inner))
        elif kind != "point":
            self.fail(f"{w}.type", f"{kind!r} is not point, spot or directional")
        return d


def _moved(m: np.ndarray, v, f, n):
    """Vertices, faces and normals under the node's world matrix (normals by the inverse
    transpose; a mirroring matrix reverses the winding)."""
    v2 = v @ m[:3, :3].T + m[:3, 3]
    if n is not None:
        n = n @ np.linalg.inv(m[:3, :3])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.where(length > 0, n / np.where(length > 0, length, 1), 0.0)
    if np.linalg.det(m[:3, :3]) < 0:
        f = f[:, ::-1]
    return v2, np.ascontiguousarray(f), n


def _unique(name: str, used: set) -> str:
    out, k = name, 1
    while out in used:
        k += 1
        out = f"{name}#{k}"
    used.add(out)
    return out
