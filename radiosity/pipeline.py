"""The radiosity pipeline: scene → patches → form factors → B = E + ρ·F·B → statistics.

Units: a material's ``emission`` is radiance L; a Lambertian emitter's exitance is E = π·L, and the
radiosity B (exitance, per RGB channel) is what the solver returns. The radiance a camera sees on a
Lambertian patch is B/π. Reflectance ρ is the material's diffuse colour ``kd``.

Point, spot and directional lights feed the exchange too (:func:`radiosity.punctual.punctual_irradiance`): H_i is a
patch's direct irradiance from them (point and spot ``intensity`` a radiant intensity I, irradiance
I·cos θ/d²; directional an irradiance), averaged over its sample points with a shadow ray from
each, and a patch lit by H reflects ρ·H. The system solved is

    B = E + ρ·H + ρ·F·B

so its unshot term is E + ρ·H (emission plus the punctual lights' first bounce); ``sol.E`` is E
alone, ``sol.H`` is H (docs/scene-format.md "Units of light").
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from raytrace import limits
from raytrace.accel.accel import Accel
from raytrace.parallel import engine_for
from raytrace.scene.loading import load_scene

from radiosity import clustered
from radiosity import solver as solver_mod
from radiosity.balance import balance_warnings, escape_fraction, reciprocity_total
from radiosity.grouping import element_view
from radiosity.form_factors import (ScenePatches, compute_form_factors, patch_colors, patch_sizes, sample_points,
                                    scene_patches)
from radiosity.openness import open_points
from radiosity.punctual import punctual_irradiance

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
    H: np.ndarray | None = None   # (P, 3) direct irradiance from point, spot and directional lights
    element_H: np.ndarray | None = None   # (E, 3) that of each triangle of merged patches (radiosity.grouping)

    @property
    def direct_punctual(self) -> np.ndarray:
        """(P, 3) exitance ρ·H of the punctual lights' first bounce (0 without such lights)."""
        return np.zeros_like(self.B) if self.H is None else self.rho * self.H

    @property
    def radiance(self) -> np.ndarray:
        """(P, 3) radiance B/π of each (Lambertian) patch."""
        return self.B / np.pi

    @property
    def element_radiance(self) -> np.ndarray:
        """(E, 3) radiance of each triangle of the merged patches (:mod:`radiosity.grouping`; (P, 3)
        :attr:`radiance` where none are): its patch's, with the punctual lights' first bounce
        ρ·H/π its own triangle's instead of the patch's mean, so that a curved merged patch keeps
        the point lights' shading across it (patch-constant, a lit ball showed its patches)."""
        if self.patches.elements is None:
            return self.radiance
        ep = self.patches.element_patch
        H = self.H if self.H is not None else np.zeros_like(self.B)
        own = H[ep] if self.element_H is None else self.element_H
        return (self.B[ep] + self.rho[ep] * (own - H[ep])) / np.pi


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
    scene = load_scene(scene)
    pt, kind = _plan(scene, max_patch_area, method, objects, matrix, samples)
    accel = accel or Accel(scene, device)
    F, seconds = _compute(scene, pt, kind, method, samples, accel, progress, seed)
    return pt, F, seconds


def _plan(scene, max_patch_area, method, objects, matrix, samples):
    """Cut the patches and choose the matrix ("dense" or "clustered"); refuse what cannot work
    (the patch and sample budgets of :func:`raytrace.limits.check_radiosity` before cutting,
    :func:`check_dense_memory` after) before any form factor is computed. Returns
    ``(patches, kind)``, the patches with their clusters for "clustered"."""
    if matrix not in MATRICES:
        raise ValueError(f"unknown matrix '{matrix}' (use {', '.join(MATRICES)})")
    limits.check_radiosity(limits.scene_patch_estimate(scene, max_patch_area, objects), samples,
                           dense=matrix == "dense")
    pt = scene_patches(scene, max_patch_area, objects, merge=matrix != "clustered")
    kind, nested = matrix, None
    # clusters nest inside the triangles, unmerged (radiosity.grouping): as many patches as elements
    plain = pt.count if pt.elements is None else pt.elements.count
    if matrix == "auto" and pt.count > DENSE_MAX_PATCHES and method == "analytic":
        nested = scene_patches(scene, max_patch_area, objects, group=clustered.default_group(plain))
        # a mesh of triangles smaller than a patch (a finely tessellated sphere) gives one cluster
        # per triangle, and nothing to gain: its merged patches stay dense
        kind = "clustered" if nested.clusters.count <= nested.count * MAX_CLUSTER_SHARE else "dense"
    elif matrix == "auto":
        kind = "dense"
    if kind == "clustered":
        if method != "analytic":
            raise ValueError("clustered form factors are computed analytically only (use --form-factors analytic)")
        return nested or scene_patches(scene, max_patch_area, objects, group=clustered.default_group(plain)), kind
    # merged patches (radiosity.grouping) come from triangles too small to cluster as well
    check_dense_memory(scene, pt, objects, method, unclusterable=nested is not None or pt.elements is not None)
    return pt, kind


