"""Monte Carlo form factors by ray shooting (``--form-factors montecarlo``): cosine-distributed rays
from each patch's sample points, F_ij the share whose first hit is the front of patch j
(:func:`shoot_form_factors`; which patch a hit lies on: :class:`PatchLocator`).
"""
from __future__ import annotations

import numpy as np

from raytrace import numerics
from raytrace.accel.accel import Accel, trace
from raytrace.progress import Progress

from radiosity import grouping
from radiosity.patches import patch_sizes


#: Monte Carlo form factors: cosine-distributed rays cast from each sample point (stratified on a
#: √M × √M grid of the unit square, so M should be a square).
MC_RAYS_PER_POINT = 64


def _cosine_directions(normals: np.ndarray, m: int, rng) -> np.ndarray:
    """(k, m, 3) cosine-distributed unit directions about each unit normal (k, 3), stratified:
    one jittered point per cell of a √m × √m grid, mapped by Malley's method."""
    g = int(round(np.sqrt(m)))
    cell = np.stack(np.meshgrid(np.arange(g), np.arange(g), indexing="ij"), -1).reshape(-1, 2)
    u = (cell[None] + rng.random((len(normals), g * g, 2))) / g
    r, phi = np.sqrt(u[..., 0]), 2 * np.pi * u[..., 1]
    z = np.sqrt(np.maximum(0.0, 1.0 - u[..., 0]))
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    helper = np.where(np.abs(n[:, :1]) > 0.9, np.array([[0.0, 1.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return ((r * np.cos(phi))[..., None] * t1[:, None] + (r * np.sin(phi))[..., None] * t2[:, None]
            + z[..., None] * n[:, None])


class PatchLocator:
    """Which patch a ray hit (scene triangle, barycentric (u, v)) lies on.

    Patches are each triangle's regular k × k barycentric grid (:func:`radiosity.patches.subdivide`):
    the cell of (u, v) and the side of its diagonal name the sub-triangle. The table is built from
    the patches' own centroids, so it does not depend on their order; a triangle whose patches do
    not form such a grid (or which has none) is resolved by the nearest patch centroid.
    """

    def __init__(self, scene, pt):
        verts, faces = scene.flat()[:2]
        self.tri = verts[faces]                                  # (T, 3, 3)
        T = len(faces)
        count = np.bincount(pt.triangle, minlength=T)
        k = np.rint(np.sqrt(count)).astype(np.int64)
        self.k = k
        self.base = np.concatenate([[0], np.cumsum(2 * k * k)[:-1]]).astype(np.int64)
        self.table = np.full(int((2 * k * k).sum()) + 1, -1, np.int64)
        slot = self._slot(pt.triangle, self._bary(pt.triangle, pt.centroid))
        regular = (k * k == count)
        self.table[slot] = np.arange(pt.count)
        # a triangle is regular when its k² patches fill k² distinct slots
        filled = np.bincount(pt.triangle, weights=(self.table[slot] == np.arange(pt.count)), minlength=T)
        self.regular = regular & (filled == count)
        self.irregular = {int(t): np.flatnonzero(pt.triangle == t) for t in np.flatnonzero(~self.regular & (count > 0))}
        self.centroid = pt.centroid
        self.has = count > 0

    def _bary(self, tri, p):
        a, b, c = (self.tri[tri, i] for i in range(3))
        e1, e2, d = b - a, c - a, p - a
        d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
        p1, p2 = (d * e1).sum(1), (d * e2).sum(1)
        den = d11 * d22 - d12 * d12
        return np.stack([(d22 * p1 - d12 * p2) / den, (d11 * p2 - d12 * p1) / den], 1)

    def _slot(self, tri, uv):
        k = self.k[tri]
        x, y = uv[:, 0] * k, uv[:, 1] * k
        i = np.clip(np.floor(x), 0, k - 1).astype(np.int64)
        j = np.clip(np.floor(y), 0, k - 1).astype(np.int64)
        down = ((x - i) + (y - j) >= 1.0) & (i + j <= k - 2)
        i = np.where(~down & (i + j > k - 1), np.clip(k - 1 - j, 0, k - 1), i)
        return self.base[tri] + 2 * (i * k + j) + down

    def locate(self, tri: np.ndarray, uv: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(n,) patch of each hit (-1: a miss, or a triangle without patches)."""
        out = np.full(len(tri), -1, np.int64)
        ok = tri >= 0
        ok[ok] = self.has[tri[ok]]
        reg = ok.copy()
        reg[ok] = self.regular[tri[ok]]
        if reg.any():
            out[reg] = self.table[self._slot(tri[reg], uv[reg].astype(np.float64))]
        for t, members in self.irregular.items():
            m = ok & (tri == t)
            if m.any():
                d = ((points[m, None] - self.centroid[members][None]) ** 2).sum(-1)
                out[m] = members[np.argmin(d, axis=1)]
        return out


def shoot_form_factors(scene, pt, pts: np.ndarray, accel: Accel, seed: int = 0,
                       progress: bool = False, rays_per_point: int = MC_RAYS_PER_POINT, rows=None) -> np.ndarray:
    """Monte Carlo form factors by ray shooting: F_ij = the share of the cosine-distributed rays
    from i's sample points ``pts`` (P, s, 3) whose first hit is the front of patch j.

    Why this estimator (and not the area-to-area one it replaces, mean cos·cos·A_j/(π r² + A_j)
    over point pairs): it samples exactly the density a diffuse emitter sends, so nothing is
    approximated in the near field (the disk term was 0.0072 for a 0.01² square 0.001 above a
    unit square, exact 0.999997), visibility is the hit itself (no ray aimed at a part of j that
    i cannot see), and every ray lands somewhere in a closed scene, so each row sums to 1 exactly
    there (the furnace B = E/(1 − ρ) holds to round-off). Its noise is binomial, √(F(1−F)/N)
    for N = s·M rays per patch, reduced by stratifying the directions; rays hitting a back face
    or nothing count for no patch (absorbed, escaped). Cost: P·s·M rays, against P²·s for the
    pairwise kernels.

    Merged patches (:mod:`radiosity.grouping`): rays leave each point about its element's normal,
    a hit on an element counts for its patch, and a hit on another element of the source's own
    patch is kept (a curved patch sees itself: F_ii > 0). ``rows`` (indices, default all): only
    those rows, (len(rows), P).
    """
    n, s = pt.count, pts.shape[1]
    m = rays_per_point
    rng = np.random.default_rng(seed + 7919)
    merged = pt.elements is not None
    loc = PatchLocator(scene, pt.elements if merged else pt)
    src_el = grouping.point_elements(pt, pts) if merged else None
    size = patch_sizes(pt)
    verts, faces = scene.flat()[:2]
    tri_v = verts[faces]
    tri_n = np.cross(tri_v[:, 1] - tri_v[:, 0], tri_v[:, 2] - tri_v[:, 0])
    todo = np.arange(n) if rows is None else np.asarray(rows, np.int64)
    counts = np.zeros(len(todo) * n, np.float64)
    step = max(1, (1 << 20) // max(s * m, 1))
    bar = Progress("form factors", len(todo), enabled=progress, unit=" patches")
    for a in range(0, len(todo), step):
        rows = todo[a:a + step]
        p = pts[rows].reshape(-1, 3)
        nrm = pt.elements.normal[src_el[rows].reshape(-1)] if merged else np.repeat(pt.normal[rows], s, axis=0)
        o = numerics.radiosity_offset_points(p - accel.center, nrm, np.repeat(size[rows], s)) + accel.center
        d = _cosine_directions(nrm, m, rng).reshape(-1, 3)
        o = np.repeat(o, m, axis=0)
        hit = trace(scene, o, d, accel=accel)
        tri = hit["triangle"].astype(np.int64)
        front = tri >= 0
        front[front] = np.einsum("ij,ij->i", tri_n[tri[front]], d[front]) < 0
        tri = np.where(front, tri, -1)
        hp = o + d * np.where(front, hit["t"], 0.0)[:, None]
        j = loc.locate(tri, hit["barycentric"], hp)
        i = np.repeat(np.arange(a, a + len(rows)), s * m)
        if merged:   # the element a ray left from is flat: a hit on it is round-off, not light
            j = np.where(j == np.repeat(src_el[rows].reshape(-1), m), -1, j)
            j = np.where(j >= 0, pt.element_patch[np.maximum(j, 0)], -1)
        good = j >= 0
        counts += np.bincount(i[good] * n + j[good], minlength=len(todo) * n)
        bar.update(len(rows))
    bar.close()
    F = counts.reshape(len(todo), n) / float(s * m)
    flat = np.ones(len(todo), bool) if not merged else np.bincount(pt.element_patch, minlength=n)[todo] == 1
    F[np.flatnonzero(flat), todo[flat]] = 0.0   # a flat patch does not see itself
    return F
