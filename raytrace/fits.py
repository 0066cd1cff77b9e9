"""Curve fits of error and time against a setting, and the error metric they are fitted to.

The studies (:mod:`raytrace.tools.study`) fit these models to their measurements; the quality
presets evaluate them to choose settings. Every fit is a dict with ``model`` (``power``, ``exp``,
``linear`` or ``saturating``), its coefficients and ``r2``.
"""
from __future__ import annotations

import math

import numpy as np


def relative_rmse(x, ref) -> float:
    """sqrt(mean((x − ref)²)) / sqrt(mean(ref²)), in float64."""
    x = np.asarray(x, np.float64)
    ref = np.asarray(ref, np.float64)
    den = math.sqrt(float(np.mean(ref * ref)))
    return math.sqrt(float(np.mean((x - ref) ** 2))) / max(den, 1e-300)


def _usable(x, y, positive_x=True):
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    ok = np.isfinite(x) & np.isfinite(y) & (y > 0)
    if positive_x:
        ok &= x > 0
    return x[ok], y[ok]


def _r2(y, yhat) -> float:
    ss = float(((y - y.mean()) ** 2).sum())
    return 1.0 - float(((y - yhat) ** 2).sum()) / ss if ss > 0 else 1.0


def fit_power(x, y) -> dict | None:
    """Least squares of log y = log a + b·log x: ``y = a·x^b``. None with fewer than 2 usable points."""
    x, y = _usable(x, y)
    if len(x) < 2 or np.ptp(np.log(x)) == 0:
        return None
    A = np.stack([np.ones_like(x), np.log(x)], 1)
    (la, b), *_ = np.linalg.lstsq(A, np.log(y), rcond=None)
    if not abs(la) < 700:
        # x barely varies (two timings within noise of each other): the slope, and a with it,
        # is meaningless and a overflows; no fit
        return None
    return {"model": "power", "a": float(math.exp(la)), "b": float(b),
            "r2": _r2(np.log(y), A @ np.array([la, b])), "n": int(len(x)),
            "x_range": [float(x.min()), float(x.max())]}


def fit_exp(x, y) -> dict | None:
    """Least squares of log y = log a + x·log r: ``y = a·r^x``."""
    x, y = _usable(x, y, positive_x=False)
    if len(x) < 2 or np.ptp(x) == 0:
        return None
    A = np.stack([np.ones_like(x), x], 1)
    (la, lr), *_ = np.linalg.lstsq(A, np.log(y), rcond=None)
    if not (abs(la) < 700 and abs(lr) < 700):
        return None   # x barely varies: no meaningful fit (see fit_power)
    return {"model": "exp", "a": float(math.exp(la)), "r": float(math.exp(lr)),
            "r2": _r2(np.log(y), A @ np.array([la, lr])), "n": int(len(x)),
            "x_range": [float(x.min()), float(x.max())]}


