"""The ray tracer's studies, one per knob (spp, depth, cutoff, shadow-samples, gather): each renders
at every setting, times it and measures its error against a reference (the table in
:mod:`raytrace.tools.study`)."""
from __future__ import annotations

import sys
import time

import numpy as np

import raytrace
from raytrace import numerics
from raytrace.accel.accel import Accel
from raytrace.fits import describe_fit, fit_linear, fit_power, fit_saturating, relative_rmse
from raytrace.render.sampling import is_square
from raytrace.scene.model import shipped_scene, with_shadow_samples
from raytrace.tools.study.results import display_path, finish_series, new_result
from raytrace.tools.study.timing import timed_rounds

KNOBS = ("spp", "depth", "cutoff", "shadow-samples", "gather")
DEFAULT_SCENES = {"spp": "edge_rich.toml", "depth": "mirror_corridor.toml", "cutoff": "mirror_corridor.toml",
                  "shadow-samples": "cornell_box_classic.toml", "gather": "cornell_box_classic.toml"}
DEFAULT_VALUES = {
    "spp": [1, 2, 3, 4, 5, 6, 8, 9, 12, 16, 24, 25, 32, 36, 48, 64],
    "depth": [0, 1, 2, 3, 4, 5, 6, 8, 12, 16, 24],
    "cutoff": [0.3, 0.1, 0.03, 0.01, 0.003, 0.001, 3e-4, 1e-4, 1e-5],
    "shadow-samples": [1, 2, 4, 8, 16, 32, 64],
    "gather": [0, 1, 2, 4, 8, 16, 32, 64],
}
DEFAULT_REFERENCE = {"spp": 1024, "depth": 96, "cutoff": 0.0, "shadow-samples": 1024, "gather": 256}
PROJECT_DEFAULTS = {"spp": 4, "depth": 5, "cutoff": 1e-3, "shadow-samples": 16, "gather": 16}   # render()'s and the scene format's
GATHER_SKIP = ("no emitter of the scene is an area light ([[lights]] type = \"area\" on every emissive object), so "
               "the radiosity pass cannot gather")
SHADOW_SAMPLES_SKIP = ("the scene has no area lights ([[lights]] type = \"area\"), so there is no shadow-sample "
                       "count to sweep")
METRIC_IMAGE = "relative RMSE of linear radiance: sqrt(mean((img - ref)^2)) / sqrt(mean(ref^2))"


def _render_fn(scene, accel, **kw):
    def fn():
        return raytrace.render(scene, accel=accel, **kw)
    return fn


SPP_FAMILIES = (("grid", "square spp: jittered grid (spp 1: pixel centre)"),
                ("lattice", "other spp: jittered lattice"))


def spp_family(spp: int) -> str:
    return "grid" if is_square(int(spp)) else "lattice"


