"""Object geometry: the object types, primitives and mesh files (through trimesh).

Every object becomes a triangle list ``vertices (V, 3) float64``, ``faces (F, 3) int64``, per-vertex
normals ``normals (V, 3) float64`` (used only by smoothly shaded objects) and texture coordinates
``uvs (V, 2)`` (None for a mesh file without them).

Primitive parameters (all lengths in scene units):

================  ================================================================  ==================
type              parameters (default)                                              smooth by default
================  ================================================================  ==================
``mesh``          ``file`` (OBJ, PLY, STL, GLB/glTF, … anything trimesh reads), or  no
                  inline ``vertices`` + ``faces``, or (Python) ``mesh``: a Trimesh
``polygons``      ``polygons``: list of planar convex polygons, each a list of       no
                  vertices, counter-clockwise seen from the front (fan-triangulated);
                  ``uv_axes`` [[u axis], [v axis]] for a planar UV projection
``quad``          ``size`` [w, h] ([1, 1]); in the z = 0 plane, centred, facing +z    no
``box``           ``size`` [x, y, z] ([1, 1, 1]); centred on the origin              no
``uv_sphere``     ``radius`` (1), ``rings`` (32), ``segments`` (64)                  yes
``icosphere``     ``radius`` (1), ``subdivisions`` (3)                               yes
``cylinder``      ``radius`` (1), ``height`` (1), ``sections`` (32); axis z          no
``cone``          ``radius`` (1), ``height`` (1), ``sections`` (32); base z = 0      no
``torus``         ``major_radius`` (1), ``minor_radius`` (0.25),                     yes
                  ``major_sections`` (48), ``minor_sections`` (24); axis z
``tetrahedron``   ``radius`` (1), circumradius                                      no
``octahedron``    ``radius`` (1), vertices on the axes                              no
``pyramid``       ``base`` [x, y] ([1, 1]), ``height`` (1); base z = 0               no
``bezier``        ``file`` (.bpt bicubic Bézier patches), ``resolution`` (8)        yes
                  cells per patch side; normals from the exact derivatives
``bezier_curve``  ``points`` (3n + 1), ``radius`` (0.05), ``resolution`` (16),       yes
                  ``sections`` (12): a capped tube (:mod:`raytrace.scene.curves`)
================  ================================================================  ==================

UVs, seams and creases of the primitives: :mod:`raytrace.scene.primitives`; transforms:
:mod:`raytrace.scene.transforms`; displacement maps (applied by the loader, which knows the
material): :mod:`raytrace.scene.displacement`.
"""
from __future__ import annotations

import math
import os
import zipfile

import numpy as np
import trimesh

from raytrace import limits
from raytrace.scene import bezier, curves, gltf, primitives
from raytrace.scene.imported import make_mesh, mesh_arrays
from raytrace.scene.schema import SceneError, Table, short

PRIMITIVES = ("mesh", "polygons", "quad", "box", "uv_sphere", "icosphere", "cylinder", "cone", "torus", "bezier",
              "tetrahedron", "octahedron", "pyramid", "bezier_curve")
SMOOTH_BY_DEFAULT = {"uv_sphere", "icosphere", "torus", "bezier", "bezier_curve"}


