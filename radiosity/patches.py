"""Cutting triangle meshes into radiosity patches.

Conventions
-----------
* All geometry is numpy float64 in scene units (lengths L, areas L^2).
* Triangles are given as ``vertices`` (V, 3) and ``faces`` (T, 3) int indices;
  winding is counter-clockwise around the normal ``(b - a) x (c - a)``.
* Each input triangle is split regularly into ``k**2`` congruent
  sub-triangles on the standard barycentric grid (every edge cut into ``k``
  equal segments).  Sub-triangles keep the parent's winding, so their unit
  normals equal the parent's.
* Patches are ordered by parent face, then by position in the grid template.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# R2 low-discrepancy sequence constants (generalised golden ratio, d = 2).
_PLASTIC = 1.324717957244746025960908854
_R2_ALPHA = np.array([1.0 / _PLASTIC, 1.0 / _PLASTIC**2])


@dataclass
class Patches:
    """Planar triangular patches cut from a mesh (float64, scene units)."""

    corners: np.ndarray  # (P, 3, 3) patch triangle vertices
    parent_face: np.ndarray  # (P,) int64 index of the source face
    area: np.ndarray  # (P,) patch area
    normal: np.ndarray  # (P, 3) unit normal (parent winding)
    centroid: np.ndarray  # (P, 3)
    dropped_faces: int = 0  # degenerate input faces that were skipped

    @property
    def count(self) -> int:
        return int(self.corners.shape[0])

    def sample_points(self, n_per_patch: int, rng=None) -> np.ndarray:
        """Points (P, n, 3) distributed uniformly by area on every patch.

        Uses the R2 low-discrepancy sequence with an independent random
        Cranley-Patterson rotation per patch, mapped to the triangle by the
        square-root parametrisation ``u = 1 - sqrt(r1)``, ``v = r2 sqrt(r1)``,
        ``p = u a + v b + (1 - u - v) c``.  ``rng`` is a numpy Generator or
        anything ``np.random.default_rng`` accepts.
        """
        rng = np.random.default_rng(rng)
        n = int(n_per_patch)
        base = np.arange(n)[:, None] * _R2_ALPHA  # (n, 2)
        shift = rng.random((self.count, 1, 2))
        r = np.mod(base[None] + shift, 1.0)  # (P, n, 2)
        s = np.sqrt(r[..., 0])
        u = 1.0 - s
        v = r[..., 1] * s
        w = 1.0 - u - v
        a, b, c = (self.corners[:, i][:, None, :] for i in range(3))
        return u[..., None] * a + v[..., None] * b + w[..., None] * c


def default_max_area(vertices) -> float:
    """Default patch area: ``(diag / 16)**2 / 2``.

    ``diag`` is the bounding-box diagonal of the scene, so a patch is about
    the size of a right triangle with legs 1/16 of the scene's extent
    (roughly 16 x 16 x 2 = 512 patches across a square the size of the scene).
    Returns ``inf`` (no subdivision) for an empty or point-like scene.
    """
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    if len(v) == 0:
        return float("inf")
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    return (diag / 16.0) ** 2 / 2.0 if diag > 0 else float("inf")


def _template(k: int) -> np.ndarray:
    """Barycentric weights (k*k, 3, 3) on the corners (a, b, c) of the parent.

    Grid point (i, j) is ``a + i/k (b - a) + j/k (c - a)``.  "Up" triangles
    (i,j),(i+1,j),(i,j+1) and "down" triangles (i+1,j),(i+1,j+1),(i,j+1) both
    have the parent's orientation.
    """
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    up = (i + j) <= k - 1
    down = (i + j) <= k - 2
    iu, ju = i[up], j[up]
    idn, jdn = i[down], j[down]
    ij = np.concatenate(
        [
            np.stack([np.c_[iu, ju], np.c_[iu + 1, ju], np.c_[iu, ju + 1]], axis=1),
            np.stack(
                [np.c_[idn + 1, jdn], np.c_[idn + 1, jdn + 1], np.c_[idn, jdn + 1]],
                axis=1,
            ),
        ]
    ).astype(np.float64) / k  # (k*k, 3 corners, 2)
    wb, wc = ij[..., 0], ij[..., 1]
    return np.stack([1.0 - wb - wc, wb, wc], axis=-1)


def subdivide(vertices, faces, max_area=None, max_edge=None) -> Patches:
    """Split every triangle into k**2 patches of area <= max_area and
    longest edge <= max_edge (either limit may be None = unlimited).

    ``k = max(1, ceil(max(sqrt(area / max_area), longest_edge / max_edge)))``.
    Degenerate faces (area <= 1e-12 * longest_edge**2, or non-finite) are
    dropped and counted in ``Patches.dropped_faces``.
    """
    tri, area, unit, longest, keep = _triangles(vertices, faces)
    ratio = np.zeros(len(tri))
    if max_area is not None:
        ratio = np.maximum(ratio, np.sqrt(area / float(max_area)))
    if max_edge is not None:
        ratio = np.maximum(ratio, longest / float(max_edge))
    k = _grid(ratio)
    unit_n = unit[keep]
    parts_c, parts_f, parts_n = [], [], []
    for kk in np.unique(k[keep]):
        sel = k[keep] == kk
        w = _template(int(kk))  # (S, 3, 3)
        parts_c.append(np.einsum("skm,tmd->tskd", w, tri[keep[sel]]).reshape(-1, 3, 3))
        parts_f.append(np.repeat(keep[sel], len(w)))
        parts_n.append(np.repeat(unit_n[sel], len(w), axis=0))
    if parts_c:
        corners = np.concatenate(parts_c)
        parent = np.concatenate(parts_f)
        normal = np.concatenate(parts_n)
        order = np.argsort(parent, kind="stable")
        corners, parent, normal = corners[order], parent[order], normal[order]
    else:
        corners = np.zeros((0, 3, 3))
        parent = np.zeros(0, dtype=np.int64)
        normal = np.zeros((0, 3))
    # sub-triangles are congruent: area = parent area / k^2 exactly
    p_area = area[parent] / (k[parent].astype(np.float64) ** 2)
    return Patches(
        corners=corners,
        parent_face=parent.astype(np.int64),
        area=p_area,
        normal=normal,
        centroid=corners.mean(axis=1),
        dropped_faces=int(len(tri) - len(keep)),
    )


def _triangles(vertices, faces):
    """(tri (T, 3, 3), area (T,), unit normal (T, 3), longest edge (T,), kept face ids): faces that
    are degenerate (area <= 1e-12 * longest_edge**2, or non-finite) are not kept."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    tri = v[f]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    dbl = np.linalg.norm(cross, axis=1)
    area = 0.5 * dbl
    longest = np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2).max(axis=1) if len(f) else np.zeros(0)
    ok = np.isfinite(area) & (area > 1e-12 * longest**2) & (area > 0)
    unit = np.zeros_like(cross)
    unit[ok] = cross[ok] / dbl[ok, None]
    return tri, area, unit, longest, np.flatnonzero(ok)


