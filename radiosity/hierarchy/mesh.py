"""The leaves of a hierarchical solve as a bake mesh without cracks.

A leaf next to finer leaves has their corners (T-vertices) on its edges; drawn as one triangle,
its Gouraud edge would interpolate its two corners while the finer side has a value at the
midpoint, and the display would crack there. :func:`crack_free_triangles` finds the T-vertices of
each leaf (edge midpoints, recursively, that are corners of leaves of the same group) and fans a
leaf that has any from its centroid through all its boundary points, so every vertex on an edge is
shared by the triangles on both sides and :func:`radiosity.vertex_bake.bake_vertices` gives it one
value. Each triangle keeps its leaf's value.
"""
from __future__ import annotations

import numpy as np

#: position quantum, relative to the bounding-box diagonal (as ``radiosity.vertex_bake``)
QUANT = 1e-9


def _keys(points: np.ndarray, groups: np.ndarray, lo: np.ndarray, q: float) -> np.ndarray:
    return np.column_stack([np.round((points - lo) / q).astype(np.int64), groups.astype(np.int64)])


def _member(query: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(len(query),) whether each row of ``query`` is a row of ``table`` (int64 rows)."""
    if len(query) == 0:
        return np.zeros(0, bool)
    _, inv = np.unique(np.concatenate([table, query]), axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    present = np.zeros(inv.max() + 1, bool)
    present[inv[:len(table)]] = True
    return present[inv[len(table):]]


def t_vertices(corners: np.ndarray, groups: np.ndarray, max_depth: int = 32):
    """The T-vertices on the leaves' edges: ``(leaf, edge, t, point)`` arrays, ``edge`` k the edge
    from corner k to corner k+1 and ``t`` in (0, 1) the point's position along it."""
    P = len(corners)
    pos = corners.reshape(-1, 3)
    lo = pos.min(axis=0)
    q = (float(np.linalg.norm(pos.max(axis=0) - lo)) or 1.0) * QUANT
    table = np.unique(_keys(pos, np.repeat(groups, 3), lo, q), axis=0)
    leaf = np.repeat(np.arange(P), 3)
    edge = np.tile(np.arange(3), P)
    a = corners.reshape(-1, 3)
    b = np.roll(corners, -1, axis=1).reshape(-1, 3)
    t0, t1 = np.zeros(3 * P), np.ones(3 * P)
    found = []
    for _ in range(max_depth):
        if len(a) == 0:
            break
        m = 0.5 * (a + b)
        hit = _member(_keys(m, groups[leaf], lo, q), table)
        tm = 0.5 * (t0 + t1)
        found.append((leaf[hit], edge[hit], tm[hit], m[hit]))
        # both halves of a split edge may hold more T-vertices
        leaf, edge = np.repeat(leaf[hit], 2), np.repeat(edge[hit], 2)
        a, b = np.stack([a[hit], m[hit]], 1).reshape(-1, 3), np.stack([m[hit], b[hit]], 1).reshape(-1, 3)
        t0, t1 = np.stack([t0[hit], tm[hit]], 1).ravel(), np.stack([tm[hit], t1[hit]], 1).ravel()
    if not found:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3))
    return tuple(np.concatenate([f[i] for f in found]) for i in range(4))


def crack_free_triangles(corners: np.ndarray, groups: np.ndarray):
    """``(triangles (T, 3, 3), leaf (T,))``: every leaf without T-vertices as it is, every other
    fanned from its centroid through its corners and T-vertices in boundary order (same winding)."""
    corners = np.asarray(corners, np.float64)
    leaf, edge, t, point = t_vertices(corners, np.asarray(groups))
    plain = np.ones(len(corners), bool)
    plain[leaf] = False
    tris, owner = [corners[plain]], [np.flatnonzero(plain)]
    if len(leaf):
        order = np.lexsort((t, edge, leaf))
        leaf, edge, point = leaf[order], edge[order], point[order]
        starts = np.flatnonzero(np.r_[True, leaf[1:] != leaf[:-1]])
        ends = np.r_[starts[1:], len(leaf)]
        fan, fan_owner = [], []
        for s, e in zip(starts, ends):
            p = leaf[s]
            c = corners[p]
            ring = []
            for k in range(3):
                ring.append(c[k])
                ring.extend(point[s:e][edge[s:e] == k])
            ring = np.array(ring)
            centre = np.broadcast_to(c.mean(axis=0), ring.shape)
            fan.append(np.stack([centre, ring, np.roll(ring, -1, axis=0)], 1))
            fan_owner.append(np.full(len(ring), p))
        tris.append(np.concatenate(fan))
        owner.append(np.concatenate(fan_owner))
    return np.concatenate(tris), np.concatenate(owner)
