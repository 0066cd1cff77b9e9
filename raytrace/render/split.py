"""Splitting a render: crops, tiles, animation frames, and the tasks a distributed engine runs.

* A **crop** (x0, y0, x1, y1), pixel bounds with x1 and y1 exclusive (pbrt's convention), renders
  those pixels with the samples they get in the whole image: the kernel seeds each pixel's
  samples from its index in the whole image (``y·width + x``), never from its place in the
  launch, so crops put together are bit-identical to the whole render. A crop's image is the
  crop's pixels (crop-sized, in any format :func:`raytrace.render.film.save_image` writes) and,
  next to each file written, ``FILE.crop.json`` (:func:`sidecar_path`) holds its bounds and the
  whole image's size: what ``raytrace merge`` reads to put the parts together.
* **Frames** ``"A:B"`` (or ``"A:B:STEP"``, a range or a list of ints) render frame i of the
  scene's camera path at time i / fps (:mod:`raytrace.scene.camera_path`) to ``out.format(i)``.
* **Tiles** (``tile`` pixels square) cut the crop (default: the whole image) into tasks; with a
  ``cluster`` the tasks (tiles × frames) run on the engine's workers
  (:func:`raytrace.parallel.engine_for`): the scene is sent to each worker once, and each worker
  builds the BVH and compiles the kernel once (both cached in the worker process).
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import time

import numpy as np

from raytrace import parallel
from raytrace.render import tile_order
from raytrace.render.film import write_json
from raytrace.scene.camera_path import camera_at

#: tile side (pixels) of a distributed render when ``tile`` is not given
DEFAULT_TILE = 64


def check_crop(crop, width: int, height: int) -> tuple[int, int, int, int]:
    """``crop`` (x0, y0, x1, y1; or "X0,Y0,X1,Y1") as ints inside the image, x0 < x1, y0 < y1
    (None: the whole image); a ValueError otherwise."""
    if crop is None:
        return 0, 0, width, height
    if isinstance(crop, str):
        crop = crop.split(",")
    try:
        x0, y0, x1, y1 = (int(c) for c in crop)
    except (TypeError, ValueError):
        raise ValueError(f"crop={crop!r} (--crop): expected X0,Y0,X1,Y1, four whole numbers") from None
    if not (0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height):
        raise ValueError(f"--crop {x0},{y0},{x1},{y1}: must satisfy 0 ≤ X0 < X1 ≤ {width} and 0 ≤ Y0 < Y1 ≤ {height} "
                         "(pixel bounds, X1 and Y1 exclusive)")
    return x0, y0, x1, y1


def parse_frames(frames) -> list[int]:
    """``frames`` ("A:B", "A:B:STEP", "N" for 0:N, a range or a list) as a non-empty list of frame numbers ≥ 0."""
    if isinstance(frames, str):
        parts = frames.split(":")
        try:
            nums = [int(p) for p in parts]
        except ValueError:
            raise ValueError(f"--frames {frames}: expected A:B (frames A to B−1), A:B:STEP or N") from None
        if len(nums) == 1:
            nums = [0, nums[0]]
        if len(nums) not in (2, 3) or (len(nums) == 3 and nums[2] < 1):
            raise ValueError(f"--frames {frames}: expected A:B (frames A to B−1), A:B:STEP or N")
        frames = range(*nums)
    out = [int(f) for f in frames]
    if not out or min(out) < 0:
        raise ValueError(f"frames={frames!r} (--frames): must name at least one frame, each ≥ 0")
    return out


def tiles(bounds, tile: int | None) -> list[tuple[int, int, int, int]]:
    """``bounds`` (x0, y0, x1, y1) cut into ``tile``-pixel squares, row by row (None: one piece)."""
    x0, y0, x1, y1 = bounds
    if tile is None:
        return [tuple(bounds)]
    if isinstance(tile, bool) or int(tile) != tile or tile < 1:
        raise ValueError(f"tile={tile!r} (--tile): must be a whole number ≥ 1")
    return [(x, y, min(x + tile, x1), min(y + tile, y1)) for y in range(y0, y1, tile) for x in range(x0, x1, tile)]


def sidecar_path(path) -> str:
    """Where a crop's bounds are written next to its image ``path``."""
    return os.fspath(path) + ".crop.json"


