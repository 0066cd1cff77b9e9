"""Patches of a scene and their dense form-factor matrix (host side).

``scene_patches`` cuts every object's triangles into patches (``radiosity.patches.subdivide``) and
records for each patch its object, material and original (scene-wide) triangle.
``compute_form_factors`` launches the kernels of :mod:`radiosity.ff_kernels` over all (i, j) pairs,
in chunks on every CPU core, with visibility rays against the ray tracer's BVH of the same scene.
F[i, j] is the fraction of the energy leaving patch i that arrives at patch j.
"""
from __future__ import annotations

import uuid
from dataclasses import dataclass

import numpy as np
import warp as wp

from raytrace import numerics
from raytrace.accel.accel import Accel, trace
from raytrace.parallel import chunk_size, launch_chunked
from raytrace.progress import Progress

from radiosity import patches as patches_mod
from radiosity.ff_kernels import analytic_kernel
from radiosity.ff_refine import refine, suspect_pairs

METHODS = ("analytic", "montecarlo")


@dataclass
class ScenePatches:
    corners: np.ndarray    # (P, 3, 3) world space
    area: np.ndarray       # (P,)
    normal: np.ndarray     # (P, 3)
    centroid: np.ndarray   # (P, 3)
    object: np.ndarray     # (P,) object index
    material: np.ndarray   # (P,) material index
    triangle: np.ndarray   # (P,) scene triangle id the patch was cut from
    max_area: float
    cluster: np.ndarray | None = None        # (P,) cluster of each patch (clustered form factors)
    clusters: "ScenePatches | None" = None   # the clusters, themselves triangles cut into patches

    @property
    def count(self) -> int:
        return len(self.area)


def patch_colors(scene, pt: ScenePatches) -> np.ndarray:
    """(P, 3) the mean of the scene's vertex colours over each patch (they multiply its
    reflectance): the colour interpolated at the patch's centroid, colours being linear on a face."""
    verts, faces = scene.flat()[:2]
    colors = scene.vertex_colors()
    f = faces[pt.triangle]
    a, b, c = verts[f[:, 0]], verts[f[:, 1]], verts[f[:, 2]]
    e1, e2, q = b - a, c - a, pt.centroid - a
    d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    q1, q2 = (q * e1).sum(1), (q * e2).sum(1)
    det = np.where(d11 * d22 - d12 * d12 > 0, d11 * d22 - d12 * d12, 1.0)
    u = np.clip((d22 * q1 - d12 * q2) / det, 0, 1)
    v = np.clip((d11 * q2 - d12 * q1) / det, 0, 1)
    w = np.clip(1 - u - v, 0, 1)
    return w[:, None] * colors[f[:, 0]] + u[:, None] * colors[f[:, 1]] + v[:, None] * colors[f[:, 2]]


def scene_patches(scene, max_patch_area: float | None = None, objects=None, group: float | None = None) -> ScenePatches:
    """Cut every surface into patches no larger than ``max_patch_area`` (scene units²).

    Default: ``radiosity.patches.default_max_area`` of the whole scene's vertices. ``objects``
    (indices) limits the patches to those objects; the others still block visibility. With
    ``group``, patches are also gathered into clusters of about ``group`` patches
    (:func:`radiosity.patches.subdivide_nested`), in ``.cluster`` and ``.clusters``.
    """
    verts = scene.flat()[0]
    max_area = max_patch_area or patches_mod.default_max_area(verts)
    parts, base, n_cl = [], 0, 0
    keep = set(range(len(scene.objects)) if objects is None else objects)
    for oi, o in enumerate(scene.objects):
        if oi in keep:
            if group is None:
                p, cl, of = patches_mod.subdivide(o.vertices, o.faces, max_area=max_area), None, None
            else:
                p, cl, of = patches_mod.subdivide_nested(o.vertices, o.faces, max_area, group)
                of = of + n_cl
                n_cl += cl.count
            parts.append((p, oi, o.material, base, cl, of))
        base += len(o.faces)
    if not parts:
        raise ValueError("no surfaces to cut into patches")
    fine = _gather([(p, oi, m, b) for p, oi, m, b, _, _ in parts], max_area)
    if group is not None:
        fine.clusters = _gather([(cl, oi, m, b) for _, oi, m, b, cl, _ in parts], max_area)
        fine.cluster = np.concatenate([of for *_, of in parts])
    return fine


