"""The camera's lens keys beyond the field of view: clip depths ``near`` and ``far``, the lens
``shift``, a set ``aspect``, and the frustum form ``frustum = { l, r, b, t, n, f }`` that stands
for all of them (``raytrace.render.camera`` turns them into rays)."""
from __future__ import annotations

import math

import numpy as np

from raytrace.scene.schema import Table, short

#: the largest lens shift, in view widths (a shift beyond it leaves the scene far out of view)
MAX_SHIFT = 1e3


def clip_shift_aspect(t: Table, cam) -> None:
    """Read ``near``, ``far``, ``shift`` and ``aspect`` of camera table ``t`` into ``cam``."""
    cam.near = t.number("near", 0.0, lo=0)
    cam.far = t.number("far", lo=0, lo_open=True) if t.has("far") else math.inf
    if cam.far <= cam.near:
        t.fail(f"{cam.far:g} is not beyond near = {cam.near:g}", "far")
    cam.shift = t.vector("shift", 2, [0.0, 0.0])
    if np.any(np.abs(cam.shift) > MAX_SHIFT):
        t.fail(f"{short(cam.shift.tolist())} is outside [-{MAX_SHIFT:g}, {MAX_SHIFT:g}]", "shift")
    cam.aspect = t.number("aspect", lo=0, hi=1e6, lo_open=True) if t.has("aspect") else 0.0


def frustum(t: Table, cam) -> None:
    """The frustum form ``frustum = { l, r, t, b, n, f }`` (glFrustum's window on the near plane,
    or the orthographic window in scene units) as the field of view (or view height), aspect,
    lens shift and clip distances it is."""
    for k in ("fov", "view_height", "near", "far", "shift", "aspect"):
        if t.has(k):
            t.fail(f"give either frustum or {k}, not both", k)
    f = t.table("frustum")
    lo, hi, bot, top = (f.number(k, required=True) for k in ("l", "r", "b", "t"))
    near = f.number("n", required=True, lo=0, lo_open=cam.kind == "perspective")
    far = f.number("f", lo=0, lo_open=True) if f.has("f") else math.inf
    if hi <= lo:
        f.fail(f"{hi:g} is not right of l = {lo:g}", "r")
    if top <= bot:
        f.fail(f"{top:g} is not above b = {bot:g}", "t")
    if far <= near:
        f.fail(f"{far:g} is not beyond n = {near:g}", "f")
    f.finish()
    if cam.kind == "perspective":
        fov = math.degrees(2 * math.atan((top - bot) / (2 * near)))
        if not 0 < fov <= 179:
            f.fail(f"the window (t − b)/n = {(top - bot) / near:g} gives a field of view of {fov:g}° (at most 179°)",
                   "t")
        cam.fov_deg = fov
    else:
        cam.view_height = top - bot
    cam.aspect = (hi - lo) / (top - bot)
    cam.shift = np.array([(hi + lo) / (2 * (hi - lo)), (top + bot) / (2 * (top - bot))])
    cam.near, cam.far = near, far
