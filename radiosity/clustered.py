"""Clustered form factors: the near field patch to patch, the far field patch to cluster.

Patches are gathered into clusters (triangles cut into b×b patches, see
:func:`radiosity.patches.subdivide_nested`). For each pair of clusters (I, J):

* one lies wholly behind the other's plane: no exchange, nothing is computed;
* near (centroids closer than ``numerics.CLUSTER_FAR_RATIO`` × the sum of their radii): every patch
  i of I gets its own F_ij to every patch j of J (a dense block per near cluster pair);
* far: every patch i of I gets one form factor F_iJ to the whole cluster J, and gathers J's
  area-weighted mean radiosity: Σ_{j∈J} F_ij·B_j ≈ F_iJ·B̄_J, exact when F_ij ∝ A_j across J,
  which holds the better the farther J is.

Storage and work are O(P·C + P·near) instead of O(P²) for P patches in C clusters; with
C ≈ √(P·k) both terms stay near P^1.5. The operator :class:`ClusteredFormFactors` stands in for the
dense matrix in ``F @ B`` (Jacobi iterations, energy balance, row sums).
"""
from __future__ import annotations

import numpy as np
import warp as wp

from raytrace import numerics
from raytrace.accel.accel import Accel
from raytrace.parallel import chunk_size, launch_chunked
from raytrace.progress import Progress

from radiosity import shafts
from radiosity.ff_kernels import far_field_kernel, pair_list_kernel
from radiosity.form_factors import patch_sizes

#: Patches per cluster when none is given: the P·C far field and the near field, which grows with
#: the patches per cluster, cost about the same at √(P / NEAR_CLUSTERS).
NEAR_CLUSTERS = 30


def default_group(patch_count: int) -> float:
    """Patches per cluster that balance the far field against the near field for ``patch_count``."""
    return float(np.clip(np.sqrt(patch_count / NEAR_CLUSTERS), 4.0, 256.0))


class NearBlocks:
    """The near field as dense blocks, one per near cluster pair, grouped by block shape.

    ``groups``: list of (rows_first (G,), cols_first (G,), blocks (G, rI, cJ) float64): block g holds
    F_ij for patches i = rows_first[g] + 0…rI−1 and j = cols_first[g] + 0…cJ−1. Numpy only: a
    batched matrix product per shape, then one scatter-add (``np.bincount``) per channel.
    """

    def __init__(self, groups, n: int):
        self.groups, self.n = groups, n

    @property
    def nbytes(self) -> int:
        return int(sum(r.nbytes + c.nbytes + b.nbytes for r, c, b in self.groups))

    @property
    def nonzero(self) -> int:
        return int(sum(np.count_nonzero(b) for _, _, b in self.groups))

    def __matmul__(self, B):
        out = np.zeros((self.n, B.shape[1]))
        for rows_first, cols_first, blocks in self.groups:
            r, c = blocks.shape[1:]
            y = blocks @ B[cols_first[:, None] + np.arange(c)]            # (G, r, k)
            idx = (rows_first[:, None] + np.arange(r)).ravel()
            for k in range(B.shape[1]):
                out[:, k] += np.bincount(idx, weights=y[..., k].ravel(), minlength=self.n)
        return out


