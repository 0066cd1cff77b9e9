"""Choose render settings from the measured accuracy/time curves (``raytrace.render(quality=...)``).

``raytrace study`` and ``radiosity study`` (with ``--save-model``) store their measured curves and
fits in ``raytrace/data/cost_models.json``; this module reads them and picks settings
(``radiosity.quality`` does the same for bakes, with the helpers here):

* ``quality="draft"|"default"|"high"`` (``--quality``): the cheapest setting whose predicted error
  is at most the preset's target (:data:`PRESETS`, in each curve's own error metric);
* ``target_error=E`` (``--target-error``): the cheapest setting with predicted error ≤ E;
* ``time_budget=SECONDS`` (``--time-budget``): the most accurate setting with predicted time ≤
  SECONDS (with a target as well: the cheapest setting that meets the target within the budget).

Render model (per candidate spp × max_depth × shadow samples N of the area lights)::

    time  = a + spp·(W·H / W₀·H₀)·D(depth)·(b + b_N·N)
                                                  a, b: linear fit of render time against spp on
                                                  edge_rich.toml at W₀×H₀; D(depth) = rays traced
                                                  up to depth / at depth 0 on the mirror corridor
                                                  (a geometric series fitted to the ray counts)
    error = sqrt(e_spp(spp)² + e_depth(depth)² + e_N(N)²)
                                                  e_spp = c·spp^d, fitted separately for square spp
                                                  (jittered grid) and other spp (jittered lattice);
                                                  e_depth = c·r^depth (mirror corridor); a scene
                                                  that reflects nothing has e_depth = 0, D = 1;
                                                  b_N, e_N = c·(spp·N)^d from the shadow-sample
                                                  study (Cornell box area light, at 1 spp: a pixel
                                                  averages spp·N shadow samples), only for scenes
                                                  with area lights

Explicit settings win: a given ``spp`` or ``max_depth`` is kept and the rest chosen around it.
"""
from __future__ import annotations

import json
import math
import os

from raytrace.fits import evaluate
from raytrace.render.sampling import is_square
from raytrace.scene.model import with_shadow_samples
from raytrace.scene.loading import load_scene

MODELS_PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "cost_models.json")
QUALITIES = ("draft", "default", "high")
#: target error of each quality preset, in the metric of each curve (docs/accuracy.md)
PRESETS = {
    "render": {"draft": 0.10, "default": 0.05, "high": 0.02},   # relative RMSE of linear radiance
    "bake": {"draft": 0.25, "default": 0.12, "high": 0.08},     # relative RMSE of B at fixed points
}
SPP_CANDIDATES = tuple(range(1, 65)) + (80, 96, 128, 192, 256, 384, 512, 768, 1024)
DEPTH_CANDIDATES = tuple(range(0, 33))
SHADOW_CANDIDATES = (1, 2, 4, 8, 16, 32, 64, 128)
DEFAULT_WIDTH = DEFAULT_HEIGHT = 512

_cache: dict = {}


def load_models(models=None) -> dict:
    """The cost models: a dict as stored, a path to one, or None for the shipped file."""
    if isinstance(models, dict):
        return models.get("models", models)
    path = models or MODELS_PATH
    if path not in _cache:
        if not os.path.exists(path):
            raise ValueError(f"{path}: no cost models (run `raytrace study --save-model {path}`)")
        with open(path) as fh:
            _cache[path] = json.load(fh)
    return _cache[path]["models"]


def series(model: dict, name: str) -> dict:
    for s in model["series"]:
        if s["name"] == name:
            for k, f in (s.get("fits") or {}).items():
                if f is None and k in ("time", "error", "rays", "form_factor_s"):
                    raise ValueError(f"cost model series '{name}' has too few points for its {k} fit "
                                     "(re-run its study with more --values)")
            return s
    raise ValueError(f"cost model has no series '{name}'")


def need(models: dict, key: str) -> dict:
    if key not in models:
        raise ValueError(f"cost models lack '{key}' (run the matching study with --save-model)")
    return models[key]


def in_range(fit, x) -> bool:
    lo, hi = fit["x_range"]
    return lo <= x <= hi