#: render settings whose PassSetup a process keeps for the scene it renders
KEPT_SETUPS = 4
#: this process's state of the scene it rendered last: ``scene key → {"scene": ..., "accel":
#: {device: Accel}, "setups": {settings: PassSetup}}`` (one scene at a time)
_worker_cache: dict = {}


def scene_key(scene) -> str:
    """A digest of ``scene``'s content (its dataclass fields, not its caches): the name under which
    an engine keeps the scene on its workers and each worker keeps the scene's BVH and tables."""
    fields = [getattr(scene, f.name) for f in dataclasses.fields(scene)]
    return hashlib.blake2b(pickle.dumps(fields, protocol=5), digest_size=16).hexdigest()


def render_task(shared: dict, task):
    """Render one ``task`` = (frame index, crop, camera, render_pass keywords) of the scene that
    ``shared`` holds (``key``, ``scene``, ``render_pass``; ``accel``, ``threads`` optional); runs
    on a worker (or here). Returns ((frame index, crop), the piece's RenderResult). The scene's BVH
    and each settings' :class:`raytrace.render.pass_setup.PassSetup` are made by the first piece
    in this process and kept for the next ones, of this render and of later renders of the scene."""
    frame, crop, cam, kwargs = task
    key = shared["key"]
    if key not in _worker_cache:
        _worker_cache.clear()
        _worker_cache[key] = {"scene": shared["scene"], "accel": {}, "setups": {}}
    state = _worker_cache[key]
    scene, device = state["scene"], kwargs["device"]
    if shared.get("accel") is not None:
        state["accel"].setdefault(device, shared["accel"])
    settings = repr(sorted(kwargs.items()))
    setup = state["setups"].get(settings)
    if cam is not scene.camera:
        scene = dataclasses.replace(scene, camera=cam)
    t0 = time.perf_counter()
    with parallel.using_threads(shared.get("threads")):
        res = shared["render_pass"](scene, **kwargs, accel=state["accel"].get(device), crop=crop, setup=setup)
    state["accel"].setdefault(device, res.setup.accel)
    state["setups"][settings] = res.setup
    while len(state["setups"]) > KEPT_SETUPS:   # the oldest settings' go first
        state["setups"].pop(next(iter(state["setups"])))
    res.__dict__.pop("setup", None)   # not sent back
    res.stats["task_s"] = time.perf_counter() - t0
    return (frame, crop), res


