"""The shipped path-traced reference of the classic Cornell box, and the pixels its error figures
leave out: what ``radiosity bench``, ``radiosity study`` and ``raytrace study --knob gather``
measure against; and the sweep of the same path tracer's samples per pixel beside it, which turns an
error into the seconds the path tracer needs for it."""
from __future__ import annotations

import json
import os
from dataclasses import replace

import numpy as np

from raytrace.render.host import render

#: Mitsuba 3 ``path``, 8192 spp, 96×96 (its provenance in the JSON beside it)
PATH_REFERENCE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "reference",
                              "cornell_box_classic_path_96.npz")


#: the path tracer of the reference at 1 … 2048 spp, its errors against the reference and its seconds,
#: with the fits :func:`path_seconds_for` uses (``benchmarks/path_sweep.py`` made it)
PATH_SWEEP = os.path.splitext(PATH_REFERENCE)[0] + "_sweep.json"


def path_reference():
    """(radiance (96, 96, 3), metadata) of the shipped path-traced reference of the classic box."""
    path = PATH_REFERENCE
    with np.load(path) as z:
        ref = z["radiance"].astype(np.float64)
    with open(os.path.splitext(path)[0] + ".json") as f:
        return ref, json.load(f)


def path_sweep():
    """The shipped spp sweep of the reference's path tracer (``PATH_SWEEP``, as a dict)."""
    with open(PATH_SWEEP) as f:
        return json.load(f)


def path_seconds_for(rel_rmse, sweep=None):
    """What the reference's path tracer needs to reach ``rel_rmse`` against the shipped reference
    (no emitter pixels, 96 × 96): ``{"spp", "seconds", "extrapolated"}`` from the sweep's fits,
    error² = noise² + c/spp and seconds = s0 + s1·spp; None where ``rel_rmse`` is at or below the
    noise floor (the reference's own noise: no spp reaches it). ``extrapolated``: the spp lies
    outside the swept range."""
    sweep = sweep or path_sweep()
    e, t = sweep["fit"]["error"], sweep["fit"]["seconds"]
    excess = float(rel_rmse) ** 2 - e["noise"] ** 2
    if excess <= 0:
        return None
    spp = e["c"] / excess
    swept = [r["spp"] for r in sweep["sweep"]]
    return {"spp": spp, "seconds": t["s0"] + t["s1"] * spp, "extrapolated": not min(swept) <= spp <= max(swept)}


def emitter_free_pixels(scene, size, device=None):
    """(size, size) bool: pixels that see no emissive surface, nor do their 8 neighbours (a pixel's
    box-filtered footprint can catch an emitter its sample points miss). The panel's radiance is
    ~200× the walls', so its outline pixels would otherwise carry the error figure."""
    zero = lambda m: replace(m, ka=0 * m.ka, kd=0 * m.kd, ks=0 * m.ks, kr=0 * m.kr, kt=0 * m.kt)  # noqa: E731
    dark = replace(scene, materials=[zero(m) for m in scene.materials], lights=[], ambient=0 * scene.ambient,
                   background=0 * scene.background, environment=None, textures=[])
    img = render(dark, width=size * 3, height=size * 3, spp=1, device=device).image  # emission only
    em = np.pad(img.reshape(size, 3, size, 3, 3).max(axis=(1, 3, 4)) > 0, 1)
    near = np.zeros((size, size), bool)
    for dy in range(3):
        for dx in range(3):
            near |= em[dy:dy + size, dx:dx + size]
    return ~near
