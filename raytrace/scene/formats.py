"""Scene files other than TOML, and TOML scenes that include them.

:func:`read_file` picks the reader by extension (``.glb``/``.gltf``: :mod:`raytrace.scene.gltf`,
``.obj``: :mod:`raytrace.scene.obj`); :func:`read_trimesh` takes a ``trimesh.Trimesh`` or
``trimesh.Scene`` (through its glTF export, so it maps exactly like a file);
:func:`expand_includes` replaces each ``[[objects]] type = "scene"`` of a TOML scene by the
objects, materials and lights of its file::

    [[objects]]
    name = "room"                      # prefix of the included names: "room/Chair", … (default object<i>)
    type = "scene"
    file = "room.glb"                  # .glb, .gltf or .obj, relative to the TOML file
    transforms = [{ scale = 2 }]       # applied to all of it, after the unit conversion
    materials = { "GlassMat" = "my_glass" }   # the file's material name → a TOML material

The included objects are named ``room/<name>`` and their own materials ``room/<name>``; the file's
camera is not used. When the TOML scene declares ``unit`` and the file has one (glTF: metres),
lengths are converted (a glTF in a ``unit = "mm"`` scene is scaled by 1000). Point and spot
intensities are multiplied by the square of the overall length scale so the included scene is lit
as in its file. An emissive material of the file makes its objects area lights; an override
replaces that too (the TOML material's emission does not make a light by itself).
"""
from __future__ import annotations

import os

import numpy as np
import trimesh

from raytrace.scene import gltf, obj, transforms, vertex_colors
from raytrace.scene.imported import Imported, make_mesh, mesh_arrays
from raytrace.scene.schema import SceneError, Table

#: extension → reader
READERS = {".glb": gltf.read, ".gltf": gltf.read, ".obj": obj.read}
#: lengths of the units a scene may declare, in metres
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "in": 0.0254, "ft": 0.3048}


def read_file(path: str, camera=None, standalone: bool = True) -> Imported:
    ext = os.path.splitext(path)[1].lower()
    if ext not in READERS:
        raise SceneError(f"{path}: unknown scene format '{ext}' (scenes: .toml, {', '.join(READERS)})")
    if ext == ".obj":
        if camera is not None:
            raise SceneError(f"{path}: cameras: an OBJ file has no cameras")
        return obj.read(path, standalone=standalone)
    return READERS[ext](path, camera=camera, standalone=standalone)


def read_trimesh(mesh, camera=None) -> Imported:
    """A trimesh.Trimesh or trimesh.Scene, through its GLB export. Colour visuals are taken off
    before the export and handed to the objects as ``colors`` or ``face_colors`` (trimesh holds
    them as 8-bit sRGB, glTF's COLOR_0 is linear; face colours need scipy to export)."""
    scene = mesh if isinstance(mesh, trimesh.Scene) else trimesh.Scene(mesh)
    label = f"<trimesh.{type(mesh).__name__}>"
    geometry, taken = dict(scene.geometry), {}
    for key, g in geometry.items():
        if isinstance(getattr(g, "visual", None), trimesh.visual.ColorVisuals):
            c, per_face = vertex_colors.trimesh_colors(g)
            kw = {"vertex_normals": g._cache["vertex_normals"]} if "vertex_normals" in g._cache else {}
            geometry[key] = trimesh.Trimesh(g.vertices, g.faces, process=False, metadata=dict(g.metadata), **kw)
            if c is not None:
                taken[key] = ("face_colors" if per_face else "colors", c)
    colours = {node: taken[scene.graph[node][1]] for node in scene.graph.nodes_geometry
               if scene.graph[node][1] in taken}
    if taken:   # the same graph (and camera) over the colourless geometry; the caller's scene is left as it is
        scene = trimesh.Scene(geometry=geometry, graph=scene.graph.copy(), base_frame=scene.graph.base_frame,
                              camera=scene.camera if scene.has_camera else None, metadata=dict(scene.metadata))
    try:
        data = scene.export(file_type="glb")
    except Exception as e:  # trimesh raises many kinds; the user needs one line
        raise SceneError(f"{label}: cannot export to glTF: {e}".splitlines()[0]) from None
    imp = gltf.read("", camera=camera, data=data, label=label)
    for o in imp.data["objects"]:
        if o.get("name") in colours:
            k, c = colours[o["name"]]
            o[k] = c
    return imp


