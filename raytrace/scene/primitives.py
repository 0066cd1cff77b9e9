"""Primitive shapes with texture coordinates and creases.

Every primitive is built as positions and faces (trimesh's where trimesh makes the shape:
:func:`revolved`), texture coordinates per face corner, and a smoothing group per face; the final
vertices, seams, poles and creases come from :mod:`raytrace.scene.corners`.

Texture orientation: seen from outside, an image reads as drawn (not mirrored): on spheres, tori and
cylinder sides u runs east (counter-clockwise seen from +z) and v up (+z); caps are mapped with +y
up; flat faces (boxes, polygons, the faceted solids) so that u runs to the viewer's right and v up,
+y up (the camera's default), −z up on a face facing +y, +z on one facing −y.
"""
from __future__ import annotations

import numpy as np
import trimesh

from raytrace.scene.corners import face_normals, normalize, split_corners, split_within_one, unique_rows, wrap_faces


def _longitude(p: np.ndarray) -> np.ndarray:
    return 0.5 + np.arctan2(p[..., 1], p[..., 0]) / (2 * np.pi)


def spherical(vertices, faces, groups=None):
    """Longitude/latitude UVs of a sphere about the origin (poles on ±z, v = 1 at +z), seam and
    poles split."""
    d = normalize(np.asarray(vertices, np.float64))
    poles = (np.abs(d[:, 2]) >= 1.0 - 1e-12)[faces]
    u = wrap_faces(_longitude(d)[faces], poles)
    v = (1.0 - np.arccos(np.clip(d[:, 2], -1, 1)) / np.pi)[faces]
    return split_within_one(vertices, faces, np.stack([u, v], -1), groups)


def revolved(make, **kw):
    """(vertices, faces) of trimesh's revolved shape ``make`` (``trimesh.creation.uv_sphere``,
    ``cylinder``, ``cone``, ``torus``), made unprocessed and merged here as trimesh's processing
    merges them (positions rounded to ``tol.merge``'s digits, equal ones one vertex, in the order of
    first use), bit for bit, by one :func:`unique_rows` instead of trimesh's hashing and sorts."""
    mesh = make(**kw, process=False)
    v, f = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)
    used = np.zeros(len(v), bool)
    used[f] = True
    at = np.flatnonzero(used)
    key = (v[at] * 10 ** trimesh.util.decimal_to_digits(trimesh.tol.merge)).round().astype(np.int64)
    first, group = unique_rows(key)
    by_use = np.argsort(first, kind="stable")         # the groups in the order of their first vertex
    new_id = np.empty(len(first), np.int64)
    new_id[by_use] = np.arange(len(first))
    inverse = np.zeros(len(v), np.int64)
    inverse[at] = new_id[group]
    return v[at[first[by_use]]], inverse[f]


def uv_sphere(radius: float, rings: int, segments: int):
    return spherical(*revolved(trimesh.creation.uv_sphere, radius=radius, count=[rings, segments]))


def icosphere(radius: float, subdivisions: int):
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return spherical(mesh.vertices, mesh.faces)


def _caps_and_side(vertices, faces, radius, z0, height, cone: bool):
    """Cylinder and cone UVs and groups: side 0 (u east, v = (z − z0)/height), top cap 1,
    bottom cap 2 (each a disk mapped to [0, 1]², read from outside)."""
    fn = normalize(face_normals(vertices, faces))
    group = np.where(fn[:, 2] > 0.999, 1, np.where(fn[:, 2] < -0.999, 2, 0))
    p = vertices[faces]
    rho = np.linalg.norm(p[..., :2], axis=-1)
    poles = rho <= 1e-12 * radius
    u_side = wrap_faces(_longitude(p), poles)
    v_side = (p[..., 2] - z0) / height
    sign = np.where(group == 2, -1.0, 1.0)[:, None]   # the bottom, seen from below, mirrors x
    u_cap = 0.5 + sign * p[..., 0] / (2 * radius)
    v_cap = 0.5 + p[..., 1] / (2 * radius)
    side = (group == 0)[:, None]
    uv = np.stack([np.where(side, u_side, u_cap), np.where(side, v_side, v_cap)], -1)
    # analytic side normals: radial (cylinder) or tilted by the slope (cone, from the corner's u)
    phi = 2 * np.pi * (u_side - 0.5)
    slope = radius / height if cone else 0.0
    n_side = np.stack([np.cos(phi), np.sin(phi), np.full_like(phi, slope)], -1)
    n_cap = np.broadcast_to(np.where(group == 2, -1.0, 1.0)[:, None, None] * np.array([0, 0, 1.0]), n_side.shape)
    normals = np.where(side[..., None], n_side, n_cap)
    return split_within_one(vertices, faces, uv, group, normals)