def select(cands, target, budget):
    """(choice, within_budget, target_met) among candidate dicts with ``predicted_time_s`` and
    ``predicted_error``, by the module's rule."""
    pool = [c for c in cands if budget is None or c["predicted_time_s"] <= budget]
    within = None if budget is None else bool(pool)
    if not pool:
        pool = [min(cands, key=lambda c: (c["predicted_time_s"], c["predicted_error"]))]
    if target is not None:
        ok = [c for c in pool if c["predicted_error"] <= target]
        if ok:
            return min(ok, key=lambda c: (c["predicted_time_s"], c["predicted_error"])), within, True
        return min(pool, key=lambda c: (c["predicted_error"], c["predicted_time_s"])), within, False
    return min(pool, key=lambda c: (c["predicted_error"], c["predicted_time_s"])), within, None


def check_request(kind, quality, time_budget, target_error):
    """(quality, target error) of a request, checked; no request at all means the default preset."""
    if quality is not None and quality not in QUALITIES:
        raise ValueError(f"quality (--quality) must be one of {', '.join(QUALITIES)}, not {quality!r}")
    if time_budget is not None and not time_budget > 0:
        raise ValueError("time_budget (--time-budget) must be > 0 seconds")
    if target_error is not None and not target_error > 0:
        raise ValueError("target_error (--target-error) must be > 0")
    if quality is None and time_budget is None and target_error is None:
        quality = "default"
    target = target_error if target_error is not None else (PRESETS[kind][quality] if quality else None)
    return quality, target


# ------------------------------------------------------------------------------------------------
# render
# ------------------------------------------------------------------------------------------------

def _reflective(scene) -> bool:
    used = {o.material for o in scene.objects}
    return any(float((scene.materials[i].kr + scene.materials[i].kt).max()) > 0 for i in used)


