"""Object geometry: primitives and mesh files (through trimesh), and their transforms.

Every object becomes a triangle list ``vertices (V, 3) float64``, ``faces (F, 3) int64`` and
per-vertex normals ``normals (V, 3) float64`` (used only by smoothly shaded objects).

Primitive parameters (all lengths in scene units):

==============  ================================================================  ==================
type            parameters (default)                                              smooth by default
==============  ================================================================  ==================
``mesh``        ``file`` (OBJ, PLY, STL, GLB/glTF, … anything trimesh reads), or  no
                inline ``vertices`` + ``faces``, or (Python) ``mesh``: a Trimesh
``polygons``    ``polygons``: list of planar convex polygons, each a list of       no
                vertices, counter-clockwise seen from the front (fan-triangulated)
``quad``        ``size`` [w, h] ([1, 1]); in the z = 0 plane, centred, facing +z    no
``box``         ``size`` [x, y, z] ([1, 1, 1]); centred on the origin              no
``uv_sphere``   ``radius`` (1), ``rings`` (32), ``segments`` (64)                  yes
``icosphere``   ``radius`` (1), ``subdivisions`` (3)                               yes
``cylinder``    ``radius`` (1), ``height`` (1), ``sections`` (32); axis z          no
``cone``        ``radius`` (1), ``height`` (1), ``sections`` (32); base z = 0      no
``torus``       ``major_radius`` (1), ``minor_radius`` (0.25),                     yes
                ``major_sections`` (48), ``minor_sections`` (24); axis z
``bezier``      ``file`` (.bpt bicubic Bézier patches), ``resolution`` (8)        yes
                cells per patch side; normals from the exact derivatives
==============  ================================================================  ==================

Transforms are a list applied in the written order, each a table with one of
``translate = [x, y, z]``, ``rotate = [ax, ay, az]`` with ``degrees = a``, or
``scale = s | [sx, sy, sz]``; ``rotate`` and ``scale`` take an optional ``pivot = [x, y, z]``.
Points map by the 4×4 matrix M; normals by the inverse transpose of its 3×3 part.
"""
from __future__ import annotations

import os
import zipfile

import numpy as np
import trimesh

from raytrace import limits
from raytrace.scene import bezier
from raytrace.scene.schema import SceneError, Table, short

PRIMITIVES = ("mesh", "polygons", "quad", "box", "uv_sphere", "icosphere", "cylinder", "cone", "torus", "bezier")
SMOOTH_BY_DEFAULT = {"uv_sphere", "icosphere", "torus", "bezier"}


