"""``radiosity study``: what accuracy costs in time for the radiosity solver, measured in one run.

=================  ================================================================================
knob               reference, error metric
=================  ================================================================================
``patch-size``     max_patch_area as a multiple of the scene's default ((diagonal/16)²/2).
                   Cornell box (``cornell_box_classic.toml``): against the same scene solved once at
                   ``--reference`` × the default area (0.25); relative RMSE of the radiosity B at a
                   fixed set of points on the non-emissive surfaces (the B of the patch containing
                   each point). White furnace (a closed 1×2×3 box, ρ = 0.8, every surface emitting):
                   against the analytic B = E/(1 − ρ); relative RMSE of B over the patches; solved
                   directly so only the form factors err; once with analytic, once with Monte Carlo
                   form factors.
``form-factors``   method (analytic, montecarlo) × samples, on two unit squares facing each other at
                   distance 1 and two sharing an edge at 90°: against the closed forms
                   (``radiosity.analytic``); the larger absolute error of the two object-to-object
                   form factors (area-weighted over the patches). And analytic form factors on the
                   Cornell box at 4× the default patch area: B against 64 samples at the same
                   patches (relative RMSE at the fixed points), the sampling error alone in the
                   patch-size metric.
``solver``         solver (jacobi, gauss-seidel, progressive) × tol on the Cornell box at the default
                   patch size, one F for all: against the direct solve of the same F; relative RMSE
                   of B, and the final residual. Time: the solve alone.
=================  ================================================================================

Cost models: ``time = a·x^b`` and ``error = c·x^d`` (numpy least squares in log–log space), with x
the patch count (time) and the patch edge relative to the default, √(area/default) (error), the
sample count, or the tolerance. See :mod:`raytrace.tools.study` for the shared helpers.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from raytrace.fits import describe_fit, fit_power, fit_power_vs_truth, relative_rmse
from raytrace.tools.study import best_of, display_path, emit, finish_series, new_result, parse_values, timed_rounds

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


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------

def fixed_points(scene, n: int = 4000, seed: int = 0, skip_emissive: bool = True, skip_buried: bool = True):
    """(triangle ids, points (k, 3)) drawn area-uniformly on the scene's triangles: n draws, less
    those buried inside closed objects (``radiosity.openness``; nobody sees them, and the solve
    gives each patch the radiosity of its visible part)."""
    verts, faces, _, mats, _ = scene.flat()
    tri = verts[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if skip_emissive:
        emissive = np.array([np.any(scene.materials[m].emission > 0) for m in mats])
        area = np.where(emissive, 0.0, area)
    rng = np.random.default_rng(seed)
    t = rng.choice(len(tri), size=n, p=area / area.sum())
    r = rng.random((n, 2))
    s = np.sqrt(r[:, 0])
    u, v = 1.0 - s, r[:, 1] * s
    p = u[:, None] * tri[t, 0] + v[:, None] * tri[t, 1] + (1.0 - u - v)[:, None] * tri[t, 2]
    if skip_buried:
        from raytrace.accel.accel import Accel

        from radiosity.openness import buried
        nrm = np.cross(tri[t, 1] - tri[t, 0], tri[t, 2] - tri[t, 0])
        keep = ~buried(scene, Accel(scene), p[:, None], nrm / np.linalg.norm(nrm, axis=1, keepdims=True))[:, 0]
        t, p = t[keep], p[keep]
    return t, p


def patch_at(pt, tri_ids, points) -> np.ndarray:
    """Index of the patch containing each point (cut from that point's triangle)."""
    out = np.full(len(points), -1, np.int64)
    order = np.argsort(pt.triangle, kind="stable")
    tsorted = pt.triangle[order]
    for t in np.unique(tri_ids):
        sel = np.flatnonzero(tri_ids == t)
        lo, hi = np.searchsorted(tsorted, [t, t + 1])
        cand = order[lo:hi]
        if len(cand) == 0:
            continue
        c = pt.corners[cand]                              # (k, 3, 3)
        e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
        d = points[sel][:, None, :] - c[None, :, 0]        # (m, k, 3)
        d11, d12, d22 = (e1 * e1).sum(-1), (e1 * e2).sum(-1), (e2 * e2).sum(-1)
        d1, d2 = (d * e1).sum(-1), (d * e2).sum(-1)
        den = d11 * d22 - d12 * d12
        b1 = (d22 * d1 - d12 * d2) / den
        b2 = (d11 * d2 - d12 * d1) / den
        inside = np.minimum(np.minimum(b1, b2), 1.0 - b1 - b2)   # ≥ 0 inside; the largest wins
        out[sel] = cand[np.argmax(inside, axis=1)]
    return out


def point_values(sol, tri_ids, points) -> np.ndarray:
    return sol.B[patch_at(sol.patches, tri_ids, points)]


def object_error(sol, ref) -> float:
    """Largest relative error of an object's area-mean B (any channel), emitters excluded."""
    worst = 0.0
    for name, o in ref.stats["objects"].items():
        b_ref = np.asarray(o["mean_B"])
        b = np.asarray(sol.stats["objects"].get(name, {}).get("mean_B", np.nan))
        if np.all(b_ref > 0):
            worst = max(worst, float(np.max(np.abs(b - b_ref) / b_ref)))
    return worst


def furnace_scene(rho: float = 0.8, L: float = 1.0) -> dict:
    """A closed 1×2×3 box, faces turned inwards, every surface with reflectance ρ and radiance L."""
    import trimesh
    box = trimesh.creation.box(extents=[1.0, 2.0, 3.0])
    return {"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
            "materials": {"w": {"kd": rho, "emission": L}},
            "objects": [{"name": "box", "type": "mesh", "material": "w", "vertices": box.vertices.tolist(),
                         "faces": box.faces[:, ::-1].tolist()}]}


def plates_scenes() -> dict:
    """The two closed-form configurations: name → (scene dict, exact F from object 0 to object 1)."""
    from radiosity import analytic
    cam = {"position": [0, 0, 5], "look_at": [0, 0, 0]}
    quad = lambda name, tf: {"name": name, "type": "quad", "material": "m", "size": [1, 1], "transforms": tf}  # noqa
    mats = {"m": {"kd": 0.5}}
    facing = [{"rotate": [1, 0, 0], "degrees": 180}, {"translate": [0, 0, 1]}]
    perp = [{"rotate": [1, 0, 0], "degrees": -90}, {"translate": [0, -0.5, 0.5]}]
    return {
        "parallel": ({"camera": cam, "materials": mats, "objects": [quad("a", []), quad("b", facing)]},
                     float(analytic.parallel_rectangles(1, 1, 1))),
        "perpendicular": ({"camera": cam, "materials": mats, "objects": [quad("a", []), quad("b", perp)]},
                          float(analytic.perpendicular_rectangles(1, 1, 1))),
    }


def object_ff(pt, F, a: int = 0, b: int = 1) -> float:
    """Area-weighted form factor from object a to object b."""
    ia, ib = pt.object == a, pt.object == b
    return float((pt.area[ia, None] * F[np.ix_(ia, ib)]).sum() / pt.area[ia].sum())


def _warm_up(device=None):
    """Compile the form-factor kernels (both methods) and the BVH queries on a tiny scene."""
    import radiosity
    sc = furnace_scene()
    for m in ("analytic", "montecarlo"):
        with np.errstate(all="ignore"):
            radiosity.solve(sc, max_patch_area=10.0, form_factor_method=m, samples=1, solver="direct", device=device)


#: Patch-area fractions of the extra clustered bakes the patch-size study times (besides its
#: reference): the chooser's time model for bakes beyond ``pipeline.DENSE_MAX_PATCHES``.
CLUSTERED_TIMING_FRACTIONS = (0.5, 0.1)


def _default_area(scene) -> float:
    from radiosity.patches import default_max_area
    return default_max_area(scene.flat()[0])


# ------------------------------------------------------------------------------------------------
# studies
# ------------------------------------------------------------------------------------------------

def study_patch_size(scene=None, values=None, reference=None, repeat=2, device=None, points=4000,
                     furnace=True, progress=False) -> dict:
    import radiosity
    import raytrace
    from raytrace.scene.model import shipped_scene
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
            res["series"].append(_furnace_series(method, repeat, device, progress))
    res["time_label"] = "time (s): radiosity.solve, best of repeats"
    res["error_label"] = "relative RMSE of B"
    res["notes"].append("x is the patch edge relative to the default, sqrt(max_patch_area / default); "
                        f"{describe_fit(s['fits']['time_vs_patches'], 'time_s', 'patches')}")
    return res


def _furnace_series(method, repeat, device, progress, rho=0.8, L=1.0) -> dict:
    import radiosity
    import raytrace
    sc = raytrace.load_scene(furnace_scene(rho, L))
    a0 = _default_area(sc)
    exact = math.pi * L / (1.0 - rho)
    rows = []
    with np.errstate(all="ignore"):
        timed = timed_rounds([lambda f=f: radiosity.solve(sc, max_patch_area=f * a0, form_factor_method=method,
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
    import radiosity
    import raytrace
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
    from raytrace.accel.accel import Accel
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
    import radiosity
    import raytrace
    from raytrace.scene.model import shipped_scene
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
    import radiosity
    import raytrace
    from raytrace.scene.model import shipped_scene

    from radiosity import solver as solver_mod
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


# ------------------------------------------------------------------------------------------------
# command line
# ------------------------------------------------------------------------------------------------

def add_study_parser(subparsers):
    from raytrace.tools.study import add_output_args

    """Add ``radiosity study`` to an argparse subparsers object; it runs :func:`run_study`."""
    p = subparsers.add_parser(
        "study", help="measure error against time for one accuracy knob (table + log-log plot)",
        description="Sweep a knob that trades accuracy for time and measure error against a reference: "
                    "patch-size (Cornell box against a fine solve, furnace against E/(1-ρ)), form-factors "
                    "(method × samples against the closed forms for parallel and perpendicular squares), "
                    "solver (solver × tol against the direct solve). Fits time = a·x^b and error = c·x^d.")
    p.add_argument("scene", nargs="?", help=f"scene for patch-size and solver (default: the shipped {DEFAULT_SCENE})")
    p.add_argument("--knob", choices=KNOBS, default="patch-size", help="what to sweep (default patch-size)")
    p.add_argument("--values", help="comma-separated settings: patch-size as multiples of the default area "
                                    "(default 16,8,4,2,1), form-factors as sample counts (1,2,4,…,64), "
                                    "solver as tolerances (0.1,…,1e-8)")
    p.add_argument("--reference", type=float, help="patch-size: the reference's area as a multiple of the default "
                                                   f"(default {DEFAULT_REFERENCE_FRACTION:g})")
    p.add_argument("--methods", help="form-factors: comma-separated methods (default analytic,montecarlo)")
    p.add_argument("--solvers", help="solver: comma-separated solvers (default jacobi,gauss-seidel,progressive)")
    p.add_argument("--patch-area", type=float,
                   help=f"form-factors: max_patch_area on the unit squares (default {FF_PATCH_AREA:g}); "
                        "solver: patch area as a multiple of the default (default 1)")
    p.add_argument("--points", type=int, default=4000, help="patch-size: fixed points B is compared at (default 4000)")
    p.add_argument("--no-furnace", action="store_true", help="patch-size: skip the white-furnace series")
    p.add_argument("--no-cornell", action="store_true", help="form-factors: skip the Cornell-box series")
    p.add_argument("--repeat", type=int, help="time each setting as the best of this many runs "
                                              "(default 3 for form-factors, else 2)")
    add_output_args(p)
    p.set_defaults(func=run_study)
    return p


def _names(text, allowed, what):
    if text is None:
        return None
    names = [x for x in text.replace(" ", "").split(",") if x]
    bad = [x for x in names if x not in allowed]
    if bad or not names:
        raise ValueError(f"--{what}: expected a comma-separated list of {', '.join(allowed)}")
    return names


def run_study(args) -> int:
    """Run ``radiosity study`` from parsed arguments; returns the exit status (0, or 2 on bad input)."""
    import os

    from raytrace.scene.schema import SceneError
    try:
        for target, exts in ((args.output, (".csv", ".json")), (args.plot, (".png",))):
            if target and os.path.splitext(target)[1].lower() not in exts:
                raise ValueError(f"{target}: expected {' or '.join(exts)}")
        if args.repeat is not None and args.repeat < 1:
            raise ValueError("--repeat must be at least 1")
        values = parse_values(args.values, int if args.knob == "form-factors" else float)
        if values and min(values) <= 0:
            raise ValueError("--values must be positive")
        methods = _names(args.methods, ("analytic", "montecarlo"), "methods")
        solvers = _names(args.solvers, ("jacobi", "gauss-seidel", "progressive"), "solvers")
        if args.points < 10:
            raise ValueError("--points must be at least 10")
        result = run_sweep(args.knob, args.scene, values, args.reference, args.repeat, args.device,
                           progress=not args.quiet, methods=methods, solvers=solvers, patch_area=args.patch_area,
                           points=args.points, furnace=not args.no_furnace,
                           cornell=not getattr(args, "no_cornell", False))
    except (ValueError, OSError, SceneError) as e:
        print(f"radiosity study: error: {e}", file=sys.stderr)
        return 2
    return emit(result, args, "radiosity study")


def main(argv=None) -> int:
    """Stand-alone entry (``python -m radiosity.tools.study ...``) until the CLI is wired."""
    import argparse
    ap = argparse.ArgumentParser(prog="radiosity")
    sub = ap.add_subparsers(dest="command", required=True)
    add_study_parser(sub)
    args = ap.parse_args(["study", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
