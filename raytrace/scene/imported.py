"""What the glTF and OBJ readers hand to the scene model: a scene dict in the TOML layout.

A reader (:mod:`raytrace.scene.gltf`, :mod:`raytrace.scene.obj`) turns a file into an
:class:`Imported`: ``data`` is the same dict a TOML file would give, except that an object's
geometry is an in-memory ``"mesh": trimesh.Trimesh`` (world space, vertex normals in its cache,
UVs in ``visual.uv``) and a material's textures are :class:`~raytrace.scene.textures.Texture`
objects. :func:`raytrace.scene.loading.load_scene` parses it like any other scene dict, so every
check of the TOML loader applies to imported scenes too.

A file with no camera gets one that frames its bounds (:func:`framing_camera`); one with no light
and no emitter gets a key light above that camera (:func:`key_light`), with a note.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh

from raytrace.limits import MAX_COORDINATE

#: the default camera's vertical field of view, degrees
FRAMING_FOV = 40.0
#: a shape's default material where the file names none: light grey clay
DEFAULT_MATERIAL = {"kd": 0.8}
#: the default image width; the height follows the camera's aspect ratio
DEFAULT_WIDTH = 512


@dataclass
class Imported:
    data: dict                                      # the scene in the TOML layout (see above)
    warnings: list[str] = field(default_factory=list)   # one line each, without the file name
    cameras: list = field(default_factory=list)     # (name, camera dict) of every camera, file order
    materials: list[str] = field(default_factory=list)  # the file's material names (for overrides)
    nodes: object = None                            # a glTF's raytrace.scene.node_tree.NodeTree


def make_mesh(vertices, faces, normals=None, uvs=None) -> trimesh.Trimesh:
    """A Trimesh that :func:`raytrace.scene.shapes.build_geometry` reads back exactly: no
    processing, the given vertex normals (when not None) and UVs (when not None)."""
    visual = trimesh.visual.TextureVisuals(uv=np.asarray(uvs, np.float64)) if uvs is not None else None
    kw = {"vertex_normals": np.asarray(normals, np.float64)} if normals is not None else {}
    return trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64).reshape(-1, 3),
                           visual=visual, process=False, **kw)


def mesh_arrays(mesh: trimesh.Trimesh):
    """(vertices, faces, normals or None, uvs or None) of a mesh made by :func:`make_mesh`."""
    cached = mesh._cache["vertex_normals"] if "vertex_normals" in mesh._cache else None
    uv = getattr(mesh.visual, "uv", None)
    return (np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64),
            None if cached is None else np.asarray(cached, np.float64), None if uv is None else np.asarray(uv))


def bounds(objects: list[dict]) -> np.ndarray:
    """(2, 3) min/max corner over the objects' meshes."""
    v = np.concatenate([np.asarray(o["mesh"].vertices) for o in objects])
    # over the vertices a scene may hold: a file's bad vertex is named where its object is parsed,
    # not as a non-finite framing camera
    v = v[np.all(np.abs(v) <= MAX_COORDINATE, axis=1)] if len(v) else v
    if not len(v):
        return np.zeros((2, 3))
    return np.stack([v.min(axis=0), v.max(axis=0)])


def framing_camera(box: np.ndarray) -> dict:
    """A perspective camera (vertical fov 40°) on +z, a little above, that sees the whole
    bounding sphere of ``box``, looking at its centre with +y up."""
    c = box.mean(axis=0)
    r = max(float(np.linalg.norm(box[1] - box[0])) / 2, 1e-6)
    d = r / math.sin(math.radians(FRAMING_FOV / 2)) * 1.05
    direction = np.array([0.0, 0.25, 1.0]) / math.hypot(0.25, 1.0)
    return {"type": "perspective", "position": (c + d * direction).tolist(), "look_at": c.tolist(),
            "up": [0.0, 1.0, 0.0], "fov": FRAMING_FOV}


def key_light(camera: dict, box: np.ndarray) -> dict:
    """A point light above the camera, lifted by half the camera's distance to the scene centre,
    whose intensity is π × its squared distance to that centre: irradiance π there, so a white
    diffuse surface facing it shows radiance ~1 (k_d/π × π) at exposure 0."""
    c = box.mean(axis=0)
    p = np.asarray(camera["position"], np.float64)
    up = np.asarray(camera.get("up", [0, 1, 0]), np.float64)
    up = up / np.linalg.norm(up)
    pos = p + up * 0.5 * max(float(np.linalg.norm(p - c)), 1e-6)
    return {"type": "point", "position": pos.tolist(), "intensity": math.pi * float(np.sum((pos - c) ** 2))}


def finish_standalone(imp: Imported, camera: dict | None, render: dict | None, what: str):
    """Give a scene read on its own a camera (framing one when the file has none) and a light
    (a key light when the file has neither lights nor emitters), noting each default."""
    data = imp.data
    box = bounds(data["objects"])
    data["camera"] = camera if camera is not None else framing_camera(box)
    if render:
        data["render"] = render
    if not data["lights"]:
        data["lights"].append(key_light(data["camera"], box))
        imp.warnings.append(f"no light and no emitter in the {what}: added a point key light above the camera")