def render_candidates(scene=None, width=None, height=None, models=None, fixed=None) -> tuple[list, dict]:
    """(candidates, basis): every (spp, max_depth) considered, each with its predicted time and
    error, and a description of the model they come from."""
    m = load_models(models)
    spp_m = need(m, "raytrace/spp")
    sc = load_scene(scene) if scene is not None else None
    W = int(width or (sc.render["width"] if sc else DEFAULT_WIDTH))
    H = int(height or (sc.render["height"] if sc else DEFAULT_HEIGHT))
    W0, H0 = spp_m["settings"]["width"], spp_m["settings"]["height"]
    k = (W * H) / (W0 * H0)
    tfit = spp_m["fits_all"]["time"]                    # time_s = a + b·spp at W0×H0
    a, b = max(tfit["a"], 0.0), max(tfit["b"], 1e-12)
    fam = {f: series(spp_m, f"spp-{f}")["fits"]["error"] for f in ("grid", "lattice")}
    reflective = True if sc is None else _reflective(sc)
    fixed = dict(fixed or {})
    spps = [int(fixed["spp"])] if fixed.get("spp") else list(SPP_CANDIDATES)
    basis = {
        "models": models_name(models),
        "measured": f"{spp_m.get('date')} on {machine(spp_m)}",
        "spp": (f"raytrace/spp on {spp_m.get('scene')} at {W0}×{H0} against "
                f"{spp_m['reference']['setting']['spp']} spp: "
                f"time_s = {a:.4g} + {b:.4g}·spp (scaled ×{k:.3g} to {W}×{H}); "
                f"error = {fam['grid']['a']:.4g}·spp^{fam['grid']['b']:.3f} for square spp (jittered grid), "
                f"{fam['lattice']['a']:.4g}·spp^{fam['lattice']['b']:.3f} for other spp (jittered lattice)"),
        "error": "relative RMSE of linear radiance as measured on the study scenes at their resolution",
        "time": "render wall time with the BVH built and kernels compiled (neither is included); other scenes "
                "cost more or less per sample than the study scene",
    }
    if reflective:
        dm = need(m, "raytrace/depth")
        ds = series(dm, "depth")
        efit, rays = ds["fits"]["error"], ds["fits"]["rays"]
        r0 = max(evaluate(rays, 0), 1.0)
        depth_factor = lambda d: max(evaluate(rays, d), r0) / r0  # noqa: E731
        lo, hi = efit["x_range"]
        depths = ([int(fixed["max_depth"])] if fixed.get("max_depth") is not None
                  else [d for d in DEPTH_CANDIDATES if lo <= d <= hi])      # the measured range only
        basis["depth"] = (f"raytrace/depth on {dm.get('scene')} (mirrors kr 0.8) against max_depth "
                          f"{dm['reference']['setting']['max_depth']}, cut-off 0: error = {efit['a']:.4g}·"
                          f"{efit['r']:.4f}^depth; per-sample time × rays(depth)/rays(0), the corridor's ray "
                          f"count (each bounce keeps a share {rays['q']:.2f} of the rays, up to ×"
                          f"{depth_factor(1000):.2f}; a worst case: most pixels see a mirror); scenes whose "
                          "mirrors keep more light per bounce need more depth than predicted")
    else:
        efit, depth_factor = None, (lambda d: 1.0)
        depths = [fixed.get("max_depth")]
        basis["depth"] = "the scene reflects and refracts nothing: max_depth changes neither time nor error"
    area = sc is not None and any(x.kind == "area" for x in sc.lights)
    if area:
        sm = need(m, "raytrace/shadow-samples")
        ss = series(sm, "shadow-samples")
        sh_err, sh_time = ss["fits"]["error"], ss["fits"]["time"]
        Ws, Hs = sm["settings"]["width"], sm["settings"]["height"]
        b_sh = max(sh_time["b"], 0.0) * (W0 * H0) / (Ws * Hs)     # seconds per shadow sample at W0×H0, 1 spp
        shadows = ([int(fixed["shadow_samples"])] if fixed.get("shadow_samples")
                   else [n for n in SHADOW_CANDIDATES if n <= 2 * sh_err["x_range"][1]])
        basis["shadow_samples"] = (f"raytrace/shadow-samples on {sm.get('scene')} at {Ws}×{Hs} against "
                                   f"{sm['reference']['setting']['samples']} samples at 1 spp: error = "
                                   f"{sh_err['a']:.4g}·"
                                   f"(spp·N)^{sh_err['b']:.3f} (a pixel averages spp·N shadow samples); time + "
                                   f"{sh_time['b']:.4g} s per shadow sample per spp at "
                                   f"{Ws}×{Hs}; applied to every area light (apply_scene)")
    else:
        sh_err, b_sh, shadows = None, 0.0, [None]
    parts = ["e_spp²"] + (["e_depth²"] if reflective else []) + (["e_shadow²"] if area else [])
    basis["combined"] = (f"error = sqrt({' + '.join(parts)}); the cut-off stays at its default (its error at 1e-3 "
                         "is ~1e-4 on the mirror corridor)")
    cands = []
    for s in spps:
        pat = "grid" if is_square(s) else "lattice"
        e_s = evaluate(fam[pat], s)
        for d in depths:
            e_d = evaluate(efit, d) if (efit is not None and d is not None) else 0.0
            for n in shadows:
                e_l = evaluate(sh_err, n * s) if n is not None else 0.0   # a pixel averages spp·N samples
                t = a + s * k * depth_factor(d or 0) * (b + b_sh * (n or 0))
                cands.append({"spp": s, "max_depth": d, "shadow_samples": n, "pattern": pat, "predicted_time_s": t,
                              "predicted_error": math.sqrt(e_s ** 2 + e_d ** 2 + e_l ** 2),
                              "error_parts": {"spp": e_s, "depth": e_d, "shadow_samples": e_l},
                              "extrapolated": not in_range(fam[pat], s)
                                              or (efit is not None and d is not None and not in_range(efit, d))
                                              or (n is not None and not in_range(sh_err, n))})
    return cands, basis


def apply_scene(scene, choice: dict):
    """The scene with the choice's scene-level settings (shadow samples of every area light)
    applied: a copy; render it with ``raytrace.render(scene, **choice["render_kwargs"])``."""
    sc = load_scene(scene)
    n = (choice.get("scene_overrides") or {}).get("area_light_samples")
    return with_shadow_samples(sc, n) if n else sc