class ClusteredFormFactors:
    """The (P, P) form-factor matrix as near-field blocks plus a (P, C) far field.

    ``F @ B`` for B of shape (P,) or (P, k) gives what the dense matrix would, up to the far-field
    approximation (module docstring). Also ``shape``, ``row_sums()`` and ``nbytes``.
    """

    def __init__(self, far, cluster, area, near: NearBlocks):
        self.far = far                      # (P, C) float64, F_iJ (0 where J is not far from i)
        self.cluster = cluster              # (P,) cluster of each patch
        self.area = np.asarray(area, np.float64)
        self.cluster_area = np.bincount(cluster, weights=self.area, minlength=far.shape[1])
        self.near = near                    # F_ij of the near pairs
        self.shape = (far.shape[0], far.shape[0])
        self.rays = None                    # (C, C) bool: cluster pairs that cast visibility rays
        self.row_scale = None               # (P,) factor on each row (scale_rows), None: 1
        self.stats: dict = {}

    def nonzero_with_rays(self) -> int:
        """Non-zero form factors whose cluster pair cast visibility rays (not shaft-culled)."""
        far = int(np.count_nonzero((self.far != 0) & self.rays[self.cluster]))
        # every patch of a near block lies in one cluster pair: the block's first row and column say which
        near = sum(int(np.count_nonzero(b[self.rays[self.cluster[rf], self.cluster[cf]]]))
                   for rf, cf, b in self.near.groups)
        return far + near

    @property
    def nbytes(self) -> int:
        return int(self.far.nbytes + self.near.nbytes)

    def __matmul__(self, B):
        B = np.asarray(B, np.float64)
        flat = B.ndim == 1
        Bm = B[:, None] if flat else B
        m = self.far.shape[1]
        mean = np.stack([np.bincount(self.cluster, weights=self.area * Bm[:, c], minlength=m)
                         for c in range(Bm.shape[1])], 1)
        out = self.far @ (mean / np.maximum(self.cluster_area, np.finfo(float).tiny)[:, None])
        out += self.near @ Bm
        if self.row_scale is not None:
            out *= self.row_scale[:, None]
        return out[:, 0] if flat else out

    def scale_rows(self, scale, area) -> None:
        """Rows F_i· times ``scale`` (P,), and ``area`` (P,) as the patches' areas in the
        clusters' mean radiosity: the visible parts of partly buried patches (radiosity.openness)."""
        self.row_scale = np.asarray(scale, np.float64)
        self.area = np.asarray(area, np.float64)
        self.cluster_area = np.bincount(self.cluster, weights=self.area, minlength=self.far.shape[1])

    def row_sums(self) -> np.ndarray:
        return self @ np.ones(self.shape[0])