def study_spp(scene=None, values=None, reference=None, width=None, height=None, repeat=3, device=None,
              progress=False) -> dict:
    """Samples per pixel: error against a high-spp render of the same scene (two seeds averaged).

    The integrator places square spp on a jittered grid and other spp on a jittered lattice; the
    two patterns converge differently, so each gets its own series and fit (and one fit over all).
    """
    path = scene or shipped_scene(DEFAULT_SCENES["spp"])
    sc = raytrace.load_scene(path)
    values = sorted({int(v) for v in (values or DEFAULT_VALUES["spp"])})
    ref_spp = int(reference or DEFAULT_REFERENCE["spp"])
    W, H = int(width or sc.render["width"]), int(height or sc.render["height"])
    accel = Accel(sc, device)
    depth = sc.render["max_depth"]
    res = new_result("raytrace study", "spp", scene=display_path(path),
                     settings={"width": W, "height": H, "max_depth": depth, "device": accel.device, "seed": 0},
                     metric=METRIC_IMAGE,
                     time=f"wall seconds of raytrace.render() with a prebuilt BVH, best of {repeat} "
                          "(kernels compiled by an 8×8 warm-up render first)")
    for s in (1, 2):   # spp 1 and spp > 1 compile different kernels (no jitter / jitter)
        raytrace.render(sc, width=8, height=8, spp=s, accel=accel)
    t0 = time.perf_counter()
    ref_a = raytrace.render(sc, width=W, height=H, spp=ref_spp, seed=1, accel=accel).image
    ref_s = time.perf_counter() - t0
    ref_b = raytrace.render(sc, width=W, height=H, spp=ref_spp, seed=2, accel=accel).image
    ref = 0.5 * (ref_a.astype(np.float64) + ref_b)
    ref_noise = relative_rmse(ref_a, ref_b) / 2.0   # the mean of two independent renders: σ/√2 = rmse(a, b)/2
    res["reference"] = {"kind": "most accurate setting run once", "setting": {"spp": ref_spp, "seeds": [1, 2]},
                        "time_s": ref_s, "noise": ref_noise,
                        "description": f"the same scene at {ref_spp} spp, the mean of two renders (seeds 1 and 2; "
                                       f"the sweep uses seed 0), {W}×{H}, {ref_s:.2f} s each; its own noise "
                                       f"≈ {ref_noise:.2g} (half the RMSE between the two)"}
    rows = []
    timed = timed_rounds([_render_fn(sc, accel, width=W, height=H, spp=v, seed=0) for v in values], repeat)
    for v, (dt, r) in zip(values, timed):
        rows.append({"x": v, "time_s": dt, "trace_s": r.stats["trace_s"], "error": relative_rmse(r.image, ref),
                     "rays": r.stats["rays_total"], "pattern": spp_family(v)})
        if progress:
            print(f"  spp {v}: {dt:.3f} s, error {rows[-1]['error']:.4g}", file=sys.stderr)
    for fam, label in SPP_FAMILIES:
        fr = [r for r in rows if r["pattern"] == fam]
        if fr:
            res["series"].append(finish_series({"name": f"spp-{fam}", "x_name": "spp", "label": label, "rows": fr},
                                               time_model="linear",
                                               default=PROJECT_DEFAULTS["spp"] if fam == "grid" else None))
    xs, ts = [r["x"] for r in rows], [r["time_s"] for r in rows]
    res["fits_all"] = {"time": fit_linear(xs, ts), "time_power": fit_power(xs, ts),
                       "error": fit_power(xs, [r["error"] for r in rows])}
    res["error_label"] = "relative RMSE of linear radiance"
    res["build_s"] = accel_build_seconds(sc, device)
    res["notes"].append("spp 1 traces through the pixel centre; square spp jitter a grid (stratified in x and y "
                        "by sqrt(spp) rows and columns), other spp a rank-1 lattice (spp distinct columns), "
                        "which resolves near-axis-aligned edges better")
    fa = res["fits_all"]
    res["notes"].append(f"over all spp: {describe_fit(fa['time'], 'time_s', 'spp')}; "
                        f"{describe_fit(fa['time_power'], 'time_s', 'spp')}; "
                        f"{describe_fit(fa['error'], 'error', 'spp')}")
    return res


def accel_build_seconds(scene, device=None) -> float:
    """Seconds to build the scene's BVH (paid once per render, outside the timed sweep)."""
    t0 = time.perf_counter()
    Accel(scene, device)
    return time.perf_counter() - t0


