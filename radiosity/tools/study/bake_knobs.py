"""The radiosity solver's studies, one per knob (patch-size, form-factors, solver): each solves at
every setting, times it and measures its error against a reference (the table in
:mod:`radiosity.tools.study`)."""
from __future__ import annotations

import math
import sys
import time

import numpy as np

import radiosity
import raytrace
from radiosity import solver as solver_mod
from radiosity.patches import default_max_area
from radiosity.tools.study.probes import (fixed_points, furnace_scene, object_error, object_ff, plates_scenes,
                                          point_values)
from raytrace.accel.accel import Accel
from raytrace.fits import describe_fit, fit_power, fit_power_vs_truth, relative_rmse
from raytrace.scene.model import shipped_scene
from raytrace.tools.study.results import display_path, finish_series, new_result
from raytrace.tools.study.timing import best_of, timed_rounds

KNOBS = ("patch-size", "form-factors", "solver")
DEFAULT_SCENE = "cornell_box_classic.toml"
DEFAULT_VALUES = {
    "patch-size": [16, 8, 4, 2, 1],                  # × the default max_patch_area
    "form-factors": [1, 2, 4, 8, 16, 32, 64],        # samples
    "solver": [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8],
}
FURNACE_VALUES = [64, 16, 4, 1]
DEFAULT_REFERENCE_FRACTION = 0.25
PROJECT_DEFAULTS = {"patch-size": 1.0, "form-factors": 4, "solver": 1e-4, "method": "analytic",
                    "solver_name": "gauss-seidel"}
METRIC_POINTS = ("relative RMSE of B at fixed points: sqrt(mean((B(p) - B_ref(p))^2)) / sqrt(mean(B_ref(p)^2)) "
                 "over {n} points drawn area-uniformly (seed 0) on the non-emissive surfaces and all three "
                 "channels, B(p) the radiosity of the patch containing p")
FF_PATCH_AREA = 0.01


def _warm_up(device=None):
    """Compile the form-factor kernels (both methods) and the BVH queries on a tiny scene."""
    sc = furnace_scene()
    for m in ("analytic", "montecarlo"):
        with np.errstate(all="ignore"):
            radiosity.solve(sc, max_patch_area=10.0, form_factors=m, samples=1, solver="direct", device=device)


#: Patch-area fractions of the extra clustered bakes the patch-size study times (besides its
#: reference): the chooser's time model for bakes beyond ``pipeline.DENSE_MAX_PATCHES``.
CLUSTERED_TIMING_FRACTIONS = (0.5, 0.1)


def _default_area(scene) -> float:
    return default_max_area(scene.flat()[0])


