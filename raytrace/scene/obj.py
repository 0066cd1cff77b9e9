"""Wavefront OBJ with its MTL libraries → a scene dict (:class:`~raytrace.scene.imported.Imported`).

Our own reader: trimesh's OBJ loader keeps Kd/Ka/Ks/Ns and map_Kd but drops Ke, Ni, d/Tr,
illum and the bump and normal maps, and names no line of a broken file. Each material used by
``usemtl`` becomes one object (named after the material; a second run of the same material in the
file joins the first). Faces (any polygon, fan-triangulated) take ``v/vt/vn`` corners, negative
indices counting back. The MTL mapping is the table in ``docs/scene-format.md``; what is not
mapped is named in one warning line. Every problem is one SceneError naming the file and the line.
"""
from __future__ import annotations

import math
import os
import shlex

import numpy as np

from raytrace.numerics import srgb_decode
from raytrace.scene.imported import DEFAULT_MATERIAL, Imported, finish_standalone, make_mesh
from raytrace.scene.schema import SceneError, Table
from raytrace.scene.textures import load_texture

#: MTL map statements → warplight material keys
MAPS = {"map_kd": "kd_texture", "map_ks": "ks_texture", "map_bump": "bump_texture", "bump": "bump_texture",
        "norm": "normal_texture", "map_kn": "normal_texture"}
COLOURS = {"ka", "kd", "ks", "ke", "tf"}
NUMBERS = {"ns", "ni", "d", "tr", "illum"}


def read(path: str, standalone: bool = True) -> Imported:
    if not os.path.isfile(path):
        raise SceneError(f"{path}: no such scene file")
    unmapped: list[str] = []

    def note(what):
        if what not in unmapped:
            unmapped.append(what)

    def fail(line_no, msg):
        raise SceneError(f"{path}: line {line_no}: {msg}")

    base = os.path.dirname(os.path.abspath(path))
    v, vt, vn = [], [], []
    vc: dict[int, list] = {}              # vertex index → its colour (v x y z r g b)
    groups: dict[str, list] = {}          # material name → [(vi, ti, ni) corner triples]
    current, libraries, smooth, smoothed = None, {}, False, set()
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line_no, line in enumerate(fh, 1):
            parts = line.split("#", 1)[0].split()
            if not parts:
                continue
            key, args = parts[0], parts[1:]
            try:
                if key == "v":
                    v.append([float(x) for x in args[:3]] if len(args) >= 3 else fail(line_no, "v needs x y z"))
                    if len(args) >= 6:   # v x y z r g b: sRGB-encoded 0..1, as trimesh and MeshLab read them
                        vc[len(v) - 1] = [float(x) for x in args[3:6]]
                elif key == "vt":
                    vt.append([float(args[0]), float(args[1]) if len(args) > 1 else 0.0])
                elif key == "vn":
                    vn.append([float(x) for x in args[:3]] if len(args) >= 3 else fail(line_no, "vn needs x y z"))
                elif key == "f":
                    if len(args) < 3:
                        fail(line_no, "a face needs at least 3 corners")
                    corners = [_corner(c, len(v), len(vt), len(vn), line_no, fail) for c in args]
                    tris = groups.setdefault(current, [])
                    if smooth:
                        smoothed.add(current)
                    for k in range(1, len(corners) - 1):
                        tris.append((corners[0], corners[k], corners[k + 1]))
                elif key == "s":
                    smooth = bool(args) and args[0].lower() not in ("off", "0")
                elif key == "usemtl":
                    current = " ".join(args)
                elif key == "mtllib":
                    for lib in _names(line):
                        libraries.update(_read_mtl(os.path.join(base, lib), line_no, path, note))
                elif key in ("l", "p"):
                    note("lines and points")
                elif key in ("curv", "curv2", "surf", "cstype"):
                    note("free-form curves and surfaces")
                elif key not in ("o", "g", "mg", "vp", "deg", "parm", "end", "trim", "hole", "bmat", "step"):
                    note(f"statement '{key}'")
            except SceneError:
                raise
            except (ValueError, IndexError):
                fail(line_no, f"cannot read '{line.strip()[:60]}'")
    verts = np.asarray(v, np.float64).reshape(-1, 3)
    if not np.all(np.isfinite(verts)):
        fail("(vertices)", f"vertex {int(np.argwhere(~np.isfinite(verts))[0, 0]) + 1} is not finite")
    data = {"materials": {}, "lights": [], "objects": []}
    imp = Imported(data, materials=list(libraries))
    for mat, tris in groups.items():
        name = mat if mat is not None else "default"
        if mat is not None and mat not in libraries:
            note(f"undefined material '{mat}' (default used)")
            name = "default"
        if name not in data["materials"]:
            data["materials"][name] = libraries.get(name, dict(DEFAULT_MATERIAL))
        corners = np.asarray(tris, np.int64).reshape(-1, 3)   # (3·F, [v, vt, vn])
        uniq, inverse = np.unique(corners, axis=0, return_inverse=True)
        faces = inverse.reshape(-1, 3)
        has_n, has_t = np.all(uniq[:, 2] >= 0), np.all(uniq[:, 1] >= 0)
        normals = np.asarray(vn, np.float64).reshape(-1, 3)[uniq[:, 2]] if has_n and vn else None
        uvs = np.asarray(vt, np.float64).reshape(-1, 2)[uniq[:, 1]] if has_t and vt else None
        if normals is not None and not np.all(np.isfinite(normals)):
            normals = None
        obj_name = name if name not in {o["name"] for o in data["objects"]} else f"{name}#{len(data['objects'])}"
        data["objects"].append({"name": obj_name, "type": "mesh", "material": name,
                                "mesh": make_mesh(verts[uniq[:, 0]], faces, normals, uvs),
                                "smooth": normals is not None or mat in smoothed})
        if vc:   # vertices without a colour are white
            cols = np.array([vc.get(int(i), (1.0, 1.0, 1.0)) for i in uniq[:, 0]], np.float64)
            data["objects"][-1]["colors"] = srgb_decode(np.clip(cols, 0.0, 1.0))
        if np.any(np.asarray(data["materials"][name].get("emission", 0)) > 0):
            data["lights"].append({"type": "area", "object": obj_name})
    if not data["objects"]:
        raise SceneError(f"{path}: the file has no faces")
    if standalone:
        finish_standalone(imp, None, None, "file")
    if unmapped:
        imp.warnings.insert(0, "not mapped: " + ", ".join(unmapped))
    return imp


