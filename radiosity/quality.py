"""Choose bake settings from the measured accuracy/time curves (``radiosity.bake(quality=...)``).

The rule and the request (``quality``, ``time_budget``, ``target_error``) are those of
:mod:`raytrace.render.quality`, which reads ``raytrace/data/cost_models.json``; the curves here
are the radiosity studies' (``radiosity study --save-model``).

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

import math

from raytrace.fits import evaluate
from raytrace.render.quality import (PRESETS, QUALITIES, check_request, flags, in_range, load_models,  # noqa: F401
                                     machine, models_name, need, requested, rule, select, series)
from raytrace.scene.model import shipped_scene
from raytrace.scene.loading import load_scene

from radiosity import clustered, pipeline
from radiosity.form_factors import scene_patches
from radiosity.patches import default_max_area

AREA_FRACTIONS = tuple(2.0 ** (k / 2) for k in range(-6, 11))      # 0.125 … 32 × the default area
SAMPLE_CANDIDATES = (1, 2, 4, 8, 16, 32)
SOLVERS = ("jacobi", "gauss-seidel", "progressive")
SOLVER_SHARE = 0.1          # a solver's error may be at most this share of the patch-size error
#: the scene a bake choice describes when none is given (the ``radiosity bake`` default)
DEFAULT_SCENE = "cornell_box_classic.toml"


def _bakes_clustered(scene, max_area: float, patches: int) -> bool:
    """Would ``radiosity.solve(matrix="auto")`` use clustered form factors here?"""
    if patches <= pipeline.DENSE_MAX_PATCHES:
        return False
    nested = scene_patches(scene, max_area, group=clustered.default_group(patches))
    return nested.clusters.count <= nested.count * pipeline.MAX_CLUSTER_SHARE


def bake_candidates(scene=None, models=None, fixed=None) -> tuple[list, dict]:
    """(candidates, basis) for radiosity: patch-area fraction × samples × solver × tol."""
    m = load_models(models)
    pm = need(m, "radiosity/patch-size")
    ps = series(pm, "cornell")
    fm = need(m, "radiosity/form-factors")
    fs = series(fm, "cornell")                      # B against many samples, same patches
    sm = need(m, "radiosity/solver")
    P0 = sm["settings"]["patches"]
    sc = load_scene(scene if scene is not None else shipped_scene(DEFAULT_SCENE))
    a0 = default_max_area(sc.flat()[0])
    fixed = dict(fixed or {})
    e_smp_fit = fs["fits"].get("error_true") or fs["fits"]["error"]
    e_smp = lambda n: evaluate(e_smp_fit, n)  # noqa: E731
    b_s = fs["fits"]["form_factor_s"]["b"]
    pf = ps["fits"]
    e_patch_fit = pf.get("error_true") or pf["error"]
    b_solve = max(pf["solve_s_vs_patches"]["b"], 1.0)   # measured (Gauss–Seidel); at least linear
    solvers = {name: series(sm, name) for name in SOLVERS}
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
        P = scene_patches(sc, f * a0, merge=True).count   # as radiosity.solve cuts them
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
                              "extrapolated": not in_range(e_patch_fit, math.sqrt(f))
                                              or not in_range(e_smp_fit, n)})
    basis = {
        "models": models_name(models),
        "measured": f"{pm.get('date')} on {machine(pm)}",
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


def choose_bake(quality=None, time_budget=None, target_error=None, scene=None, models=None, fixed=None) -> dict:
    """Radiosity settings chosen from the measured curves (see the module docstring for the rule).

    Returns a dict: ``max_patch_area`` (absolute, scene units²), ``max_patch_area_fraction`` (of
    the scene's default), ``patches``, ``samples``, ``form_factors``, ``solver``, ``tol``,
    ``solve_kwargs`` (pass as ``radiosity.solve(scene, **solve_kwargs)``), ``predicted_error``,
    ``predicted_time_s``, ``quality``, ``target_error``, ``time_budget``, ``target_met``,
    ``within_budget``, ``extrapolated`` and ``basis``. Without ``scene`` the shipped
    ``cornell_box_classic.toml`` (the bake default) gives the patch counts and the default area.
    """
    quality, target = check_request("bake", quality, time_budget, target_error)
    cands, basis = bake_candidates(scene, models, fixed)
    c, within, met = select(cands, target, time_budget)
    basis["rule"] = rule(target, time_budget)
    kw = {"max_patch_area": c["max_patch_area"], "form_factors": "analytic", "samples": c["samples"],
          "solver": c["solver"]}
    if c["tol"] is not None:
        kw["tol"] = c["tol"]
    return {**{k: c[k] for k in ("max_patch_area", "max_patch_area_fraction", "patches", "samples", "solver", "tol")},
            "form_factors": "analytic", "solve_kwargs": kw,
            "predicted_error": c["predicted_error"], "predicted_time_s": c["predicted_time_s"],
            "error_parts": c["error_parts"], "quality": quality, "target_error": target, "time_budget": time_budget,
            "target_met": met, "within_budget": within, "extrapolated": c["extrapolated"],
            "candidates": len(cands), "basis": basis}


def _pl(fit) -> str:
    return f"{fit['a']:.3g}·P^{fit['b']:.3f}"


def summary(choice: dict) -> str:
    """One line for the console: the chosen bake settings, and the predicted error and time."""
    what = (f"max_patch_area {choice['max_patch_area']:.4g} ({choice['max_patch_area_fraction']:.3g}× default, "
            f"{choice['patches']} patches), {choice['samples']} samples, {choice['solver']}"
            + (f" tol {choice['tol']:g}" if choice.get("tol") is not None else ""))
    return (f"quality: {what}; predicted error {choice['predicted_error']:.3g}, time {choice['predicted_time_s']:.3g} s"
            + flags(choice))