def study_depth(scene=None, values=None, reference=None, width=None, height=None, repeat=3, device=None,
                spp=1, cutoff=None, knob="depth", progress=False) -> dict:
    """Bounce depth (``knob="depth"``) or cut-off (``knob="cutoff"``) on the mirror corridor."""
    path = scene or shipped_scene(DEFAULT_SCENES[knob])
    sc = raytrace.load_scene(path)
    W, H = int(width or sc.render["width"]), int(height or sc.render["height"])
    accel = Accel(sc, device)
    spp = int(spp or 1)
    ref_depth = int(reference if (knob == "depth" and reference) else DEFAULT_REFERENCE["depth"])
    default_cutoff = numerics.DEFAULT_CUTOFF if cutoff is None else float(cutoff)
    if knob == "depth":
        values = [int(v) for v in (values or DEFAULT_VALUES["depth"])]
        settings = lambda v: {"max_depth": v, "cutoff": default_cutoff}  # noqa: E731
        ref_set = {"max_depth": ref_depth, "cutoff": 0.0}
        desc = f"max_depth {ref_depth} with cut-off 0, the same {spp} spp and seed, {W}×{H}"
    else:
        values = [float(v) for v in (values or DEFAULT_VALUES["cutoff"])]
        settings = lambda v: {"max_depth": ref_depth, "cutoff": v}  # noqa: E731
        ref_set = {"max_depth": ref_depth, "cutoff": float(reference or 0.0)}
        desc = f"cut-off {ref_set['cutoff']:g} at max_depth {ref_depth}, the same {spp} spp and seed, {W}×{H}"
    res = new_result("raytrace study", knob, scene=display_path(path),
                     settings={"width": W, "height": H, "spp": spp, "device": accel.device, "seed": 0,
                               **({"cutoff": default_cutoff} if knob == "depth" else {"max_depth": ref_depth})},
                     metric=METRIC_IMAGE,
                     time=f"wall seconds of raytrace.render() with a prebuilt BVH, best of {repeat} "
                          "(each setting's kernel compiled by an 8×8 warm-up render first)")
    raytrace.render(sc, width=8, height=8, spp=spp, accel=accel, **ref_set)
    t0 = time.perf_counter()
    ref = raytrace.render(sc, width=W, height=H, spp=spp, seed=0, accel=accel, **ref_set)
    ref_s = time.perf_counter() - t0
    res["reference"] = {"kind": "most accurate setting run once", "setting": ref_set, "time_s": ref_s,
                        "description": desc + f", run once ({ref_s:.2f} s)"}
    rows = []
    for v in values:
        raytrace.render(sc, width=8, height=8, spp=spp, accel=accel, **settings(v))   # compile this variant
    timed = timed_rounds([_render_fn(sc, accel, width=W, height=H, spp=spp, seed=0, **settings(v)) for v in values],
                         repeat)
    for v, (dt, r) in zip(values, timed):
        rows.append({"x": v, "time_s": dt, "trace_s": r.stats["trace_s"], "error": relative_rmse(r.image, ref.image),
                     "rays": r.stats["rays_total"], "planned_depth": r.stats["effects"]["depth"]["value"]})
        if progress:
            print(f"  {knob} {v:g}: {dt:.3f} s, error {rows[-1]['error']:.4g}", file=sys.stderr)
    if knob == "depth":
        s = finish_series({"name": "depth", "x_name": "max_depth", "label": f"max_depth ({display_path(path)})",
                           "rows": rows}, time_model="linear", error_model="exp", default=PROJECT_DEFAULTS["depth"])
        xs = [r["x"] for r in rows]
        s["fits"]["trace"] = fit_linear(xs, [r["trace_s"] for r in rows])
        s["fits"]["rays"] = fit_saturating(xs, [r["rays"] for r in rows])
        s["fits"]["time_vs_rays"] = fit_linear([r["rays"] for r in rows], [r["time_s"] for r in rows])
        w = max(float(np.max(m.kr + m.kt)) for m in sc.materials)
        res["notes"].append(f"largest per-bounce weight in the scene: {w:g}; the truncated tail falls as "
                            f"r^depth with r fitted (expect about {w:g})")
        rf = s["fits"]["rays"]
        if rf:
            res["notes"].append(f"rays traced: {describe_fit(rf, 'rays', 'depth')}: each bounce level keeps a share "
                                f"{rf['q']:.2f} of the rays, so the cost saturates at "
                                f"×{(rf['a'] + rf['b'] / (1 - rf['q'])) / max(rf['a'], 1):.2f} of depth 0's; "
                                f"{describe_fit(s['fits']['time_vs_rays'], 'time_s', 'rays')}")
    else:
        s = finish_series({"name": "cutoff", "x_name": "cutoff", "label": f"cut-off ({display_path(path)})", "rows": rows},
                          default=PROJECT_DEFAULTS["cutoff"])
    res["series"].append(s)
    res["error_label"] = "relative RMSE of linear radiance"
    return res