def _compute(scene, pt, kind, method, samples, accel, progress, seed, points=None, targets=None, engine=None,
             partial=None):
    """The form factors of :func:`_plan`'s patches (rays from the sample ``points``, default
    ``sample_points(pt, samples, seed)``, visibility rays aimed at ``targets``; the dense pairs on
    a distributed ``engine`` when one is given); returns ``(F, seconds)``."""
    t0 = time.perf_counter()
    if kind == "clustered":
        F = clustered.compute(pt, sample_points(pt, samples, seed) if points is None else points,
                              sample_points(pt.clusters, samples, seed + 1), accel, progress=progress, scene=scene,
                              targets=targets)
    else:
        F = compute_form_factors(scene, pt, method=method, samples=samples, accel=accel, progress=progress, seed=seed,
                                 points=points, targets=targets, engine=engine, partial=partial)
    return F, time.perf_counter() - t0


#: bytes per entry of a dense (P, P) form-factor matrix while it is computed: the float64 matrix,
#: the kernel's float32 one and a temporary
DENSE_BYTES_PER_ENTRY = 2.5 * 8
#: share of the machine's memory a dense matrix may take
DENSE_MEMORY_SHARE = 0.75


def check_dense_memory(scene, pt: ScenePatches, objects=None, method: str = "analytic",
                       unclusterable: bool = False) -> None:
    """Refuse, before any form factor is computed, a dense matrix that will not fit in memory.

    The message names the settings that fix it: the ``--max-patch-area`` that gives few enough
    patches (found by cutting the scene again, which is cheap), or, where even one patch per
    triangle is too many and they cannot merge into fewer (:mod:`radiosity.grouping`), a coarser
    mesh; and ``--matrix clustered`` unless ``unclusterable`` (``matrix="auto"`` found the
    triangles too small to cluster).
    """
    need = DENSE_BYTES_PER_ENTRY * pt.count ** 2
    have = DENSE_MEMORY_SHARE * physical_memory()
    if need <= have:
        return
    fits = int((have / DENSE_BYTES_PER_ENTRY) ** 0.5)
    triangles = len(np.unique(pt.triangle))
    # small triangles merge into fewer patches at a larger area (radiosity.grouping): the fewest
    # there can be is what an area of the whole scene gives
    if triangles > fits and scene_patches(scene, 8.0 * float(pt.area.sum()), objects, merge=True).count > fits:
        fix = (f"its {triangles} triangles are a patch each at least, so no --max-patch-area helps: "
               "use a coarser mesh")
    else:
        area, count = pt.max_area, pt.count
        for _ in range(40):   # patch counts fall about as 1/area until the triangles are reached
            area *= max(1.1, 1.05 * count / fits)
            count = scene_patches(scene, area, objects, merge=True).count
            if count <= fits:
                break
        step = 10.0 ** (np.floor(np.log10(area)) - 2)   # three digits, rounded up: the area shown is one that fits
        area = float(np.ceil(area / step * (1 - 1e-12)) * step)
        count = scene_patches(scene, area, objects, merge=True).count
        fix = f"use --max-patch-area {area:.3g} or larger ({count} patches; now {pt.max_area:.3g})"
    if unclusterable:
        fix += " (the triangles are too small to cluster, so --matrix clustered would not help)"
    elif method != "analytic":
        fix += ", or --form-factors analytic --matrix clustered"
    else:
        fix += ", or --matrix clustered"
    raise ValueError(f"{pt.count} patches need about {_size(need)} for the dense form-factor matrix, more than "
                     f"the {_size(have)} it may take ({DENSE_MEMORY_SHARE:.0%} of this machine's "
                     f"{_size(physical_memory())}; {fits} patches fit): {fix}")


