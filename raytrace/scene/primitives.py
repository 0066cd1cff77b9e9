"""Primitive shapes with texture coordinates and creases.

Every primitive is built as positions and faces (trimesh's where trimesh makes the shape), texture
coordinates per face corner, and a smoothing group per face. :func:`split_corners` then makes the
final vertices: one per (position, group, UV), so that

- faces of different groups (a cylinder's cap and side, a box's faces) share no vertex and no
  normal: smooth shading keeps their crease;
- a face that crosses the wrap meridian of a periodic coordinate (u ≈ 0 → 1) gets its own copies
  of the vertices there, with u + 1 (the seam is split, no face interpolates across the texture);
  where the meridian passes between a face's corners (icosphere, torus) the face is cut at u = 1
  (:func:`cut_past_one`), so every u is in [0, 1];
- a pole (a vertex where u is undefined) gets, per face, the mean u of the face's other corners.

Vertex normals are area-weighted over the faces of one group at one position (or analytic where a
primitive gives them), computed before the UV split, so a split seam stays smooth.

Texture orientation: seen from outside, an image reads as drawn (not mirrored): on spheres, tori and
cylinder sides u runs east (counter-clockwise seen from +z) and v up (+z); caps are mapped with +y
up; flat faces (boxes, polygons, the faceted solids) so that u runs to the viewer's right and v up,
+y up (the camera's default), −z up on a face facing +y, +z on one facing −y.
"""
from __future__ import annotations

import numpy as np
import trimesh


