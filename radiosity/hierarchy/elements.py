"""The element hierarchy: every root patch (``radiosity.form_factors.scene_patches``, cut to
``max_patch_area``) is the root of a quadtree of triangles, each element split at its edge
midpoints into four congruent children of the parent's winding (so their normals are the
parent's). Elements are stored flat (float64, scene units), roots first; the four children of an
element are contiguous, and a child always comes after its parent.
"""
from __future__ import annotations

import numpy as np

from radiosity.form_factors import ScenePatches
from radiosity.patches import _R2_ALPHA


def _edges(corners: np.ndarray) -> np.ndarray:
    return np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)


class Elements:
    """A growing forest of triangle quadtrees over a scene's root patches."""

    def __init__(self, roots: ScenePatches):
        n = roots.count
        self.roots = roots
        self.corners = np.asarray(roots.corners, np.float64).copy()   # (N, 3, 3)
        self.normal = np.asarray(roots.normal, np.float64).copy()     # (N, 3)
        self.area = np.asarray(roots.area, np.float64).copy()         # (N,)
        self.parent = np.full(n, -1, np.int64)                         # (N,) -1 for a root
        self.child = np.full(n, -1, np.int64)                          # (N,) first of 4 children, -1: leaf
        self.level = np.zeros(n, np.int64)                             # (N,) 0 for a root
        self.root = np.arange(n, dtype=np.int64)                       # (N,) the root patch

    @property
    def count(self) -> int:
        return len(self.area)

    @property
    def size(self) -> np.ndarray:
        """(N,) longest edge of each element (the local length of the ray offsets)."""
        return _edges(self.corners)

    def leaves(self) -> np.ndarray:
        return np.flatnonzero(self.child < 0)

    def split(self, ids: np.ndarray) -> np.ndarray:
        """Give each leaf among ``ids`` its four children (elements that have them keep them);
        returns the ids of the children created."""
        ids = np.unique(np.asarray(ids, np.int64))
        ids = ids[self.child[ids] < 0]
        if len(ids) == 0:
            return np.zeros(0, np.int64)
        a, b, c = (self.corners[ids, i] for i in range(3))
        ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
        kids = np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1),
                         np.stack([bc, ca, ab], 1)], 1).reshape(-1, 3, 3)
        first = self.count
        self.child[ids] = first + 4 * np.arange(len(ids))
        rep = lambda x: np.repeat(x, 4, axis=0)  # noqa: E731
        self.corners = np.concatenate([self.corners, kids])
        self.normal = np.concatenate([self.normal, rep(self.normal[ids])])
        self.area = np.concatenate([self.area, rep(self.area[ids]) / 4.0])
        self.parent = np.concatenate([self.parent, rep(ids)])
        self.child = np.concatenate([self.child, np.full(4 * len(ids), -1, np.int64)])
        self.level = np.concatenate([self.level, rep(self.level[ids]) + 1])
        self.root = np.concatenate([self.root, rep(self.root[ids])])
        return np.arange(first, self.count)

    def children(self, ids: np.ndarray) -> np.ndarray:
        """(len(ids), 4) children of elements that have them."""
        return self.child[np.asarray(ids, np.int64)][:, None] + np.arange(4)[None, :]

    def sample_points(self, ids: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
        """(len(ids), n, 3) points spread by area over each element: the R2 sequence with a
        Cranley–Patterson rotation drawn per element from (seed, element id), so an element's
        points do not depend on which other elements are asked for."""
        ids = np.asarray(ids, np.int64)
        base = np.arange(n)[:, None] * _R2_ALPHA                      # (n, 2)
        # a per-element shift from a hash of (seed, id): reproducible and independent of the call
        h = (ids.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(seed * 7919 + 1)) & np.uint64(
            (1 << 53) - 1)
        shift = np.stack([np.modf(h.astype(np.float64) * 1.1102230246251565e-16 * k)[0] for k in (1.0, 4093.0)], -1)
        r = np.mod(base[None] + shift[:, None, :], 1.0)
        s = np.sqrt(r[..., 0])
        u, v = 1.0 - s, r[..., 1] * s
        c = self.corners[ids]
        return (u[..., None] * c[:, None, 0] + v[..., None] * c[:, None, 1]
                + (1.0 - u - v)[..., None] * c[:, None, 2])

    def by_level(self) -> list[np.ndarray]:
        """Element ids per level, coarsest first."""
        order = np.argsort(self.level, kind="stable")
        cuts = np.searchsorted(self.level[order], np.arange(1, int(self.level.max()) + 1))
        return np.split(order, cuts)