def _size(nbytes: float) -> str:
    return f"{nbytes / 2 ** 30:.0f} GiB" if nbytes >= 2 ** 32 else f"{nbytes / 2 ** 20:.3g} MiB"


def diffuse_objects(scene) -> list[int]:
    """Indices of the objects that take part in the diffuse exchange: those without mirror (k_r)
    or glass (k_t). Mirrors and glass still block light; finely tessellated ones (the default
    scene's spheres) would otherwise be a patch per triangle."""
    return [i for i, o in enumerate(scene.objects)
            if not (np.any(scene.materials[o.material].kr > 0) or np.any(scene.materials[o.material].kt > 0))]


def check_emission(scene, objects=None) -> None:
    """Refuse, before any work, a scene with no light: nothing that takes part in the exchange
    emits, and it has no point, spot or directional light with intensity > 0.
    """
    keep = range(len(scene.objects)) if objects is None else objects
    if any(np.any(np.asarray(scene.materials[scene.objects[i].material].emission) > 0) for i in keep):
        return
    if any(lt.kind != "area" and np.any(np.asarray(lt.intensity) > 0) for lt in scene.lights):
        return
    which = "of the objects chosen" if objects is not None else "in the scene"
    raise ValueError(f"{scene.source}: nothing {which} emits light and it has no point, spot or directional "
                     "light: radiosity needs a surface whose material has emission > 0 (an area light) or a light")


def physical_memory() -> int:
    """Bytes of RAM (inf where the system does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 1 << 62


def _punctual(scene, accel, pt, points, share, samples, seed):
    """``(H, H_e)``: (P, 3) the punctual lights' irradiance H of each patch
    (:func:`punctual_irradiance` at its sample ``points``), and (E, 3) that of each triangle of
    merged patches (None where none are); a merged patch's (:mod:`radiosity.grouping`) is the area-weighted mean of
    its triangles', each from its own ``samples`` points (4 points on a patch that bends by up to
    60° measured a lit ball's mean B 6 % off the per-triangle value), over its visible part."""
    if pt.elements is None:
        return punctual_irradiance(scene, accel, points, pt.normal, share), None
    el = pt.elements
    h = punctual_irradiance(scene, accel, sample_points(el, samples, seed), el.normal)
    H = np.stack([np.bincount(pt.element_patch, weights=el.area * h[:, c], minlength=pt.count) for c in range(3)], 1)
    return np.where(share[:, None] > 0, H / (pt.area * np.maximum(share, 1e-300))[:, None], 0.0), h


