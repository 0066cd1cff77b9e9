"""Face corners to vertices: one vertex per (position, smoothing group, UV) of the corners
(:func:`split_corners`), and the seams of periodic coordinates.

The primitives (:mod:`raytrace.scene.primitives`) give positions, faces, texture coordinates per
face corner and a smoothing group per face; here

- faces of different groups (a cylinder's cap and side, a box's faces) share no vertex and no
  normal: smooth shading keeps their crease;
- a face that crosses the wrap meridian of a periodic coordinate (u ≈ 0 → 1) gets its own copies
  of the vertices there, with u + 1 (:func:`wrap_faces`: the seam is split, no face interpolates
  across the texture); where the meridian passes between a face's corners (icosphere, torus,
  cylinder and cone of odd sections) the face is cut at u = 1 (:func:`cut_past_one`), so every u
  is in [0, 1];
- a pole (a vertex where u is undefined) gets, per face, the mean u of the face's other corners.

Vertex normals are area-weighted over the faces of one group at one position (or analytic where a
primitive gives them), computed before the UV split, so a split seam stays smooth.
"""
from __future__ import annotations

import numpy as np


def normalize(n: np.ndarray) -> np.ndarray:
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
    return normalize(acc)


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
        cn = normalize(np.asarray(corner_normals, np.float64).reshape(-1, 3)[rep])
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
    on both sides), its UV and normal interpolated along the edge; an uncut face on such an edge (a
    cylinder's cap on its rim) is split there too (:func:`_split_at_points`). Returns (vertices, faces,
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
        p_n = normalize(cn[r, lo] + t[:, None] * (cn[r, hi] - cn[r, lo]))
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
    real = ~np.concatenate(at_end)[first]             # the edges that got a new point
    rf, ruv, rn, rg = _split_at_points(faces[rest], uv[rest], np.asarray(corner_normals, np.float64)[rest], g[rest],
                                       key[first][real], tt[real, 0], len(vertices) + np.flatnonzero(real))
    return (np.concatenate([vertices, new_pos]),
            np.concatenate([rf] + [tris[q][keep[q]] for q in range(3)]),
            np.concatenate([ruv] + [tuv[q][keep[q]] for q in range(3)]),
            np.concatenate([rn] + [tn[q][keep[q]] for q in range(3)]),
            np.concatenate([rg] + [np.broadcast_to(g[cut], len(cut))[keep[q]] for q in range(3)]))


def _split_at_points(faces, uv, normals, groups, keys, t, ids):
    """The faces that have one of the edges ``keys`` ((n, 2): lower, higher vertex id) split at that
    edge's new point (vertex ``ids``, at ``t`` from the lower end), UV and normal interpolated
    along the edge: the faces beside a cut that were not cut themselves (a cylinder's cap on the
    rim), so no T-junction is left. Returns (faces, uv, normals, groups)."""
    n_v = int(max(faces.max(), keys.max())) + 1
    code = keys[:, 0] * n_v + keys[:, 1]
    order = np.argsort(code)
    code = code[order]
    while len(faces):
        hit_edge = np.full(len(faces), -1)
        at = np.zeros(len(faces), np.int64)
        for j in (2, 1, 0):                           # the first cut edge of each face
            a, b = faces[:, j], faces[:, (j + 1) % 3]
            e = np.minimum(a, b) * n_v + np.maximum(a, b)
            pos = np.minimum(np.searchsorted(code, e), len(code) - 1)
            hit = code[pos] == e
            hit_edge[hit], at[hit] = j, order[pos[hit]]
        sel = np.flatnonzero(hit_edge >= 0)
        if not len(sel):
            break
        j = hit_edge[sel]
        r = sel[:, None]
        turn = (j[:, None] + np.arange(3)) % 3        # A, B (the cut edge), C
        f, cuv, cn = faces[r, turn], uv[r, turn], normals[r, turn]
        w = np.where(f[:, 0] < f[:, 1], t[at[sel]], 1.0 - t[at[sel]])[:, None]
        x = ids[at[sel]]
        x_uv = cuv[:, 0] + w * (cuv[:, 1] - cuv[:, 0])
        x_n = normalize(cn[:, 0] + w * (cn[:, 1] - cn[:, 0]))
        keep = np.ones(len(faces), bool)
        keep[sel] = False
        faces = np.concatenate([faces[keep], np.column_stack([f[:, 0], x, f[:, 2]]),
                                np.column_stack([x, f[:, 1], f[:, 2]])])
        uv = np.concatenate([uv[keep], np.stack([cuv[:, 0], x_uv, cuv[:, 2]], 1),
                             np.stack([x_uv, cuv[:, 1], cuv[:, 2]], 1)])
        normals = np.concatenate([normals[keep], np.stack([cn[:, 0], x_n, cn[:, 2]], 1),
                                  np.stack([x_n, cn[:, 1], cn[:, 2]], 1)])
        groups = np.concatenate([groups[keep], groups[sel], groups[sel]])
    return faces, uv, normals, groups


def split_within_one(vertices, faces, corner_uv, groups=None, corner_normals=None, periodic=(0,)):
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