def choose_render(quality=None, time_budget=None, target_error=None, scene=None, width=None, height=None,
                  models=None, fixed=None) -> dict:
    """Render settings chosen from the measured curves (see the module docstring for the rule).

    Returns a dict: ``spp``, ``max_depth`` (None where the scene reflects nothing: keep the
    scene's), ``shadow_samples`` (None without area lights), ``render_kwargs`` (pass as
    ``raytrace.render(apply_scene(scene, choice), **render_kwargs)``), ``scene_overrides``
    (``{"area_light_samples": N}``, applied by :func:`apply_scene`),
    ``predicted_error``, ``predicted_time_s``, ``quality``, ``target_error``, ``time_budget``,
    ``target_met``, ``within_budget``, ``extrapolated`` and ``basis`` (which curves and fits).
    ``fixed`` pins settings the user gave explicitly, e.g. ``{"spp": 8}`` (keys ``spp``,
    ``max_depth``, ``shadow_samples``).
    """
    quality, target = check_request("render", quality, time_budget, target_error)
    cands, basis = render_candidates(scene, width, height, models, fixed)
    c, within, met = select(cands, target, time_budget)
    basis["rule"] = rule(target, time_budget)
    kw = {"spp": c["spp"]}
    if c["max_depth"] is not None:
        kw["max_depth"] = c["max_depth"]
    return {"spp": c["spp"], "max_depth": c["max_depth"], "shadow_samples": c["shadow_samples"],
            "pattern": c["pattern"],
            "render_kwargs": kw,
            "scene_overrides": ({"area_light_samples": c["shadow_samples"]} if c["shadow_samples"] is not None else {}),
            "predicted_error": c["predicted_error"], "predicted_time_s": c["predicted_time_s"],
            "error_parts": c["error_parts"], "quality": quality, "target_error": target, "time_budget": time_budget,
            "target_met": met, "within_budget": within, "extrapolated": c["extrapolated"],
            "candidates": len(cands), "basis": basis}


def models_name(models) -> str:
    """How a choice's basis names the models it read."""
    return models if isinstance(models, str) else ("<dict>" if isinstance(models, dict) else MODELS_PATH)



def rule(target, budget) -> str:
    """The selection rule in words, for a choice's basis."""
    if target is not None and budget is not None:
        return (f"cheapest setting with predicted error ≤ {target:g} and time ≤ {budget:g} s "
                "(else the most accurate within the budget)")
    if target is not None:
        return f"cheapest setting with predicted error ≤ {target:g} (else the most accurate)"
    return f"most accurate setting with predicted time ≤ {budget:g} s (else the fastest)"



def machine(model) -> str:
    """The machine a model was measured on, in words."""
    m = model.get("machine", {})
    return f"{m.get('cores')}-core {m.get('arch')}, {m.get('memory_gib')} GiB, warp {m.get('warp')}"


def requested(quality=None, time_budget=None, target_error=None) -> bool:
    """Was a choice asked for (any of ``quality``, ``time_budget``, ``target_error`` given)?"""
    return any(v is not None for v in (quality, time_budget, target_error))


def flags(choice: dict) -> str:
    """What a choice could not do (target unreachable, over budget, extrapolated), for its summary."""
    out = []
    if choice.get("target_met") is False:
        out.append(f"target {choice['target_error']:g} not reachable: most accurate instead")
    if choice.get("within_budget") is False:
        out.append(f"nothing fits {choice['time_budget']:g} s: fastest instead")
    if choice.get("extrapolated"):
        out.append("extrapolated beyond the measured range")
    return f" ({'; '.join(out)})" if out else ""


def summary(choice: dict) -> str:
    """One line for the console: the chosen render settings, and the predicted error and time."""
    what = f"spp {choice['spp']}"
    if choice.get("max_depth") is not None:
        what += f", max_depth {choice['max_depth']}"
    if choice.get("shadow_samples") is not None:
        what += f", {choice['shadow_samples']} shadow samples per area light"
    return (f"quality: {what}; predicted error {choice['predicted_error']:.3g}, time {choice['predicted_time_s']:.3g} s"
            + flags(choice))
