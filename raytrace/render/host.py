"""The render pipeline in one function: scene → kernel plan → camera rays → trace and shade → image.

:func:`render` loads the scene, builds the BVH (:class:`raytrace.accel.accel.Accel`), chooses the effects
the scene needs (:mod:`raytrace.render.effects`), specialises the integrator kernel to them, runs it over
the image in chunks on every CPU core (one launch on CUDA) and returns the linear radiance image
with statistics.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from raytrace.render import effects as effects_mod
from raytrace import numerics
from raytrace.accel.accel import Accel, init_warp
from raytrace.render.camera import camera_params
from raytrace.render.integrator import RAY_KINDS, RayStack, RenderSettings, make_render_kernel
from raytrace.parallel import chunk_size, launch_chunked, load_kernel, worker_count
from raytrace.progress import Progress
from raytrace.scene.model import DEFAULT_RENDER, load_scene
from raytrace.render.device_scene import lights_table, materials_table, texture_table


@dataclass
class RenderResult:
    image: np.ndarray                 # (height, width, 3) float32 linear radiance
    stats: dict = field(default_factory=dict)


def render(scene, width: int | None = None, height: int | None = None, spp: int | None = None,
           max_depth: int | None = None, device: str | None = None, cutoff: float | None = None,
           seed: int = 0, effects: dict | None = None, progress: bool = False, accel: Accel | None = None,
           gather: int | None = None):
    """Render ``scene`` with the Whitted integrator.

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
        Where the kernels run; None picks CUDA when available.
    effects : dict effect → bool, optional
        Turn an effect on or off regardless of the plan (see :mod:`raytrace.render.effects`).
    progress : bool
        Print progress to stderr.

    Returns
    -------
    RenderResult
        ``image`` (height, width, 3) float32 linear radiance and ``stats`` (a JSON-ready dict).
    """
    t_start = time.perf_counter()
    init_warp()
    scene = load_scene(scene)
    r = scene.render
    width = int(width or r["width"])
    height = int(height or r["height"])
    spp = int(spp or r["spp"])
    max_depth = int(r["max_depth"] if max_depth is None else max_depth)
    cutoff = float(r.get("cutoff", numerics.DEFAULT_CUTOFF) if cutoff is None else cutoff)
    gather = int(r.get("gather", DEFAULT_RENDER["gather"]) if gather is None else gather)
    if width < 1 or height < 1 or spp < 1 or max_depth < 0 or gather < 0:
        raise ValueError("width, height and spp must be ≥ 1, max_depth and gather ≥ 0")

    t0 = time.perf_counter()
    accel = accel or Accel(scene, device)
    device = accel.device
    build_s = time.perf_counter() - t0

    plan = effects_mod.plan(scene, spp, max_depth, cutoff, effects)
    for w in plan.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if plan.decisions["radiosity"].on:
        raise ValueError("the radiosity effect is a two-pass render (a radiosity solve, then this render): "
                         "call radiosity.render(scene, ...), which `raytrace render --effect radiosity=on` uses")
    kernel = make_render_kernel(plan.effects())

    compile_s = load_kernel(kernel, device)

    st = RenderSettings()
    st.spp, st.max_depth, st.cutoff, st.seed = spp, plan.depth, cutoff, seed
    st.ambient = wp.vec3(*scene.ambient.astype(np.float32))
    st.background = wp.vec3(*scene.background.astype(np.float32))
    env = scene.environment if scene.environment is not None else np.zeros((1, 1, 3))
    st.environment = wp.array(env.astype(np.float32), dtype=wp.vec3, device=device)
    st.offset_scale = accel.extent
    st.exposure_scale = 1.0
    st.gather = gather
    st.gather_near = gather_near_distance(scene)
    mats = materials_table(scene, device)
    tex = texture_table(scene.textures, device)
    lights = lights_table(scene, accel.center, device, plan.occludable)
    cam = camera_params(scene.camera, width, height, accel.center)

    npix = width * height
    image = wp.zeros(npix, dtype=wp.vec3, device=device)
    counts = wp.zeros((npix, len(RAY_KINDS)), dtype=wp.int32, device=device)
    depth_slots = plan.depth + 2
    on_cpu = not device.startswith("cuda")
    chunk = chunk_size(npix, 16 * worker_count(), 64) if on_cpu else npix
    stacks = _StackPool(chunk, depth_slots, device)

    bar = Progress("render", npix, enabled=progress)

    def inputs(off, cnt):
        return [accel.bvh, accel.mesh, mats, tex, lights, cam, st, off, stacks.get(), image, counts]

    t0 = time.perf_counter()
    launch_chunked(kernel, npix, inputs, device, chunk=chunk, on_done=bar.update)
    wp.synchronize_device(device)
    trace_s = time.perf_counter() - t0
    bar.close()

    img = image.numpy().reshape(height, width, 3)
    rays = counts.numpy().sum(axis=0, dtype=np.int64)
    ray_counts = {k: int(rays[i]) for i, k in enumerate(RAY_KINDS)}
    total = sum(ray_counts.values())
    stats = {
        "time_s": time.perf_counter() - t_start,
        "compile_s": compile_s,
        "build_s": build_s,
        "trace_s": trace_s,
        "width": width, "height": height, "spp": spp, "max_depth": max_depth, "cutoff": cutoff, "gather": gather,
        "device": device,
        "threads": worker_count() if on_cpu else 1,
        "triangles": scene.triangle_count,
        "rays": ray_counts,
        "rays_total": total,
        "rays_per_s": total / trace_s if trace_s > 0 else None,
        "effects": plan.to_json(),
        "warnings": plan.warnings,
    }
    return RenderResult(img, stats)


def gather_near_distance(scene) -> float:
    """``numerics.GATHER_NEAR_PATCHES`` × the patch size (√ of the median patch area) of the
    scene's reflected-light bakes (0 without one)."""
    areas = []
    for o in scene.objects:
        if o.baked and o.bake == "reflected":
            t = o.vertices[o.faces]
            a = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
            k = np.ones(len(a)) if o.bake_grid is None else np.asarray(o.bake_grid, float)
            areas.append((a / np.maximum(k, 1) ** 2)[k > 0])
    if not areas:
        return 0.0
    return float(numerics.GATHER_NEAR_PATCHES * np.sqrt(np.median(np.concatenate(areas))))


class _StackPool:
    """One ray-stack scratch per concurrently running chunk, handed out and returned."""

    def __init__(self, rows: int, slots: int, device: str):
        import queue
        self.rows, self.slots, self.device = rows, slots, device
        self.free = queue.SimpleQueue()
        self.local = __import__("threading").local()

    def _new(self) -> RayStack:
        s = RayStack()
        shape, d = (self.rows, self.slots), self.device
        s.origin = wp.zeros(shape, dtype=wp.vec3, device=d)
        s.direction = wp.zeros(shape, dtype=wp.vec3, device=d)
        s.weight = wp.zeros(shape, dtype=wp.vec3, device=d)
        s.depth = wp.zeros(shape, dtype=wp.int32, device=d)
        s.kind = wp.zeros(shape, dtype=wp.int32, device=d)
        return s

    def get(self) -> RayStack:
        # one scratch per worker thread: chunks on the same thread run one after another
        s = getattr(self.local, "stack", None)
        if s is None:
            s = self.local.stack = self._new()
        return s
