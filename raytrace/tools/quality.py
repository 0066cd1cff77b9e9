"""Choose render and bake settings from the measured accuracy/time curves.

``raytrace study`` and ``radiosity study`` (with ``--save-model``) store their measured curves and
fits in ``raytrace/data/cost_models.json``; this module reads them and picks settings:

* ``--quality draft|default|high``: the cheapest setting whose predicted error is at most the
  preset's target (:data:`PRESETS`, in each curve's own error metric);
* ``--target-error E``: the cheapest setting with predicted error ≤ E;
* ``--time-budget SECONDS``: the most accurate setting with predicted time ≤ SECONDS (with a
  target as well: the cheapest setting that meets the target within the budget).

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

Bake model (per candidate patch-area fraction f × samples × solver × tol), from the Cornell box::

    time  = t_ff(P)·(samples/4)^b_s + t_other(P) + t_solve(solver, tol)·(P/P₀)^b_P
    error = sqrt(e_patch(√f)² + max(0, e_smp(samples)² − e_smp(4)²) + max(0, e_solve² − e_solve(GS, 1e-4)²))

(a bake that ``radiosity.solve`` would do with clustered form factors, beyond
``pipeline.DENSE_MAX_PATCHES`` patches: time = t_clustered(P)·(samples/4)^b_s, a power law fitted
on the clustered bakes the patch-size study times, whatever the solver: it is Jacobi then)

P the scene's patch count at f × its default area, t_ff, t_other power laws in P (and b_P the
exponent of the solve time in P) from the patch-size study, b_s from the samples study, e_patch the
patch-size error against the truth (the fine reference's own error taken out in quadrature, see
:func:`raytrace.fits.fit_power_vs_truth`), e_smp the error of B from sampling the form factors
(Cornell box, against 64 samples at the same patches, likewise), e_solve
the solver's error against the direct solve. The patch-size curve was measured at 4 samples with
Gauss–Seidel at 1e-4, so only what is worse than those settings adds to its error. Tolerances
whose solver error exceeds a tenth of the patch-size error are not considered (an unconverged
solve darkens every patch alike). Montecarlo form factors are never chosen: on the measured curves
they are less accurate than analytic ones at every time.
"""
from __future__ import annotations

import json
import math
import os

from raytrace.fits import evaluate
from raytrace.render.sampling import is_square
from raytrace.scene.model import with_shadow_samples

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
AREA_FRACTIONS = tuple(2.0 ** (k / 2) for k in range(-6, 11))      # 0.125 … 32 × the default area
SAMPLE_CANDIDATES = (1, 2, 4, 8, 16, 32)
SOLVERS = ("jacobi", "gauss-seidel", "progressive")
SOLVER_SHARE = 0.1          # a solver's error may be at most this share of the patch-size error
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


def _series(model: dict, name: str) -> dict:
    for s in model["series"]:
        if s["name"] == name:
            for k, f in (s.get("fits") or {}).items():
                if f is None and k in ("time", "error", "rays", "form_factor_s"):
                    raise ValueError(f"cost model series '{name}' has too few points for its {k} fit "
                                     "(re-run its study with more --values)")
            return s
    raise ValueError(f"cost model has no series '{name}'")


def _need(models: dict, key: str) -> dict:
    if key not in models:
        raise ValueError(f"cost models lack '{key}' (run the matching study with --save-model)")
    return models[key]


def _in_range(fit, x) -> bool:
    lo, hi = fit["x_range"]
    return lo <= x <= hi


def _select(cands, target, budget):
    """(choice, within_budget, target_met) by the module's rule."""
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


