"""The radiosity pipeline: scene → patches → form factors → B = E + ρ·F·B → statistics.

Units: a material's ``emission`` is radiance L; a Lambertian emitter's exitance is E = π·L, and the
radiosity B (exitance, per RGB channel) is what the solver returns. The radiance a camera sees on a
Lambertian patch is B/π. Reflectance ρ is the material's diffuse colour ``kd``.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from raytrace.accel.accel import Accel, trace
from raytrace.scene.loading import load_scene

from radiosity import solver as solver_mod
from radiosity import clustered
from radiosity.form_factors import ScenePatches, compute_form_factors, sample_points, scene_patches
from radiosity.openness import openness

SOLVERS = ("direct", "jacobi", "gauss-seidel", "progressive")


@dataclass
class RadiositySolution:
    patches: ScenePatches
    B: np.ndarray                 # (P, 3) radiosity (exitance) per patch
    rho: np.ndarray               # (P, 3)
    E: np.ndarray                 # (P, 3) emitted exitance π·L
    F: np.ndarray | None          # (P, P) form factors
    stats: dict = field(default_factory=dict)
    row_sums: np.ndarray | None = None   # (P,) Σ_j F_ij, once (energy escaped, bake vertex weights)
    openness: np.ndarray | None = None   # (P,) share of each patch not buried (radiosity.openness);
                                         # B and F are those of the visible part, area openness·A

    @property
    def radiance(self) -> np.ndarray:
        """(P, 3) radiance B/π of each (Lambertian) patch."""
        return self.B / np.pi


#: ``matrix="auto"`` stores the dense (P, P) form factors up to this many patches (122 MiB) and
#: switches to clustered form factors (:mod:`radiosity.clustered`) beyond.
DENSE_MAX_PATCHES = 4000
#: ...unless clustering would leave more than this share of clusters per patch (meshes whose
#: triangles are smaller than a patch cannot be clustered by nesting; they stay dense).
MAX_CLUSTER_SHARE = 0.25
MATRICES = ("auto", "dense", "clustered")


def form_factors(scene, max_patch_area=None, method="analytic", samples=4, device=None, progress=False,
                 seed=0, accel=None, objects=None, matrix="dense"):
    """The patches of ``scene`` and their form factors, with timing.

    ``matrix``: "dense" gives a (P, P) array; "clustered" a
    :class:`radiosity.clustered.ClusteredFormFactors`; "auto" picks by :data:`DENSE_MAX_PATCHES`
    and :data:`MAX_CLUSTER_SHARE`.
    Returns ``(patches, F, seconds)``.
    """
    if matrix not in MATRICES:
        raise ValueError(f"unknown matrix '{matrix}' (use {', '.join(MATRICES)})")
    scene = load_scene(scene)
    accel = accel or Accel(scene, device)
    pt = scene_patches(scene, max_patch_area, objects)
    requested, nested = matrix, None
    if matrix == "auto" and pt.count > DENSE_MAX_PATCHES and method == "analytic":
        nested = scene_patches(scene, max_patch_area, objects, group=clustered.default_group(pt.count))
        # clusters nest inside the scene's triangles: a mesh of triangles smaller than a patch
        # (a finely tessellated sphere) gives one cluster per patch, and nothing to gain
        matrix = "clustered" if nested.clusters.count <= nested.count * MAX_CLUSTER_SHARE else "dense"
    elif matrix == "auto":
        matrix = "dense"
    t0 = time.perf_counter()
    if matrix == "clustered":
        if method != "analytic":
            raise ValueError("clustered form factors are computed analytically only (use --form-factors analytic)")
        pt = nested or scene_patches(scene, max_patch_area, objects, group=clustered.default_group(pt.count))
        F = clustered.compute(pt, sample_points(pt, samples, seed), sample_points(pt.clusters, samples, seed + 1),
                              accel, progress=progress, scene=scene)
    else:
        need = 2.5 * pt.count ** 2 * 8   # the float64 matrix, the kernel's float32 one, a temporary
        if need > 0.75 * physical_memory():
            raise ValueError(f"{pt.count} patches need about {need / 2 ** 30:.0f} GiB for the dense form-factor "
                             f"matrix, more than this machine has ({physical_memory() / 2 ** 30:.0f} GiB): use a "
                             "larger --max-patch-area" + ("" if requested == "dense" else
                                                         " (the scene's triangles are too small to cluster)"))
        F = compute_form_factors(scene, pt, method=method, samples=samples, accel=accel, progress=progress, seed=seed)
    return pt, F, time.perf_counter() - t0


#: :func:`form_factors` under a name that :func:`solve`'s keyword ``form_factors`` does not hide
_patch_form_factors = form_factors


def physical_memory() -> int:
    """Bytes of RAM (inf where the system does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 1 << 62


def reciprocity_total(F, areas) -> float:
    """Σ|A_i·F_ij − A_j·F_ji| / Σ A_i·F_ij: the share of exchanged energy that violates reciprocity."""
    G = areas[:, None] * F
    return float(np.abs(G - G.T).sum() / max(G.sum(), 1e-300))


def escape_fraction(scene, accel: Accel, pt: ScenePatches, rays: int = 20000, seed: int = 1) -> float:
    """Fraction of cosine-distributed rays from patch centroids that leave the scene (0: closed)."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, pt.count, rays)
    n = pt.normal[idx]
    d = rng.normal(size=(rays, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(((d * n).sum(1) < 0)[:, None], -d, d) + n * 1e-3
    o = pt.centroid[idx] + n * 1e-5 * accel.extent
    return float((trace(scene, o, d, accel=accel)["triangle"] < 0).mean())


def solve(scene, max_patch_area=None, form_factors="analytic", samples=4, solver="gauss-seidel",
          tol=1e-4, max_iters=10000, device=None, progress=False, seed=0, objects=None,
          matrix="auto") -> RadiositySolution:
    """Solve the radiosity of ``scene``.

    Parameters
    ----------
    max_patch_area : float, optional
        Largest patch (scene units²); default relative to the scene size.
    form_factors : "analytic" | "montecarlo"
        How form factors are computed (``radiosity bake --form-factors``).
    samples : int
        Sample points per patch and visibility rays per patch pair.
    solver : "direct" | "jacobi" | "gauss-seidel" | "progressive"
    tol, max_iters
        Convergence tolerance on the relative residual (see :mod:`radiosity.solver`) and the cap.
    objects : list of int, optional
        Only these objects take part in the exchange (the rest still block light).
    matrix : "auto" | "dense" | "clustered"
        How form factors are stored (:func:`form_factors`). The clustered operator is solved with
        Jacobi whatever ``solver`` says (the others need the dense matrix); ``stats["notes"]``
        says so.

    Returns
    -------
    RadiositySolution
        With ``stats``: patches, form_factor_s, solve_s, total_s, iterations, residual, converged,
        reciprocity_error (None for clustered form factors), row_sum_error (None unless the scene
        is closed), power_emitted, power_absorbed, objects (per object name: visible area and mean
        B), matrix, clusters, form_factor_mib, notes, buried_patches and partly_buried_patches
        (``radiosity.openness``: B is the radiosity of each patch's visible part).
    """
    t_start = time.perf_counter()
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver '{solver}' (use {', '.join(SOLVERS)})")
    method = form_factors
    scene = load_scene(scene)
    accel = Accel(scene, device)
    pt, F, ff_s = _patch_form_factors(scene, max_patch_area, method, samples, progress=progress,
                                      seed=seed, accel=accel, objects=objects, matrix=matrix)
    dense = isinstance(F, np.ndarray)
    # solve for the visible part of each patch (radiosity.openness): area o·A, form factors F/o
    share = openness(scene, accel, sample_points(pt, samples, seed), pt.normal)
    area = np.where(share > 0, share, 1.0) * pt.area
    scale = np.where(share > 0, 1.0 / np.maximum(share, 1e-300), 0.0)
    if dense:
        F *= scale[:, None]
    else:
        F.scale_rows(scale, area)
    notes = []
    if not dense and solver != "jacobi":
        notes.append(f"{pt.count} patches: clustered form factors, solved with jacobi "
                     f"({solver} needs the dense matrix)")
        solver = "jacobi"
    elif not dense:
        notes.append(f"{pt.count} patches: clustered form factors ({pt.clusters.count} clusters)")
    if not dense and pt.clusters.count > pt.count * MAX_CLUSTER_SHARE:
        notes.append(f"only {pt.count / pt.clusters.count:.1f} patches per cluster: the scene's triangles are "
                     "smaller than the patch size, so clustering saves little")
    if dense and pt.count > DENSE_MAX_PATCHES:
        notes.append(f"{pt.count} patches: dense {pt.count ** 2 * 8 / 2 ** 30:.1f} GiB form-factor matrix "
                     "(the triangles are too small to cluster; a coarser mesh or fewer objects would help)")
    mats = scene.materials
    rho = np.array([mats[m].kd for m in pt.material], np.float64).reshape(-1, 3)
    E = np.pi * np.array([mats[m].emission for m in pt.material], np.float64).reshape(-1, 3)
    if not E.any():
        raise ValueError("the scene has no emissive material: radiosity needs an area light (emission > 0)")
    t0 = time.perf_counter()
    def cb(it, res):  # progress of the iterations
        sys.stderr.write(f"solve ({solver}): iteration {it}, residual {res:.3g}\n")
    sol = solver_mod.solve(F, rho, E, method=solver, tol=tol, max_iters=max_iters, areas=area,
                           progress=cb if progress else None)
    solve_s = time.perf_counter() - t0
    eb = solver_mod.energy_balance(F, rho, E, sol.B, area)
    # an open scene loses what leaves through its openings: A_i·B_i·(1 − Σ_j F_ij)
    rows = solver_mod.row_sums(F)
    escaped = (area[:, None] * sol.B * np.clip(1.0 - rows, 0, None)[:, None]).sum(axis=0)
    emitted = np.asarray(eb["power_emitted"])
    absorbed = np.asarray(eb["power_absorbed"])
    balance_err = float(np.max(np.abs(emitted - absorbed - escaped) / np.maximum(emitted, 1e-300)))
    esc = escape_fraction(scene, accel, pt)
    objects = {}
    for oi, o in enumerate(scene.objects):
        m = pt.object == oi
        if not m.any():
            continue
        a = area[m]
        objects[o.name] = {"area": float(a.sum()),
                           "mean_B": ((sol.B[m] * a[:, None]).sum(0) / max(a.sum(), 1e-300)).tolist()}
    stats = {
        "patches": pt.count, "max_patch_area": pt.max_area,
        "form_factors": method, "samples": samples, "solver": solver, "tol": tol, "max_iters": max_iters,
        "form_factor_s": ff_s, "solve_s": solve_s,
        "iterations": sol.iterations, "residual": sol.residual, "converged": bool(sol.converged),
        "reciprocity_error": solver_mod.reciprocity_error(F, area) if dense else None,
        "reciprocity_error_total": reciprocity_total(F, area) if dense else None,
        "buried_patches": int((share == 0).sum()), "partly_buried_patches": int(((share > 0) & (share < 1)).sum()),
        "matrix": "dense" if dense else "clustered",
        "clusters": None if dense else pt.clusters.count,
        "cluster_pairs": None if dense else F.stats,
        "form_factor_mib": F.nbytes / 2 ** 20,
        "notes": notes,
        "escape_fraction": esc, "closed": esc == 0.0,
        "row_sum_error": float(np.abs(rows - 1.0).max()) if esc == 0.0 else None,
        "power_emitted": emitted.tolist(),
        "power_absorbed": absorbed.tolist(),
        "power_escaped": escaped.tolist(),
        "energy_relative_error": balance_err,
        "device": accel.device,
        "objects": objects,
    }
    stats["total_s"] = time.perf_counter() - t_start
    return RadiositySolution(pt, sol.B, rho, E, F, stats, rows, share)