def study_shadow_samples(scene=None, values=None, reference=None, width=None, height=None, repeat=3, device=None,
                         spp=1, progress=False) -> dict:
    """Shadow rays per area light: error against many samples (two seeds averaged), the same
    primary rays (spp 1 through the pixel centres unless ``spp`` says otherwise)."""
    path = scene or shipped_scene(DEFAULT_SCENES["shadow-samples"])
    sc = raytrace.load_scene(path)
    if not any(x.kind == "area" for x in sc.lights):
        return skipped_result("shadow-samples", SHADOW_SAMPLES_SKIP + f" in {display_path(path)}")
    values = sorted({int(v) for v in (values or DEFAULT_VALUES["shadow-samples"])})
    ref_n = int(reference or DEFAULT_REFERENCE["shadow-samples"])
    W, H = int(width or 128), int(height or 128)
    spp = int(spp or 1)
    accel = Accel(sc, device)
    res = new_result("raytrace study", "shadow-samples", scene=display_path(path),
                     settings={"width": W, "height": H, "spp": spp, "device": accel.device, "seed": 0,
                               "area_lights": [x.object for x in sc.lights if x.kind == "area"]},
                     metric=METRIC_IMAGE,
                     time=f"wall seconds of raytrace.render() with a prebuilt BVH, best of {repeat} "
                          "(kernels compiled by an 8×8 warm-up render first)")
    raytrace.render(with_shadow_samples(sc, 1), width=8, height=8, spp=spp, accel=accel)
    t0 = time.perf_counter()
    ref_sc = with_shadow_samples(sc, ref_n)
    ref_a = raytrace.render(ref_sc, width=W, height=H, spp=spp, seed=1, accel=accel).image
    ref_s = time.perf_counter() - t0
    ref_b = raytrace.render(ref_sc, width=W, height=H, spp=spp, seed=2, accel=accel).image
    ref = 0.5 * (ref_a.astype(np.float64) + ref_b)
    ref_noise = relative_rmse(ref_a, ref_b) / 2.0
    res["reference"] = {"kind": "most accurate setting run once", "setting": {"samples": ref_n, "seeds": [1, 2]},
                        "time_s": ref_s, "noise": ref_noise,
                        "description": f"the same scene with {ref_n} shadow samples per area light, the mean of two "
                                       f"renders (seeds 1 and 2; the sweep uses seed 0), {spp} spp, {W}×{H}, "
                                       f"{ref_s:.2f} s each; its own noise ≈ {ref_noise:.2g}"}
    scenes = [with_shadow_samples(sc, v) for v in values]
    timed = timed_rounds([_render_fn(x, accel, width=W, height=H, spp=spp, seed=0) for x in scenes], repeat)
    rows = []
    for v, (dt, r) in zip(values, timed):
        rows.append({"x": v, "time_s": dt, "trace_s": r.stats["trace_s"], "error": relative_rmse(r.image, ref),
                     "rays": r.stats["rays_total"], "shadow_rays": r.stats["rays"].get("shadow")})
        if progress:
            print(f"  shadow samples {v}: {dt:.3f} s, error {rows[-1]['error']:.4g}", file=sys.stderr)
    s = finish_series({"name": "shadow-samples", "x_name": "shadow samples", "rows": rows,
                       "label": f"shadow samples per area light ({display_path(path)})"},
                      time_model="linear", default=PROJECT_DEFAULTS["shadow-samples"])
    res["series"].append(s)
    res["error_label"] = "relative RMSE of linear radiance"
    res["notes"].append("a pixel's shadow samples are one rank-1 lattice over the emitter (raytrace.render.sampling); at "
                        "1 spp that is N stratified points per pixel, so the error can fall faster than N^-1/2")
    res["notes"].append(f"the reference's own noise ({ref_noise:.2g}) is a floor under the measured error; it comes "
                        "from a few pixels next to the emitter, where area sampling (1/d²) has a heavy tail")
    return res