def _check(kind, quality, time_budget, target_error):
    if quality is not None and quality not in QUALITIES:
        raise ValueError(f"quality must be one of {', '.join(QUALITIES)}, not {quality!r}")
    if time_budget is not None and not time_budget > 0:
        raise ValueError("--time-budget must be > 0 seconds")
    if target_error is not None and not target_error > 0:
        raise ValueError("--target-error must be > 0")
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
    from raytrace.scene.model import load_scene
    m = load_models(models)
    spp_m = _need(m, "raytrace/spp")
    sc = load_scene(scene) if scene is not None else None
    W = int(width or (sc.render["width"] if sc else DEFAULT_WIDTH))
    H = int(height or (sc.render["height"] if sc else DEFAULT_HEIGHT))
    W0, H0 = spp_m["settings"]["width"], spp_m["settings"]["height"]
    k = (W * H) / (W0 * H0)
    tfit = spp_m["fits_all"]["time"]                    # time_s = a + b·spp at W0×H0
    a, b = max(tfit["a"], 0.0), max(tfit["b"], 1e-12)
    fam = {f: _series(spp_m, f"spp-{f}")["fits"]["error"] for f in ("grid", "lattice")}
    reflective = True if sc is None else _reflective(sc)
    fixed = dict(fixed or {})
    spps = [int(fixed["spp"])] if fixed.get("spp") else list(SPP_CANDIDATES)
    basis = {
        "models": _models_name(models),
        "measured": f"{spp_m.get('date')} on {_machine(spp_m)}",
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
        dm = _need(m, "raytrace/depth")
        ds = _series(dm, "depth")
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
        sm = _need(m, "raytrace/shadow-samples")
        ss = _series(sm, "shadow-samples")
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
                              "extrapolated": not _in_range(fam[pat], s)
                                              or (efit is not None and d is not None and not _in_range(efit, d))
                                              or (n is not None and not _in_range(sh_err, n))})
    return cands, basis


def apply_scene(scene, choice: dict):
    """The scene with the choice's scene-level settings (shadow samples of every area light)
    applied: a copy; render it with ``raytrace.render(scene, **choice["render_kwargs"])``."""
    from raytrace.scene.model import load_scene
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
    quality, target = _check("render", quality, time_budget, target_error)
    cands, basis = render_candidates(scene, width, height, models, fixed)
    c, within, met = _select(cands, target, time_budget)
    basis["rule"] = _rule(target, time_budget)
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


# ------------------------------------------------------------------------------------------------
# bake
# ------------------------------------------------------------------------------------------------

def _bakes_clustered(scene, max_area: float, patches: int) -> bool:
    """Would ``radiosity.solve(matrix="auto")`` use clustered form factors here?"""
    from radiosity import clustered
    from radiosity import pipeline
    from radiosity.form_factors import scene_patches
    if patches <= pipeline.DENSE_MAX_PATCHES:
        return False
    nested = scene_patches(scene, max_area, group=clustered.default_group(patches))
    return nested.clusters.count <= nested.count * pipeline.MAX_CLUSTER_SHARE