def build_geometry(t: Table, kind: str, base_dir: str | None, extras: dict | None = None):
    """Vertices, faces, vertex normals and UVs (or None) of one object table, before transforms;
    ``extras``, when given, receives the trimesh the geometry was read from (``"mesh"``)."""
    if kind == "bezier":
        return _bezier(t, base_dir)
    if kind in _MADE or kind == "bezier_curve":
        with np.errstate(all="ignore"):   # a huge size is refused just below, by its vertices
            v, f, n, uv = _bezier_curve(t) if kind == "bezier_curve" else _MADE[kind](t)
        _check_vertices(t, v, "vertices")
        return v, f, n, uv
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
        uvs = None
    elif kind == "polygons":
        mesh, uvs = _polygons(t)
    elif kind == "quad":
        w, h = t.vector("size", 2, [1.0, 1.0], lo=0.0)
        v = np.array([[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [w / 2, h / 2, 0], [-w / 2, h / 2, 0]])
        mesh = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
        uvs = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    else:  # pragma: no cover - checked by the caller
        raise AssertionError(kind)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    _check_vertices(t, vertices, "file" if t.has("file") else "vertices")
    if len(faces) == 0:
        t.fail("the mesh has no faces", "file" if t.has("file") else "faces")
    if faces.min() < 0 or faces.max() >= len(vertices):
        t.fail(f"face index {int(faces.max() if faces.max() >= len(vertices) else faces.min())} is out of range "
               f"0..{len(vertices) - 1}", "file" if t.has("file") else "faces")
    normals = _vertex_normals(mesh, vertices, faces)
    if extras is not None:
        extras["mesh"] = mesh
    if uvs is None:
        uvs = _file_uvs(mesh, vertices)
    return vertices, faces, normals, uvs


def _check_vertices(t: Table, vertices: np.ndarray, where: str):
    if not np.all(np.abs(vertices) <= limits.MAX_COORDINATE):   # also NaN
        bad = int(np.argwhere(~(np.abs(vertices) <= limits.MAX_COORDINATE))[0, 0])
        t.fail(f"vertex {bad} is not finite or beyond ±{limits.MAX_COORDINATE:g} ({vertices[bad].tolist()})", where)


def _bezier(t: Table, base_dir: str | None):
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
    return v, f, n, bezier.grid_uvs(len(patches), res)


def _bezier_curve(t: Table):
    raw = t.raw("points", required=True)
    if not isinstance(raw, list) or len(raw) < 4 or (len(raw) - 1) % 3 != 0:
        t.fail(f"expected 3n + 1 control points (4, 7, 10, …), got {len(raw) if isinstance(raw, list) else short(raw)}",
               "points")
    pts = np.array([t.check_vector(p, 3, "points") for p in raw])
    if np.ptp(pts, axis=0).max() == 0:
        t.fail("all control points coincide", "points")
    radius = t.number("radius", 0.05, lo=0, lo_open=True)
    res = t.number("resolution", 16, lo=1, hi=1 << 16, integer=True)
    sections = t.number("sections", 12, lo=3, hi=1 << 16, integer=True)
    n = curves.triangle_count(len(pts), res, sections)
    _budget(t, "resolution", f"{(len(pts) - 1) // 3} segments × {res} × {sections} sections × 2", n)
    return curves.tube(pts, radius, res, sections)


def _positive(t: Table, key: str, default: float) -> float:
    return t.number(key, default, lo=0, lo_open=True)


_DETAIL = {"uv_sphere": "{rings} rings × {segments} segments", "icosphere": "{subdivisions} subdivisions",
           "cylinder": "{sections} sections × 4", "cone": "{sections} sections × 2",
           "torus": "{major_sections} major × {minor_sections} minor sections"}


def _counted(t: Table, kind: str, keys: dict, budget_key: str):
    n = {k: t.number(k, d, lo=lo, hi=hi, integer=True) for k, (d, lo, hi) in keys.items()}
    _budget(t, budget_key, _DETAIL[kind].format(**n), primitives.triangle_counts(kind, n))
    return n


def _uv_sphere(t):
    n = _counted(t, "uv_sphere", {"rings": (32, 3, math.inf), "segments": (64, 3, math.inf)}, "rings")
    return primitives.uv_sphere(_positive(t, "radius", 1.0), n["rings"], n["segments"])


def _icosphere(t):
    n = _counted(t, "icosphere", {"subdivisions": (3, 0, 8)}, "subdivisions")
    return primitives.icosphere(_positive(t, "radius", 1.0), n["subdivisions"])


def _round(kind):
    def make(t):
        radius, height = _positive(t, "radius", 1.0), _positive(t, "height", 1.0)
        n = _counted(t, kind, {"sections": (32, 3, math.inf)}, "sections")
        return getattr(primitives, kind)(radius, height, n["sections"])
    return make


def _torus(t):
    major, minor = _positive(t, "major_radius", 1.0), _positive(t, "minor_radius", 0.25)
    n = _counted(t, "torus", {"major_sections": (48, 3, math.inf), "minor_sections": (24, 3, math.inf)},
                 "minor_sections")
    return primitives.torus(major, minor, n["major_sections"], n["minor_sections"])


def _box(t):
    size = t.vector("size", 3, [1.0, 1.0, 1.0], lo=0.0)
    if np.any(size == 0):
        t.fail("a box needs a size above 0 on every axis", "size")
    return primitives.box(size)


def _pyramid(t):
    base = t.vector("base", 2, [1.0, 1.0], lo=0.0)
    if np.any(base == 0):
        t.fail("a pyramid needs a base above 0 on both axes", "base")
    return primitives.pyramid(base, _positive(t, "height", 1.0))


_MADE = {
    "uv_sphere": _uv_sphere, "icosphere": _icosphere, "cylinder": _round("cylinder"), "cone": _round("cone"),
    "torus": _torus, "box": _box, "pyramid": _pyramid,
    "tetrahedron": lambda t: primitives.tetrahedron(_positive(t, "radius", 1.0)),
    "octahedron": lambda t: primitives.octahedron(_positive(t, "radius", 1.0)),
}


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


def _file_uvs(mesh, vertices: np.ndarray):
    """A mesh's own texture coordinates (OBJ ``vt``, glTF), or None."""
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
    if t.boolean("baked", False) and path.lower().endswith((".glb", ".gltf")):
        return _baked_gltf(path)
    try:
        mesh = _read_ply(path) if path.lower().endswith(".ply") else trimesh.load(path, force="mesh", process=False)
    except ImportError as e:  # trimesh falls back on optional decoders for files that are not UTF-8
        t.fail(f"cannot read '{path}': not a readable {os.path.splitext(path)[1] or 'mesh'} file (trimesh needs "
               f"the missing module '{e.name or str(e).rsplit(' ', 1)[-1].strip(chr(39))}' to go on with it)", "file")
    except Exception as e:  # trimesh raises many kinds; the user needs one line
        t.fail(f"cannot read '{path}': {type(e).__name__}: {e}".splitlines()[0], "file")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        t.fail(f"'{path}' holds no triangles", "file")
    return mesh


def _read_ply(path: str) -> trimesh.Trimesh:
    """A PLY file through trimesh's own parser, the mesh made here: ``trimesh.load`` copies a mesh
    with face colours through scipy.sparse (their vertex colours), and scipy is no dependency."""
    with open(path, "rb") as f:
        kw = trimesh.exchange.ply.load_ply(f)
    if kw.get("faces") is None:
        kw["faces"] = np.zeros((0, 3), np.int64)
    return trimesh.Trimesh(**kw, process=False)


def _baked_gltf(path: str) -> trimesh.Trimesh:
    """A bake's glTF as one mesh in the file's units, by our own reader: its primitives node by
    node, depth first, which is the order of the radiance in the bake's ``.npz``
    (:mod:`radiosity.gltf_nodes`); trimesh's loader concatenates them in another order."""
    parts = [mesh_arrays(o["mesh"]) for o in gltf.read(path, standalone=False).data["objects"]]
    base = np.cumsum([0] + [len(p[0]) for p in parts])[:-1]
    normals = None if any(p[2] is None for p in parts) else np.concatenate([p[2] for p in parts])
    return make_mesh(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] + b for p, b in zip(parts, base)]),
                     normals)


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