def solve(scene, max_patch_area=None, form_factors="analytic", samples=4, solver="gauss-seidel",
          tol=1e-4, max_iters=10000, device=None, progress=False, seed=0, objects=None,
          matrix="auto", cluster=None) -> RadiositySolution:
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
    cluster : optional
        A distributed engine or its spec (``raytrace render --cluster``'s; :mod:`raytrace.tools.cluster`):
        the dense form factors are computed on its workers in blocks of rows and the solve runs
        here (the same matrix as computed here). The clustered operator is computed here.

    Returns
    -------
    RadiositySolution
        With ``stats``: patches, merged_patches (those gathering several small triangles,
        :mod:`radiosity.grouping`; ``sol.patches.elements`` holds the triangles), form_factor_s,
        solve_s, total_s, iterations, residual, converged,
        reciprocity_error (None for clustered form factors), row_sum_error (None unless the scene
        is closed; over the patches not buried), power_emitted (of the unshot term E + ρ·H),
        power_absorbed, power_escaped (0 in a closed scene; buried patches take no part in these),
        punctual_lights, objects (per object name: visible area and mean
        B), matrix, clusters, form_factor_mib, notes, buried_patches and partly_buried_patches
        (``radiosity.openness``: B is the radiosity of each patch's visible part), and warnings
        (:func:`radiosity.balance.balance_warnings`: an energy balance or row sums off by more than
        :data:`BALANCE_TOLERANCE`; each is also printed to stderr as one line).

    Raises
    ------
    ValueError
        Before any form factor is computed: when nothing taking part emits and the scene has no
        point, spot or directional light (:func:`check_emission`), or when the dense matrix would not fit in memory
        (:func:`check_dense_memory`).
    """
    t_start = time.perf_counter()
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver '{solver}' (use {', '.join(SOLVERS)})")
    method = form_factors
    scene = load_scene(scene)
    # refuse what cannot work before any work: a dark scene, a matrix that does not fit
    check_emission(scene, objects)
    pt, kind = _plan(scene, max_patch_area, method, objects, matrix, samples)
    accel = Accel(scene, device)
    # solve for the visible part of each patch (radiosity.openness): area o·A, and form factors
    # from sample points on that part only (buried points are replaced by open ones)
    spread = sample_points(pt, samples, seed)
    share, points = open_points(scene, accel, pt, spread, patch_sizes(pt), seed)
    area = np.where(share > 0, share, 1.0) * pt.area
    engine = None if cluster is None or kind != "dense" else engine_for(cluster)
    try:
        F, ff_s = _compute(scene, pt, kind, method, samples, accel, progress, seed, points, spread, engine,
                           (share > 0) & (share < 1))
    finally:
        if engine is not None and engine is not cluster:
            engine.close()
    dense = isinstance(F, np.ndarray)
    scale = (share > 0).astype(np.float64)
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
    if scene.has_vertex_colors:
        rho = rho * patch_colors(scene, pt)   # the patch's mean vertex colour multiplies k_d
    E = np.pi * np.array([mats[m].emission for m in pt.material], np.float64).reshape(-1, 3)
    # the punctual lights' first bounce: B = E + ρ·H + ρ·F·B
    H, H_elements = _punctual(scene, accel, pt, spread, share, samples, seed)
    E_all = E + rho * H
    if not E_all.any():   # emissive objects whose patches all vanished, or lights that reach no patch
        raise ValueError(f"{scene.source}: no patch emits or is lit: radiosity needs a surface whose material has "
                         "emission > 0 (an area light) or a light that reaches a diffuse patch")
    t0 = time.perf_counter()
    def cb(it, res):  # progress of the iterations
        sys.stderr.write(f"solve ({solver}): iteration {it}, residual {res:.3g}\n")
    sol = solver_mod.solve(F, rho, E_all, method=solver, tol=tol, max_iters=max_iters, areas=area,
                           progress=cb if progress else None)
    solve_s = time.perf_counter() - t0
    # buried patches (sealed inside an object, or covered by one) take no part in the exchange:
    # their rows are 0 and their emission never leaves, so the balance is over the others
    live = share > 0
    eb = solver_mod.energy_balance(F, rho, E_all, sol.B, area * live)
    # an open scene loses what leaves through its openings: A_i·B_i·(1 − Σ_j F_ij); a closed one
    # (no escape ray got out) loses nothing, and a row short of 1 there is an error of F that the
    # balance shows, not power that escaped
    rows = solver_mod.row_sums(F)
    drawn, drawn_share = element_view(pt, share)[:2]   # a merged patch's rays leave from its triangles
    esc = escape_fraction(scene, accel, drawn, share=drawn_share)
    escaped = (live * area)[:, None] * sol.B * np.clip(1.0 - rows, 0, None)[:, None]
    escaped = escaped.sum(axis=0) * (esc > 0.0)
    emitted = np.asarray(eb["power_emitted"])
    absorbed = np.asarray(eb["power_absorbed"])
    balance_err = float(np.max(np.abs(emitted - absorbed - escaped) / np.maximum(emitted, 1e-300)))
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
        "merged_patches": 0 if pt.elements is None else int((np.bincount(pt.element_patch) > 1).sum()),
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
        "row_sum_error": float(np.abs(rows[live] - 1.0).max()) if esc == 0.0 and live.any() else None,
        "power_emitted": emitted.tolist(),
        "power_absorbed": absorbed.tolist(),
        "power_escaped": escaped.tolist(),
        "energy_relative_error": balance_err,
        "device": accel.device,
        "objects": objects,
    }
    stats["warnings"] = balance_warnings(stats, rows, share)
    for w in stats["warnings"]:
        print(f"radiosity: warning: {w}", file=sys.stderr)
    stats["total_s"] = time.perf_counter() - t_start
    stats["punctual_lights"] = sum(1 for lt in scene.lights if lt.kind != "area")
    return RadiositySolution(pt, sol.B, rho, E, F, stats, rows, share, H, H_elements)