def bake_candidates(scene=None, models=None, fixed=None) -> tuple[list, dict]:
    """(candidates, basis) for radiosity: patch-area fraction × samples × solver × tol."""
    import raytrace
    from radiosity.form_factors import scene_patches
    from radiosity.patches import default_max_area

    from raytrace.scene.model import shipped_scene
    m = load_models(models)
    pm = _need(m, "radiosity/patch-size")
    ps = _series(pm, "cornell")
    fm = _need(m, "radiosity/form-factors")
    fs = _series(fm, "cornell")                      # B against many samples, same patches
    sm = _need(m, "radiosity/solver")
    P0 = sm["settings"]["patches"]
    sc = raytrace.load_scene(scene if scene is not None else shipped_scene("cornell_box_classic.toml"))
    a0 = default_max_area(sc.flat()[0])
    fixed = dict(fixed or {})
    e_smp_fit = fs["fits"].get("error_true") or fs["fits"]["error"]
    e_smp = lambda n: evaluate(e_smp_fit, n)  # noqa: E731
    b_s = fs["fits"]["form_factor_s"]["b"]
    pf = ps["fits"]
    e_patch_fit = pf.get("error_true") or pf["error"]
    b_solve = max(pf["solve_s_vs_patches"]["b"], 1.0)   # measured (Gauss–Seidel); at least linear
    solvers = {name: _series(sm, name) for name in SOLVERS}
    e_sv_ref = evaluate(solvers["gauss-seidel"]["fits"]["error"], 1e-4)
    fracs = [float(fixed["max_patch_area"]) / a0] if fixed.get("max_patch_area") else list(AREA_FRACTIONS)
    samples = [int(fixed["samples"])] if fixed.get("samples") else list(SAMPLE_CANDIDATES)
    pairs = []
    for name, s in solvers.items():
        if fixed.get("solver") and name != fixed["solver"]:
            continue
        tols = [float(fixed["tol"])] if fixed.get("tol") else [r["x"] for r in s["rows"]]
        pairs += [(name, tol) for tol in tols]
    if fixed.get("solver") == "direct":
        pairs = [("direct", None)]
    t_clustered = pf.get("clustered_s_vs_patches")
    cands = []
    for f in fracs:
        P = scene_patches(sc, f * a0).count
        e_p = evaluate(e_patch_fit, math.sqrt(f))
        t_ff, t_other = evaluate(pf["form_factor_s_vs_patches"], P), evaluate(pf["other_s_vs_patches"], P)
        clustered = t_clustered is not None and _bakes_clustered(sc, f * a0, P)
        for n in samples:
            e_f2 = max(0.0, e_smp(n) ** 2 - e_smp(4) ** 2)
            for name, tol in pairs:
                if name == "direct":
                    e_s, t_s = 0.0, sm["reference"]["time_s"] * (P / P0) ** 3
                else:
                    sf = solvers[name]["fits"]
                    e_s = evaluate(sf["error"], tol)
                    t_s = evaluate(sf["time"], tol) * (P / P0) ** b_solve
                if e_s > SOLVER_SHARE * e_p and not fixed.get("tol"):
                    continue   # an unconverged solve biases every patch the same way: keep it negligible
                e_s2 = max(0.0, e_s ** 2 - e_sv_ref ** 2)
                t = t_ff * (n / 4) ** b_s + t_other + t_s
                if clustered:   # clustered form factors, solved with Jacobi whatever the solver
                    t = evaluate(t_clustered, P) * (n / 4) ** b_s
                cands.append({"max_patch_area_fraction": f, "max_patch_area": f * a0, "patches": P, "samples": n,
                              "solver": name, "tol": tol, "predicted_time_s": t,
                              "predicted_error": math.sqrt(e_p ** 2 + e_f2 + e_s2),
                              "error_parts": {"patch_size": e_p, "samples": math.sqrt(e_f2), "solver": math.sqrt(e_s2)},
                              "extrapolated": not _in_range(e_patch_fit, math.sqrt(f))
                                              or not _in_range(e_smp_fit, n)})
    basis = {
        "models": _models_name(models),
        "measured": f"{pm.get('date')} on {_machine(pm)}",
        "patch_size": (f"radiosity/patch-size on {pm.get('scene')} against {pm['reference']['setting']['fraction']:g}× "
                       f"the default area: error = {e_patch_fit['a']:.4g}·(patch edge / default edge)"
                       f"^{e_patch_fit['b']:.3f} against the truth (the reference's own error "
                       f"{e_patch_fit.get('reference_error', 0):.3g} taken out in quadrature; 4 samples, "
                       f"Gauss–Seidel 1e-4); form factors "
                       f"{_pl(pf['form_factor_s_vs_patches'])} s, the rest {_pl(pf['other_s_vs_patches'])} s in the "
                       f"patch count P (this scene: default area {a0:.4g})"),
        "samples": (f"radiosity/form-factors, Cornell box, B against {fs.get('reference', {}).get('samples')} samples: "
                    f"error = {e_smp_fit['a']:.4g}·samples^{e_smp_fit['b']:.3f} against the truth, adding to the "
                    f"patch-size error only below 4 samples; form-factor time ∝ samples^{b_s:.3f}; montecarlo form "
                    "factors are never chosen (less accurate than analytic at every measured time)"),
        "solver": (f"radiosity/solver on {sm.get('scene')} ({P0} patches) against the direct solve; time ∝ "
                   f"P^{b_solve:.3f} (the patch-size study's solve time); "
                   f"only tolerances whose solver error ≤ {SOLVER_SHARE:g} × the patch-size error"),
        "error": ("relative RMSE of B at fixed points, against the converged answer as extrapolated from a fine "
                  "solve (Cornell box); against that fine solve itself expect sqrt(error² + its own error²)"),
        "time": "radiosity.solve wall time on this machine",
    }
    return cands, basis


def _models_name(models) -> str:
    return models if isinstance(models, str) else ("<dict>" if isinstance(models, dict) else MODELS_PATH)


def _pl(fit) -> str:
    return f"{fit['a']:.3g}·P^{fit['b']:.3f}"