def study_patch_size(scene=None, values=None, reference=None, repeat=2, device=None, points=4000,
                     furnace=True, progress=False) -> dict:
    path = scene or shipped_scene(DEFAULT_SCENE)
    sc = raytrace.load_scene(path)
    fracs = sorted({float(v) for v in (values or DEFAULT_VALUES["patch-size"])}, reverse=True)
    ref_frac = float(reference or DEFAULT_REFERENCE_FRACTION)
    if ref_frac >= min(fracs):
        raise ValueError(f"--reference {ref_frac:g} must be finer (smaller) than every swept patch size")
    a0 = _default_area(sc)
    _warm_up(device)
    res = new_result("radiosity study", "patch-size", scene=display_path(path),
                     settings={"default_max_patch_area": a0, "form_factors": "analytic", "samples": 4,
                               "solver": "gauss-seidel", "tol": 1e-4, "points": points},
                     metric=METRIC_POINTS.format(n=points) + "; furnace: relative RMSE of B over the patches "
                            "against E/(1 − ρ)",
                     time=f"wall seconds of radiosity.solve() (patches, BVH, form factors, solve, statistics), "
                          f"best of {repeat} (one run when it takes over 2 s), kernels compiled first")
    t0 = time.perf_counter()
    ref = radiosity.solve(sc, max_patch_area=ref_frac * a0, device=device)
    ref_s = time.perf_counter() - t0
    tri_ids, pts = fixed_points(sc, points)
    ref_vals = point_values(ref, tri_ids, pts)
    res["reference"] = {"kind": "most accurate setting run once; analytic for the furnace",
                        "setting": {"max_patch_area": ref_frac * a0, "fraction": ref_frac},
                        "patches": ref.stats["patches"], "time_s": ref_s,
                        "description": f"Cornell box: the same scene at max_patch_area {ref_frac:g} × default "
                                       f"({ref_frac * a0:.4g}, {ref.stats['patches']} patches, run once, "
                                       f"{ref_s:.1f} s); furnace: B = E/(1 − ρ)"}
    rows = []
    timed = timed_rounds([lambda f=f: radiosity.solve(sc, max_patch_area=f * a0, device=device) for f in fracs], repeat)
    for f, (dt, sol) in zip(fracs, timed):
        st = sol.stats
        rows.append({"x": math.sqrt(f), "label_x": f"{f:g}×", "area_fraction": f, "max_patch_area": f * a0,
                     "patches": st["patches"],
                     "time_s": dt, "form_factor_s": st["form_factor_s"], "solve_s": st["solve_s"],
                     "other_s": max(dt - st["form_factor_s"] - st["solve_s"], 1e-6),
                     "error": relative_rmse(point_values(sol, tri_ids, pts), ref_vals),
                     "object_error": object_error(sol, ref), "iterations": st["iterations"]})
        if progress:
            print(f"  patch area {f:g}× default: {st['patches']} patches, {dt:.2f} s, error {rows[-1]['error']:.4g}",
                  file=sys.stderr)
    s = finish_series({"name": "cornell", "x_name": "patch edge / default edge", "rows": rows,
                       "label": "Cornell box vs fine reference (analytic FF, 4 samples)"},
                      default=math.sqrt(PROJECT_DEFAULTS["patch-size"]))
    s["fits"]["error_true"] = fit_power_vs_truth([r["x"] for r in rows], [r["error"] for r in rows],
                                                 math.sqrt(ref_frac))
    P = [r["patches"] for r in rows]
    s["fits"]["time_vs_patches"] = fit_power(P, [r["time_s"] for r in rows])
    s["fits"]["form_factor_s_vs_patches"] = fit_power(P, [r["form_factor_s"] for r in rows])
    s["fits"]["solve_s_vs_patches"] = fit_power(P, [r["solve_s"] for r in rows])
    s["fits"]["other_s_vs_patches"] = fit_power(P, [r["other_s"] for r in rows])
    s["fits"]["patches_vs_area_fraction"] = fit_power([r["area_fraction"] for r in rows], P)
    # beyond DENSE_MAX_PATCHES the bake switches to clustered form factors, whose time grows
    # otherwise: time a few clustered bakes too (the reference is one) for the chooser's model
    clustered = [(ref.stats["patches"], ref_s)] if ref.stats["matrix"] == "clustered" else []
    for f in CLUSTERED_TIMING_FRACTIONS:
        t1 = time.perf_counter()
        sol = radiosity.solve(sc, max_patch_area=f * a0, device=device, matrix="clustered")
        clustered.append((sol.stats["patches"], time.perf_counter() - t1))
    if len(clustered) >= 2:
        s["clustered_timing"] = [{"patches": n, "time_s": t} for n, t in sorted(clustered)]
        s["fits"]["clustered_s_vs_patches"] = fit_power([n for n, _ in clustered], [t for _, t in clustered])
    res["series"].append(s)
    if furnace:
        for method in ("analytic", "montecarlo"):
            res["series"].append(furnace_series(method, repeat, device, progress))
    res["time_label"] = "time (s): radiosity.solve, best of repeats"
    res["error_label"] = "relative RMSE of B"
    res["notes"].append("x is the patch edge relative to the default, sqrt(max_patch_area / default); "
                        f"{describe_fit(s['fits']['time_vs_patches'], 'time_s', 'patches')}")
    return res


def furnace_series(method, repeat, device, progress, rho=0.8, L=1.0) -> dict:
    """The white furnace solved directly at each of ``FURNACE_VALUES`` × the default patch area with
    one form-factor method: B against the analytic E/(1 − ρ), so only the form factors err."""
    sc = raytrace.load_scene(furnace_scene(rho, L))
    a0 = _default_area(sc)
    exact = math.pi * L / (1.0 - rho)
    rows = []
    with np.errstate(all="ignore"):
        timed = timed_rounds([lambda f=f: radiosity.solve(sc, max_patch_area=f * a0, form_factors=method,
                                                          samples=4, solver="direct", device=device)
                              for f in FURNACE_VALUES], repeat)
    for f, (dt, sol) in zip(FURNACE_VALUES, timed):
        B = sol.B
        err = relative_rmse(B, np.full_like(B, exact)) if np.isfinite(B).all() else float("inf")
        rows.append({"x": math.sqrt(f), "label_x": f"{f:g}×", "area_fraction": f, "patches": sol.stats["patches"],
                     "time_s": dt,
                     "error": err, "row_sum_error": sol.stats["row_sum_error"]})
        if progress:
            print(f"  furnace ({method}) {f:g}× default: {rows[-1]['patches']} patches, error {err:.3g}",
                  file=sys.stderr)
    return finish_series({"name": f"furnace-{method}", "x_name": "patch edge / default edge", "rows": rows,
                          "label": f"white furnace 1×2×3, ρ = {rho:g}, vs E/(1−ρ) ({method} FF, 4 samples, direct)"},
                         knee=False)


