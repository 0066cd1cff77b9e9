"""``radiosity.bake``: solve a scene's radiosity and write it as a vertex-coloured mesh.

:func:`bake` is what ``radiosity bake`` runs (its options are the keywords, by the same names):
the quality choice (:mod:`radiosity.quality`), the solve (:func:`radiosity.pipeline.solve`), the
vertex bake and the mesh files (:mod:`radiosity.vertex_bake`), the optional preview render and the
stats JSON. Every file is written atomically.
"""
from __future__ import annotations

import os
import sys
from dataclasses import replace

import numpy as np

from raytrace import limits
from raytrace.parallel import using_threads
from raytrace.render.film import OutputBatch, check_output_paths, write_json, written_path
from raytrace.render.host import check_device, check_image_paths, check_settings
from raytrace.render.host import render as render_image
from raytrace.scene.model import Scene
from raytrace.scene.loading import load_scene
from raytrace.scene.schema import check_setting

from radiosity import quality as quality_mod
from radiosity import gltf, vertex_bake
from radiosity.grouping import element_view
from radiosity.hierarchy.mesh import crack_free_triangles
from radiosity.hierarchy.vertex_gather import gather_vertices
from radiosity.hierarchy.solve import DEFAULT_ERROR, DEFAULT_SAMPLES, solve_hierarchical
from radiosity.pipeline import diffuse_objects, solve
from radiosity.wireframe import draw_wireframe

#: the bake's settings when neither the caller nor a quality choice gives them
DEFAULTS = {"samples": 4, "solver": "gauss-seidel", "tol": 1e-4}
MESH_SUFFIXES = (".glb", ".gltf", ".ply")
METHODS = ("uniform", "hierarchical")