def choose_bake(quality=None, time_budget=None, target_error=None, scene=None, models=None, fixed=None) -> dict:
    """Radiosity settings chosen from the measured curves (see the module docstring for the rule).

    Returns a dict: ``max_patch_area`` (absolute, scene units²), ``max_patch_area_fraction`` (of
    the scene's default), ``patches``, ``samples``, ``form_factor_method``, ``solver``, ``tol``,
    ``solve_kwargs`` (pass as ``radiosity.solve(scene, **solve_kwargs)``), ``predicted_error``,
    ``predicted_time_s``, ``quality``, ``target_error``, ``time_budget``, ``target_met``,
    ``within_budget``, ``extrapolated`` and ``basis``. Without ``scene`` the shipped
    ``cornell_box_classic.toml`` (the bake default) gives the patch counts and the default area.
    """
    quality, target = _check("bake", quality, time_budget, target_error)
    cands, basis = bake_candidates(scene, models, fixed)
    c, within, met = _select(cands, target, time_budget)
    basis["rule"] = _rule(target, time_budget)
    kw = {"max_patch_area": c["max_patch_area"], "form_factor_method": "analytic", "samples": c["samples"],
          "solver": c["solver"]}
    if c["tol"] is not None:
        kw["tol"] = c["tol"]
    return {**{k: c[k] for k in ("max_patch_area", "max_patch_area_fraction", "patches", "samples", "solver", "tol")},
            "form_factor_method": "analytic", "solve_kwargs": kw,
            "predicted_error": c["predicted_error"], "predicted_time_s": c["predicted_time_s"],
            "error_parts": c["error_parts"], "quality": quality, "target_error": target, "time_budget": time_budget,
            "target_met": met, "within_budget": within, "extrapolated": c["extrapolated"],
            "candidates": len(cands), "basis": basis}


def _rule(target, budget) -> str:
    if target is not None and budget is not None:
        return (f"cheapest setting with predicted error ≤ {target:g} and time ≤ {budget:g} s "
                "(else the most accurate within the budget)")
    if target is not None:
        return f"cheapest setting with predicted error ≤ {target:g} (else the most accurate)"
    return f"most accurate setting with predicted time ≤ {budget:g} s (else the fastest)"


def _machine(model) -> str:
    m = model.get("machine", {})
    return f"{m.get('cores')}-core {m.get('arch')}, {m.get('memory_gib')} GiB, warp {m.get('warp')}"


# ------------------------------------------------------------------------------------------------
# command line
# ------------------------------------------------------------------------------------------------

def add_quality_args(parser):
    """Add ``--quality``, ``--time-budget`` and ``--target-error`` to an argparse parser."""
    g = parser.add_argument_group("quality", "choose settings from the measured accuracy/time curves "
                                             "(docs/accuracy.md); explicit settings win over the choice")
    g.add_argument("--quality", choices=QUALITIES,
                   help="a preset target error: draft, default or high (render: relative RMSE 0.10, 0.05, 0.02; "
                        "bake: 0.25, 0.12, 0.08)")
    g.add_argument("--time-budget", type=float, metavar="SECONDS",
                   help="the most accurate settings predicted to finish within SECONDS")
    g.add_argument("--target-error", type=float, metavar="E",
                   help="the cheapest settings predicted to reach error E (the curve's metric)")
    return g


def requested(args) -> bool:
    """Did the command line ask for a choice?"""
    return any(getattr(args, k, None) is not None for k in ("quality", "time_budget", "target_error"))


def from_args(args, kind: str = "render", scene=None, width=None, height=None, fixed=None) -> dict | None:
    """``choose_render`` / ``choose_bake`` from parsed arguments; None when no quality flag was given."""
    if not requested(args):
        return None
    kw = dict(quality=args.quality, time_budget=args.time_budget, target_error=args.target_error, scene=scene,
              fixed=fixed)
    if kind == "render":
        return choose_render(width=width, height=height, **kw)
    if kind == "bake":
        return choose_bake(**kw)
    raise ValueError(f"kind must be 'render' or 'bake', not {kind!r}")


def summary(choice: dict) -> str:
    """One line for the console: what was chosen, and the predicted error and time."""
    if "spp" in choice:
        what = f"spp {choice['spp']}"
        if choice.get("max_depth") is not None:
            what += f", max_depth {choice['max_depth']}"
        if choice.get("shadow_samples") is not None:
            what += f", {choice['shadow_samples']} shadow samples per area light"
    else:
        what = (f"max_patch_area {choice['max_patch_area']:.4g} ({choice['max_patch_area_fraction']:.3g}× default, "
                f"{choice['patches']} patches), {choice['samples']} samples, {choice['solver']}"
                + (f" tol {choice['tol']:g}" if choice.get("tol") is not None else ""))
    flags = []
    if choice.get("target_met") is False:
        flags.append(f"target {choice['target_error']:g} not reachable: most accurate instead")
    if choice.get("within_budget") is False:
        flags.append(f"nothing fits {choice['time_budget']:g} s: fastest instead")
    if choice.get("extrapolated"):
        flags.append("extrapolated beyond the measured range")
    return (f"quality: {what}; predicted error {choice['predicted_error']:.3g}, time {choice['predicted_time_s']:.3g} s"
            + (f" ({'; '.join(flags)})" if flags else ""))