def build_geometry(t: Table, kind: str, base_dir: str | None, extras: dict | None = None):
    """Vertices, faces, vertex normals and UVs (or None) of one object table, before transforms;
    ``extras``, when given, receives the trimesh the geometry was read from (``"mesh"``)."""
    if kind == "bezier":
        name = t.string("file", required=True)
        path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
        if not os.path.isfile(path):
            t.fail(f"no such file '{path}'", "file")
        try:
            patches = bezier.read_bpt(path)
        except (ValueError, IndexError) as e:
            t.fail(f"cannot read '{path}': {e}", "file")
        if not np.all(np.isfinite(patches)):
            t.fail(f"'{path}' has non-finite control points", "file")
        res = t.number("resolution", 8, lo=1, hi=256, integer=True)
        _budget(t, "resolution", f"{len(patches)} patches × {res}² × 2", 2 * len(patches) * res * res)
        v, f, n = bezier.tessellate(patches, res)
        return v, f, n, None
    if kind == "mesh":
        if t.has("mesh"):
            mesh = _in_memory_mesh(t)
        elif t.has("file"):
            mesh = _load_mesh_file(t, base_dir)
        else:
            v = _inline_array(t, "vertices", integer=False)
            f = _inline_array(t, "faces", integer=True)
            if f.min() < 0 or f.max() >= len(v):
                t.fail(f"face index out of range 0..{len(v) - 1}", "faces")
            mesh = trimesh.Trimesh(v, f, process=False)
    elif kind == "polygons":
        mesh = _polygons(t)
    elif kind == "quad":
        w, h = t.vector("size", 2, [1.0, 1.0], lo=0.0)
        v = np.array([[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [w / 2, h / 2, 0], [-w / 2, h / 2, 0]])
        mesh = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
    elif kind == "box":
        mesh = trimesh.creation.box(extents=t.vector("size", 3, [1.0, 1.0, 1.0], lo=0.0))
    elif kind == "uv_sphere":
        count = [t.number("rings", 32, lo=3, integer=True), t.number("segments", 64, lo=3, integer=True)]
        # trimesh cuts 2·rings − 2 bands of 2·segments triangles
        _budget(t, "rings", f"{count[0]} rings × {count[1]} segments", 4 * count[1] * (count[0] - 2))
        mesh = trimesh.creation.uv_sphere(radius=t.number("radius", 1.0, lo=0, lo_open=True), count=count)
    elif kind == "icosphere":
        mesh = trimesh.creation.icosphere(subdivisions=t.number("subdivisions", 3, lo=0, hi=8, integer=True),
                                          radius=t.number("radius", 1.0, lo=0, lo_open=True))
    elif kind in ("cylinder", "cone"):
        make = trimesh.creation.cylinder if kind == "cylinder" else trimesh.creation.cone
        radius, height = t.number("radius", 1.0, lo=0, lo_open=True), t.number("height", 1.0, lo=0, lo_open=True)
        sections = t.number("sections", 32, lo=3, integer=True)
        per = 4 if kind == "cylinder" else 2
        _budget(t, "sections", f"{sections} sections × {per}", per * sections)
        mesh = make(radius=radius, height=height, sections=sections)
    elif kind == "torus":
        major, minor = t.number("major_radius", 1.0, lo=0, lo_open=True), t.number("minor_radius", 0.25, lo=0, lo_open=True)
        n_major = t.number("major_sections", 48, lo=3, integer=True)
        n_minor = t.number("minor_sections", 24, lo=3, integer=True)
        _budget(t, "minor_sections", f"{n_major} major × {n_minor} minor sections", 2 * n_major * n_minor)
        mesh = trimesh.creation.torus(major_radius=major, minor_radius=minor, major_sections=n_major,
                                      minor_sections=n_minor)
    else:  # pragma: no cover - checked by the caller
        raise AssertionError(kind)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    where = "file" if t.has("file") else "vertices"
    if not np.all(np.abs(vertices) <= limits.MAX_COORDINATE):   # also NaN
        bad = int(np.argwhere(~(np.abs(vertices) <= limits.MAX_COORDINATE))[0, 0])
        t.fail(f"vertex {bad} is not finite or beyond ±{limits.MAX_COORDINATE:g} ({vertices[bad].tolist()})", where)
    if len(faces) == 0:
        t.fail("the mesh has no faces", "file" if t.has("file") else "faces")
    if faces.min() < 0 or faces.max() >= len(vertices):
        t.fail(f"face index {int(faces.max() if faces.max() >= len(vertices) else faces.min())} is out of range "
               f"0..{len(vertices) - 1}", "file" if t.has("file") else "faces")
    normals = _vertex_normals(mesh, vertices, faces)
    if extras is not None:
        extras["mesh"] = mesh
    return vertices, faces, normals, _uvs(mesh, kind, vertices)


def _budget(t: Table, key: str, detail: str, triangles: int):
    """Refuse a tessellation beyond the machine's triangle budget before it is made."""
    msg = limits.triangles_message(t.key(key), detail, triangles)
    if msg:
        t.fail(msg.split(": ", 1)[1], key)


def _inline_array(t: Table, key: str, integer: bool) -> np.ndarray:
    """An inline mesh's ``vertices`` ([x, y, z] numbers, finite) or ``faces`` ([i, j, k] integers)
    as an (N, 3) array; anything else (2-D vertices, 2.7 or true as an index, none at all) fails."""
    raw = t.raw(key, required=True)
    what = "[i, j, k] integers" if integer else "[x, y, z] numbers"
    try:
        a = np.asarray(raw)
    except (ValueError, TypeError, OverflowError, RecursionError):
        a = None
    if a is None or a.ndim != 2 or a.shape[1] != 3 or len(a) == 0:
        shape = "no rows" if a is not None and a.size == 0 else short(raw)
        t.fail(f"expected a list of {what}, got {shape}", key)
    if a.dtype.kind not in ("iu" if integer else "iuf"):
        ok = (int, np.integer) if integer else (int, float, np.integer, np.floating)
        flat = [x.item() if isinstance(x, np.generic) else x for row in raw for x in row]
        bad = next((x for x in flat if isinstance(x, bool) or not isinstance(x, ok)
                    or (integer and float(x) != x)), flat[0])
        t.fail(f"expected a list of {what}, got {short(bad)} in it", key)
    if integer:
        return a.astype(np.int64)
    a = a.astype(np.float64)
    if not np.all(np.abs(a) <= limits.MAX_COORDINATE):
        bad = int(np.argwhere(~(np.abs(a) <= limits.MAX_COORDINATE))[0, 0])
        t.fail(f"vertex {bad} is not finite or beyond ±{limits.MAX_COORDINATE:g} ({a[bad].tolist()})", key)
    return a


def _uvs(mesh, kind: str, vertices: np.ndarray):
    """Texture coordinates: the file's, or generated for quads (0..1) and UV spheres (longitude,
    latitude); None for the other primitives."""
    if kind == "quad":
        return np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    if kind == "uv_sphere":
        d = vertices / np.maximum(np.linalg.norm(vertices, axis=1, keepdims=True), 1e-300)
        return np.stack([0.5 + np.arctan2(d[:, 1], d[:, 0]) / (2 * np.pi), np.arccos(np.clip(d[:, 2], -1, 1)) / np.pi], 1)
    uv = getattr(getattr(mesh, "visual", None), "uv", None)
    if uv is not None and len(uv) == len(vertices):
        return np.asarray(uv, np.float64)
    return None


def _in_memory_mesh(t: Table) -> trimesh.Trimesh:
    """An object dict's ``"mesh"``: a trimesh.Trimesh (its vertex normals and UVs are used) or a
    trimesh.Scene (its geometry concatenated in world space)."""
    mesh = t.raw("mesh")
    if isinstance(mesh, trimesh.Scene):
        mesh = mesh.to_geometry() if hasattr(mesh, "to_geometry") else mesh.dump(concatenate=True)
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        t.fail(f"expected a trimesh.Trimesh with triangles, got {type(mesh).__name__}", "mesh")
    return mesh


def _load_mesh_file(t: Table, base_dir: str | None) -> trimesh.Trimesh:
    name = t.string("file")
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    if not os.path.isfile(path):
        t.fail(f"no such file '{path}'", "file")
    size = os.path.getsize(path)
    _budget(t, "file", f"'{path}' of {limits.gib(size)} (about {limits.BYTES_PER_FILE_TRIANGLE} bytes a triangle)",
            size / limits.BYTES_PER_FILE_TRIANGLE)
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except ImportError as e:  # trimesh falls back on optional decoders for files that are not UTF-8
        t.fail(f"cannot read '{path}': not a readable {os.path.splitext(path)[1] or 'mesh'} file (trimesh needs "
               f"the missing module '{e.name}' to go on with it)", "file")
    except Exception as e:  # trimesh raises many kinds; the user needs one line
        t.fail(f"cannot read '{path}': {type(e).__name__}: {e}".splitlines()[0], "file")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        t.fail(f"'{path}' holds no triangles", "file")
    return mesh


def baked_radiance(t: Table, base_dir: str | None, n_vertices: int) -> np.ndarray:
    """Per-vertex radiance of a baked mesh: the ``.npz`` that ``radiosity bake`` writes beside it."""
    name = t.string("file")
    path = name if os.path.isabs(name) or base_dir is None else os.path.join(base_dir, name)
    npz = os.path.splitext(path)[0] + ".npz"
    if not os.path.isfile(npz):
        t.fail(f"baked mesh needs its radiance file '{npz}' (written by 'radiosity bake')", "baked")
    try:
        with np.load(npz) as z:
            if "vertex_values" not in getattr(z, "files", ()):
                t.fail(f"'{npz}' has no 'vertex_values' array (not written by 'radiosity bake')", "baked")
            values = np.asarray(z["vertex_values"], np.float64)
    except SceneError:
        raise
    except (OSError, EOFError, ValueError, TypeError, KeyError, AttributeError, zipfile.BadZipFile) as e:
        t.fail(f"cannot read '{npz}': {type(e).__name__}: {e}".splitlines()[0], "baked")
    if values.shape != (n_vertices, 3) or not np.all(np.isfinite(values)):
        t.fail(f"'{npz}' does not match the mesh's {n_vertices} vertices", "baked")
    return np.maximum(values, 0.0)


def _polygons(t: Table) -> trimesh.Trimesh:
    polys = t.raw("polygons", required=True)
    if not isinstance(polys, list) or not polys:
        t.fail("expected a list of polygons", "polygons")
    verts, faces = [], []
    for i, poly in enumerate(polys):
        if not isinstance(poly, list) or len(poly) < 3:
            t.fail(f"polygon {i} needs at least 3 vertices", "polygons")
        base = len(verts)
        for v in poly:
            verts.append(t.check_vector(v, 3, f"polygons[{i}]"))
        faces += [[base, base + k, base + k + 1] for k in range(1, len(poly) - 1)]
    return trimesh.Trimesh(np.array(verts), np.array(faces), process=False)


def _vertex_normals(mesh: trimesh.Trimesh, vertices, faces) -> np.ndarray:
    """Normals from the file when it has them, else area-weighted face normals."""
    n = None
    cached = getattr(mesh, "_cache", None)
    if cached is not None and "vertex_normals" in cached:
        n = np.asarray(cached["vertex_normals"], dtype=np.float64)
    if n is None or n.shape != vertices.shape or not np.all(np.isfinite(n)):
        tri = vertices[faces]
        fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # length = 2 * area
        n = np.zeros_like(vertices)
        for k in range(3):
            np.add.at(n, faces[:, k], fn)
    return _normalize(n)


def _normalize(n: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)


def transform_matrix(t: Table) -> np.ndarray:
    """The 4×4 matrix of an object's ``transforms`` list, applied in the written order."""
    m = np.eye(4)
    for step in t.tables("transforms"):
        ops = [k for k in ("translate", "rotate", "scale") if step.has(k)]
        if len(ops) != 1:
            step.fail("each transform needs exactly one of translate, rotate, scale")
        op = ops[0]
        if op == "translate":
            s = trimesh.transformations.translation_matrix(step.vector("translate"))
        elif op == "rotate":
            axis = step.vector("rotate")
            if np.linalg.norm(axis) == 0:
                step.fail("rotation axis is zero", "rotate")
            s = trimesh.transformations.rotation_matrix(np.radians(step.number("degrees", required=True)),
                                                        axis, step.vector("pivot", default=[0, 0, 0]))
        else:
            raw = step.raw("scale")
            factors = np.full(3, step.number("scale")) if not isinstance(raw, list) else step.vector("scale")
            if np.any(factors == 0):
                step.fail("a scale factor of 0 flattens the object", "scale")
            pivot = step.vector("pivot", default=[0, 0, 0])
            s = (trimesh.transformations.translation_matrix(pivot) @ np.diag([*factors, 1.0])
                 @ trimesh.transformations.translation_matrix(-pivot))
        step.finish()
        m = s @ m
    return m


def apply_transform(m: np.ndarray, vertices, faces, normals):
    """Transform points by M and normals by the inverse transpose; mirror transforms keep winding."""
    v = vertices @ m[:3, :3].T + m[:3, 3]
    n = _normalize(normals @ np.linalg.inv(m[:3, :3]))  # (M^-T n) for row vectors
    if np.linalg.det(m[:3, :3]) < 0:
        faces = faces[:, ::-1].copy()
    return v, faces, n