def classify(clusters, extent: float, far_ratio: float = numerics.CLUSTER_FAR_RATIO):
    """(near, far) boolean (C, C) matrices over cluster pairs; pairs that cannot exchange light
    (one wholly behind the other's plane, or I == J) are in neither."""
    c, corners, nrm = clusters.centroid, clusters.corners, clusters.normal
    radius = np.linalg.norm(corners - c[:, None], axis=2).max(axis=1)
    tol = numerics.CLUSTER_PLANE_REL * extent
    m = len(c)
    near = np.zeros((m, m), bool)
    far = np.zeros((m, m), bool)
    step = max(1, (1 << 22) // max(m, 1))
    for s in range(0, m, step):
        r = slice(s, s + step)
        # corners of J in front of I's plane: max_k (x_Jk − c_I)·n_I > tol
        h = np.einsum("jkd,id->ijk", corners, nrm[r]) - (c[r] * nrm[r]).sum(1)[:, None, None]
        j_front = h.max(axis=2) > tol
        h2 = np.einsum("ikd,jd->ijk", corners[r], nrm) - (c * nrm).sum(1)[None, :, None]
        i_front = h2.max(axis=2) > tol
        live = j_front & i_front
        live[np.arange(r.start, min(r.stop, m)) - s, np.arange(r.start, min(r.stop, m))] = False
        dist = np.linalg.norm(c[r, None] - c[None], axis=2)
        close = dist < far_ratio * (radius[r, None] + radius[None])
        near[r] = live & close
        far[r] = live & ~close
    return near, far


def near_pairs(cluster, near):
    """Every near patch pair, block by block: ``(src, dst, blocks)`` where ``blocks`` lists, per
    near cluster pair (I, J) in row-major order, (first patch of I, first of J, patches of I, of J,
    offset of its block in src/dst); within a block the pairs run i-major. Patches of a cluster
    must be contiguous."""
    m = near.shape[0]
    counts = np.bincount(cluster, minlength=m)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    ci, cj = np.nonzero(near)
    rI, cJ = counts[ci], counts[cj]
    per = rI * cJ
    offset = np.concatenate([[0], np.cumsum(per)[:-1]])
    owner = np.repeat(np.arange(len(ci)), per)
    local = np.arange(int(per.sum()), dtype=np.int64) - offset[owner]
    src = first[ci][owner] + local // cJ[owner]
    dst = first[cj][owner] + local % cJ[owner]
    return src.astype(np.int32), dst.astype(np.int32), (first[ci], first[cj], rI, cJ, offset)


def near_blocks(blocks, values, n: int) -> NearBlocks:
    """:class:`NearBlocks` from the flat near-field form factors ``values`` (order of :func:`near_pairs`)."""
    fi, fj, rI, cJ, offset = blocks
    groups = []
    for r, c in sorted(set(zip(rI.tolist(), cJ.tolist()))):
        sel = np.flatnonzero((rI == r) & (cJ == c))
        take = offset[sel][:, None] + np.arange(r * c)
        groups.append((fi[sel], fj[sel], values[take].astype(np.float64).reshape(len(sel), r, c)))
    return NearBlocks(groups, n)


def compute(pt, points, cluster_points, accel: Accel, visibility: bool = True, progress: bool = False,
            far_ratio: float = numerics.CLUSTER_FAR_RATIO, scene=None, targets=None) -> ClusteredFormFactors:
    """Clustered form factors of the patches ``pt`` (which carry ``.cluster`` and ``.clusters``),
    with ``points`` (P, s, 3) and ``cluster_points`` (C, s, 3) sample points in world space, and
    ``targets`` (P, s, 3) where the near field's visibility rays aim (default ``points``).

    With ``scene``, cluster pairs that no surface can come between (:mod:`radiosity.shafts`)
    skip their visibility rays."""
    cl = pt.clusters
    dev = accel.device
    n, m = pt.count, cl.count
    near, far = classify(cl, accel.extent, far_ratio)
    rays = np.full((m, m), bool(visibility))
    if visibility and scene is not None:
        rays &= ~shafts.unoccludable(cl, scene, accel.extent)
    src, dst, blocks = near_pairs(pt.cluster, near)
    local = lambda x: wp.array(accel.to_local(x), dtype=wp.vec3, device=dev)  # noqa: E731
    vec = lambda x: wp.array(np.asarray(x, np.float32), dtype=wp.vec3, device=dev)  # noqa: E731
    corners, normals, pts = local(pt.corners), vec(pt.normal), local(points)
    tgts = pts if targets is None else local(targets)
    c_corners, c_normals, c_pts = local(cl.corners), vec(cl.normal), local(cluster_points)
    fl = lambda x: wp.array(patch_sizes(x).astype(np.float32), dtype=float, device=dev)  # noqa: E731
    sizes, c_sizes = fl(pt), fl(cl)
    cluster_of = wp.array(pt.cluster.astype(np.int32), dtype=wp.int32, device=dev)
    far_w = wp.array((far * (1 + rays)).astype(np.int8), dtype=wp.int8, device=dev)
    rays_w = wp.array(rays.astype(np.int8), dtype=wp.int8, device=dev)
    far_F = wp.zeros(n * m, dtype=float, device=dev)
    near_F = wp.zeros(len(src), dtype=float, device=dev)
    src_w = wp.array(src, dtype=wp.int32, device=dev)
    dst_w = wp.array(dst, dtype=wp.int32, device=dev)
    bar = Progress("form factors (clustered)", n * m + len(src), enabled=progress)
    launch_chunked(far_field_kernel, n * m,
                   lambda off, cnt: [accel.bvh, pts, normals, sizes, cluster_of, far_w, c_corners, c_normals, c_pts,
                                     c_sizes, m, off, far_F],
                   dev, chunk=chunk_size(n * m, 64, 4096, 1 << 20), on_done=bar.update)
    if len(src):
        launch_chunked(pair_list_kernel, len(src),
                       lambda off, cnt: [accel.bvh, corners, normals, pts, tgts, sizes, src_w, dst_w, cluster_of,
                                         rays_w, off, near_F],
                       dev, chunk=chunk_size(len(src), 64, 4096, 1 << 20), on_done=lambda d: bar.update(n * m + d))
    bar.close()
    op = ClusteredFormFactors(far_F.numpy().astype(np.float64).reshape(n, m), pt.cluster, pt.area,
                              near_blocks(blocks, near_F.numpy(), n))
    op.rays = rays
    live = near | far
    op.stats = {"cluster_pairs": int(live.sum()), "near_cluster_pairs": int(near.sum()),
                "cluster_pairs_without_rays": int((live & ~rays).sum()) if visibility else None}
    return op
