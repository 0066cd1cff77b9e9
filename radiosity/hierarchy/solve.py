"""Hierarchical radiosity: iterate refine → solve over element links (Hanrahan, Salzman and
Aupperle 1991), without clustering.

Roots are the scene's patches cut to ``max_patch_area`` (default :data:`ROOT_AREA_SCALE` times the
uniform default, so few roots and few initial links). Every facing pair of roots is linked; each
round solves B on the current links, then refines every link whose oracle
(:func:`radiosity.hierarchy.links.link_error`: ρ_r·B_s·spread of the point-to-element terms over
r's sample points) exceeds ``error`` × the mean radiosity of the non-emitting leaves, down to
``min_area``. The solve gathers over links (G_e = Σ F·B_s at the level of the link) and
push–pulls: a leaf's B is E + ρ·H + ρ·(G of it and all its ancestors), an inner element's the
mean of its four (congruent) children's. H is the punctual lights' direct irradiance at each
element's sample points (:func:`radiosity.punctual.punctual_irradiance`), as in the uniform solve.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from raytrace.accel.accel import Accel
from raytrace.scene.loading import load_scene

from radiosity import patches as patches_mod
from radiosity.form_factors import ScenePatches, scene_patches
from radiosity.hierarchy.elements import Elements
from radiosity.hierarchy.links import Links, evaluate, facing_pairs, link_error, receiver_variation, refine
from radiosity.openness import buried
from radiosity.pipeline import check_emission
from radiosity.punctual import punctual_irradiance

#: default root size: this many times ``radiosity.patches.default_max_area`` (legs 4× as long)
ROOT_AREA_SCALE = 16.0
#: default smallest element: ``radiosity.patches.default_max_area`` over this (legs 1/4 as long)
MIN_AREA_SCALE = 16.0
#: default refinement threshold (``--error``): a link is refined when the radiosity it gathers
#: may vary over its receiver by more than this share of the mean radiosity of the lit surfaces
DEFAULT_ERROR = 0.01
#: an element whose gathered radiosity varies over it by more than this × ``error`` × the mean
#: radiosity has its larger links refined (:func:`radiosity.hierarchy.links.receiver_variation`).
#: 4 kept the furnace's leaves within −3 … +5 %, 8 within −5 … +10 % (mean absolute 1.0 and 1.6 %),
#: but the bake mesh's vertices gather their own light (``vertex_gather``), and on the classic box
#: 8 took 30 % less time for a slightly lower error of the bake alone
VARIATION_FACTOR = 8.0
#: default sample points per element (``--samples``): visibility rays per link. The classic box's
#: bake alone against the path tracer, at ``--error`` 0.01: 3.7 % with 4, 3.1 % with 8, 2.9 % with
#: 12 (1.3× the time of 8), 2.9 % with 16 (1.6×); fewer samples also bias the bake dark (the mean
#: 1.9 % low with 4, 1.1 % with 8, 0.9 % with 12)
DEFAULT_SAMPLES = 12
#: refinement stops after a round that refined fewer than this share of the links: the last rounds
#: refine a few dozen of ~10⁶ links each and change the bake little, while each pays the oracle
#: and a sweep over every link
MIN_REFINED_SHARE = 0.002
#: refine → solve rounds at most
MAX_ROUNDS = 16
#: the initial links (facing root pairs) at most: beyond, the roots are too many without clustering
MAX_ROOT_LINKS = 20_000_000
#: links at most (refinement stops after the round that passes it, with a note)
MAX_LINKS = 60_000_000


@dataclass
class HierarchicalSolution:
    """A hierarchical solve: its leaves as patches (``patches``: object, material and scene
    triangle of each leaf's root) with B, ρ, E (emitted exitance) and H per leaf, and the whole
    hierarchy (``elements``, ``links``) for the bake mesh and the wireframe."""
    patches: ScenePatches
    B: np.ndarray
    rho: np.ndarray
    E: np.ndarray
    H: np.ndarray
    row_sums: np.ndarray          # (leaves,) Σ F over the links of each leaf and its ancestors
    elements: Elements
    links: Links
    leaf_ids: np.ndarray          # (leaves,) element id of each leaf
    openness: np.ndarray          # (leaves,) share of each leaf not buried (radiosity.openness)
    stats: dict = field(default_factory=dict)
    element_B: np.ndarray | None = None   # (elements, 3) B of every element, inner ones included
    targets: np.ndarray | None = None     # (elements, samples, 3) the points the links' rays aim at
    F = None

    @property
    def radiance(self) -> np.ndarray:
        return self.B / np.pi

    @property
    def direct_punctual(self) -> np.ndarray:
        return self.rho * self.H


def gather(el: Elements, links: Links, B: np.ndarray) -> np.ndarray:
    """(N, 3) irradiance each element gathers over its own links, Σ F_rs·B_s."""
    G = np.zeros((el.count, 3))
    for c in range(3):
        G[:, c] = np.bincount(links.recv, weights=links.F * B[links.src, c], minlength=el.count)
    return G


def push_pull(el: Elements, levels, G: np.ndarray, unshot: np.ndarray, rho: np.ndarray,
              open_area: np.ndarray) -> np.ndarray:
    """(N, 3) B of every element: push the gathered irradiance down to the leaves (each adds its
    ancestors'), B = unshot + ρ·irradiance there, pull back up the means over the children's open
    areas (``open_area``: area × openness; B is the radiosity of an element's visible part, as
    the form factors to it are those of its visible part)."""
    down = G.copy()
    for ids in levels[1:]:
        down[ids] += down[el.parent[ids]]
    B = np.zeros_like(G)
    leaf = el.child < 0
    B[leaf] = unshot[leaf] + rho[leaf] * down[leaf]
    for ids in reversed(levels[:-1]):
        inner = ids[el.child[ids] >= 0]
        if len(inner):
            kids = el.children(inner)
            w = open_area[kids]                                    # (n, 4)
            tot = w.sum(axis=1)
            w = np.where(tot[:, None] > 0, w / np.where(tot > 0, tot, 1.0)[:, None], 0.25)
            B[inner] = (B[kids] * w[..., None]).sum(axis=1)
    return B


def _iterate(el, links, unshot, rho, B, tol, max_iters, open_area):
    """Jacobi sweeps of gather + push–pull from ``B`` until the change is within ``tol`` of the
    largest unshot exitance; returns ``(B, sweeps, residual)``."""
    levels = el.by_level()
    scale = max(float(unshot.max()), 1e-300)
    res, it = np.inf, 0
    for it in range(1, max_iters + 1):
        new = push_pull(el, levels, gather(el, links, B), unshot, rho, open_area)
        leaf = el.child < 0
        res = float(np.abs(new[leaf] - B[leaf]).max()) / scale
        B = new
        if res <= tol:
            break
    return B, it, res


def solve_hierarchical(scene, max_patch_area: float | None = None, error: float = DEFAULT_ERROR,
                       min_area: float | None = None, samples: int = DEFAULT_SAMPLES, tol: float = 1e-4,
                       max_iters: int = 10000, device=None, progress: bool = False, seed: int = 0,
                       objects=None, accel: Accel | None = None) -> HierarchicalSolution:
    """Solve ``scene``'s radiosity hierarchically (module docstring); stats: elements (leaves),
    element_nodes, links, levels, refinements, rounds, link_mib, min_area, error, and the keys of
    :func:`radiosity.solve` that apply (patches = elements, form_factor_s: the link kernels,
    solve_s, total_s, iterations, residual, converged, notes, warnings)."""
    t_start = time.perf_counter()
    if not error > 0:
        raise ValueError(f"--error {error!r}: must be > 0")
    if samples < 1:
        raise ValueError("samples must be at least 1")
    scene = load_scene(scene)
    check_emission(scene, objects)
    default = patches_mod.default_max_area(scene.flat()[0])
    root_area = max_patch_area or default * ROOT_AREA_SCALE
    min_area = float(min_area) if min_area is not None else default / MIN_AREA_SCALE
    if not min_area > 0:
        raise ValueError(f"--min-area {min_area!r}: must be > 0")
    roots = scene_patches(scene, root_area, objects)
    if roots.count * (roots.count - 1) > MAX_ROOT_LINKS:   # before the pairs' (roots × roots) table
        raise ValueError(_too_many_roots(roots.count, roots.count * (roots.count - 1)))
    el = Elements(roots)
    accel = accel or Accel(scene, device)
    mats = scene.materials
    rho_root = np.array([mats[m].kd for m in roots.material], np.float64).reshape(-1, 3)
    E_root = np.pi * np.array([mats[m].emission for m in roots.material], np.float64).reshape(-1, 3)
    recv, src = facing_pairs(el, np.arange(el.count))
    if len(recv) > MAX_ROOT_LINKS:
        raise ValueError(_too_many_roots(el.count, len(recv)))
    notes = []
    tgts = el.sample_points(np.arange(el.count), samples, seed)
    share, pts = _open(scene, accel, el, np.arange(el.count), tgts)
    H = punctual_irradiance(scene, accel, pts, el.normal, share)
    ff_s = time.perf_counter()
    links = evaluate(el, recv, src, pts, tgts, accel)
    ff_s = time.perf_counter() - ff_s
    say = (lambda msg: print(msg, file=sys.stderr)) if progress else (lambda msg: None)
    B = np.zeros((el.count, 3))
    refinements, rounds, sweeps, solve_s = 0, 0, 0, 0.0
    for rounds in range(1, MAX_ROUNDS + 1):
        rho, unshot = rho_root[el.root], E_root[el.root] + rho_root[el.root] * H
        t0 = time.perf_counter()
        B, it, res = _iterate(el, links, unshot, rho, B, max(tol, 1e-3), max_iters, el.area * share)
        solve_s += time.perf_counter() - t0
        sweeps += it
        leaf = el.leaves()
        lit = leaf[~(E_root[el.root[leaf]] > 0).any(axis=1)]
        w = el.area[lit]
        ref = float(((B[lit] * w[:, None]).sum(0) / max(w.sum(), 1e-300)).max()) if len(lit) else float(unshot.max())
        err = link_error(links, rho, B)
        flagged = receiver_variation(el, links, rho, B) > VARIATION_FACTOR * error * ref
        kept, (nr, ns), n_ref = refine(el, links, err, error * ref, min_area, flagged)
        say(f"hierarchical: round {rounds}: {len(leaf)} elements, {links.count} links, solve {it} sweeps "
            f"(change {res:.2g}), {n_ref} links refined")
        if n_ref == 0:
            break
        refinements += n_ref
        new = np.arange(len(pts), el.count)
        if len(new):
            t_new = el.sample_points(new, samples, seed)
            o_new, p_new = _open(scene, accel, el, new, t_new, share[el.parent[new]])
            tgts, pts = np.concatenate([tgts, t_new]), np.concatenate([pts, p_new])
            share = np.concatenate([share, o_new])
            H = np.concatenate([H, punctual_irradiance(scene, accel, p_new, el.normal[new], o_new)])
            B = np.concatenate([B, B[el.parent[new]]])   # children start from their parent's value
        t0 = time.perf_counter()
        links = Links.join([kept, evaluate(el, nr, ns, pts, tgts, accel)])
        ff_s += time.perf_counter() - t0
        if links.count > MAX_LINKS:
            notes.append(f"refinement stopped at {links.count} links (the cap is {MAX_LINKS})")
            break
        if n_ref < MIN_REFINED_SHARE * links.count:
            break
    else:
        notes.append(f"refinement stopped after {MAX_ROUNDS} rounds")
    rho, unshot = rho_root[el.root], E_root[el.root] + rho_root[el.root] * H
    t0 = time.perf_counter()
    B, it, res = _iterate(el, links, unshot, rho, B, tol, max_iters, el.area * share)
    solve_s += time.perf_counter() - t0
    sweeps += it
    say(f"hierarchical: final solve: {it} sweeps (change {res:.2g})")
    leaf = el.leaves()
    rows = push_pull_sum(el, np.bincount(links.recv, weights=links.F, minlength=el.count))[leaf]
    pt = leaf_patches(el, leaf)
    stats = {
        "method": "hierarchical", "patches": len(leaf), "elements": len(leaf), "element_nodes": el.count,
        "links": links.count, "levels": int(el.level.max()) + 1, "refinements": refinements, "rounds": rounds,
        "link_mib": links.nbytes / 2 ** 20, "error": error, "min_area": min_area, "max_patch_area": root_area,
        "roots": roots.count, "form_factors": "analytic", "samples": samples, "solver": "hierarchical",
        "tol": tol, "max_iters": max_iters, "form_factor_s": ff_s, "solve_s": solve_s, "iterations": sweeps,
        "residual": res, "converged": bool(res <= tol), "matrix": "links", "notes": notes, "warnings": [],
        "device": accel.device, "punctual_lights": sum(1 for lt in scene.lights if lt.kind != "area"),
    }
    stats["total_s"] = time.perf_counter() - t_start
    stats["buried_elements"] = int((share[leaf] == 0).sum())
    return HierarchicalSolution(pt, B[leaf], rho[leaf], E_root[el.root[leaf]], H[leaf], rows, el, links, leaf,
                                share[leaf], stats, B, tgts)


def _open(scene, accel, el: Elements, ids: np.ndarray, points: np.ndarray, parent_share=None):
    """``(openness (n,), points (n, s, 3))`` of elements ``ids``: the share of their sample
    ``points`` that are not buried (:func:`radiosity.openness.buried`: under another surface or
    sealed inside an object), and those points with each buried one replaced by an open one of the
    same element (cyclically; all kept where none is open). With ``parent_share`` (n,), only the
    children of partly buried parents are tested at every point, and those of open parents at
    their centroid (the full test where that is buried): the others of open parents count as open,
    those of buried ones as buried (the test casts a ring of rays from every point, and most
    elements are children of open ones). The centroid test finds the children of an open parent
    that lie over a lamp panel just below the ceiling, which counted as open and unlit darkened the
    vertices around the panel."""
    share = np.ones(len(ids)) if parent_share is None else (np.asarray(parent_share) > 0).astype(np.float64)
    out = points.copy()
    test = np.arange(len(ids)) if parent_share is None else np.flatnonzero((parent_share > 0) & (parent_share < 1))
    if parent_share is not None:
        # children of open parents: one test at the centroid, the full test where it is buried
        quick = np.flatnonzero(np.asarray(parent_share) >= 1)
        if len(quick):
            c = el.corners[ids[quick]].mean(axis=1)[:, None, :]
            hit = buried(scene, accel, c, el.normal[ids[quick]], el.size[ids[quick]])[:, 0]
            test = np.union1d(test, quick[hit])
    if len(test) == 0:
        return share, out
    b = buried(scene, accel, points[test], el.normal[ids[test]], el.size[ids[test]])
    share[test] = 1.0 - b.mean(axis=1)
    for t in np.flatnonzero((share[test] > 0) & (share[test] < 1)):
        i = test[t]
        ok = np.flatnonzero(~b[t])
        bad = np.flatnonzero(b[t])
        out[i, bad] = points[i, ok[np.arange(len(bad)) % len(ok)]]
    return share, out


def _too_many_roots(roots: int, links: int) -> str:
    return (f"{roots} root elements give up to {links} initial links, more than {MAX_ROOT_LINKS}: hierarchical "
            "radiosity without clustering needs few roots (a larger --max-patch-area, a coarser mesh, or "
            "--method uniform)")


def push_pull_sum(el: Elements, per_element: np.ndarray) -> np.ndarray:
    """(N,) each element's value plus all its ancestors' (the push of :func:`push_pull`)."""
    down = np.asarray(per_element, np.float64).copy()
    for ids in el.by_level()[1:]:
        down[ids] += down[el.parent[ids]]
    return down


def leaf_patches(el: Elements, leaf: np.ndarray) -> ScenePatches:
    """The leaves as :class:`radiosity.form_factors.ScenePatches` (their roots' object, material
    and scene triangle)."""
    r = el.roots
    c = el.corners[leaf]
    return ScenePatches(corners=c, area=el.area[leaf], normal=el.normal[leaf], centroid=c.mean(axis=1),
                        object=r.object[el.root[leaf]], material=r.material[el.root[leaf]],
                        triangle=r.triangle[el.root[leaf]], max_area=r.max_area)
