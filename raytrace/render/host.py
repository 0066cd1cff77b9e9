"""The render pipeline in one function: scene → kernel plan → camera rays → trace and shade → image.

:func:`render` loads the scene, builds the BVH (:class:`raytrace.accel.accel.Accel`), chooses the effects
the scene needs (:mod:`raytrace.render.effects`), specialises the integrator kernel to them, runs it over
the image in chunks on every CPU core (one launch on CUDA) and returns the linear radiance image
with statistics.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from PIL import Image
import warp as wp

from raytrace.render import quality as quality_mod
from raytrace import numerics
from raytrace.accel.accel import Accel, init_warp
from raytrace.render.camera import camera_cone, camera_params
from raytrace.render.integrator import RAY_KINDS
from raytrace.parallel import chunk_size, launch_chunked, module_load_seconds, using_threads, worker_count
from raytrace.progress import Progress
from raytrace.render.pass_setup import PassSetup, make_setup, pass_settings
from raytrace.render.split import check_crop, render_split
from raytrace.render.film import (HDR_SUFFIXES, LDR_SUFFIXES, OutputBatch, check_output_paths, missing_writer, save_image,
                                  to_8bit, write_json)
from raytrace.scene.loading import load_scene
from raytrace.scene.model import DEFAULT_RENDER, RENDER_RANGES, Scene, with_shadow_samples
from raytrace.scene.schema import check_setting
from raytrace.limits import MAX_INTEGER


#: The most camera samples one CPU launch takes (about half a second of a core on the default
#: scene): a Ctrl-C ends the render once the running launches return, so at high spp the image is
#: cut into more launches than ``16 × threads``. Results never depend on the cut.
SAMPLES_PER_LAUNCH = 1 << 19


@dataclass
class RenderResult:
    image: np.ndarray                 # (height, width, 3) float32 linear radiance
    stats: dict = field(default_factory=dict)
    #: (height, width, 3) the mean of each sample's radiance × 2^display_exposure clamped to [0, 1]:
    #: what an 8-bit image at that exposure shows (None: clamp the mean instead)
    display: np.ndarray | None = None
    display_exposure: float = 0.0

    def _exposure(self, exposure):
        return float(self.stats.get("exposure", 0.0) if exposure is None else exposure)

    def display_at(self, exposure: float) -> np.ndarray | None:
        """The per-sample clamped display image when it was made at ``exposure``, else None."""
        return self.display if self.display is not None and exposure == self.display_exposure else None

    def save(self, path, exposure: float | None = None) -> None:
        """Write the image as ``raytrace render -o PATH`` does for that extension (``.png`` 8-bit
        sRGB after ``exposure`` stops, default the render's; ``.hdr``, ``.npy``, ``.exr`` linear),
        atomically."""
        missing = missing_writer(os.path.splitext(os.fspath(path))[1])
        if missing:
            raise ValueError(missing)
        e = self._exposure(exposure)
        save_image(os.fspath(path), self.image, e, self.display_at(e))

    def to_pil(self, exposure: float | None = None):
        """The display image (8-bit sRGB after ``exposure`` stops, default the render's) as a
        ``PIL.Image``."""
        e = self._exposure(exposure)
        return Image.fromarray(to_8bit(self.image, e, self.display_at(e)))


def render(scene, width: int | None = None, height: int | None = None, spp: int | None = None,
           max_depth: int | None = None, device: str | None = None, cutoff: float | None = None,
           seed: int = 0, effects: dict | None = None, progress: bool = False, accel: Accel | None = None,
           gather: int | None = None, *, out: str | None = None, hdr: str | None = None, stats: str | None = None,
           exposure: float | None = None, quality: str | None = None, time_budget: float | None = None,
           target_error: float | None = None, threads: int | None = None, light_samples: int | None = None,
           max_patch_area: float | None = None, form_factors: str | None = None,
           samples: int | None = None, crop=None, frames=None, cluster=None,
           tile: int | None = None, camera: str | int | None = None) -> RenderResult:
    """Render ``scene`` with the Whitted integrator; what ``raytrace render`` does (its options are
    these keywords, by the same names).

    Parameters
    ----------
    scene : Scene | str | dict
        Anything :func:`raytrace.load_scene` takes.
    width, height, spp, max_depth, cutoff : optional
        Image size in pixels, samples per pixel (stratified jitter when > 1), the deepest bounce
        of reflection/refraction (0 = local illumination only) and the throughput below which a
        secondary ray is not traced. Defaults: the scene's ``[render]`` table, else 512, 512, 4,
        5 and ``numerics.DEFAULT_CUTOFF``.
    gather : int, optional
        Final-gather rays per camera sample where the radiosity pass baked reflected light (0: no
        final gather, the bake of indirect light is drawn as it is). Default: the scene's
        ``[render] gather``, else 16.
    device : "cpu" | "cuda" | None
        Where the kernels run; None picks CUDA when available ("cuda" without one is a ValueError).
    seed : int
        Random seed of the pixel jitter.
    effects : dict effect → bool, optional
        Turn an effect on or off regardless of the plan (see :mod:`raytrace.render.effects`).
    progress : bool
        Print progress (and the quality choice) to stderr.
    out, hdr : str, optional
        Write the image to ``out`` (.png 8-bit sRGB; .hdr, .npy, .exr linear) and also the linear
        radiance to ``hdr``, each atomically (:func:`raytrace.render.film.save_image`).
    stats : str, optional
        Write the statistics as JSON to this path (atomically).
    exposure : float, optional
        Stops applied before display in the written files (default: the scene's ``[render]
        exposure``); the returned image stays linear.
    quality, time_budget, target_error : optional
        Choose spp, max_depth and the area lights' shadow samples from the measured curves
        (:mod:`raytrace.render.quality`): a preset "draft", "default" or "high", the most accurate
        settings predicted to finish in ``time_budget`` seconds, or the cheapest predicted to
        reach ``target_error``. Explicit ``spp`` and ``max_depth`` win; ``stats["quality"]``
        holds the choice.
    threads : int, optional
        CPU threads for this call (default: WARPLIGHT_THREADS, else every core;
        :func:`raytrace.parallel.worker_count`).
    light_samples : int, optional
        Shadow rays per area light at each shading point, for every area light (default: each
        light's ``samples``; wins over a quality choice).
    max_patch_area, form_factors, samples : optional
        The radiosity pass's settings (:func:`radiosity.render`, which takes the same keywords);
        here, where there is no radiosity pass, giving one is a ValueError.
    crop, frames, cluster, tile : optional
        Splitting a render (:mod:`raytrace.render.split`): ``crop=(x0, y0, x1, y1)`` renders those
        pixels only (x1, y1 exclusive) with the samples they get in the whole image, and writes a
        crop-sized image with a ``OUT.crop.json`` sidecar that ``raytrace merge`` reads;
        ``frames="A:B"`` (or a range) renders frames A…B−1 of the scene's camera path (frame i at
        time i / the camera's fps) to ``out.format(i)``; ``cluster`` ("local", "local:N",
        "tcp://HOST:PORT" or an engine object) runs the render's tiles (``tile`` pixels square,
        default 64; the whole frame per task with ``frames``) on a Dask cluster
        (:mod:`raytrace.tools.cluster`, which must be imported to accept a string).

    camera : str | int, optional
        A glTF scene's camera by name or index (default: its first; :func:`raytrace.load_scene`).
    Returns
    -------
    RenderResult
        ``image`` (height, width, 3) float32 linear radiance and ``stats`` (a JSON-ready dict;
        with ``scene``, ``output`` and ``exposure``: what ``--stats`` writes).
    """
    given = [k for k, v in (("max_patch_area", max_patch_area), ("form_factors", form_factors), ("samples", samples))
             if v is not None]
    if given:
        raise ValueError(f"{', '.join('--' + k.replace('_', '-') for k in given)}: a setting of the radiosity pass, "
                         "which this render does not run (turn it on with --effect radiosity=on, or call "
                         "radiosity.render)")
    with using_threads(threads), OutputBatch():   # the image, HDR and stats files: all or none
        req = prepare_render(scene, width=width, height=height, spp=spp, max_depth=max_depth, device=device, out=out,
                             hdr=hdr, stats=stats, quality=quality, time_budget=time_budget,
                             target_error=target_error, progress=progress, light_samples=light_samples, camera=camera,
                             cutoff=cutoff, exposure=exposure, seed=seed, gather=gather, tile=tile)
        if crop is None and frames is None and cluster is None and tile is None:
            result = render_pass(req.scene, width, height, req.spp, req.max_depth, device, cutoff, seed, effects,
                                 progress, accel, gather, exposure=exposure)
            return finish_render(result, req, out=out, hdr=hdr, stats=stats, exposure=exposure)
        pass_kwargs = dict(width=width, height=height, spp=req.spp, max_depth=req.max_depth, device=device,
                           cutoff=cutoff, seed=seed, effects=effects, gather=gather, exposure=exposure)
        return render_split(req, pass_kwargs, render_pass, finish_render, crop=crop, frames=frames, cluster=cluster,
                            tile=tile, accel=accel, progress=progress, out=out, hdr=hdr, stats=stats, exposure=exposure)


@dataclass
class RenderRequest:
    """A render's scene and sample settings after the quality choice (:func:`prepare_render`)."""
    scene: Scene                      # the scene to render (the choice's shadow samples applied)
    source: str                       # what the stats call the scene (its path)
    spp: int | None
    max_depth: int | None
    choice: dict | None               # the quality choice, None when none was asked for


def check_device(device: str | None):
    """A ValueError, before any work, when ``device`` is "cuda" and there is none."""
    if device not in (None, "cpu", "cuda") and not str(device).startswith("cuda:"):
        raise ValueError(f"device must be cpu or cuda, not {device!r}")
    if device is not None and device.startswith("cuda"):
        init_warp(device)
        if not wp.is_cuda_available():
            raise ValueError(f"--device {device}: no CUDA device is available here (no NVIDIA driver or GPU found; "
                             "use --device cpu)")


def check_image_paths(*paths):
    """A ValueError, before any work, for an output image of a type
    :func:`raytrace.render.film.save_image` cannot write, or whose optional writer is missing."""
    for target in filter(None, paths):
        ext = os.path.splitext(os.fspath(target))[1].lower()
        if ext not in LDR_SUFFIXES + HDR_SUFFIXES:
            raise ValueError(f"{target}: unsupported image type '{ext}' (use .png, .hdr, .npy or .exr)")
        missing = missing_writer(ext)
        if missing:
            raise ValueError(f"{target}: {missing}")


def check_sizes(**values):
    """A ValueError naming each of ``values`` (width, height, spp, ...) that is given but not ≥ 1."""
    bad = [k for k, v in values.items() if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float, np.number))
                                                             or not math.isfinite(v) or int(v) != v or v < 1)]
    if bad:
        shown = ", ".join(f"{k}={values[k]!r} (--{k.replace('_', '-')})" for k in bad)
        raise ValueError(f"{shown}: must be a whole number ≥ 1")


