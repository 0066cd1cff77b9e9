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
from raytrace.accel.accel import Accel
from raytrace.parallel import chunk_size, launch_chunked
from raytrace.progress import Progress

from radiosity import patches as patches_mod
from radiosity import grouping
from radiosity.ff_kernels import PER_POINT_HI, analytic_kernel
from radiosity.ff_refine import refine, suspect_pairs
from radiosity.patches import patch_sizes  # noqa: F401  (the offsets' patch size, used here and re-exported)
from radiosity.shooting import MC_RAYS_PER_POINT, shoot_form_factors  # noqa: F401  (re-exported)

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
    elements: "ScenePatches | None" = None   # merged patches (radiosity.grouping): the triangles,
    element_patch: np.ndarray | None = None  # (E,) and the patch of each

    @property
    def count(self) -> int:
        return len(self.area)


def patch_colors(scene, pt: ScenePatches) -> np.ndarray:
    """(P, 3) the mean of the scene's vertex colours over each patch (they multiply its
    reflectance): the colour interpolated at the patch's centroid, colours being linear on a face;
    a merged patch's, the area-weighted mean of its elements'."""
    if pt.elements is not None:
        el = pt.elements
        c = patch_colors(scene, el) * el.area[:, None]
        return np.stack([np.bincount(pt.element_patch, weights=c[:, k], minlength=pt.count) for k in range(3)],
                        1) / pt.area[:, None]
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


def scene_patches(scene, max_patch_area: float | None = None, objects=None, group: float | None = None,
                  merge: bool = False) -> ScenePatches:
    """Cut every surface into patches no larger than ``max_patch_area`` (scene units²).

    Default: ``radiosity.patches.default_max_area`` of the whole scene's vertices. ``objects``
    (indices) limits the patches to those objects; the others still block visibility. With
    ``group``, patches are also gathered into clusters of about ``group`` patches
    (:func:`radiosity.patches.subdivide_nested`), in ``.cluster`` and ``.clusters``. With
    ``merge`` (and no ``group``), whole triangles of at most ``grouping.MERGE_MAX_SHARE`` of
    ``max_patch_area`` are merged into patches of up to it (:mod:`radiosity.grouping`:
    ``.elements`` and ``.element_patch``); the patches are those of ``merge=False`` where none merge.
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
    elif merge:
        whole = grouping.mergeable(fine.triangle, fine.area, max_area)
        label = np.arange(fine.count)   # a patch per element, but where an object's merge
        for oi in np.unique(fine.object[whole]):
            m = fine.object == oi
            if np.count_nonzero(whole & m) < grouping.MERGE_MIN_ELEMENTS:
                continue
            label[m] = grouping.merge_labels(fine.corners[m], fine.normal[m], fine.area[m], whole[m], max_area) \
                + np.flatnonzero(m)[0]   # apart from every other object's labels, which stay below or above
        if len(np.unique(label)) < fine.count:
            _, label = np.unique(label, return_inverse=True)   # numbered in element order
            return grouping.grouped(fine, label.reshape(-1))
    return fine


def _gather(parts, max_area) -> ScenePatches:
    cat = lambda f: np.concatenate([f(p, oi, m, b) for p, oi, m, b in parts])  # noqa: E731
    return ScenePatches(
        corners=cat(lambda p, *_: p.corners), area=cat(lambda p, *_: p.area),
        normal=cat(lambda p, *_: p.normal), centroid=cat(lambda p, *_: p.centroid),
        object=cat(lambda p, oi, m, b: np.full(p.count, oi)), material=cat(lambda p, oi, m, b: np.full(p.count, m)),
        triangle=cat(lambda p, oi, m, b: p.parent_face + b), max_area=float(max_area))


def sample_points(pt: ScenePatches, samples: int, seed: int = 0) -> np.ndarray:
    """(P, samples, 3) stratified points on each patch (over a merged patch's elements,
    :func:`radiosity.grouping.sample_points`)."""
    if pt.elements is not None:
        return grouping.sample_points(pt, samples, np.random.default_rng(seed))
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
        With merged patches (``pt.elements``), the rows are shot and "analytic" keeps the kernel's
        entries between one-triangle patches (:func:`_merged_analytic`). Otherwise
        point-to-polygon (Lambert, finite for touching patches, times the share of the pair's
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
    if method == "montecarlo" and visibility:
        return shoot_form_factors(scene, pt, pts, accel or Accel(scene), seed, progress)
    if pt.elements is not None:
        return _merged_analytic(scene, pt, samples, accel or Accel(scene), visibility, progress, seed, pts, tgts,
                                weights, engine, part)
    tgts = target_rounds(pt, tgts, seed)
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


#: The analytic kernel's partly hidden pairs: each sample point aims its rays at its own targets,
#: up to ``ff_kernels.PER_POINT_HI`` of them, from at most this many per patch (or s·PER_POINT_HI).
TARGETS_PER_PATCH = 256


def target_rounds(pt: ScenePatches, targets: np.ndarray, seed: int = 0) -> np.ndarray:
    """(P, T, 3): ``targets`` (P, s, 3) followed by more points on each patch, T =
    min(s·PER_POINT_HI, max(:data:`TARGETS_PER_PATCH`, PER_POINT_HI)): the first T points of the
    stratified sequence whose first s are :func:`sample_points` (``ff_kernels.per_point_ff``:
    sample point k of a partly hidden pair aims at the next ``per`` of them from k·per, so up to
    s·per distinct targets; ``ff_refine_kernels.rays_agree`` checks with those past the first s)."""
    s = targets.shape[1]
    count = min(s * PER_POINT_HI, max(TARGETS_PER_PATCH, PER_POINT_HI))
    if count <= s:
        return targets
    out = sample_points(pt, count, seed)
    out[:, :s] = targets
    return out


def _merged_analytic(scene, pt, samples, accel, visibility, progress, seed, pts, tgts, weights, engine, partial):
    """Analytic form factors where patches are merged (:mod:`radiosity.grouping`; the kernel takes
    one triangle per patch): every row is shot (:func:`shoot_form_factors`); a merged patch keeps
    its shot row, and a one-triangle patch takes the analytic kernel's entries to the other
    one-triangle patches and shares what its shot row says leaves it, less those, among the merged
    patches in proportion to its hits on them. So each row sums to the share that leaves the
    patch (exactly 1 in a closed scene), as the shot rows do, and flat surfaces keep the analytic
    accuracy among themselves (the reciprocal of the merged rows measured rows 0.51 … 1.14 inside
    a tessellated sphere: a small patch gets few of their rays)."""
    n = pt.count
    one = np.bincount(pt.element_patch, minlength=n) == 1
    single, many = np.flatnonzero(one), np.flatnonzero(~one)
    F = shoot_form_factors(scene, pt, pts, accel, seed, progress)
    if len(single):
        sub = ScenePatches(pt.corners[single], pt.area[single], pt.normal[single], pt.centroid[single],
                           pt.object[single], pt.material[single], pt.triangle[single], pt.max_area)
        A = compute_form_factors(scene, sub, "analytic", samples, accel, visibility, progress, seed, pts[single],
                                 tgts[single], weights[single], engine, partial[single])
        shot = F[single][:, many]
        hits = shot.sum(axis=1)
        rest = np.clip(F[single].sum(axis=1) - A.sum(axis=1), 0.0, None)
        F[np.ix_(single, single)] = A
        F[np.ix_(single, many)] = shot * np.where(hits > 0, rest / np.where(hits > 0, hits, 1.0), 0.0)[:, None]
    return F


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