def study_form_factors(values=None, methods=("analytic", "montecarlo"), patch_area=FF_PATCH_AREA, repeat=3,
                       device=None, progress=False, scene=None, cornell=True, cornell_fraction=4.0,
                       cornell_reference=64, points=4000) -> dict:
    samples = sorted({int(v) for v in (values or DEFAULT_VALUES["form-factors"])})
    configs = {k: (raytrace.load_scene(s), exact) for k, (s, exact) in plates_scenes().items()}
    _warm_up(device)
    res = new_result("radiosity study", "form-factors", scene="two unit squares: parallel at distance 1; "
                     "perpendicular sharing an edge",
                     settings={"max_patch_area": patch_area, "methods": list(methods)},
                     reference={"kind": "analytic",
                                "description": "closed forms: parallel_rectangles(1, 1, 1) = "
                                               f"{configs['parallel'][1]:.6f}, perpendicular_rectangles(1, 1, 1) = "
                                               f"{configs['perpendicular'][1]:.6f} (radiosity.analytic)"},
                     metric="max over the two configurations of |F_ab - F_exact|, F_ab the area-weighted "
                            "object-to-object form factor",
                     time=f"seconds of the form-factor computation (radiosity.form_factors, both configurations "
                          f"summed), best of {repeat}, kernels compiled first")
    accels = {k: Accel(sc, device) for k, (sc, _) in configs.items()}
    jobs = [(method, n, k) for method in methods for n in samples for k in configs]
    timed = dict(zip(jobs, timed_rounds(
        [lambda method=method, n=n, k=k: radiosity.form_factors(configs[k][0], max_patch_area=patch_area, method=method,
                                                               samples=n, accel=accels[k]) for method, n, k in jobs],
        repeat)))
    for method in methods:
        rows = []
        for n in samples:
            row = {"x": n, "time_s": 0.0}
            errs = []
            for k, (sc, exact) in configs.items():
                dt, out = timed[(method, n, k)]
                pt, F, _ = out
                e = abs(object_ff(pt, F) - exact)
                row[f"error_{k}"] = e
                row["patches"] = row.get("patches", 0) + pt.count
                row["time_s"] += dt
                errs.append(e)
            row["error"] = max(errs)
            rows.append(row)
            if progress:
                print(f"  {method} {n} samples: {row['time_s']:.3f} s, error {row['error']:.3g}", file=sys.stderr)
        res["series"].append(finish_series({"name": method, "x_name": "samples", "rows": rows,
                                            "label": f"{method} form factors vs closed forms (max |ΔF|)"},
                                           default=PROJECT_DEFAULTS["form-factors"] if method == "analytic" else None))
    if cornell:
        res["series"].append(_cornell_samples_series(scene, samples, cornell_fraction, cornell_reference, repeat,
                                                     device, progress, points))
        res["reference"]["description"] += (f"; Cornell box: B with {cornell_reference} samples at the same "
                                            f"patches ({cornell_fraction:g}× the default area)")
        res["metric"] += ("; Cornell box: relative RMSE of B at fixed points (the patch containing each) against "
                          f"{cornell_reference} samples")
    res["error_label"] = "max |F - F_exact|  (Cornell: relative RMSE of B)"
    res["time_label"] = "time (s): form factors (squares) / radiosity.solve (Cornell), best of repeats"
    return res


def _cornell_samples_series(scene, samples, fraction, ref_samples, repeat, device, progress, points) -> dict:
    """Analytic form factors on the Cornell box: B against many samples at the same patches, so only
    the sampling of the form factors errs (the patch-size study measures the rest)."""
    sc = raytrace.load_scene(scene or shipped_scene(DEFAULT_SCENE))
    area = fraction * _default_area(sc)
    ref = radiosity.solve(sc, max_patch_area=area, samples=ref_samples, device=device)
    tri_ids, pts = fixed_points(sc, points)
    ref_vals = point_values(ref, tri_ids, pts)
    samples = [n for n in samples if n < ref_samples]
    timed = timed_rounds([lambda n=n: radiosity.solve(sc, max_patch_area=area, samples=n, device=device)
                          for n in samples], repeat)
    rows = []
    for n, (dt, sol) in zip(samples, timed):
        rows.append({"x": n, "time_s": dt, "form_factor_s": sol.stats["form_factor_s"], "patches": sol.stats["patches"],
                     "error": relative_rmse(point_values(sol, tri_ids, pts), ref_vals)})
        if progress:
            print(f"  Cornell box, {n} samples: {dt:.3f} s, error {rows[-1]['error']:.3g}", file=sys.stderr)
    s = finish_series({"name": "cornell", "x_name": "samples", "rows": rows,
                       "label": f"Cornell box B vs {ref_samples} samples ({ref.stats['patches']} patches, analytic)"},
                      default=PROJECT_DEFAULTS["form-factors"])
    s["reference"] = {"samples": ref_samples, "area_fraction": fraction, "patches": ref.stats["patches"]}
    s["fits"]["error_true"] = fit_power_vs_truth(samples, [r["error"] for r in rows], ref_samples)
    s["fits"]["form_factor_s"] = fit_power(samples, [r["form_factor_s"] for r in rows])
    return s