def bake(scene, out, max_patch_area: float | None = None, form_factors: str = "analytic",
         samples: int | None = None, solver: str | None = None, tol: float | None = None, max_iters: int = 10000,
         matrix: str = "auto", exposure: float | None = None, tonemap: str = "clamp", preview: str | None = None,
         preview_size: int = 512, quality: str | None = None, time_budget: float | None = None,
         target_error: float | None = None, stats: str | None = None, device: str | None = None, seed: int = 0,
         progress: bool = False, threads: int | None = None, cluster=None, camera: str | int | None = None,
         method: str = "uniform", error: float | None = None, min_area: float | None = None,
         wireframe: bool = False) -> dict:
    """Bake ``scene``'s diffuse global illumination to per-vertex colours in ``out``.

    Parameters
    ----------
    scene : Scene | str | dict
        Anything :func:`raytrace.load_scene` takes.
    out : str
        The baked mesh, ``.glb``, ``.gltf`` or ``.ply``; an ``.npz`` with the linear radiance goes
        beside it (:func:`radiosity.vertex_bake.write_baked_mesh`). A glTF is in metres (from the
        scene's ``unit``), with linear ``COLOR_0`` (the display colours before their sRGB
        encoding), the radiance as ``_RADIANCE``, an unlit material, the scene's camera and these
        statistics in ``scenes[0].extras.warplight`` (:mod:`radiosity.gltf`). A glTF scene's bake
        keeps the file's nodes, each baked mesh in its node's local frame (:mod:`radiosity.gltf_nodes`).
    max_patch_area, form_factors, samples, solver, tol, max_iters, matrix, seed
        :func:`radiosity.solve`'s settings; ``samples``, ``solver`` and ``tol`` default to 4,
        "gauss-seidel" and 1e-4 unless a quality choice sets them.
    method : "uniform" | "hierarchical"
        Uniform patches (:func:`radiosity.solve`) or hierarchical radiosity with an adaptive mesh
        (:func:`radiosity.hierarchy.solve.solve_hierarchical`): ``max_patch_area`` is then the
        largest (root) element, default 16× the uniform default, and ``samples`` defaults to 8
        (``DEFAULT_SAMPLES``); ``form_factors``, ``solver``,
        ``matrix``, ``cluster`` and a quality choice are refused with it (``ValueError``).
    error : float, optional
        Hierarchical: the refinement threshold (default ``DEFAULT_ERROR``, 0.01): a link is
        refined while the radiosity it gathers may vary over its receiver by more than this share
        of the lit surfaces' mean radiosity.
    min_area : float, optional
        Hierarchical: the smallest element, scene units² (default the uniform default / 16).
    wireframe : bool
        Draw the bake's element edges over the preview (white, edges hidden by nearer surfaces
        left out).
    exposure : float, optional
        Stops applied to the vertex colours and the preview; default: the scene's ``[render]
        exposure``, as :func:`raytrace.render` does.
    tonemap : "clamp" | "reinhard"
        Display mapping of the vertex colours (:func:`radiosity.vertex_bake.to_display`).
    preview : str, optional
        Also render the baked mesh from the scene's camera to this image (``preview_size`` square,
        4 spp).
    quality, time_budget, target_error : optional
        Choose the patch size, samples, solver and tolerance from the measured curves
        (:mod:`radiosity.quality`); explicit ``max_patch_area``, ``samples``, ``solver`` and
        ``tol`` win. ``stats["quality"]`` holds the choice.
    stats : str, optional
        Also write the returned statistics as JSON to this path.
    device : "cpu" | "cuda" | None
        Where kernels run; None picks CUDA when available.
    progress : bool
        Print progress, the quality choice and the solve's notes to stderr.
    threads : int, optional
        CPU threads for this call (default: WARPLIGHT_THREADS, else every core;
        :func:`raytrace.parallel.worker_count`).
    cluster : optional
        Compute the form factors on a Dask cluster ("local:N", "tcp://HOST:PORT" with
        :mod:`raytrace.tools.cluster` imported, or an engine); the solve runs here
        (:func:`radiosity.solve`).

    Returns
    -------
    dict
        The solve's statistics (``converged``, ``residual``, ``iterations``, timings, energy
        figures: see :func:`radiosity.solve`) with ``output`` (the files written), ``baked_vertices``,
        ``exposure``, ``scene``, and ``preview`` and ``preview_s`` with a preview. An unconverged
        solve is still written (``converged`` False; ``radiosity bake`` exits 3).
    """
    with using_threads(threads), OutputBatch():   # the bake, its .npz, the preview and the stats: all or none
        return _bake(scene, out, max_patch_area, form_factors, samples, solver, tol, max_iters, matrix, exposure,
                     tonemap, preview, preview_size, quality, time_budget, target_error, stats, device, seed, progress,
                     cluster, camera, method, error, min_area, wireframe)