def fit_linear(x, y) -> dict | None:
    """Least squares of y = a + b·x."""
    x, y = _usable(x, y, positive_x=False)
    if len(x) < 2 or np.ptp(x) == 0:
        return None
    A = np.stack([np.ones_like(x), x], 1)
    (a, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    return {"model": "linear", "a": float(a), "b": float(b), "r2": _r2(y, A @ np.array([a, b])),
            "n": int(len(x)), "x_range": [float(x.min()), float(x.max())]}


def fit_power_vs_truth(x, y, x_ref) -> dict | None:
    """The error law against the true answer when the reference itself is a setting x_ref of the
    same knob: least squares (in logs) of ``y = c·sqrt(x^(2d) + x_ref^(2d))``, i.e. the sweep's
    error ``c·x^d`` and the reference's ``c·x_ref^d`` adding in quadrature (independent errors:
    patch meshes that are not nested, sample sets that differ). Reported as ``y = a·x^b``."""
    x, y = _usable(x, y)
    if len(x) < 3 or not x_ref or x_ref <= 0:
        return None
    ly = np.log(y)
    best = None
    for d in np.concatenate([np.linspace(-3.0, -0.02, 150), np.linspace(0.02, 3.0, 150)]):
        g = 0.5 * np.log(x ** (2 * d) + float(x_ref) ** (2 * d))
        lc = float(np.mean(ly - g))
        sse = float(((ly - lc - g) ** 2).sum())
        if best is None or sse < best[0]:
            best = (sse, d, lc, lc + g)
    _, d, lc, yhat = best
    return {"model": "power", "a": float(math.exp(lc)), "b": float(d), "r2": _r2(ly, yhat), "n": int(len(x)),
            "x_range": [float(x.min()), float(x.max())], "x_ref": float(x_ref),
            "reference_error": float(math.exp(lc) * float(x_ref) ** d)}


def fit_saturating(x, y) -> dict | None:
    """Least squares of ``y = a + b·(1 − q^x)/(1 − q)`` (q on a grid in (0, 1), then a and b linear):
    a geometric series, e.g. the rays traced up to depth x when each bounce keeps a share q."""
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 3 or np.ptp(x) == 0:
        return None
    best = None
    for q in np.linspace(0.005, 0.995, 199):
        g = (1.0 - q ** x) / (1.0 - q)
        A = np.stack([np.ones_like(x), g], 1)
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        sse = float(((A @ coef - y) ** 2).sum())
        if best is None or sse < best[0]:
            best = (sse, q, coef, A @ coef)
    _, q, (a, b), yhat = best
    return {"model": "saturating", "a": float(a), "b": float(b), "q": float(q), "r2": _r2(y, yhat),
            "n": int(len(x)), "x_range": [float(x.min()), float(x.max())]}


FITTERS = {"power": fit_power, "exp": fit_exp, "linear": fit_linear, "saturating": fit_saturating}


def evaluate(fit: dict, x):
    """The fitted model at x (scalar or array)."""
    x = np.asarray(x, np.float64)
    m = fit["model"]
    if m == "power":
        y = fit["a"] * x ** fit["b"]
    elif m == "exp":
        y = fit["a"] * fit["r"] ** x
    elif m == "saturating":
        y = fit["a"] + fit["b"] * (1.0 - fit["q"] ** x) / (1.0 - fit["q"])
    else:
        y = fit["a"] + fit["b"] * x
    return float(y) if y.ndim == 0 else y


def describe_fit(fit: dict | None, y: str, x: str) -> str:
    """e.g. ``time_s = 0.0123·spp^0.97 (R² 0.998)``."""
    if not fit:
        return f"{y}: too few points to fit"
    if fit["model"] == "power":
        s = f"{y} = {fit['a']:.4g}·{x}^{fit['b']:.3f}"
    elif fit["model"] == "exp":
        s = f"{y} = {fit['a']:.4g}·{fit['r']:.4f}^{x}"
    elif fit["model"] == "saturating":
        s = f"{y} = {fit['a']:.4g} + {fit['b']:.4g}·(1 − {fit['q']:.3f}^{x})/(1 − {fit['q']:.3f})"
    else:
        s = f"{y} = {fit['a']:.4g} + {fit['b']:.4g}·{x}"
    if fit.get("x_ref") is not None:
        s += f" against the truth, the reference {x} = {fit['x_ref']:g} erring ≈ {fit['reference_error']:.3g}"
    return f"{s} (R² {fit['r2']:.3f})"


def knee_index(times, errors, min_depth: float = 0.05) -> int | None:
    """Knee of an error-against-time curve: the point farthest below the chord between the cheapest
    and the most expensive point, in log–log space with both axes scaled to [0, 1] (Kneedle).
    None with fewer than 3 usable points, or when no point lies more than ``min_depth`` (in those
    scaled units) below the chord: a straight line, or a curve whose returns grow, has no knee."""
    t = np.asarray(times, np.float64)
    e = np.asarray(errors, np.float64)
    ok = np.isfinite(t) & np.isfinite(e) & (t > 0) & (e > 0)
    idx = np.flatnonzero(ok)
    if len(idx) < 3:
        return None
    idx = idx[np.argsort(t[idx], kind="stable")]
    lt, le = np.log(t[idx]), np.log(e[idx])
    sx = (lt - lt[0]) / max(lt[-1] - lt[0], 1e-12)
    span = le.max() - le.min()
    sy = (le - le.min()) / max(span, 1e-12)
    # chord from the first point to the last; distance below it (error drops faster than the chord)
    x0, y0, x1, y1 = sx[0], sy[0], sx[-1], sy[-1]
    d = ((y1 - y0) * sx - (x1 - x0) * sy + x1 * y0 - y1 * x0) / math.hypot(x1 - x0, y1 - y0)
    # d > 0 for points below the chord (the convex "elbow" of a falling curve); a curve that bends
    # the other way (returns that do not diminish in log–log) or a straight line has no knee
    i = int(np.argmax(d))
    return int(idx[i]) if d[i] > min_depth else None