def study_gather(scene=None, values=None, reference=None, width=None, height=None, repeat=3, device=None,
                 spp=None, progress=False) -> dict:
    """Final-gather rays per sample of the radiosity pass: one bake (default settings, as the
    radiosity pass makes it), rendered with each gather count; error against the shipped
    path-traced reference for the shipped classic box, else against many gather rays."""
    # the radiosity layer, imported by this study alone: every raytrace command builds the study's
    # parser from this module, and a plain render should not pay for loading radiosity
    import radiosity
    from radiosity.tools.reference import emitter_free_pixels, path_reference
    from radiosity.two_pass import GATHER_FF_SAMPLES, baked_scene, emitters_without_area_light
    path = scene or shipped_scene(DEFAULT_SCENES["gather"])
    sc = raytrace.load_scene(path)
    if emitters_without_area_light(sc) or not any(x.kind == "area" for x in sc.lights):
        return skipped_result("gather", GATHER_SKIP + f" in {display_path(path)}")
    values = sorted({int(v) for v in (values or DEFAULT_VALUES["gather"])})
    classic = scene is None
    W, H = (96, 96) if classic else (int(width or 128), int(height or 128))
    spp = int(spp or 16)
    t0 = time.perf_counter()
    sol = radiosity.solve(sc, device=device, samples=GATHER_FF_SAMPLES)
    bake_s = time.perf_counter() - t0
    gathered, split = baked_scene(sc, sol, gather=True), baked_scene(sc, sol, split=True)
    accel, accel_split = Accel(gathered, device), Accel(split, device)
    res = new_result("raytrace study", "gather", scene=display_path(path),
                     settings={"width": W, "height": H, "spp": spp, "device": accel.device, "seed": 0,
                               "patches": sol.stats["patches"], "bake_s": bake_s},
                     metric=METRIC_IMAGE + (" over the pixels that see no emitter" if classic else ""),
                     time=f"wall seconds of raytrace.render() of the baked scene with a prebuilt BVH, best of "
                          f"{repeat} (kernels compiled first; the bake, {bake_s:.2f} s, is not counted)")
    raytrace.render(split, width=8, height=8, spp=spp, gather=0, accel=accel_split)
    raytrace.render(gathered, width=8, height=8, spp=spp, gather=1, accel=accel)
    if classic:
        ref, info = path_reference()
        mask = emitter_free_pixels(sc, ref.shape[0], device)
        res["reference"] = {"kind": "path-traced", "description": f"{info['made_by']} ({info['spp']} spp); "
                                                                  f"its own noise {info['noise'].split('; ')[-1]}"}
    else:
        ref_n = int(reference or DEFAULT_REFERENCE["gather"])
        a, b = (raytrace.render(gathered, width=W, height=H, spp=spp, gather=ref_n, seed=k, accel=accel).image
                for k in (1, 2))
        ref, mask = 0.5 * (a.astype(np.float64) + b), np.ones((H, W), bool)
        res["reference"] = {"kind": "most accurate setting run once", "setting": {"gather": ref_n, "seeds": [1, 2]},
                            "noise": relative_rmse(a, b) / 2.0,
                            "description": f"the same bake gathered with {ref_n} rays per sample, mean of two seeds"}
    fns = [_render_fn(split, accel_split, width=W, height=H, spp=spp, gather=0, seed=0) if v == 0 else
           _render_fn(gathered, accel, width=W, height=H, spp=spp, gather=v, seed=0) for v in values]
    rows = []
    for v, (dt, r) in zip(values, timed_rounds(fns, repeat)):
        rows.append({"x": v, "time_s": dt, "trace_s": r.stats["trace_s"],
                     "error": relative_rmse(r.image[mask], ref[mask]), "rays": r.stats["rays_total"],
                     "gather_rays": r.stats["rays"].get("gather")})
        if progress:
            print(f"  gather {v}: {dt:.3f} s, error {rows[-1]['error']:.4g}", file=sys.stderr)
    fit_rows = [r for r in rows if r["x"] > 0]
    s = finish_series({"name": "gather", "x_name": "gather rays per sample", "rows": fit_rows,
                       "label": f"final-gather rays per sample ({display_path(path)}, {spp} spp)"},
                      time_model="linear", default=PROJECT_DEFAULTS["gather"])
    res["series"].append(s)
    if rows and rows[0]["x"] == 0:
        res["notes"].append(f"gather 0 (the split render: bake of indirect light drawn as it is): error "
                            f"{rows[0]['error']:.4g} in {rows[0]['time_s']:.3f} s (left out of the fits)")
    res["error_label"] = "relative RMSE of linear radiance"
    return res


def skipped_result(knob: str, reason: str) -> dict:
    r = new_result("raytrace study", knob, skipped=reason, metric="", reference={"description": "none"})
    r["notes"].append(f"skipped: {reason}")
    return r


def run_sweep(knob: str, scene=None, values=None, reference=None, width=None, height=None, repeat=3,
              device=None, spp=None, progress=False) -> dict:
    """Run one study (see the module docstring) and return its result dict."""
    if knob == "spp":
        return study_spp(scene, values, reference, width, height, repeat, device, progress=progress)
    if knob in ("depth", "cutoff"):
        return study_depth(scene, values, reference, width, height, repeat, device, spp=spp or 1, knob=knob,
                           progress=progress)
    if knob == "shadow-samples":
        return study_shadow_samples(scene, values, reference, width, height, repeat, device, spp=spp or 1,
                                    progress=progress)
    if knob == "gather":
        return study_gather(scene, values, reference, width, height, repeat, device, spp=spp, progress=progress)
    raise ValueError(f"unknown knob '{knob}' (use {', '.join(KNOBS)})")