def _bake(scene, out, max_patch_area, form_factors, samples, solver, tol, max_iters, matrix, exposure, tonemap,
          preview, preview_size, quality, time_budget, target_error, stats, device, seed, progress,
          cluster=None, camera=None, method="uniform", error=None, min_area=None, wireframe=False) -> dict:
    source = os.fspath(scene) if isinstance(scene, (str, os.PathLike)) else None
    scene = load_scene(scene, camera=camera)
    out = os.fspath(out)
    if os.path.splitext(out)[1].lower() not in MESH_SUFFIXES:
        raise ValueError(f"{out}: the baked mesh must be .glb, .gltf or .ply")
    _check_settings(max_patch_area, samples, tol, max_iters, exposure, preview_size, seed, time_budget, target_error)
    check_image_paths(preview)
    if method not in METHODS:
        raise ValueError(f"--method {method!r}: use {' or '.join(METHODS)}")
    if method == "uniform" and (error is not None or min_area is not None):
        raise ValueError("--error and --min-area are settings of --method hierarchical")
    if method == "hierarchical":
        given = [flag for flag, on in (("--form-factors", form_factors != "analytic"), ("--solver", solver is not None),
                                       ("--matrix", matrix != "auto"), ("--cluster", cluster is not None),
                                       ("--quality/--time-budget/--target-error",
                                        quality_mod.requested(quality, time_budget, target_error))) if on]
        if given:
            raise ValueError(f"{', '.join(given)}: not settings of --method hierarchical")
    if wireframe and not (preview and preview.lower().endswith(".png")):
        raise ValueError("--wireframe draws over the preview: give --preview OUT.png too")
    check_output_paths(out, os.path.splitext(out)[0] + ".npz", preview, stats)
    check_device(device)
    unit = getattr(scene, "unit", "m") or "m"  # "" (the scene does not say): metres
    gltf.metres_per_unit(unit)  # an unknown unit fails here, before the solve
    fixed = {k: v for k, v in (("max_patch_area", max_patch_area), ("samples", samples), ("solver", solver),
                               ("tol", tol)) if v is not None}
    settings = {"max_patch_area": max_patch_area, **DEFAULTS}
    choice = None
    if quality_mod.requested(quality, time_budget, target_error):
        choice = quality_mod.choose_bake(quality, time_budget, target_error, scene=scene, fixed=fixed)
        settings.update({k: choice["solve_kwargs"][k] for k in settings if k in choice["solve_kwargs"]})
        if progress:
            print(quality_mod.summary(choice), file=sys.stderr)
    settings.update(fixed)
    if settings["samples"] < 1 or max_iters < 1 or settings["tol"] <= 0 or preview_size < 1:
        raise ValueError("--samples, --max-iters and --preview-size must be ≥ 1 and --tol > 0")
    exposure = scene.render["exposure"] if exposure is None else float(exposure)
    # mirrors and glass block light but take no part in the diffuse exchange (as in the two-pass render)
    if method == "hierarchical":
        sol = solve_hierarchical(scene, max_patch_area=settings["max_patch_area"],
                                 error=DEFAULT_ERROR if error is None else error, min_area=min_area,
                                 samples=DEFAULT_SAMPLES if samples is None else samples, tol=settings["tol"], max_iters=max_iters, device=device,
                                 progress=progress, seed=seed, objects=diffuse_objects(scene))
    else:
        sol = solve(scene, form_factors=form_factors, max_iters=max_iters, device=device, progress=progress,
                    matrix=matrix, seed=seed, objects=diffuse_objects(scene), cluster=cluster, **settings)
    pt, st = sol.patches, sol.stats
    st.setdefault("method", method)
    if progress:
        for note in st["notes"]:
            print(f"radiosity: {note}", file=sys.stderr)
    if choice is not None:
        st["quality"] = choice
    verts, faces, values = bake_mesh(scene, sol)
    colors = vertex_bake.to_display(values, exposure=exposure, tonemap=tonemap)
    st["baked_vertices"] = int(len(verts))
    st["exposure"], st["scene"] = exposure, source or scene.source
    st["tonemap"] = tonemap
    name = os.path.splitext(os.path.basename(st["scene"]))[0] if st["scene"] else "bake"
    written = vertex_bake.write_baked_mesh(
        out, verts, faces, values, colors, vertex_bake.display_linear(values, exposure, tonemap), unit=unit,
        camera=scene.camera, aspect=scene.render["width"] / scene.render["height"], name=name,
        extras=_gltf_extras(st, tonemap), nodes=getattr(scene, "nodes", None), face_object=element_view(pt)[0].object,
        object_names=[o.name for o in scene.objects])
    st["output"] = [str(w) for w in written]
    if preview:
        shown = preview_scene(scene, written_path(out))   # the mesh as written, before the batch renames it
        res = render_image(shown, width=preview_size, height=preview_size, spp=4, device=device,
                           seed=seed, progress=progress, out=preview, exposure=exposure)
        st["preview"] = os.fspath(preview)
        st["preview_s"] = res.stats["time_s"]
        if wireframe:
            draw_wireframe(preview, scene, element_view(pt)[0].corners, preview_size)
    if stats:
        write_json(stats, st)
    return st