def _polygons(t: Table):
    """The fan-triangulated polygons and their planar UVs: along ``uv_axes`` = [[u axis], [v axis]]
    (u = p·a_u, v = p·a_v, in scene units) or, without it, each polygon stretched over [0, 1]²
    (``primitives.planar_axes``: u to the right and v up, seen from the front)."""
    polys = t.raw("polygons", required=True)
    if not isinstance(polys, list) or not polys:
        t.fail("expected a list of polygons", "polygons")
    axes = None
    if t.has("uv_axes"):
        raw = t.raw("uv_axes")
        if not isinstance(raw, list) or len(raw) != 2:
            t.fail(f"expected two axes [[ux, uy, uz], [vx, vy, vz]], got {short(raw)}", "uv_axes")
        axes = [t.check_vector(a, 3, "uv_axes") for a in raw]
        if np.linalg.norm(np.cross(*axes)) == 0:
            t.fail("the two axes are parallel or zero", "uv_axes")
    verts, faces, uvs = [], [], []
    for i, poly in enumerate(polys):
        if not isinstance(poly, list) or len(poly) < 3:
            t.fail(f"polygon {i} needs at least 3 vertices", "polygons")
        base = len(verts)
        p = np.array([t.check_vector(v, 3, f"polygons[{i}]") for v in poly])
        verts += list(p)
        faces += [[base, base + k, base + k + 1] for k in range(1, len(poly) - 1)]
        if axes is not None:
            uvs.append(np.stack([p @ axes[0], p @ axes[1]], -1))
        else:
            normal = np.cross(p - np.roll(p, -1, 0), p + np.roll(p, -1, 0)).sum(0)   # Newell: 2·area·n
            length = np.linalg.norm(normal)
            right, up = primitives.planar_axes(normal / length if length > 0 else np.array([0.0, 0.0, 1.0]))
            uvs.append(primitives.planar_uv(p, right, up))
    return trimesh.Trimesh(np.array(verts), np.array(faces), process=False), np.concatenate(uvs)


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