def _corner(token: str, nv: int, nt: int, nn: int, line_no: int, fail):
    out = []
    for k, (s, count, what) in enumerate(zip((token.split("/") + ["", ""])[:3], (nv, nt, nn), ("vertex", "texture coordinate", "normal"))):
        if s == "":
            if k == 0:
                fail(line_no, f"face corner '{token}' has no vertex index")
            out.append(-1)
            continue
        i = int(s)
        j = i - 1 if i > 0 else count + i
        if i == 0 or not 0 <= j < count:
            fail(line_no, f"{what} index {i} out of range for {count} {'vertices' if k == 0 else what + 's'}")
        out.append(j)
    return tuple(out)


def _names(line: str) -> list[str]:
    rest = line.split("#", 1)[0].split(None, 1)[1] if len(line.split()) > 1 else ""
    try:
        return shlex.split(rest)
    except ValueError:
        return rest.split()


def _read_mtl(path: str, line_no: int, obj_path: str, note) -> dict:
    """Material name → material dict (the TOML keys) of one MTL library."""
    if not os.path.isfile(path):
        raise SceneError(f"{obj_path}: line {line_no}: no such material library '{path}'")
    raw: dict[str, dict] = {}
    cur = None
    with open(path, encoding="utf-8", errors="replace") as fh:
        for n, line in enumerate(fh, 1):
            parts = line.split("#", 1)[0].split()
            if not parts:
                continue
            key, args = parts[0].lower(), parts[1:]
            if key == "newmtl":
                cur = raw.setdefault(" ".join(args), {"_line": n})
                continue
            if cur is None:
                raise SceneError(f"{path}: line {n}: '{parts[0]}' before any newmtl")
            try:
                if key in COLOURS:
                    if args and args[0] in ("spectral", "xyz"):
                        note(f"{parts[0]} {args[0]}")
                        continue
                    c = [float(x) for x in args[:3]]
                    cur[key] = c * 3 if len(c) == 1 else c
                elif key in NUMBERS:
                    cur[key] = float(args[0])
                elif key in MAPS:
                    cur[key] = (_map(args, path, n, note), n)
                elif key.startswith("map_") or key in ("disp", "decal", "refl"):
                    note(parts[0])
                else:
                    note(f"MTL statement '{parts[0]}'")
            except SceneError:
                raise
            except (ValueError, IndexError):
                raise SceneError(f"{path}: line {n}: cannot read '{line.strip()[:60]}'") from None
    return {name: _material(name, m, path, os.path.dirname(os.path.abspath(path)), note) for name, m in raw.items()}