def bake_mesh(scene: Scene, sol):
    """``(vertices, faces, vertex radiance)`` of a solution's bake: its patches averaged into their
    corners by :func:`radiosity.vertex_bake.bake_vertices`, with vertices split between objects,
    materials and creases; or a hierarchical solve's leaves, T-vertices resolved by
    :func:`radiosity.hierarchy.mesh.crack_free_triangles`, each vertex's value gathered at it over
    its leaf's links (:func:`radiosity.hierarchy.vertex_gather.gather_vertices`)."""
    pt = sol.patches
    groups = pt.object * (len(scene.materials) + 1) + pt.material
    weights = vertex_bake.vertex_weights(sol)
    if getattr(sol, "elements", None) is None:
        # a merged patch (radiosity.grouping) is drawn as its triangles, each with its value
        el, groups, weights, share = element_view(pt, groups, weights)
        return vertex_bake.bake_vertices(el.corners, sol.element_radiance, groups, el.normal, weights * share)
    tris, leaf = crack_free_triangles(pt.corners, groups)
    part = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    w = part / np.maximum(pt.area[leaf], 1e-300) * weights[leaf]
    verts, faces, values = vertex_bake.bake_vertices(tris, sol.radiance[leaf], groups[leaf], pt.normal[leaf], w)
    return verts, faces, gather_vertices(scene, sol, verts, faces, leaf, values)


def _check_settings(max_patch_area, samples, tol, max_iters, exposure, preview_size, seed, time_budget, target_error):
    """A ValueError, before any work, for a setting out of its range (the preview's image budget too)."""
    check_setting("max_patch_area (--max-patch-area)", max_patch_area, 0.0, limits.FLOAT32_MAX, lo_open=True)
    check_setting("tol (--tol)", tol, 0.0, 1.0, lo_open=True)
    for name, v in (("samples", samples), ("max_iters", max_iters), ("preview_size", preview_size)):
        check_setting(f"{name} (--{name.replace('_', '-')})", v, 1, limits.MAX_INTEGER, integer=True)
    check_settings(exposure=exposure, seed=seed, time_budget=time_budget, target_error=target_error)
    limits.check_memory(preview_size ** 2 * limits.BYTES_PER_PIXEL,
                        f"preview_size: {preview_size} × {preview_size} = {limits.count(preview_size ** 2)} pixels")


def _gltf_extras(st: dict, tonemap: str) -> dict:
    """The statistics a glTF carries in ``scenes[0].extras.warplight`` (the viewer's legend)."""
    keys = ("patches", "method", "elements", "links", "levels", "refinements", "link_mib", "solver",
            "iterations", "residual", "converged", "tol", "form_factors", "matrix",
            "form_factor_s", "solve_s", "total_s", "baked_vertices", "exposure", "scene")
    out = {k: st[k] for k in keys if k in st and isinstance(st[k], (int, float, str, bool))}
    out["tonemap"] = tonemap
    out["radiance_attribute"] = "_RADIANCE"
    return out


def preview_scene(scene: Scene, mesh_path: str) -> Scene:
    """A scene showing the baked mesh at ``mesh_path`` (radiance per vertex, Gouraud) from
    ``scene``'s camera, with ``scene``'s mirrors and glass (which take no part in the bake) as
    they are, unlit, so they reflect and refract the bake as the two-pass render's do. A glTF
    bake is in metres: the object scales it back to the scene's units (by the ``mesh_scale`` its
    ``.npz`` records), so the scene's camera sees it as baked."""
    c = scene.camera
    cam = {"type": c.kind, "position": c.position.tolist(), "look_at": c.look_at.tolist(), "up": c.up.tolist()}
    if c.kind == "perspective":
        cam["fov"] = c.fov_deg
    else:
        cam["view_height"] = c.view_height
    obj = {"name": "bake", "type": "mesh", "file": os.path.abspath(mesh_path), "material": "baked", "baked": True}
    scale = vertex_bake.baked_mesh_scale(mesh_path)
    if scale != 1.0:
        obj["transforms"] = [{"scale": 1.0 / scale}]
    shown = load_scene({
        "camera": cam, "materials": {"baked": {"kd": 0.0}},
        "objects": [obj],
    })
    keep = [o for i, o in enumerate(scene.objects) if i not in set(diffuse_objects(scene))]
    if not keep:
        return shown
    used = sorted({o.material for o in keep})
    index = {m: len(shown.materials) + k for k, m in enumerate(used)}
    return replace(shown, materials=shown.materials + [scene.materials[m] for m in used],
                   objects=shown.objects + [replace(o, material=index[o.material]) for o in keep],
                   textures=scene.textures)