def cylinder(radius: float, height: float, sections: int):
    v, f = revolved(trimesh.creation.cylinder, radius=radius, height=height, sections=sections)
    return _caps_and_side(v, f, radius, -height / 2, height, False)


def cone(radius: float, height: float, sections: int):
    v, f = revolved(trimesh.creation.cone, radius=radius, height=height, sections=sections)
    return _caps_and_side(v, f, radius, 0.0, height, True)


def torus(major: float, minor: float, major_sections: int, minor_sections: int):
    """Parametric UVs: u the angle about z (east), v the angle about the tube (0.5 on the outer
    equator, increasing towards +z there)."""
    v, f = revolved(trimesh.creation.torus, major_radius=major, minor_radius=minor, major_sections=major_sections,
                    minor_sections=minor_sections)
    rho = np.linalg.norm(v[:, :2], axis=-1)
    u = wrap_faces(_longitude(v)[f])
    w = wrap_faces((0.5 + np.arctan2(v[:, 2], rho - major) / (2 * np.pi))[f])
    return split_within_one(v, f, np.stack([u, w], -1), periodic=(0, 1))


def planar_axes(normal: np.ndarray):
    """(right, up) unit axes of a flat face with unit ``normal``, seen from its front: up is +y (the
    camera's default up), or −z for a face facing +y and +z for one facing −y (a floor seen by a
    camera looking down −z)."""
    normal = np.asarray(normal, np.float64)
    up = np.array([0.0, 0.0, -np.sign(normal[1])]) if abs(normal[1]) > 0.999 else np.array([0.0, 1.0, 0.0])
    right = np.cross(up, normal)
    right /= np.linalg.norm(right)
    return right, np.cross(normal, right)


def planar_uv(points: np.ndarray, right: np.ndarray, up: np.ndarray, fit: bool = True) -> np.ndarray:
    """UVs of points on a plane along (right, up): stretched over [0, 1]² of their extent (``fit``)
    or in scene units."""
    uv = np.stack([points @ right, points @ up], -1)
    if fit:
        lo, hi = uv.reshape(-1, 2).min(0), uv.reshape(-1, 2).max(0)
        uv = (uv - lo) / np.where(hi > lo, hi - lo, 1.0)
    return uv


def flat_faces(vertices, faces, plane_of_face):
    """Faceted solids (box, tetrahedron, octahedron, pyramid): each plane (``plane_of_face`` (F,)
    ids) a smoothing group of its own, mapped to [0, 1]² of its extent, read from outside."""
    vertices, faces = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    fn = normalize(face_normals(vertices, faces))
    uv = np.zeros((len(faces), 3, 2))
    for g in np.unique(plane_of_face):
        sel = plane_of_face == g
        right, up = planar_axes(fn[sel][0])
        uv[sel] = planar_uv(vertices[faces[sel]], right, up)
    return split_corners(vertices, faces, uv, plane_of_face)


def _planes(vertices, faces) -> np.ndarray:
    """One id per distinct face plane (faces with the same unit normal)."""
    fn = np.round(normalize(face_normals(vertices, faces)), 9)
    return np.unique(fn, axis=0, return_inverse=True)[1].ravel()


def box(size):
    mesh = trimesh.creation.box(extents=size)
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    return flat_faces(v, f, _planes(v, f))


def tetrahedron(radius: float):
    """Regular, circumradius ``radius``, centred; a vertex towards (1, 1, 1)."""
    v = radius / np.sqrt(3.0) * np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], np.float64)
    f = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])
    return flat_faces(v, f, np.arange(4))


def octahedron(radius: float):
    """Regular, vertices at ±radius on each axis."""
    v = radius * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float64)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return flat_faces(v, f, np.arange(8))


def pyramid(base, height: float):
    """A rectangular base ``base`` [x, y] centred in z = 0, apex at z = ``height``."""
    x, y = base[0] / 2, base[1] / 2
    v = np.array([[-x, -y, 0], [x, -y, 0], [x, y, 0], [-x, y, 0], [0, 0, height]], np.float64)
    f = np.array([[0, 2, 1], [0, 3, 2], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return flat_faces(v, f, np.array([0, 0, 1, 2, 3, 4]))


def triangle_counts(kind: str, n: dict) -> int:
    """Triangles a primitive makes from its counts, for the budget check before it is built."""
    if kind == "uv_sphere":
        return 4 * n["segments"] * (n["rings"] - 2)   # trimesh cuts 2·rings − 2 bands of 2·segments
    if kind == "cylinder":
        return 4 * n["sections"]
    if kind == "cone":
        return 2 * n["sections"]
    if kind == "torus":
        return 2 * n["major_sections"] * n["minor_sections"]
    if kind == "icosphere":
        return 20 * 4 ** n["subdivisions"]
    raise KeyError(kind)