def study_solver(scene=None, values=None, solvers=("jacobi", "gauss-seidel", "progressive"), fraction=1.0,
                 repeat=3, device=None, progress=False) -> dict:
    path = scene or shipped_scene(DEFAULT_SCENE)
    sc = raytrace.load_scene(path)
    tols = sorted({float(v) for v in (values or DEFAULT_VALUES["solver"])}, reverse=True)
    a0 = _default_area(sc)
    pt, F, ff_s = radiosity.form_factors(sc, max_patch_area=fraction * a0, device=device)
    mats = sc.materials
    rho = np.array([mats[m].kd for m in pt.material], np.float64).reshape(-1, 3)
    E = np.pi * np.array([mats[m].emission for m in pt.material], np.float64).reshape(-1, 3)
    t_direct, direct = best_of(lambda: solver_mod.solve(F, rho, E, method="direct", areas=pt.area), repeat)
    res = new_result("radiosity study", "solver", scene=display_path(path),
                     settings={"max_patch_area": fraction * a0, "fraction": fraction, "patches": pt.count,
                               "form_factors": "analytic", "samples": 4, "form_factor_s": ff_s},
                     reference={"kind": "most accurate setting (exact for this F)", "setting": {"solver": "direct"},
                                "time_s": t_direct, "residual": direct.residual,
                                "description": f"the direct solve (numpy.linalg.solve) of the same F, {pt.count} "
                                               f"patches, residual {direct.residual:.2g}, {t_direct:.3f} s"},
                     metric="relative RMSE of B against the direct solve: sqrt(mean((B - B_direct)^2)) / "
                            "sqrt(mean(B_direct^2)) over patches and channels; also the solver's final residual",
                     time=f"seconds of radiosity.solver.solve() alone on a precomputed F, best of {repeat}")
    res["series"].append({"name": "direct", "x_name": "tol", "label": "direct (the reference)",
                          "rows": [{"x": "direct", "time_s": t_direct, "error": None, "residual": direct.residual,
                                    "iterations": 1}], "fits": {}, "knee": None})
    jobs = [(name, tol) for name in solvers for tol in tols]
    timed = dict(zip(jobs, timed_rounds(
        [lambda name=name, tol=tol: solver_mod.solve(F, rho, E, method=name, tol=tol, max_iters=100000, areas=pt.area)
         for name, tol in jobs], repeat)))
    for name in solvers:
        rows = []
        for tol in tols:
            dt, sol = timed[(name, tol)]
            rows.append({"x": tol, "time_s": dt, "error": relative_rmse(sol.B, direct.B), "residual": sol.residual,
                         "iterations": sol.iterations, "converged": bool(sol.converged)})
            if progress:
                print(f"  {name} tol {tol:g}: {dt:.4f} s, {sol.iterations} iterations, error {rows[-1]['error']:.3g}",
                      file=sys.stderr)
        res["series"].append(finish_series({"name": name, "x_name": "tol", "rows": rows, "label": name},
                                           default=PROJECT_DEFAULTS["solver"] if name == "gauss-seidel" else None))
    res["error_label"] = "relative RMSE of B vs direct"
    res["time_label"] = "time (s): the solve alone, best of repeats"
    res["notes"].append(f"form factors for this F took {ff_s:.2f} s, solving is a small share of a bake")
    return res


def run_sweep(knob, scene=None, values=None, reference=None, repeat=None, device=None, progress=False,
              methods=None, solvers=None, patch_area=None, points=4000, furnace=True, cornell=True) -> dict:
    if knob == "patch-size":
        return study_patch_size(scene, values, reference, repeat or 2, device, points, furnace, progress)
    if knob == "form-factors":
        return study_form_factors(values, tuple(methods or ("analytic", "montecarlo")),
                                  patch_area or FF_PATCH_AREA, repeat or 3, device, progress, scene=scene,
                                  cornell=cornell, points=points)
    if knob == "solver":
        return study_solver(scene, values, tuple(solvers or ("jacobi", "gauss-seidel", "progressive")),
                            patch_area or 1.0, repeat or 2, device, progress)
    raise ValueError(f"unknown knob '{knob}' (use {', '.join(KNOBS)})")