def _gather(parts, max_area) -> ScenePatches:
    cat = lambda f: np.concatenate([f(p, oi, m, b) for p, oi, m, b in parts])  # noqa: E731
    return ScenePatches(
        corners=cat(lambda p, *_: p.corners), area=cat(lambda p, *_: p.area),
        normal=cat(lambda p, *_: p.normal), centroid=cat(lambda p, *_: p.centroid),
        object=cat(lambda p, oi, m, b: np.full(p.count, oi)), material=cat(lambda p, oi, m, b: np.full(p.count, m)),
        triangle=cat(lambda p, oi, m, b: p.parent_face + b), max_area=float(max_area))


def sample_points(pt: ScenePatches, samples: int, seed: int = 0) -> np.ndarray:
    """(P, samples, 3) stratified points on each patch."""
    tmp = patches_mod.Patches(corners=pt.corners, parent_face=pt.triangle, area=pt.area, normal=pt.normal,
                              centroid=pt.centroid, dropped_faces=0)
    return tmp.sample_points(samples, np.random.default_rng(seed))


def compute_form_factors(scene, pt: ScenePatches, method: str = "analytic", samples: int = 4,
                         accel: Accel | None = None, visibility: bool = True, progress: bool = False,
                         seed: int = 0, points: np.ndarray | None = None,
                         targets: np.ndarray | None = None, areas: np.ndarray | None = None,
                         engine=None, partial: np.ndarray | None = None) -> np.ndarray:
    """Dense (P, P) float64 form factors between the patches of ``scene``.

    Parameters
    ----------
    method : "analytic" | "montecarlo"
        Point-to-polygon (Lambert, finite for touching patches, times the share of the pair's
        kernel that visibility rays find unblocked: one per sample point and pair, one from each
        point to each target where those disagree) or Monte Carlo ray shooting (:func:`shoot_form_factors`: cosine-distributed rays
        from each sample point, F_ij the share that lands on j).
    samples : int
        Sample points per patch (analytic: and visibility rays per pair; montecarlo: each point
        casts :data:`MC_RAYS_PER_POINT` rays).
    visibility : bool
        Trace shadow rays between the sample points (off: the unoccluded form factor, by the
        analytic kernel for either method).
    points : (P, samples, 3), optional
        The sample points (default :func:`sample_points` with ``seed``): where rays start.
    targets : (P, samples, 3), optional
        Analytic: where the visibility rays toward each patch aim (default ``points``); the
        pipeline starts rays on the open part of a partly buried patch and aims them at points
        spread over all of it (:func:`radiosity.openness.open_points`).
    areas : (P,), optional
        The areas reciprocal completion weighs with (default the patches'; the visible areas
        o·A of :func:`radiosity.openness.open_points` measured worse on a cube standing in a
        closed room: rows 0.951 … 1.037 against 0.993 … 1.004). Analytic only: Monte Carlo rows
        are kept as shot, so they sum to 1 in a closed scene.
    engine : optional
        A distributed engine (:func:`raytrace.parallel.engine_for`): the analytic pairs are
        computed on its workers in blocks of rows (:func:`form_factor_block`) and put together
        here, identical to computing them here (each entry is written by one pair, the same
        kernel). Monte Carlo shooting runs here.
    partial : (P,) bool, optional
        Analytic: the patches partly buried (:func:`radiosity.openness.open_points`, share in
        (0, 1)); every pair with one is treated as partly hidden (each sample point's rays to its
        own round of targets, :func:`target_rounds`), and none is completed reciprocally.
    """
    if method not in METHODS:
        raise ValueError(f"unknown form-factor method '{method}' (use {' or '.join(METHODS)})")
    if samples < 1:
        raise ValueError("samples must be at least 1")
    pts = sample_points(pt, samples, seed) if points is None else np.asarray(points, np.float64)
    tgts = pts if targets is None else np.asarray(targets, np.float64)
    weights = pt.area if areas is None else areas
    # partly buried patches (rays from their open part: targets differ from points) keep their own
    # estimates: completing with their whole area A_i instead of the unknown visible o·A_i made
    # the row of a ceiling patch 70 % under a lamp housing sum to 0.83
    part = np.zeros(pt.count, bool) if partial is None else np.asarray(partial, bool)
    whole = (pts == tgts).all(axis=(1, 2)) & ~part
    n = pt.count
    tgts = target_rounds(pt, tgts, seed)
    if method == "montecarlo" and visibility:
        return shoot_form_factors(scene, pt, pts, accel or Accel(scene), seed, progress)
    # montecarlo without visibility: the unoccluded form factor, which the analytic kernel gives exactly
    if engine is not None:
        rows = max(1, -(-n // (4 * max(1, engine.info().get("workers", 1)))))
        blocks = [(r * n, min(r + rows, n) * n) for r in range(0, n, rows)]
        shared = {"key": uuid.uuid4().hex, "scene": scene, "pt": pt, "points": pts, "targets": tgts, "partial": part,
                  "visibility": visibility, "device": accel.device if accel is not None else None}
        F = np.zeros(n * n, np.float32)
        cls = np.zeros(n * n, np.int8)
        for f, c in engine.map(form_factor_block, shared, blocks):
            F += f   # each entry is written by one block, the others hold 0 there
            cls += c
        accel = accel or Accel(scene)
        F = wp.array(F, dtype=float, device=accel.device)
    else:
        accel = accel or Accel(scene)
        F, cls = _pairs(pt, pts, tgts, part, accel, visibility, 0, n * n, progress)
        cls = cls.numpy()
    F = F.numpy().astype(np.float64)
    if visibility:
        F = refine(pt, pts, tgts, patch_sizes(pt), accel, suspect_pairs(pt, cls, accel.device), F, cls)
    return reciprocal_completion(F.reshape(n, n), weights, whole=whole)


#: The analytic kernel's partly hidden pairs: each sample point aims its rays at its own round of
#: s targets, up to this many targets per patch in all (rounds = min(s, this // s)).
TARGETS_PER_PATCH = 256


def target_rounds(pt: ScenePatches, targets: np.ndarray, seed: int = 0) -> np.ndarray:
    """(P, r·s, 3): ``targets`` (P, s, 3) followed by r − 1 more rounds of s points on each patch,
    r = min(s, :data:`TARGETS_PER_PATCH` // s): the first r·s points of the stratified sequence
    whose first s are :func:`sample_points` (``ff_kernels.per_point_ff``: sample point k of a
    partly hidden pair aims at round k mod r, so the pair's rays reach r·s distinct targets)."""
    s = targets.shape[1]
    r = max(1, min(s, TARGETS_PER_PATCH // s))
    if r == 1:
        return targets
    out = sample_points(pt, r * s, seed)
    out[:, :s] = targets
    return out


#: a worker's BVH of the bake in progress: key → Accel (:func:`form_factor_block`)
_block_cache: dict = {}


def form_factor_block(shared: dict, block) -> tuple[np.ndarray, np.ndarray]:
    """The (P·P,) float32 form factors and int8 pair classes (``ff_kernels.PAIR_*``) written by
    pairs ``block`` = [start, stop) of the bake ``shared`` describes (0 elsewhere); runs on a
    worker, which builds its BVH once per bake."""
    key = shared["key"]
    if key not in _block_cache:
        _block_cache.clear()
        _block_cache[key] = Accel(shared["scene"], shared["device"])
    start, stop = block
    F, cls = _pairs(shared["pt"], shared["points"], shared["targets"], shared["partial"], _block_cache[key],
                    shared["visibility"], start, stop, False)
    return F.numpy(), cls.numpy()


def _pairs(pt, pts, targets, partial, accel, visibility, start, stop, progress):
    """The analytic kernel's (P·P,) float32 form factors of pairs [start, stop) (0 where none of
    them wrote): from sample points ``pts``, visibility rays aimed at ``targets`` (rounds of
    :func:`target_rounds`), per-point rays on every pair with a ``partial`` (P,) patch."""
    dev = accel.device
    n = pt.count
    local = lambda x: wp.array(accel.to_local(x), dtype=wp.vec3, device=dev)  # noqa: E731
    corners = local(pt.corners)
    normals = wp.array(pt.normal.astype(np.float32), dtype=wp.vec3, device=dev)
    points = local(pts)
    tgts = local(targets)
    sizes = wp.array(patch_sizes(pt).astype(np.float32), dtype=float, device=dev)
    part = wp.array(np.asarray(partial, np.int32), dtype=wp.int32, device=dev)
    F = wp.zeros(n * n, dtype=float, device=dev)
    cls = wp.zeros(n * n, dtype=wp.int8, device=dev)
    vis = int(visibility)
    bar = Progress("form factors", stop - start, enabled=progress, unit=" pairs")

    def inputs(off, cnt):
        return [accel.bvh, corners, normals, points, tgts, sizes, part, n, start + off, vis, F, cls]
    launch_chunked(analytic_kernel, stop - start, inputs, dev, chunk=chunk_size(n * n, 64, 4096, 1 << 20),
                   on_done=bar.update)
    bar.close()
    return F, cls


def reciprocal_completion(F: np.ndarray, areas: np.ndarray, ratio: float = numerics.FF_RECIPROCAL_AREA_RATIO,
                          whole=None):
    """Where A_i ≥ ratio·A_j, replace F_ij by A_j·F_ji/A_i (the small patch's estimate), and scale
    the rest of row i so that it keeps its own sum; in place. ``whole`` (P,) bool, optional: only
    pairs of two such patches are completed.

    Why the rest is scaled: from each sample point p of patch i the form factors to everything p
    sees sum to exactly what leaves p (1 in a closed scene), however few the points; what a few
    points get wrong is the split, too little to a small patch touching i near none of them and
    so too much to the rest. Completion mends the small patch's entry, and the rest must give
    back what it took, or the row no longer sums to what leaves i: a ceiling patch beside a lamp
    housing summed to 1.017 in a closed room. The row keeps its own estimate of what leaves, so a
    row that was wrong (a leak) stays visibly wrong."""
    A = np.asarray(areas, np.float64)
    ok = np.ones(len(A), bool) if whole is None else np.asarray(whole, bool)
    step = max(1, (1 << 22) // max(len(A), 1))
    for s in range(0, len(A), step):
        rows = slice(s, s + step)
        big = (A[rows, None] >= ratio * A[None, :]) & ok[rows, None] & ok[None, :]
        if big.any():
            own = F[rows].sum(axis=1)
            done = np.where(big, F[:, rows].T * A[None, :] / A[rows, None], 0.0)
            old = np.where(big, F[rows], 0.0).sum(axis=1)
            new = done.sum(axis=1)
            scale = np.clip((own - new) / np.where(own - old > 0, own - old, 1.0), 0.0, None)
            scale = np.where(own - old > 0, scale, 1.0)
            F[rows] = np.where(big, done, F[rows] * scale[:, None])
    return F


def patch_sizes(pt: ScenePatches) -> np.ndarray:
    """(P,) longest edge of each patch: the local length the radiosity ray offset scales with
    (``numerics.RADIOSITY_OFFSET_REL``)."""
    c = pt.corners
    return np.linalg.norm(c - np.roll(c, 1, axis=1), axis=2).max(axis=1)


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

    def __init__(self, scene, pt: ScenePatches):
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


def shoot_form_factors(scene, pt: ScenePatches, pts: np.ndarray, accel: Accel, seed: int = 0,
                       progress: bool = False, rays_per_point: int = MC_RAYS_PER_POINT) -> np.ndarray:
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
    """
    n, s = pt.count, pts.shape[1]
    m = rays_per_point
    rng = np.random.default_rng(seed + 7919)
    loc = PatchLocator(scene, pt)
    size = patch_sizes(pt)
    verts, faces = scene.flat()[:2]
    tri_v = verts[faces]
    tri_n = np.cross(tri_v[:, 1] - tri_v[:, 0], tri_v[:, 2] - tri_v[:, 0])
    counts = np.zeros(n * n, np.float64)
    step = max(1, (1 << 20) // max(s * m, 1))
    bar = Progress("form factors", n, enabled=progress, unit=" patches")
    for a in range(0, n, step):
        rows = np.arange(a, min(n, a + step))
        p = pts[rows].reshape(-1, 3)
        nrm = np.repeat(pt.normal[rows], s, axis=0)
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
        i = np.repeat(rows, s * m)
        good = j >= 0
        counts += np.bincount(i[good] * n + j[good], minlength=n * n)
        bar.update(len(rows))
    bar.close()
    F = counts.reshape(n, n) / float(s * m)
    np.fill_diagonal(F, 0.0)
    return F