#: the ranges of the render's settings that are not ``[render]`` keys (lo, hi, integer, lo excluded)
SETTING_RANGES = {"seed": (-MAX_INTEGER, MAX_INTEGER, True, False), "light_samples": (1, 4096, True, False),
                  "tile": (1, 1 << 15, True, False), "time_budget": (0.0, math.inf, False, True),
                  "target_error": (0.0, math.inf, False, True)}


def check_settings(**values):
    """A ValueError for the first of ``values`` (given, not None) outside its range: the ``[render]``
    key's (``RENDER_RANGES``) or :data:`SETTING_RANGES`; a zero or negative count is
    :func:`check_sizes`'s error."""
    check_sizes(**{k: values[k] for k in ("width", "height", "spp", "light_samples") if k in values})
    for k, v in values.items():
        if k in RENDER_RANGES:
            lo, hi, integer = RENDER_RANGES[k]
            check_setting(f"{k} (--{k.replace('_', '-')})", v, lo, hi, integer)
        else:
            lo, hi, integer, lo_open = SETTING_RANGES[k]
            check_setting(f"{k} (--{k.replace('_', '-')})", v, lo, hi, integer, lo_open)


def prepare_render(scene, width=None, height=None, spp=None, max_depth=None, device=None, out=None, hdr=None,
                   quality=None, time_budget=None, target_error=None, progress=False,
                   light_samples=None, camera=None, stats=None, **settings) -> RenderRequest:
    """Check a render's arguments (``settings``: the other keywords to check, e.g. ``cutoff``,
    ``exposure``, ``seed``; :func:`check_settings`) and output paths and make its quality choice
    (before any kernel runs)."""
    check_settings(width=width, height=height, spp=spp, light_samples=light_samples, max_depth=max_depth,
                   time_budget=time_budget, target_error=target_error, **settings)
    source = os.fspath(scene) if isinstance(scene, (str, os.PathLike)) else None
    scene = load_scene(scene, camera=camera)
    check_image_paths(out, hdr)
    check_output_paths(out, hdr, stats)
    check_device(device)
    choice = None
    if quality_mod.requested(quality, time_budget, target_error):
        fixed = {k: v for k, v in (("spp", spp), ("max_depth", max_depth), ("shadow_samples", light_samples))
                 if v is not None}
        choice = quality_mod.choose_render(quality, time_budget, target_error, scene=scene, width=width,
                                           height=height, fixed=fixed)
        scene = quality_mod.apply_scene(scene, choice)
        spp = spp if spp is not None else choice["render_kwargs"].get("spp")
        max_depth = max_depth if max_depth is not None else choice["render_kwargs"].get("max_depth")
        if progress:
            print(quality_mod.summary(choice), file=sys.stderr)
    if light_samples is not None:
        scene = with_shadow_samples(scene, light_samples)
    return RenderRequest(scene, source or scene.source, spp, max_depth, choice)


