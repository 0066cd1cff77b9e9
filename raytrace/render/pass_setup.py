"""What the pieces of one render share, made once (:class:`PassSetup`): the BVH, the effect plan,
the kernel specialised to it, the scene's materials, textures and lights on the device, the render
settings and the ray-stack scratch.

A render in one piece makes its setup and uses it once. The tiles and frames of a split render
(:mod:`raytrace.render.split`) share one per process, so every piece after the first pays only for
its camera, its image and the launch (the tables alone took about 4 ms a piece).
None of it depends on the camera or on which pixels a piece covers.
"""
from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from raytrace import limits, numerics
from raytrace.accel.accel import Accel
from raytrace.parallel import chunk_size, load_kernel, worker_count
from raytrace.render import effects as effects_mod
from raytrace.render.device_scene import lights_table, materials_table, texture_table
from raytrace.render.integrator import RayStack, RenderSettings, make_render_kernel
from raytrace.scene.model import Scene


@dataclass
class PassSetup:
    """One render's shared state (:func:`make_setup`); the numbers are the resolved settings."""
    scene: Scene
    accel: Accel
    plan: effects_mod.Plan
    kernel: object
    settings: RenderSettings          # the kernel's struct: spp, depth, cut-off, seed, ambient, ...
    mats: object
    tex: object
    lights: object
    width: int
    height: int
    spp: int
    max_depth: int
    cutoff: float
    gather: int
    build_s: float                    # the BVH build (0 when the caller gave the BVH)
    compile_s: float                  # building or loading the kernel
    _stacks: "StackPool | None" = field(default=None, repr=False)

    @property
    def device(self) -> str:
        return self.accel.device

    def stacks(self, rows: int) -> "StackPool":
        """A ray-stack pool of at least ``rows`` rows per scratch (kept for the next pieces)."""
        if self._stacks is None or self._stacks.rows < rows:
            self._stacks = StackPool(rows, self.plan.depth + 2, self.device)
        return self._stacks


def make_setup(scene: Scene, width: int, height: int, spp: int, max_depth: int, cutoff: float, gather: int,
               seed: int, device: str | None, effects: dict | None, accel: Accel | None = None,
               plan=None) -> PassSetup:
    """Build (or take) the BVH, plan the effects (unless ``plan`` is given; its warnings are
    printed), check the image and ray-stack budgets, load the kernel and upload the tables."""
    t0 = time.perf_counter()
    given = accel is not None
    accel = accel or Accel(scene, device)
    device = accel.device
    build_s = 0.0 if given else time.perf_counter() - t0

    if plan is None:
        plan = effects_mod.plan(scene, spp, max_depth, cutoff, effects)
        for w in plan.warnings:
            print(f"warning: {w}", file=sys.stderr)
    if plan.decisions["radiosity"].on:
        raise ValueError("the radiosity effect is a two-pass render (a radiosity solve, then this render): "
                         "call radiosity.render(scene, ...), which `raytrace render --effect radiosity=on` uses")
    on_cpu = not device.startswith("cuda")   # the image and ray-stack budgets, before they are allocated
    limits.check_render(width, height, max_depth, min(width * height, chunk_size(width * height, 16 * worker_count(), 64)
                        * worker_count()) if on_cpu else width * height, device, plan.depth)
    kernel = make_render_kernel(plan.effects())
    compile_s = load_kernel(kernel, device)

    st = RenderSettings()
    st.spp, st.max_depth, st.cutoff, st.seed = spp, plan.depth, cutoff, seed
    st.ambient = wp.vec3(*scene.ambient.astype(np.float32))
    st.background = wp.vec3(*scene.background.astype(np.float32))
    env = scene.environment if scene.environment is not None else np.zeros((1, 1, 3))
    st.environment = wp.array(env.astype(np.float32), dtype=wp.vec3, device=device)
    st.offset_scale = accel.extent
    st.exposure_scale = 1.0   # per piece (pass_settings), as the camera's cone
    st.cone_width, st.cone_spread = 0.0, 0.0
    st.gather = gather
    st.gather_near = gather_near_distance(scene)
    return PassSetup(scene, accel, plan, kernel, st, materials_table(scene, device), texture_table(scene.textures, device),
                     lights_table(scene, accel.center, device, plan.occludable), width, height, spp, max_depth, cutoff,
                     gather, build_s, compile_s)


def pass_settings(shared: RenderSettings, exposure_scale: float, cone_width: float,
                  cone_spread: float) -> RenderSettings:
    """A copy of a setup's settings with what one piece may change: the display exposure and the
    camera's ray cone (its field of view can change from frame to frame)."""
    st = RenderSettings()
    for k in RenderSettings.vars:   # every field, so one added to the struct is never left unset
        setattr(st, k, getattr(shared, k))
    st.exposure_scale, st.cone_width, st.cone_spread = exposure_scale, cone_width, cone_spread
    return st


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


class StackPool:
    """One ray-stack scratch per thread that launches chunks (chunks on one thread run one after
    another), made on first use; the kernel writes a row before it reads it."""

    def __init__(self, rows: int, slots: int, device: str):
        self.rows, self.slots, self.device = rows, slots, device
        self.local = threading.local()

    def _new(self) -> RayStack:
        s = RayStack()
        shape, d = (self.rows, self.slots), self.device
        s.origin = wp.zeros(shape, dtype=wp.vec3, device=d)
        s.direction = wp.zeros(shape, dtype=wp.vec3, device=d)
        s.weight = wp.zeros(shape, dtype=wp.vec3, device=d)
        s.depth = wp.zeros(shape, dtype=wp.int32, device=d)
        s.kind = wp.zeros(shape, dtype=wp.int32, device=d)
        s.cone = wp.zeros(shape, dtype=wp.vec2, device=d)
        return s

    def get(self) -> RayStack:
        s = getattr(self.local, "stack", None)
        if s is None:
            s = self.local.stack = self._new()
        return s