def expand_includes(data: dict, source: str, base_dir: str | None, warnings: list) -> dict:
    """``data`` with every ``type = "scene"`` object replaced by its file's contents (a copy
    when there is any; ``data`` itself otherwise). The file's warnings are appended, prefixed."""
    objs = data.get("objects")
    if not isinstance(objs, list) or not any(isinstance(o, dict) and o.get("type") == "scene" for o in objs):
        return data
    out = dict(data)
    out["objects"], out["lights"] = [], list(data.get("lights", []))
    out["materials"] = dict(data.get("materials", {})) if isinstance(data.get("materials"), dict) else data.get("materials")
    unit = data.get("unit")
    for i, o in enumerate(objs):
        if not (isinstance(o, dict) and o.get("type") == "scene"):
            # the default name follows the object's place in the file, not in the expanded list
            out["objects"].append(o if "name" in o or not isinstance(o, dict) else {**o, "name": f"object{i}"})
            continue
        t = Table(source, f"objects[{i}]", o)
        t.string("type")
        prefix = t.string("name", f"object{i}")
        name = t.string("file", required=True)
        path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
        if not os.path.isfile(path):
            t.fail(f"no such file '{path}'", "file")
        if os.path.splitext(path)[1].lower() not in READERS:
            t.fail(f"'{name}' is not a .glb, .gltf or .obj file", "file")
        imp = read_file(path, standalone=False)
        overrides = t.table("materials")
        mapping = {}
        if overrides is not None:
            for k in list(overrides.data):
                if k not in imp.materials and k not in imp.data["materials"]:
                    overrides.fail(f"'{name}' has no material '{k}' (it has: {', '.join(imp.materials) or 'none'})", k)
                target = overrides.string(k)
                if not isinstance(out["materials"], dict) or target not in out["materials"]:
                    overrides.fail(f"unknown material '{target}'", k)
                mapping[k] = target
            overrides.finish()
        m = transforms.transform_matrix(t)
        sub_unit = imp.data.get("unit")
        if unit in UNITS and sub_unit in UNITS:
            m = m @ np.diag([UNITS[sub_unit] / UNITS[unit]] * 3 + [1.0])
        t.finish()
        _merge(out, imp, prefix, mapping, m)
        warnings += [f"{name}: {w}" for w in imp.warnings]
    return out


def _merge(out: dict, imp: Imported, prefix: str, mapping: dict, m: np.ndarray):
    mats = {}
    for k, v in imp.data["materials"].items():
        if k in mapping:
            mats[k] = mapping[k]
        else:
            mats[k] = f"{prefix}/{k}"
            out["materials"][mats[k]] = v
    names = {}
    for o in imp.data["objects"]:
        v, f, n, uv = mesh_arrays(o["mesh"])
        v, f, n2 = transforms.apply_transform(m, v, f, n if n is not None else np.zeros_like(v))
        names[o["name"]] = f"{prefix}/{o['name']}"
        out["objects"].append({**o, "name": names[o["name"]], "material": mats[o["material"]],
                               "mesh": make_mesh(v, f, n2 if n is not None else None, uv)})
    scale = abs(np.linalg.det(m[:3, :3])) ** (1 / 3)
    for light in imp.data["lights"]:
        light = dict(light)
        if light["type"] == "area":
            src = next(o for o in imp.data["objects"] if o["name"] == light["object"])
            if src["material"] in mapping:
                continue  # the override decides what the object is
            light["object"] = names[light["object"]]
        else:
            if "position" in light:
                light["position"] = (m[:3, :3] @ light["position"] + m[:3, 3]).tolist()
                light["intensity"] = (np.asarray(light["intensity"]) * scale ** 2).tolist()
            if "direction" in light:
                d = m[:3, :3] @ light["direction"]
                light["direction"] = (d / np.linalg.norm(d)).tolist()
        out["lights"].append(light)