def _map(args: list[str], path: str, n: int, note) -> dict:
    """A map statement's options (-s, -clamp, -bm) and file."""
    opts, k = {}, 0
    takes = {"-s": 3, "-o": 3, "-t": 3, "-bm": 1, "-clamp": 1, "-blendu": 1, "-blendv": 1, "-mm": 2,
             "-texres": 1, "-boost": 1, "-imfchan": 1, "-cc": 1, "-type": 1}
    while k < len(args) and args[k].startswith("-") and args[k] in takes:
        flag, k = args[k], k + 1
        count = takes[flag]
        vals = []
        while len(vals) < count and k < len(args) and (flag not in ("-s", "-o", "-t") or _is_float(args[k])):
            vals.append(args[k])
            k += 1
        opts[flag] = vals
    name = " ".join(args[k:])
    if not name:
        raise SceneError(f"{path}: line {n}: the map names no file")
    for flag in opts:
        if flag not in ("-s", "-bm", "-clamp"):
            note(f"map option {flag}")
    return {"file": name, **opts}


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _material(name: str, m: dict, path: str, base: str, note) -> dict:
    where = f"{path}: line {m['_line']}: newmtl {name}"

    def colour(key, default, hi=1.0):
        c = m.get(key, default)
        if isinstance(c, (int, float)):
            c = [float(c)] * 3
        if not all(math.isfinite(x) and 0 <= x <= hi for x in c):
            raise SceneError(f"{where}: {key.capitalize()} {' '.join(f'{x:g}' for x in c)} is outside [0, {hi:g}]")
        return list(c)

    illum = int(m.get("illum", 2 if "ks" in m else 1))
    if illum > 10 or illum < 0:
        raise SceneError(f"{where}: illum {illum} is not 0..10")
    if illum == 10:
        note("illum 10 (shadows on invisible surfaces)")
    kd = colour("kd", [0.8, 0.8, 0.8])
    ks = colour("ks", [0.0, 0.0, 0.0])
    d = 1.0 - m["tr"] if "tr" in m and "d" not in m else m.get("d", 1.0)
    if not 0 <= d <= 1:
        raise SceneError(f"{where}: d {d:g} is outside [0, 1]")
    out = {"kd": kd, "ka": [0.0] * 3 if illum == 0 else colour("ka", kd),
           "ks": ks if illum >= 2 else [0.0] * 3, "shininess": float(min(max(m.get("ns", 32.0), 0.0), 1e6)),
           "emission": colour("ke", [0.0, 0.0, 0.0], math.inf)}
    ior = m.get("ni", 1.5)
    if illum in (3, 4, 5, 6, 7, 8, 9):
        out["kr"] = ks
    if illum in (4, 6, 7, 9):          # glass: transparent with refraction at Ni
        t = (1.0 - d) if d < 1 else 1.0
        out["kt"] = [t * x for x in colour("tf", [1.0, 1.0, 1.0])]
        out["kd"] = [x * (1 - t) for x in kd]
        out["ior"] = float(ior) if ior > 0 else 1.5
    elif d < 1:                        # dissolve: see-through without refraction
        out["kt"] = [1.0 - d] * 3
        out["kd"] = [x * d for x in kd]
        out["ior"] = 1.0
    for key, (opts, n) in ((k, v) for k, v in m.items() if k in MAPS):
        tex_key = MAPS[key]
        if tex_key in out or (tex_key in ("bump_texture", "normal_texture") and
                              ("bump_texture" in out or "normal_texture" in out)):
            note(f"a second bump or normal map ({key})")
            continue
        t = {tex_key: opts["file"], "texture_wrap": "clamp" if opts.get("-clamp") == ["on"] else "repeat"}
        if "-s" in opts:
            s = [float(x) for x in opts["-s"]] + [1.0, 1.0]
            t["texture_scale"] = s[:2]
        out[tex_key] = load_texture(Table(f"{path}: line {n}", f"newmtl {name}", t), tex_key, base,
                                    srgb=tex_key in ("kd_texture", "ks_texture"))
        if tex_key == "bump_texture" and "-bm" in opts:
            out["bump_scale"] = float(opts["-bm"][0])
    return out