def render_split(req, pass_kwargs: dict, render_pass, finish, *, crop=None, frames=None, cluster=None, tile=None,
                 accel=None, progress=False, out=None, hdr=None, stats=None, exposure=None):
    """:func:`raytrace.render.host.render` with a crop, frames, tiles or a cluster: ``render_pass``
    renders a piece, ``finish`` adds the stats and writes the files (host's functions)."""
    t_start = time.perf_counter()
    scene = req.scene
    r = scene.render
    width = int(r["width"] if pass_kwargs["width"] is None else pass_kwargs["width"])
    height = int(r["height"] if pass_kwargs["height"] is None else pass_kwargs["height"])
    bounds = check_crop(crop, width, height)
    frame_list = parse_frames(frames) if frames is not None else None
    if frame_list is not None:
        for target in (out, hdr):
            if target is not None and os.fspath(target).format(0) == os.fspath(target).format(1):
                raise ValueError(f"{target}: with --frames the output is a pattern with the frame number in it, "
                                 "e.g. frame_{:04d}.png")
    if tile is None and cluster is not None and frame_list is None:
        tile = DEFAULT_TILE
    pieces = tiles(bounds, tile)
    cams = [scene.camera] if frame_list is None else [camera_at(scene.camera, f / scene.camera.fps) for f in frame_list]
    kwargs = {**pass_kwargs, "width": width, "height": height,
              "progress": progress and cluster is None and len(cams) * len(pieces) == 1}
    items = [(fi, p, cams[fi], kwargs) for fi in range(len(cams)) for p in pieces]
    key = scene_key(scene) if cluster is not None else "here"   # here the cache ends with the render
    shared = {"key": key, "scene": scene, "render_pass": render_pass}
    engine_info = None
    if cluster is None:
        shared["accel"] = accel
        try:
            results = [render_task(shared, it) for it in items]
        finally:
            _worker_cache.clear()
    else:
        engine = parallel.engine_for(cluster)
        shared["threads"] = 1  # one kernel thread per worker process (the engine's workers use one each)
        try:
            t0 = time.perf_counter()
            # the scene goes to each worker once for as long as the engine lives: a later render of
            # the same scene finds it there, with its BVH and kernel
            results = engine.map(render_task, shared, tile_order.costliest_first(items, scene, width, height), key=key)
            engine_info = {**engine.info(), "tasks": len(items), "tile": tile, "map_s": time.perf_counter() - t0}
        finally:
            if engine is not cluster:   # made here from a spec: this render's own
                engine.close()
    x0, y0, x1, y1 = bounds
    frame_stats, last = [], None
    for fi in range(len(cams)):
        mine = [(it, res.image, res.stats) for it, res in results if it[0] == fi]
        image = np.zeros((y1 - y0, x1 - x0, 3), np.float32)
        for (_, (a, b, c, d)), img, _ in mine:
            image[b - y0:d - y0, a - x0:c - x0] = img
        parts = [(it, getattr(res, "display", None)) for it, res in results if it[0] == fi]
        display = np.zeros_like(image) if all(p is not None for _, p in parts) else None
        if display is not None:
            for (_, (a, b, c, d)), disp in parts:
                display[b - y0:d - y0, a - x0:c - x0] = disp
        st = dict(mine[0][2])
        rays = {k: sum(m[2]["rays"][k] for m in mine) for k in st["rays"]}
        st.update(rays=rays, rays_total=sum(rays.values()), width=width, height=height,
                  trace_s=sum(m[2]["trace_s"] for m in mine), compile_s=max(m[2]["compile_s"] for m in mine),
                  build_s=max(m[2]["build_s"] for m in mine), time_s=time.perf_counter() - t_start)
        st["rays_per_s"] = st["rays_total"] / st["trace_s"] if st["trace_s"] > 0 else None
        render_s = sum(m[2].get("task_s", 0.0) for m in mine)
        st.pop("task_s", None)
        st.pop("crop", None)
        if crop is not None:
            st["crop"] = list(bounds)
        if len(pieces) > 1:
            st["tiles"] = len(pieces)
        if engine_info is not None:
            st["cluster"] = engine_info
        first = results[0][1]   # host's RenderResult, which this module cannot import
        result = type(first)(image, st, display, getattr(first, "display_exposure", 0.0))
        frame = None if frame_list is None else frame_list[fi]
        if frame is not None:
            st["frame"], st["time"], st["render_s"] = frame, frame / scene.camera.fps, render_s
        f_out = None if out is None else os.fspath(out).format(frame) if frame is not None else out
        f_hdr = None if hdr is None else os.fspath(hdr).format(frame) if frame is not None else hdr
        finish(result, req, out=f_out, hdr=f_hdr, stats=stats if frame_list is None else None, exposure=exposure)
        if crop is not None:
            for target in filter(None, (f_out, f_hdr)):
                write_json(sidecar_path(target), {"crop": list(bounds), "width": width, "height": height,
                                                  "exposure": result.stats["exposure"]})
        frame_stats.append({k: st[k] for k in ("frame", "time", "output", "render_s", "rays_total") if k in st})
        last = result
    if frame_list is not None:
        last.stats["frames"] = frame_stats
        if stats:
            write_json(stats, last.stats)
    return last