def _grid(ratio):
    """Grid size k = max(1, ceil(ratio)), with a small relative tolerance so that exact integers
    are not bumped by rounding."""
    return np.maximum(1, np.ceil(np.asarray(ratio) * (1.0 - 1e-12))).astype(np.int64)


def subdivide_nested(vertices, faces, max_area: float, group: float):
    """Patches of area <= ``max_area`` grouped into clusters of about ``group`` patches each.

    Each triangle gets the ``k x k`` grid of :func:`subdivide` (``k = ceil(sqrt(area/max_area))``),
    rounded up to ``k_c * b`` so that its ``k_c x k_c`` cluster grid nests exactly: every cluster is
    a triangle cut into ``b x b`` patches (``b`` within one of ``sqrt(group)``, chosen per triangle
    so that ``k_c * b`` exceeds ``k`` the least). Returns ``(patches, clusters,
    cluster_of)``: two :class:`Patches` and, per patch, the index of its cluster; the patches of one
    cluster are contiguous and in cluster order.
    """
    tri, area, unit, _, keep = _triangles(vertices, faces)
    dropped = int(len(tri) - len(keep))
    if len(keep) == 0:
        empty = Patches(np.zeros((0, 3, 3)), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)),
                        dropped)
        return empty, empty, np.zeros(0, np.int64)
    k = _grid(np.sqrt(area[keep] / float(max_area)))
    b_target = max(1, int(round(np.sqrt(max(group, 1.0)))))
    # b per triangle from b_target − 1 … b_target + 1, whichever overshoots k the least
    cands = np.unique(np.clip([b_target - 1, b_target, b_target + 1], min(2, b_target), None))
    kcs = np.ceil(k[:, None] / cands[None, :]).astype(np.int64)
    bs = np.ceil(k[:, None] / kcs).astype(np.int64)
    best = np.argmin(kcs * bs * 8 + np.abs(cands[None, :] - b_target), axis=1)
    kc = kcs[np.arange(len(k)), best]
    b = bs[np.arange(len(k)), best]
    clusters_c, clusters_f, fine_c, fine_f, fine_cl = [], [], [], [], []
    n_cl = 0
    grid = np.zeros(len(tri), np.int64)   # the fine grid size k_c·b of each kept face
    grid[keep] = kc * b
    cgrid = np.zeros(len(tri), np.int64)
    cgrid[keep] = kc
    for kk, bb in sorted(set(zip(kc.tolist(), b.tolist()))):
        sel = keep[(kc == kk) & (b == bb)]
        cc = np.einsum("skm,tmd->tskd", _template(kk), tri[sel]).reshape(-1, 3, 3)
        fc = np.einsum("skm,tmd->tskd", _template(bb), cc).reshape(-1, 3, 3)
        clusters_c.append(cc)
        clusters_f.append(np.repeat(sel, kk * kk))
        fine_c.append(fc)
        fine_f.append(np.repeat(sel, kk * kk * bb * bb))
        fine_cl.append(n_cl + np.repeat(np.arange(len(cc)), bb * bb))
        n_cl += len(cc)
    cl_corners, cl_face = np.concatenate(clusters_c), np.concatenate(clusters_f)
    fi_corners, fi_face, fi_cl = np.concatenate(fine_c), np.concatenate(fine_f), np.concatenate(fine_cl)
    # order clusters by parent face (like subdivide), patches by their cluster
    order = np.argsort(cl_face, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    fi_cl = rank[fi_cl]
    fine_order = np.argsort(fi_cl, kind="stable")

    def patches(corners, parent, k):
        # congruent sub-triangles: area = parent area / k² exactly, normal = the parent's
        return Patches(corners, parent, area[parent] / k[parent].astype(np.float64) ** 2, unit[parent],
                       corners.mean(axis=1), dropped)
    return (patches(fi_corners[fine_order], fi_face[fine_order], grid),
            patches(cl_corners[order], cl_face[order], cgrid), fi_cl[fine_order])


def patch_sizes(pt) -> np.ndarray:
    """(P,) longest edge of each patch (anything with ``corners`` (P, 3, 3)): the local length the
    radiosity ray offset scales with (``numerics.RADIOSITY_OFFSET_REL``)."""
    c = pt.corners
    return np.linalg.norm(c - np.roll(c, 1, axis=1), axis=2).max(axis=1)
