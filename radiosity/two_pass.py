"""The two-pass render (effect ``radiosity``): a radiosity solve, then the Whitted render of its bake.

:func:`render` is what ``raytrace render --effect radiosity=on`` runs.

The scene's radiosity is solved (``radiosity.solve``) and every diffuse object (no k_r, no k_t)
carries its bake; mirrors and glass block light in the exchange but take no part in it (they
neither reflect nor emit diffusely there). The bake stays on the object's own triangles: values at
the grid points of each face's patches (``Object.bake_grid``), which the renderer interpolates
where a ray lands (``raytrace.render.bake_lookup``). What it holds (``Object.bake``):

* ``all``: (B − ρ·H)/π (emission and all interreflection), drawn in place of emission and
  ambient; the direct Phong light of point, spot and directional lights adds per pixel (the solve
  interreflects their light, B = E + ρ·H + ρ·F·B, ``radiosity.pipeline``; the bake leaves out
  their first bounce ρ·H, which the renderer draws with its per-pixel shadows);
* ``indirect`` (``baked_scene(split=True)``, every emitter an area light): emission + indirect
  light, (B − ρ·F·E − ρ·H)/π; the area and punctual lights add the direct light per pixel, so
  shadows and falloff keep per-pixel detail;
* ``reflected`` (``gather=True``; what ``raytrace render`` uses with ``gather`` > 0): the indirect
  reflected light, for a final gather per pixel.

So the two-pass render is, pixel by pixel, the plain render less its ambient term plus indirect
light ≥ 0 (``tests/radiosity/test_convention.py``): the first bounce is k_d/π × irradiance in both.

Against a path tracer on the classic Cornell box (docs/performance.md): 7.7 % relative RMSE for
the bake alone, 2.8 % split, 1.3 % with the final gather, at the default patch size.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from radiosity import vertex_bake
from radiosity.grouping import element_view
from radiosity.pipeline import diffuse_objects, solve
from raytrace.accel.accel import Accel, default_device
from raytrace.parallel import module_load_seconds, using_threads
from raytrace.render.film import OutputBatch, write_json
from raytrace.render.host import RenderResult, finish_render, prepare_render, render_pass
from raytrace.render.split import render_split
from raytrace.scene.model import DEFAULT_RENDER, Object, Scene


#: Form-factor sample points per patch of the radiosity pass when it bakes for a final gather.
GATHER_FF_SAMPLES = 2


def emitters_without_area_light(scene: Scene) -> list[str]:
    """Names of the emissive objects that no area light samples (a split bake needs none)."""
    lit = {x.object for x in scene.lights if x.kind == "area"}
    return sorted(o.name for o in scene.objects
                  if np.any(scene.materials[o.material].emission > 0) and o.name not in lit)


def baked_scene(scene: Scene, sol, direct: bool = True, split: bool = False, gather: bool = False) -> Scene:
    """``scene`` with each object that has patches in ``sol`` replaced by its bake.

    ``direct=False`` drops the lights (the bake alone, B/π: what ``radiosity bake --preview`` shows);
    with them on, the punctual lights' first bounce ρ·H is left to the renderer in every mode.
    ``split=True`` bakes emission + indirect light only, (B − ρ·F·E)/π, and leaves the first
    bounce from emitters to the renderer's area lights (sampled per pixel, so shadows and falloff
    keep their detail); every emissive object must then be an area light.
    ``gather=True`` (a split as well) bakes the indirect reflected light ρ·F·(B − E)/π instead: the
    renderer adds emission and the area lights' direct light per pixel, and the indirect light by
    final gather: k_d · the mean, over cosine-distributed rays (the render's ``gather`` per camera
    sample), of the light reflected where they land, that point's direct light (one sample of
    each area light) plus the bake there. The bake's patch-sized errors then reach the image only
    after two bounces, and through that average.
    """
    pt = sol.patches
    punctual = sol.direct_punctual                       # ρ·H: drawn per pixel while the lights are on
    radiance = (sol.B - punctual) / np.pi if direct else sol.radiance
    kind = "all"
    if split or gather:
        unlit = emitters_without_area_light(scene)
        if not direct or unlit:
            raise ValueError("a split bake needs direct light on and every emissive object an area light "
                             f"(not: {', '.join(unlit) or 'direct is off'})")
        # the first bounce: ρ·F·E from the emitters, ρ·H from point, spot and directional lights
        first = sol.rho * (sol.F @ sol.E) + punctual
        if gather:
            radiance, kind = (sol.B - sol.E - first) / np.pi, "reflected"
        else:
            radiance, kind = (sol.B - first) / np.pi, "indirect"   # E + ρ·F·(B − E)
    # a merged patch (radiosity.grouping) is baked onto its triangles, each with its patch's values
    pt, radiance, first, weights, share = element_view(pt, radiance, first if kind == "reflected" else radiance,
                                                       vertex_bake.vertex_weights(sol))
    weights = weights * share
    if not direct:   # the bake alone: each triangle keeps its own first bounce of the punctual lights
        radiance = getattr(sol, "element_radiance", radiance)
    first_face = np.cumsum([0] + [len(o.faces) for o in scene.objects])
    objects = []
    for oi, o in enumerate(scene.objects):
        sel = pt.object == oi
        if not sel.any():
            objects.append(o)
            continue
        # patch values averaged into the patches' corners (bake_vertices; a reflected-light bake
        # carries its direct part beside it), then laid out on each face's patch grid: the
        # renderer traces the object's own triangles and looks the grid up
        vals = radiance[sel] if kind != "reflected" else np.hstack([radiance[sel], first[sel] / np.pi])
        _, vid, values = vertex_bake.bake_vertices(pt.corners[sel], vals, np.zeros(sel.sum(), int), pt.normal[sel],
                                            weights[sel])
        k, grids = patch_grids(o, pt.triangle[sel] - first_face[oi], pt.corners[sel], vid,
                               [values[:, c:c + 3] for c in range(0, values.shape[1], 3)])
        objects.append(replace(o, bake=kind, bake_grid=k, bake_values=grids[0],
                               bake_direct=grids[1] if len(grids) > 1 else None))
    # replace() keeps every other field (textures, unit, warnings, cameras): the materials index
    # the scene's texture list, and a rebuilt Scene without it sent the kernel out of bounds
    return replace(scene, lights=scene.lights if direct else [], objects=objects,
                   effects={k: v for k, v in scene.effects.items() if k != "radiosity"})


def patch_grids(o: Object, face, corners, vid, fields):
    """(k per face (F,), per field (G, 3) values at the grid points): the grid layout of
    ``Object.bake_grid`` for an object whose patches (``corners`` (P, 3, 3), cut from the object's
    faces ``face`` (P,) on ``radiosity.patches``' barycentric grid) carry per-corner vertex ids
    ``vid`` (P, 3) into each of ``fields`` (V, 3)."""
    n_faces = len(o.faces)
    k = np.rint(np.sqrt(np.bincount(face, minlength=n_faces))).astype(np.int64)
    size = np.where(k > 0, (k + 1) * (k + 2) // 2, 0)
    start = np.concatenate([[0], np.cumsum(size)[:-1]])
    tri = o.vertices[o.faces[face]]                      # (P, 3, 3) each patch's face
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    d = corners - tri[:, :1]                             # (P, 3 corners, 3)
    g11, g12, g22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    r1, r2 = np.einsum("pcd,pd->pc", d, e1), np.einsum("pcd,pd->pc", d, e2)
    det = (g11 * g22 - g12 ** 2)[:, None]
    kk = k[face][:, None]
    i = np.rint((g22[:, None] * r1 - g12[:, None] * r2) / det * kk).astype(np.int64)
    j = np.rint((g11[:, None] * r2 - g12[:, None] * r1) / det * kk).astype(np.int64)
    point = start[face][:, None] + i * (kk + 1) - i * (i - 1) // 2 + j
    out = []
    for values in fields:
        grid = np.zeros((int(size.sum()), 3))
        grid[point.ravel()] = np.asarray(values)[vid.ravel()]
        out.append(grid)
    return k, out


def with_radiosity(scene: Scene, device=None, progress=False, gather: int = 16, max_patch_area: float | None = None,
                   form_factors: str | None = None, samples: int | None = None):
    """(a copy of ``scene`` with diffuse objects replaced by their bakes, the solve's stats).

    When every emitter is an area light the bake leaves the direct light to the renderer, and with
    ``gather`` > 0 it holds the reflected light for the final gather (``baked_scene``).
    ``max_patch_area``, ``form_factors`` and ``samples`` go to the solve (None: its defaults, and
    ``GATHER_FF_SAMPLES`` sample points when the bake is gathered)."""

    diffuse = diffuse_objects(scene)
    # every emitter an area light: the bake carries indirect light only, direct light stays per pixel
    split = not emitters_without_area_light(scene)
    gathered = split and gather > 0
    # the final gather takes the bake's errors two bounces away: 2 form-factor samples serve as
    # well as the default 4 there (classic box against a path tracer: 1.22 against 1.23 % at 2,188
    # patches, 1.34 against 1.35 % at 1,244), for 40 % less bake time
    if samples is None and gathered:
        samples = GATHER_FF_SAMPLES
    given = {k: v for k, v in (("max_patch_area", max_patch_area), ("form_factors", form_factors),
                               ("samples", samples)) if v is not None}
    sol = solve(scene, device=device, progress=progress, objects=diffuse, **given)
    stats = {k: sol.stats[k] for k in ("patches", "max_patch_area", "form_factors", "samples", "form_factor_s",
                                       "solve_s", "total_s", "iterations", "residual", "converged")}
    if gathered:
        stats["bake"] = (f"indirect reflected light, gathered per pixel ({gather} rays per camera sample); "
                         "emission, direct light and the gather's first bounce per pixel")
    elif split:
        stats["bake"] = "emission + indirect light; direct light from the area, point, spot and directional lights per pixel"
    else:
        stats["bake"] = ("all light but the first bounce of point, spot and directional lights, drawn per pixel "
                          "(some emitter is not an area light)")
    return baked_scene(scene, sol, split=split, gather=gathered), stats


def render(scene, width: int | None = None, height: int | None = None, spp: int | None = None,
           max_depth: int | None = None, device: str | None = None, cutoff: float | None = None,
           seed: int = 0, effects: dict | None = None, progress: bool = False, accel: Accel | None = None,
           gather: int | None = None, *, out: str | None = None, hdr: str | None = None, stats: str | None = None,
           exposure: float | None = None, quality: str | None = None, time_budget: float | None = None,
           target_error: float | None = None, threads: int | None = None, light_samples: int | None = None,
           max_patch_area: float | None = None, form_factors: str | None = None,
           samples: int | None = None, crop=None, frames=None, cluster=None,
           tile: int | None = None, camera: str | int | None = None) -> RenderResult:
    """Render ``scene`` with indirect diffuse light: solve its radiosity, then render the bake.

    Takes :func:`raytrace.render`'s keywords, with the same meaning (``effects`` may name
    ``radiosity``; it is on here whatever it says; ``accel`` is the render's, the solve builds its
    own; a quality choice is made on ``scene`` by the render curves). The stats carry the solve's
    under ``radiosity``.

    ``max_patch_area``, ``form_factors`` and ``samples`` are the solve's (:func:`radiosity.solve`;
    ``radiosity bake``'s options of the same names; default: its default patch size, "analytic",
    and 4 sample points per patch, 2 when the render gathers the bake). ``light_samples`` (shadow
    rays per area light) is the render's, as in :func:`raytrace.render`; so are ``crop``,
    ``frames``, ``cluster`` and ``tile`` (the solve runs here, once; the render of its bake is split).
    """
    t_start = time.perf_counter()
    loads_start = module_load_seconds()
    if samples is not None and (isinstance(samples, bool) or int(samples) != samples or samples < 1):
        raise ValueError(f"--samples {samples!r}: must be a whole number ≥ 1")
    if max_patch_area is not None and not max_patch_area > 0:
        raise ValueError(f"--max-patch-area {max_patch_area!r}: must be > 0")
    if form_factors not in (None, "analytic", "montecarlo"):
        raise ValueError(f"--form-factors {form_factors!r}: expected analytic or montecarlo")
    with using_threads(threads), OutputBatch():   # the image, HDR and stats files: all or none
        req = prepare_render(scene, width=width, height=height, spp=spp, max_depth=max_depth, device=device, out=out,
                             hdr=hdr, stats=stats, quality=quality, time_budget=time_budget,
                             target_error=target_error, progress=progress, light_samples=light_samples, camera=camera,
                             cutoff=cutoff, exposure=exposure, seed=seed, gather=gather, tile=tile)
        device = device or default_device()
        n_gather = int(req.scene.render.get("gather", DEFAULT_RENDER["gather"]) if gather is None else gather)
        baked, solve_stats = with_radiosity(req.scene, device=device, progress=progress, gather=n_gather,
                                            max_patch_area=max_patch_area, form_factors=form_factors, samples=samples)
        forced = {k: v for k, v in (effects or {}).items() if k != "radiosity"}
        if crop is not None or frames is not None or cluster is not None or tile is not None:
            kw = dict(width=width, height=height, spp=req.spp, max_depth=req.max_depth, device=device, cutoff=cutoff,
                      seed=seed, effects=forced, gather=gather, exposure=exposure)
            result = render_split(replace(req, scene=baked), kw, render_pass, finish_render, crop=crop,
                                  frames=frames, cluster=cluster, tile=tile, accel=accel, progress=progress, out=out,
                                  hdr=hdr, stats=None, exposure=exposure)
            result.stats["effects"]["radiosity"] = {"on": True, "reason": "indirect diffuse light requested",
                                                    "forced": True}
            result.stats["radiosity"] = solve_stats
            if stats:
                write_json(stats, result.stats)
            return result
        result = render_pass(baked, width, height, req.spp, req.max_depth, device, cutoff, seed, forced, progress,
                             accel, gather, exposure=exposure)
        result.stats["effects"]["radiosity"] = {"on": True, "reason": "indirect diffuse light requested",
                                                "forced": True}
        result.stats["radiosity"] = solve_stats
        result.stats["time_s"] = time.perf_counter() - t_start
        result.stats["compile_s"] = module_load_seconds() - loads_start   # the solve's modules too
        return finish_render(result, req, out=out, hdr=hdr, stats=stats, exposure=exposure)
