"""Shaft culling (Haines and Wallace, 1994): which pairs of clusters no surface can come between.

The segments joining two planar clusters I and J fill the convex hull of their six corners (the
shaft). A visibility ray between the two can only be blocked by a surface that meets the shaft;
this module proves, conservatively, that none does, so that the form-factor kernels skip those
rays (they would all come back visible). A blocker is one of:

* a convex object with at most :data:`MAX_PLANES` distinct face planes: it misses the shaft when
  all six corners lie in front of one of its face planes (a separating plane);
* a planar object, or else each triangle of an object of at most :data:`MAX_PIECES` triangles,
  as a sheet: it misses the shaft when all six corners lie on one side of its plane;
* otherwise the object's bounding box.

Any blocker also misses the shaft when its bounding box misses the shaft's, or when it lies wholly
behind I's plane while all of J is in front of it (or the same with I and J swapped): then every
segment from I runs in front of I's plane. Touching (within
``numerics.CLUSTER_PLANE_REL`` of the scene's diagonal) counts as in front, since sample points lie
strictly inside the clusters. Host side, numpy; (C, C) matrices.
"""
from __future__ import annotations

import numpy as np

from raytrace import numerics

MAX_PLANES = 64    # a convex object with more face planes is tested by its triangles or its box
MAX_PIECES = 64    # objects with more triangles are tested by their bounding box only


def _planes(tri):
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ln = np.linalg.norm(n, axis=1)
    ok = ln > 0
    n = n[ok] / ln[ok, None]
    return n, (tri[ok, 0] * n).sum(1), ok


def blockers(scene, extent: float):
    """(lo, hi, planes, kind) per blocker: kind "convex" (shaft must be in front of one plane),
    "sheet" (one plane, either side separates) or "box" (no planes)."""
    tol = numerics.CLUSTER_PLANE_REL * extent
    out = []
    for o in scene.objects:
        V = np.asarray(o.vertices, np.float64)
        tri = V[np.asarray(o.faces)]
        if len(tri) == 0:
            continue
        n, off, ok = _planes(tri)
        if len(n) == 0:
            continue  # zero-area triangles block nothing
        key = np.round(np.c_[n, off / extent] * 1e6).astype(np.int64)
        _, first = np.unique(key, axis=0, return_index=True)
        un, uoff = n[first], off[first]
        convex = len(un) <= MAX_PLANES and bool(((V @ un.T - uoff) <= tol).all())
        if convex and len(un) > 1:
            out.append((V.min(0) - tol, V.max(0) + tol, (un, uoff), "convex"))
        elif len(un) == 1:   # planar: one sheet, however many triangles
            out.append((V.min(0) - tol, V.max(0) + tol, (un, uoff), "sheet"))
        elif len(tri) <= MAX_PIECES:
            for t, pn, po in zip(tri[ok], n, off):
                out.append((t.min(0) - tol, t.max(0) + tol, (pn[None], po[None]), "sheet"))
        else:
            out.append((V.min(0) - tol, V.max(0) + tol, None, "box"))
    return out


def unoccludable(clusters, scene, extent: float) -> np.ndarray:
    """(C, C) bool: True where no surface of ``scene`` can block a segment between clusters I, J."""
    tol = numerics.CLUSTER_PLANE_REL * extent
    corners = clusters.corners                      # (C, 3, 3)
    m = len(corners)
    lo, hi = corners.min(1), corners.max(1)
    plane_off = (corners[:, 0] * clusters.normal).sum(1)
    may_block = np.zeros((m, m), bool)
    step = max(1, (1 << 21) // max(m, 1))
    # j_front[I, J]: all of J in front of I's plane (sample points behind it would leave the shaft)
    j_front = np.zeros((m, m), bool)
    for s in range(0, m, step):
        r = slice(s, s + step)
        d = np.einsum("jkd,id->ijk", corners, clusters.normal[r]) - plane_off[r, None, None]
        j_front[r] = d.min(2) >= -tol
    for blo, bhi, planes, kind in blockers(scene, extent):
        # clusters whose plane has this blocker wholly behind it (≤ tol): the shaft is in front
        bverts = np.array(np.meshgrid(*zip(blo, bhi))).reshape(3, -1).T   # box corners
        behind = (bverts @ clusters.normal.T - plane_off).max(0) <= tol
        sides = None
        if planes is not None:
            d = np.einsum("ckd,pd->cpk", corners, planes[0]) - planes[1][None, :, None]   # (C, P, 3)
            front = d.min(2) >= -tol
            back = d.max(2) <= tol
            sides = (front, back)
        for s in range(0, m, step):
            r = slice(s, s + step)
            hit = np.all((np.minimum(lo[r, None], lo[None]) <= bhi) & (np.maximum(hi[r, None], hi[None]) >= blo), -1)
            hit &= ~((behind[r, None] & j_front[r]) | (behind[None, :] & j_front[:, r].T))
            if sides is not None:
                front, back = sides
                sep = (front[r, None, :] & front[None, :, :]).any(-1)
                if kind == "sheet":
                    sep |= (back[r, None, :] & back[None, :, :]).any(-1)
                hit &= ~sep
            may_block[r] |= hit
    return ~may_block
