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
from radiosity.ff_kernels import analytic_kernel, montecarlo_kernel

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
                         seed: int = 0, engine=None) -> np.ndarray:
    """Dense (P, P) float64 form factors between the patches of ``scene``.

    Parameters
    ----------
    method : "analytic" | "montecarlo"
        Point-to-polygon (Lambert, finite for touching patches) or area-to-area Monte Carlo.
    samples : int
        Sample points per patch (and visibility rays per pair).
    visibility : bool
        Trace shadow rays between the sample points (off: the unoccluded form factor).
    engine : optional
        A distributed engine (:func:`raytrace.parallel.engine_for`): the pairs are computed on its
        workers in blocks of rows (:func:`form_factor_block`) and put together here, identical to
        computing them here (each entry is written by one pair, the same kernel).
    """
    if method not in METHODS:
        raise ValueError(f"unknown form-factor method '{method}' (use {' or '.join(METHODS)})")
    if samples < 1:
        raise ValueError("samples must be at least 1")
    if engine is not None:
        n = pt.count
        rows = max(1, -(-n // (4 * max(1, engine.info().get("workers", 1)))))
        blocks = [(r * n, min(r + rows, n) * n) for r in range(0, n, rows)]
        shared = {"key": uuid.uuid4().hex, "scene": scene, "pt": pt, "method": method, "samples": samples,
                  "visibility": visibility, "seed": seed, "device": accel.device if accel is not None else None}
        F = np.zeros(n * n, np.float32)
        for part in engine.map(form_factor_block, shared, blocks):
            F += part   # each entry is written by one block, the others hold 0 there
        return reciprocal_completion(F.astype(np.float64).reshape(n, n), pt.area)
    accel = accel or Accel(scene)
    F = _pairs(scene, pt, method, samples, accel, visibility, seed, 0, pt.count ** 2, progress)
    return reciprocal_completion(F.numpy().astype(np.float64).reshape(pt.count, pt.count), pt.area)


#: a worker's BVH of the bake in progress: key → Accel (:func:`form_factor_block`)
_block_cache: dict = {}


def form_factor_block(shared: dict, block) -> np.ndarray:
    """The (P·P,) float32 form factors written by pairs ``block`` = [start, stop) of the bake
    ``shared`` describes (0 elsewhere); runs on a worker, which builds its BVH once per bake."""
    key = shared["key"]
    if key not in _block_cache:
        _block_cache.clear()
        _block_cache[key] = Accel(shared["scene"], shared["device"])
    start, stop = block
    F = _pairs(shared["scene"], shared["pt"], shared["method"], shared["samples"], _block_cache[key],
               shared["visibility"], shared["seed"], start, stop, False)
    return F.numpy()


def _pairs(scene, pt, method, samples, accel, visibility, seed, start, stop, progress):
    """The kernel's (P·P,) float32 form factors of pairs [start, stop) (0 where none of them wrote)."""
    dev = accel.device
    n = pt.count
    pts = sample_points(pt, samples, seed)
    local = lambda x: wp.array(accel.to_local(x), dtype=wp.vec3, device=dev)  # noqa: E731
    corners = local(pt.corners)
    normals = wp.array(pt.normal.astype(np.float32), dtype=wp.vec3, device=dev)
    points = local(pts)
    areas = wp.array(pt.area.astype(np.float32), dtype=float, device=dev)
    F = wp.zeros(n * n, dtype=float, device=dev)
    vis = int(visibility)
    bar = Progress("form factors", stop - start, enabled=progress, unit=" pairs")
    if method == "analytic":
        def inputs(off, cnt):
            return [accel.bvh, corners, normals, points, accel.extent, n, start + off, vis, F]
        kernel = analytic_kernel
    else:
        def inputs(off, cnt):
            return [accel.bvh, normals, areas, points, accel.extent, n, start + off, vis, F]
        kernel = montecarlo_kernel
    launch_chunked(kernel, stop - start, inputs, dev, chunk=chunk_size(n * n, 64, 4096, 1 << 20), on_done=bar.update)
    bar.close()
    return F


def reciprocal_completion(F: np.ndarray, areas: np.ndarray, ratio: float = numerics.FF_RECIPROCAL_AREA_RATIO):
    """Where A_i ≥ ratio·A_j, replace F_ij by A_j·F_ji/A_i (the small patch's estimate); in place."""
    A = np.asarray(areas, np.float64)
    step = max(1, (1 << 22) // max(len(A), 1))
    for s in range(0, len(A), step):
        rows = slice(s, s + step)
        big = A[rows, None] >= ratio * A[None, :]
        if big.any():
            F[rows] = np.where(big, F[:, rows].T * A[None, :] / A[rows, None], F[rows])
    return F