def _normalize(n: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unnormalised face normals (length 2 × area): (p1 − p0) × (p2 − p0), component by component
    over contiguous columns (the products and differences of ``np.cross``, in less memory)."""
    vertices, faces = np.asarray(vertices), np.asarray(faces)
    x, y, z = (np.ascontiguousarray(vertices[:, c]) for c in range(3))
    i, j, k = (np.ascontiguousarray(faces[:, c]) for c in range(3))
    ax, ay, az = x[j] - x[i], y[j] - y[i], z[j] - z[i]
    bx, by, bz = x[k] - x[i], y[k] - y[i], z[k] - z[i]
    return np.column_stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def unique_rows(a: np.ndarray):
    """(first index, inverse) of the distinct rows of ``a`` (N, k), compared bit for bit (−0 as +0):
    ``np.unique(axis=0)`` through one lexsort of integer columns, many times faster on floats."""
    a = np.ascontiguousarray(a)
    if a.dtype.kind == "f":
        a = (a.astype(np.float64) + 0.0).view(np.int64)
    order = np.lexsort(a.T[::-1])
    s = a[order]
    new = np.ones(len(s), bool)
    new[1:] = np.any(s[1:] != s[:-1], axis=1)
    group = np.cumsum(new) - 1
    inverse = np.empty(len(a), np.int64)
    inverse[order] = group
    return order[new], inverse


def _slot_normals(vertices, faces, slot, n_slots):
    """Area-weighted unit normals per slot (a (position, group) id per corner, (F·3,)), summed
    face by face in corner order."""
    fn = face_normals(vertices, faces)
    k = np.tile(fn, (3, 1))                          # corner 0 of every face, then 1, then 2
    s = slot.reshape(-1, 3).T.ravel()
    acc = np.stack([np.bincount(s, k[:, c], n_slots) for c in range(3)], -1)
    return _normalize(acc)


def split_corners(vertices, faces, corner_uv, groups=None, corner_normals=None):
    """(vertices, faces, unit normals, uvs) with one vertex per (position, group, UV) of the corners.

    ``corner_uv`` (F, 3, 2); ``groups`` (F,) int smoothing groups (default one group);
    ``corner_normals`` (F, 3, 3), analytic normals (equal on corners of one position, group and
    UV), else area-weighted per position and group. The faces keep their order and their corners'
    positions; the vertices are ordered by (position, group, UV).

    A (position, group) is one slot of a dense index; a slot whose corners all have one UV (all but
    the few at seams and poles) is one vertex, and only the corners of the other slots are
    de-duplicated (:func:`unique_rows`).
    """
    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces, np.int64)
    f = len(faces)
    groups = np.zeros(f, np.int64) if groups is None else np.asarray(groups, np.int64)
    vid = faces.ravel()
    n_groups = int(groups.max()) + 1
    vg = vid * n_groups + np.repeat(groups, 3)       # one integer per (position, group)
    n_slots = len(vertices) * n_groups
    uv = np.asarray(corner_uv, np.float64).reshape(-1, 2)
    bits = (uv + 0.0).view(np.int64)                 # UVs compared bit for bit, −0 as +0
    pair = bits.view(np.complex128).ravel()          # (u, v) as one number: finite, so equal iff the bits are
    slot_uv = np.empty(n_slots, np.complex128)
    slot_uv[vg] = pair                               # one of each slot's UVs
    many = np.zeros(n_slots, bool)                   # slots whose corners have more than one UV
    many[vg[slot_uv[vg] != pair]] = True
    count = np.zeros(n_slots, np.int64)
    count[vg] = 1
    split = np.flatnonzero(many[vg])                 # the corners of those slots
    first, inv_split = unique_rows(np.column_stack([vg[split], bits[split]]))
    split_slot = vg[split[first]]                    # ascending
    count += np.bincount(split_slot, minlength=n_slots) - many
    start = np.cumsum(count) - count                 # each slot's first vertex
    rank = np.arange(len(first)) - np.searchsorted(split_slot, split_slot)
    inv = start[vg]
    inv[split] = (start[split_slot] + rank)[inv_split]
    rep = np.empty(int(count.sum()), np.int64)       # a corner of each vertex
    rep[inv] = np.arange(len(inv))
    if corner_normals is None:
        cn = _slot_normals(vertices, faces, vg, n_slots)[vg[rep]]
    else:
        cn = _normalize(np.asarray(corner_normals, np.float64).reshape(-1, 3)[rep])
    return vertices[vid[rep]], inv.reshape(f, 3), cn, uv[rep]


def wrap_faces(u: np.ndarray, poles: np.ndarray | None = None) -> np.ndarray:
    """Per-corner periodic coordinates ``u`` (F, 3) in [0, 1] made continuous across each face:
    where a face spans more than ½, its corners at u = 1 become 0 (a vertex on the meridian), or
    else its corners below ½ get + 1; pole corners (``poles`` (F, 3) bool) get the mean of the
    face's other corners. Only the faces that span the meridian or touch a pole are rewritten."""
    u = np.array(u, np.float64)
    if poles is None:
        hi = lo = u
        poles = np.zeros(u.shape, bool)
    else:   # the span of the face's other corners (−∞ where all three are poles)
        hi, lo = np.where(poles, -np.inf, u), np.where(poles, np.inf, u)
    span = (np.maximum(np.maximum(hi[:, 0], hi[:, 1]), hi[:, 2])
            - np.minimum(np.minimum(lo[:, 0], lo[:, 1]), lo[:, 2]))
    at = np.flatnonzero(span > 0.5)
    w, p = u[at], poles[at]
    wraps = ~p
    # a face whose high corners sit on the meridian at u = 1 takes them to 0; any other that spans
    # it takes its low corners to u + 1 (beyond 1 where the meridian cuts the face's inside)
    high_on_seam = np.all(np.where(wraps & (w >= 0.5), w >= 1.0 - 1e-9, True), 1, keepdims=True)
    u[at] = np.where(wraps & high_on_seam & (w >= 0.5), w - 1.0,
                     np.where(wraps & ~high_on_seam & (w < 0.5), w + 1.0, w))
    at = np.flatnonzero(poles[:, 0] | poles[:, 1] | poles[:, 2])
    if len(at):
        w, p = u[at], poles[at]
        n = np.maximum((~p).sum(1, keepdims=True), 1)
        u[at] = np.where(p, np.where(p, 0.0, w).sum(1, keepdims=True) / n, w)
    return u


def cut_past_one(vertices, faces, corner_uv, corner_normals, groups, k: int = 0):
    """Faces whose periodic coordinate ``k`` (continued past 1 by :func:`wrap_faces`) crosses 1 cut
    along the line where it is 1 (a straight line: the coordinate is linear over the face), so that
    every corner is in [0, 1]: the part beyond takes the coordinate − 1, a face wholly at or beyond
    1 is moved down by 1. The texture reads as before; only the faces the meridian crosses are cut
    (a triangle into a triangle and a quad, or into two where the meridian meets a corner), their
    pieces appended in place of them. A point on an edge is one new position (shared by the faces
    on both sides), its UV and normal interpolated along the edge. Returns (vertices, faces,
    corner_uv, corner_normals, groups)."""
    uv = np.array(corner_uv, np.float64)
    c = uv[..., k]
    beyond = c > 1.0
    whole = beyond.any(1) & np.all(c >= 1.0, 1)
    uv[whole, :, k] -= 1.0
    cut = np.flatnonzero(beyond.any(1) & ~whole)
    if not len(cut):
        return vertices, faces, uv, corner_normals, groups
    b = beyond[cut]
    lone_beyond = b.sum(1) == 1
    lone = np.where(lone_beyond, np.argmax(b, 1), np.argmin(b, 1))
    rows = np.arange(len(cut))[:, None]
    order = (lone[:, None] + np.arange(3)) % 3        # the lone corner L first, then P, Q (winding kept)
    f, cc = faces[cut][rows, order], c[cut][rows, order]
    cuv, cn = uv[cut][rows, order], np.asarray(corner_normals, np.float64)[cut][rows, order]
    r = rows[:, 0]
    ends, t_of, at_end = [], [], []
    for j in (1, 2):                                  # X on edge L–P, Y on edge L–Q, from the lower vertex id
        lo = np.where(f[:, 0] < f[:, j], 0, j)
        hi = j - lo
        ends.append(np.column_stack([f[r, lo], f[r, hi]]))
        t = (1.0 - cc[r, lo]) / (cc[r, hi] - cc[r, lo])
        t_of.append((t, lo, hi))
        at_end.append(cc[:, j] == 1.0)               # the meridian meets corner j: no new point
    key = np.concatenate(ends)
    first, inv = unique_rows(key)
    tt = np.concatenate([t for t, _, _ in t_of])[first][:, None]
    a, e = vertices[key[first, 0]], vertices[key[first, 1]]
    new_pos = a + tt * (e - a)
    ids = len(vertices) + inv.reshape(2, -1)
    pts_uv, pts_n = [], []
    for j, (t, lo, hi) in zip((1, 2), t_of):
        on = at_end[j - 1]
        ids[j - 1][on] = f[on, j]
        p_uv = cuv[r, lo] + t[:, None] * (cuv[r, hi] - cuv[r, lo])
        p_uv[on] = cuv[on, j]
        p_uv[:, k] = 1.0
        pts_uv.append(p_uv)
        p_n = _normalize(cn[r, lo] + t[:, None] * (cn[r, hi] - cn[r, lo]))
        p_n[on] = cn[on, j]
        pts_n.append(p_n)
    (X, Y), (uX, uY), (nX, nY) = ids, pts_uv, pts_n
    L, P, Q = f[:, 0], f[:, 1], f[:, 2]
    tris = [np.column_stack([L, X, Y]), np.column_stack([X, P, Q]), np.column_stack([X, Q, Y])]
    tuv = [np.stack([cuv[:, 0], uX, uY], 1), np.stack([uX, cuv[:, 1], cuv[:, 2]], 1), np.stack([uX, cuv[:, 2], uY], 1)]
    tn = [np.stack([cn[:, 0], nX, nY], 1), np.stack([nX, cn[:, 1], cn[:, 2]], 1), np.stack([nX, cn[:, 2], nY], 1)]
    keep = [np.ones(len(cut), bool), ~at_end[0], ~at_end[1]]
    side = [lone_beyond, ~lone_beyond, ~lone_beyond]  # the pieces beyond 1 move down by 1
    for q in range(3):
        tuv[q][side[q], :, k] -= 1.0
    rest = np.ones(len(faces), bool)
    rest[cut] = False
    g = np.asarray(groups)
    return (np.concatenate([vertices, new_pos]),
            np.concatenate([faces[rest]] + [tris[q][keep[q]] for q in range(3)]),
            np.concatenate([uv[rest]] + [tuv[q][keep[q]] for q in range(3)]),
            np.concatenate([np.asarray(corner_normals)[rest]] + [tn[q][keep[q]] for q in range(3)]),
            np.concatenate([g[rest]] + [np.broadcast_to(g[cut], len(cut))[keep[q]] for q in range(3)]))


def _longitude(p: np.ndarray) -> np.ndarray:
    return 0.5 + np.arctan2(p[..., 1], p[..., 0]) / (2 * np.pi)


def spherical(vertices, faces, groups=None):
    """Longitude/latitude UVs of a sphere about the origin (poles on ±z, v = 1 at +z), seam and
    poles split."""
    d = _normalize(np.asarray(vertices, np.float64))
    poles = (np.abs(d[:, 2]) >= 1.0 - 1e-12)[faces]
    u = wrap_faces(_longitude(d)[faces], poles)
    v = (1.0 - np.arccos(np.clip(d[:, 2], -1, 1)) / np.pi)[faces]
    return _split_within_one(vertices, faces, np.stack([u, v], -1), groups)


def _split_within_one(vertices, faces, corner_uv, groups=None, corner_normals=None, periodic=(0,)):
    """:func:`split_corners` after :func:`cut_past_one` of each periodic coordinate, the normals
    (area-weighted over the uncut faces, unless given) carried onto the cut."""
    if not any(np.any(corner_uv[..., k] > 1.0) for k in periodic):
        return split_corners(vertices, faces, corner_uv, groups, corner_normals)
    vertices, faces = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    groups = np.zeros(len(faces), np.int64) if groups is None else np.asarray(groups, np.int64)
    if corner_normals is None:
        n_groups = int(groups.max()) + 1
        slot = faces.ravel() * n_groups + np.repeat(groups, 3)
        corner_normals = _slot_normals(vertices, faces, slot, len(vertices) * n_groups)[slot].reshape(-1, 3, 3)
    for k in periodic:
        vertices, faces, corner_uv, corner_normals, groups = cut_past_one(vertices, faces, corner_uv,
                                                                          corner_normals, groups, k)
    return split_corners(vertices, faces, corner_uv, groups, corner_normals)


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
    fn = _normalize(face_normals(vertices, faces))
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
    return split_corners(vertices, faces, uv, group, normals)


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
    return _split_within_one(v, f, np.stack([u, w], -1), periodic=(0, 1))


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
    fn = _normalize(face_normals(vertices, faces))
    uv = np.zeros((len(faces), 3, 2))
    for g in np.unique(plane_of_face):
        sel = plane_of_face == g
        right, up = planar_axes(fn[sel][0])
        uv[sel] = planar_uv(vertices[faces[sel]], right, up)
    return split_corners(vertices, faces, uv, plane_of_face)


def _planes(vertices, faces) -> np.ndarray:
    """One id per distinct face plane (faces with the same unit normal)."""
    fn = np.round(_normalize(face_normals(vertices, faces)), 9)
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