def finish_render(result: RenderResult, req: RenderRequest, out=None, hdr=None, stats=None,
                  exposure=None) -> RenderResult:
    """Add the choice, scene, output and exposure to the stats, and write the files asked for."""
    s = result.stats
    if req.choice is not None:
        s["quality"] = req.choice
    exposure = req.scene.render["exposure"] if exposure is None else float(exposure)
    s["scene"], s["output"], s["exposure"] = req.source, (os.fspath(out) if out else None), exposure
    if out:
        save_image(out, result.image, exposure, result.display_at(exposure))
    if hdr:
        save_image(hdr, result.image, exposure, result.display_at(exposure))
    if stats:
        write_json(stats, s)
    return result


def render_pass(scene, width: int | None = None, height: int | None = None, spp: int | None = None,
                max_depth: int | None = None, device: str | None = None, cutoff: float | None = None,
                seed: int = 0, effects: dict | None = None, progress: bool = False, accel: Accel | None = None,
                gather: int | None = None, crop=None, setup: PassSetup | None = None,
                exposure: float | None = None) -> RenderResult:
    """One Whitted render of ``scene`` (:func:`render` without the choice and the files): the
    parameters are :func:`render`'s; with ``crop`` (x0, y0, x1, y1) the image is the crop's pixels.
    ``setup``: the :class:`raytrace.render.pass_setup.PassSetup` of these settings when the caller has
    one (a split render's pieces share it; only the camera of ``scene`` is then read); the result
    carries its own as ``result.setup``. ``exposure`` (default the scene's) is the one the display
    image is clamped at."""
    t_start = time.perf_counter()
    loads_start = module_load_seconds()
    init_warp()
    made = setup is None
    if made:
        scene = load_scene(scene)
        r = scene.render
        check_sizes(width=width, height=height, spp=spp)
        width = int(r["width"] if width is None else width)
        height = int(r["height"] if height is None else height)
        spp = int(r["spp"] if spp is None else spp)
        max_depth = int(r["max_depth"] if max_depth is None else max_depth)
        cutoff = float(r.get("cutoff", numerics.DEFAULT_CUTOFF) if cutoff is None else cutoff)
        gather = int(r.get("gather", DEFAULT_RENDER["gather"]) if gather is None else gather)
        if width < 1 or height < 1 or spp < 1 or max_depth < 0 or gather < 0:
            raise ValueError("width, height and spp must be ≥ 1, max_depth and gather ≥ 0")
        setup = make_setup(scene, width, height, spp, max_depth, cutoff, gather, seed, device, effects, accel)
    width, height, device, plan, accel = setup.width, setup.height, setup.device, setup.plan, setup.accel
    x0, y0, x1, y1 = check_crop(crop, width, height)
    cam = camera_params(scene.camera, width, height, accel.center, (x0, y0, x1, y1))
    exposure = float(setup.scene.render["exposure"] if exposure is None else exposure)
    settings = pass_settings(setup.settings, 2.0 ** exposure, *camera_cone(scene.camera, height, setup.spp))

    npix = (x1 - x0) * (y1 - y0)
    image = wp.zeros(npix, dtype=wp.vec3, device=device)
    display = wp.zeros(npix, dtype=wp.vec3, device=device)
    counts = wp.zeros((npix, len(RAY_KINDS)), dtype=wp.int32, device=device)
    on_cpu = not device.startswith("cuda")
    chunk = chunk_size(npix, 16 * worker_count(), 64, max(64, SAMPLES_PER_LAUNCH // setup.spp)) if on_cpu else npix
    stacks = setup.stacks(chunk)
    s = setup

    bar = Progress("render", npix, enabled=progress, unit=" px")

    def inputs(off, cnt):
        return [accel.bvh, accel.mesh, s.mats, s.tex, s.lights, cam, settings, off, stacks.get(), image, display, counts]

    t0 = time.perf_counter()
    launch_chunked(setup.kernel, npix, inputs, device, chunk=chunk, on_done=bar.update)
    wp.synchronize_device(device)
    trace_s = time.perf_counter() - t0
    bar.close()

    img = image.numpy().reshape(y1 - y0, x1 - x0, 3)
    rays = counts.numpy().sum(axis=0, dtype=np.int64)
    ray_counts = {k: int(rays[i]) for i, k in enumerate(RAY_KINDS)}
    total = sum(ray_counts.values())
    stats = {
        "time_s": time.perf_counter() - t_start,
        "compile_s": module_load_seconds() - loads_start,   # every kernel module load: BVH build, render
        "build_s": s.build_s if made else 0.0,
        "trace_s": trace_s,
        "width": width, "height": height, "spp": s.spp, "max_depth": s.max_depth, "cutoff": s.cutoff,
        "gather": s.gather, "device": device,
        "threads": worker_count() if on_cpu else 1,
        "triangles": s.scene.triangle_count,
        "rays": ray_counts,
        "rays_total": total,
        "rays_per_s": total / trace_s if trace_s > 0 else None,
        "effects": plan.to_json(),
        "warnings": plan.warnings,
    }
    if crop is not None:
        stats["crop"] = [x0, y0, x1, y1]
    result = RenderResult(img, stats, display.numpy().reshape(y1 - y0, x1 - x0, 3), exposure)
    result.setup = setup   # not a field: for a split render's next pieces (raytrace.render.split)
    return result
