"""``raytrace study``: what accuracy costs in time, measured on this machine in one run.

Each study sweeps one knob that trades accuracy for time, renders (or solves) at every setting,
times it (best of ``--repeat`` runs, kernels compiled first by a tiny warm-up render), measures its
error against a reference, fits a cost model in log–log space and writes a table (CSV or JSON) and
a plot (log–log error against time).

=================  ===================  ==============================================================
knob               default scene        reference, error metric
=================  ===================  ==============================================================
``spp``            ``edge_rich.toml``   the same scene at ``--reference`` spp (default 1024), two
                                        other seeds averaged; relative RMSE of linear radiance
``depth``          ``mirror_corridor``  max_depth ``--reference`` (default 96) with cut-off 0, same
                                        primary rays; relative RMSE of linear radiance
``cutoff``         ``mirror_corridor``  cut-off 0 at max_depth 96; relative RMSE of linear radiance
``shadow-samples`` ``cornell_box_``     ``--reference`` (default 1024) shadow rays per area light, two
                   ``classic.toml``     seeds averaged, the same primary rays; relative RMSE of linear
                                        radiance. Skipped (exit 0, saying so) for a scene without
                                        area lights
``gather``         ``cornell_box_``     final-gather rays per sample of the radiosity pass (0: the
                   ``classic.toml``     split render), one bake shared by all: for the shipped classic
                                        box the shipped path-traced reference at 96² (its emitter
                                        pixels left out, ``radiosity.tools.bench``); for another scene
                                        ``--reference`` (default 256) gather rays, two seeds averaged
=================  ===================  ==============================================================

Relative RMSE of linear radiance: ``sqrt(mean((img - ref)^2)) / sqrt(mean(ref^2))`` over every
pixel and channel.

Cost models (numpy least squares): ``error = c·x^d`` in log–log space for spp (one fit for square
spp, a jittered grid, one for the others, a jittered lattice, and one over all), cut-off and shadow
samples, ``time = a + b·x`` for spp and shadow samples (a fixed cost plus a cost per sample; the
log–log exponent ``time = a·x^b`` is reported beside it) and ``time = a·x^b`` for the cut-off. For
depth ``error = c·r^depth`` (each bounce keeps a share r of the light, so the truncated tail falls
geometrically), the rays traced a geometric series ``a + b·(1 − q^depth)/(1 − q)`` and time linear
in the rays. Every series also gets the trade-off exponent k of ``error ∝ time^k``, the slope of the
plotted curve, and its knee (the point of the log–log curve farthest below the chord between its
ends, after scaling both axes to [0, 1]; none for a straight line).

The helpers here (fits, knee, tables, plots, machine description) are shared with
:mod:`radiosity.tools.study`.
"""
from __future__ import annotations

import csv
import datetime
import io
import json
import math
import os
import platform
import sys
import time

import numpy as np

from raytrace.render.sampling import is_square
from raytrace.scene.model import with_shadow_samples
from raytrace.fits import (FITTERS, describe_fit, evaluate, fit_exp, fit_linear, fit_power,  # noqa: F401
                          fit_power_vs_truth, fit_saturating, knee_index, relative_rmse)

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


# ------------------------------------------------------------------------------------------------
# shared helpers: fits, knee, machine, tables, plots
# ------------------------------------------------------------------------------------------------

def machine() -> dict:
    """A short description of this machine and software, for the table's header."""
    mem = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemTotal:"):
                    mem = round(int(line.split()[1]) / 2 ** 20, 1)
    except OSError:
        pass
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import warp as wp
        warp_version = wp.config.version
    except Exception:  # pragma: no cover
        warp_version = None
    return {"cpu": cpu, "cores": os.cpu_count(), "arch": platform.machine(), "memory_gib": mem,
            "os": platform.system(), "python": platform.python_version(), "numpy": np.__version__,
            "warp": warp_version}


def best_of(fn, repeat: int, slow_s: float = 2.0, min_total_s: float = 0.5):
    """(best seconds, result of the best run) over at least ``repeat`` calls of ``fn()``; see
    :func:`timed_rounds`."""
    return timed_rounds([fn], repeat, slow_s, min_total_s)[0]


def timed_rounds(fns, repeat: int, slow_s: float = 2.0, min_total_s: float = 0.5) -> list:
    """[(best seconds, result of the best run)] for each of ``fns``, timed round-robin.

    Every round calls each function once, so a burst of load from other work on a shared machine
    falls on one run of many settings instead of all runs of one. ``repeat`` rounds at least;
    a setting slower than ``slow_s`` is not repeated (noise is then a small share), and a fast one
    is repeated (up to 4·repeat calls) until it has used ``min_total_s``, since the best time of a
    short run is the noisiest."""
    n = len(fns)
    best = [(math.inf, None)] * n
    spent = [0.0] * n
    calls = [0] * n
    repeat = max(1, int(repeat))
    for rnd in range(4 * repeat):
        active = [i for i in range(n)
                  if calls[i] == 0 or (best[i][0] <= slow_s and
                                       (rnd < repeat or spent[i] < min_total_s))]
        if not active:
            break
        for i in active:
            t0 = time.perf_counter()
            r = fns[i]()
            dt = time.perf_counter() - t0
            spent[i] += dt
            calls[i] += 1
            if dt < best[i][0]:
                best[i] = (dt, r)
    return best


def _chmod_default(path: str) -> None:
    """atomic_write's temporary file is private (0600): give the result the usual mode."""
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(path, 0o666 & ~umask)
    except OSError:  # pragma: no cover
        pass


def finish_series(series: dict, time_model: str = "power", error_model: str = "power",
                  x_key: str = "x", default=None, knee: bool = True) -> dict:
    """Add the fits (time and error against x, error against time) and the knee to a series."""
    rows = series["rows"]
    x = [r[x_key] for r in rows]
    t = [r["time_s"] for r in rows]
    e = [r["error"] for r in rows]
    series["fits"] = {
        "time": FITTERS[time_model](x, t),
        "error": FITTERS[error_model](x, e),
        "tradeoff": fit_power(t, e),
    }
    if time_model != "power":
        series["fits"]["time_power"] = fit_power(x, t)   # the log–log exponent, for comparison
    if error_model != "power":
        series["fits"]["error_power"] = fit_power(x, e)
    k = knee_index(t, e) if knee else None
    series["knee"] = ({"x": rows[k][x_key], "time_s": rows[k]["time_s"], "error": rows[k]["error"]}
                      if k is not None else None)
    if default is not None:
        series["default"] = default
    return series


def new_result(tool: str, knob: str, **kw) -> dict:
    return {"tool": tool, "knob": knob, **kw, "machine": machine(),
            "date": datetime.date.today().isoformat(), "series": [], "notes": []}


def _jsonable(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def write_table(path: str, result: dict) -> str:
    """Write ``result`` as JSON (everything) or CSV (one row per setting, with ``#`` header lines
    giving the reference, the metric and the fits; read it with ``pandas.read_csv(p, comment="#")``)."""
    from raytrace.render.film import atomic_write
    ext = os.path.splitext(path)[1].lower()
    if ext == ".json":
        text = json.dumps(result, indent=2, default=_jsonable) + "\n"
    elif ext == ".csv":
        text = table_csv(result)
    else:
        raise ValueError(f"{path}: the table must be .csv or .json")

    def write(p):
        with open(p, "w", newline="") as fh:
            fh.write(text)
    atomic_write(path, write)
    _chmod_default(path)
    return path


def table_csv(result: dict) -> str:
    buf = io.StringIO()
    m = result.get("machine", {})
    buf.write(f"# {result['tool']} --knob {result['knob']}; {result.get('scene', '')}\n")
    buf.write(f"# machine: {m.get('cores')}-core {m.get('arch')} {m.get('cpu')}, {m.get('memory_gib')} GiB, "
              f"warp {m.get('warp')}; date {result.get('date')}\n")
    ref = result.get("reference", {})
    buf.write(f"# reference: {ref.get('description', '')}\n")
    buf.write(f"# metric: {result.get('metric', '')}\n")
    buf.write(f"# time: {result.get('time', '')}\n")
    for s in result["series"]:
        f = s.get("fits", {})
        xn = s.get("x_name", "x")
        if not f:
            continue
        more = (("time_power", "time_s"), ("error_power", "error"), ("error_true", "error"))
        extra = "".join(f"{describe_fit(f[k], y, xn)}; " for k, y in more if f.get(k))
        buf.write(f"# fit [{s['name']}]: {describe_fit(f.get('time'), 'time_s', xn)}; "
                  f"{describe_fit(f.get('error'), 'error', xn)}; {extra}"
                  f"{describe_fit(f.get('tradeoff'), 'error', 'time_s')}\n")
        if s.get("knee"):
            buf.write(f"# knee [{s['name']}]: {xn} = {s['knee']['x']:g}\n")
    for note in result.get("notes", []):
        buf.write(f"# note: {note}\n")
    cols = ["series", "x_name", "x", "time_s", "error"]
    for s in result["series"]:
        for r in s["rows"]:
            for k in r:
                if k not in cols and k != "x" and not isinstance(r[k], (dict, list)):
                    cols.append(k)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for s in result["series"]:
        for r in s["rows"]:
            row = {"series": s["name"], "x_name": s.get("x_name", "x"), **r}
            w.writerow(["" if row.get(c) is None else _cell(row.get(c, "")) for c in cols])
    return buf.getvalue()


def _cell(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def plot(path: str, result: dict, quiet: bool = False) -> bool:
    """Left: log–log error against time, one line per series, each point labelled with its
    setting and the knee ringed. Right: error against the knob's setting. Returns False (and says
    so) when matplotlib is not installed."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"note: matplotlib is not installed, plot {path} skipped (pip install matplotlib)", file=sys.stderr)
        return False
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.6), dpi=100)
    log_x = True
    for s in result["series"]:
        rows = [r for r in s["rows"] if r.get("error") and r["error"] > 0 and r.get("time_s")]
        if not rows:
            continue
        t = [r["time_s"] for r in rows]
        e = [r["error"] for r in rows]
        line, = ax.loglog(t, e, "o-", ms=4, label=s.get("label", s["name"]))
        for r in rows:
            ax.annotate(_short(r.get("label_x", r["x"])), (r["time_s"], r["error"]), textcoords="offset points",
                        xytext=(3, 3), fontsize=7, color=line.get_color())
        k = s.get("knee")
        if k:
            ax.loglog([k["time_s"]], [k["error"]], "o", ms=11, mfc="none", mec=line.get_color())
        xs = [r["x"] for r in rows]
        if all(isinstance(x, (int, float)) for x in xs):
            bx.plot(xs, e, "o-", ms=4, color=line.get_color(), label=s.get("label", s["name"]))
            log_x &= min(xs) > 0 and max(xs) / min(xs) >= 8
            d = s.get("default")
            if isinstance(d, (int, float)):
                bx.axvline(d, color=line.get_color(), ls=":", lw=1)
    ax.set_xlabel(result.get("time_label", "time (s, best of repeats)"))
    ax.set_ylabel(result.get("error_label", "error"))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    bx.set_yscale("log")
    if log_x:
        bx.set_xscale("log")
    names = {s.get("x_name", "x") for s in result["series"] if s.get("fits")}
    bx.set_xlabel(" / ".join(sorted(names)) + "   (dotted: the project default)")
    bx.set_ylabel(result.get("error_label", "error"))
    bx.grid(True, which="both", alpha=0.3)
    m = result.get("machine", {})
    fig.suptitle(f"{result['tool']} --knob {result['knob']}   ({result.get('scene', '')}; {m.get('cores')}-core "
                 f"{m.get('arch')}, {result.get('date')})", fontsize=9)
    fig.tight_layout()
    from raytrace.render.film import atomic_write
    atomic_write(path, lambda p: fig.savefig(p, format="png"))
    _chmod_default(path)
    plt.close(fig)
    return True


def _short(x) -> str:
    if isinstance(x, str):
        return x
    return f"{x:g}"


def save_model(path: str, result: dict) -> None:
    """Merge this study's series (rows, fits, knee, reference) into a cost-model JSON file under
    ``<tool>/<knob>``: the file :mod:`raytrace.tools.quality` reads."""
    from raytrace.render.film import atomic_write
    data = {}
    if os.path.exists(path):
        with open(path) as fh:
            data = json.load(fh)
    key = f"{result['tool'].split()[0]}/{result['knob']}"
    keep = {k: result[k] for k in ("scene", "settings", "reference", "metric", "time", "date", "machine",
                                   "fits_all", "build_s", "notes") if k in result}
    keep["series"] = [{k: s[k] for k in ("name", "x_name", "rows", "fits", "knee", "default", "label", "reference")
                       if k in s}
                      for s in result["series"]]
    data.setdefault("models", {})[key] = keep
    data["about"] = ("Measured accuracy/time curves: `raytrace study` and `radiosity study` with --save-model; "
                     "read by raytrace.tools.quality. See docs/accuracy.md.")
    text = json.dumps(data, indent=1, default=_jsonable) + "\n"

    def write(p):
        with open(p, "w") as fh:
            fh.write(text)
    atomic_write(path, write)
    _chmod_default(path)


def report(result: dict, out=sys.stdout) -> None:
    """A short human-readable table of the study."""
    ref = result.get("reference", {})
    if result.get("skipped"):
        print(f"{result['tool']} --knob {result['knob']}: skipped: {result['skipped']}", file=out)
        return
    print(f"{result['tool']} --knob {result['knob']}: {result.get('scene', '')}", file=out)
    print(f"  reference: {ref.get('description', '')}", file=out)
    print(f"  metric: {result.get('metric', '')}", file=out)
    for s in result["series"]:
        xn = s.get("x_name", "x")
        print(f"  [{s.get('label', s['name'])}]", file=out)
        extra = [k for k in ("area_fraction", "residual", "iterations", "patches", "rays")
                 if any(k in r for r in s["rows"])]
        print(f"    {xn:>14} {'time_s':>10} {'error':>11}" + "".join(f" {k:>11}" for k in extra), file=out)
        for r in s["rows"]:
            cells = "".join(f" {_fmtnum(r.get(k)):>11}" for k in extra)
            print(f"    {_short(r['x']):>14} {r['time_s']:10.4f} {_fmtnum(r['error']):>11}{cells}", file=out)
        f = s.get("fits", {})
        if not f:
            continue
        print(f"    fit: {describe_fit(f.get('time'), 'time_s', xn)}", file=out)
        if f.get("time_power"):
            print(f"    fit: {describe_fit(f.get('time_power'), 'time_s', xn)}", file=out)
        print(f"    fit: {describe_fit(f.get('error'), 'error', xn)}", file=out)
        if f.get("error_power"):
            print(f"    fit: {describe_fit(f.get('error_power'), 'error', xn)}", file=out)
        if f.get("error_true"):
            print(f"    fit: {describe_fit(f.get('error_true'), 'error', xn)}", file=out)
        print(f"    fit: {describe_fit(f.get('tradeoff'), 'error', 'time_s')}", file=out)
        if s.get("knee"):
            d = s.get("default")
            print(f"    knee: {xn} = {_short(s['knee']['x'])}" + (f" (default {_short(d)})" if d is not None else ""),
                  file=out)
    for note in result.get("notes", []):
        print(f"  note: {note}", file=out)


def _fmtnum(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def parse_values(text: str | None, cast=float) -> list | None:
    """``"1,2,4"`` → [1, 2, 4] (None stays None)."""
    if text is None:
        return None
    out = []
    for part in str(text).replace(" ", "").split(","):
        if part:
            try:
                out.append(cast(float(part)) if cast is int else cast(part))
            except ValueError:
                raise ValueError(f"--values: '{part}' is not a number") from None
    if not out:
        raise ValueError("--values: no values given")
    return out


# ------------------------------------------------------------------------------------------------
# the ray tracer's studies
# ------------------------------------------------------------------------------------------------

def _render_fn(scene, accel, **kw):
    import raytrace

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
    import raytrace
    from raytrace.accel.accel import Accel
    from raytrace.scene.model import shipped_scene
    path = scene or shipped_scene(DEFAULT_SCENES["spp"])
    sc = raytrace.load_scene(path)
    values = sorted({int(v) for v in (values or DEFAULT_VALUES["spp"])})
    ref_spp = int(reference or DEFAULT_REFERENCE["spp"])
    W, H = int(width or sc.render["width"]), int(height or sc.render["height"])
    accel = Accel(sc, device)
    depth = sc.render["max_depth"]
    res = new_result("raytrace study", "spp", scene=_rel(path),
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
    from raytrace.accel.accel import Accel
    t0 = time.perf_counter()
    Accel(scene, device)
    return time.perf_counter() - t0


def study_depth(scene=None, values=None, reference=None, width=None, height=None, repeat=3, device=None,
                spp=1, cutoff=None, knob="depth", progress=False) -> dict:
    """Bounce depth (``knob="depth"``) or cut-off (``knob="cutoff"``) on the mirror corridor."""
    import raytrace
    from raytrace import numerics
    from raytrace.accel.accel import Accel
    from raytrace.scene.model import shipped_scene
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
    res = new_result("raytrace study", knob, scene=_rel(path),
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
        s = finish_series({"name": "depth", "x_name": "max_depth", "label": f"max_depth ({_rel(path)})",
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
        s = finish_series({"name": "cutoff", "x_name": "cutoff", "label": f"cut-off ({_rel(path)})", "rows": rows},
                          default=PROJECT_DEFAULTS["cutoff"])
    res["series"].append(s)
    res["error_label"] = "relative RMSE of linear radiance"
    return res


def study_shadow_samples(scene=None, values=None, reference=None, width=None, height=None, repeat=3, device=None,
                         spp=1, progress=False) -> dict:
    """Shadow rays per area light: error against many samples (two seeds averaged), the same
    primary rays (spp 1 through the pixel centres unless ``spp`` says otherwise)."""
    import raytrace
    from raytrace.accel.accel import Accel
    from raytrace.scene.model import shipped_scene
    path = scene or shipped_scene(DEFAULT_SCENES["shadow-samples"])
    sc = raytrace.load_scene(path)
    if not any(x.kind == "area" for x in sc.lights):
        return skipped_result("shadow-samples", SHADOW_SAMPLES_SKIP + f" in {_rel(path)}")
    values = sorted({int(v) for v in (values or DEFAULT_VALUES["shadow-samples"])})
    ref_n = int(reference or DEFAULT_REFERENCE["shadow-samples"])
    W, H = int(width or 128), int(height or 128)
    spp = int(spp or 1)
    accel = Accel(sc, device)
    res = new_result("raytrace study", "shadow-samples", scene=_rel(path),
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
                       "label": f"shadow samples per area light ({_rel(path)})"},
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
    import raytrace
    from radiosity.tools.reference import emitter_free_pixels, path_reference

    from raytrace.accel.accel import Accel
    from radiosity.two_pass import GATHER_FF_SAMPLES, baked_scene, emitters_without_area_light
    from raytrace.scene.model import shipped_scene
    import radiosity
    path = scene or shipped_scene(DEFAULT_SCENES["gather"])
    sc = raytrace.load_scene(path)
    if emitters_without_area_light(sc) or not any(x.kind == "area" for x in sc.lights):
        return skipped_result("gather", GATHER_SKIP + f" in {_rel(path)}")
    values = sorted({int(v) for v in (values or DEFAULT_VALUES["gather"])})
    classic = scene is None
    W, H = (96, 96) if classic else (int(width or 128), int(height or 128))
    spp = int(spp or 16)
    t0 = time.perf_counter()
    sol = radiosity.solve(sc, device=device, samples=GATHER_FF_SAMPLES)
    bake_s = time.perf_counter() - t0
    gathered, split = baked_scene(sc, sol, gather=True), baked_scene(sc, sol, split=True)
    accel, accel_split = Accel(gathered, device), Accel(split, device)
    res = new_result("raytrace study", "gather", scene=_rel(path),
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
                       "label": f"final-gather rays per sample ({_rel(path)}, {spp} spp)"},
                      time_model="linear", default=PROJECT_DEFAULTS["gather"])
    res["series"].append(s)
    if rows and rows[0]["x"] == 0:
        res["notes"].append(f"gather 0 (the split render: bake of indirect light drawn as it is): error "
                            f"{rows[0]['error']:.4g} in {rows[0]['time_s']:.3f} s (left out of the fits)")
    res["error_label"] = "relative RMSE of linear radiance"
    return res


def _rel(path) -> str:
    if not isinstance(path, str):
        return "<scene>"
    try:
        rel = os.path.relpath(path)
        return rel if not rel.startswith("..") else path
    except ValueError:  # pragma: no cover
        return path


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


# ------------------------------------------------------------------------------------------------
# command line
# ------------------------------------------------------------------------------------------------

def add_output_args(p):
    """The options every study shares: device, table and plot output, cost-model file, quiet."""
    p.add_argument("--device", choices=("cpu", "cuda"), help="where kernels run")
    p.add_argument("-o", "--output", metavar="OUT.csv|OUT.json", help="write the table here")
    p.add_argument("--plot", metavar="OUT.png", help="write the log-log plot of error against time here (matplotlib)")
    p.add_argument("--save-model", metavar="MODELS.json",
                   help="merge the measured curve and fits into this cost-model file (raytrace/data/cost_models.json "
                        "is the one --quality and --time-budget read)")
    p.add_argument("-q", "--quiet", action="store_true", help="print no table")


def add_study_parser(subparsers):
    """Add ``raytrace study`` to an argparse subparsers object; it runs :func:`run_study`."""
    p = subparsers.add_parser(
        "study", help="measure error against time for one accuracy knob (table + log-log plot)",
        description="Sweep a knob that trades accuracy for time, time every setting (best of --repeat, "
                    "kernels compiled first), measure its error against a reference (relative RMSE of "
                    "linear radiance), fit time = a·x^b and error = c·x^d (depth: linear time, error = c·r^depth) "
                    "and write a table and a log-log plot. Knobs: spp (edge_rich.toml against 1024 spp), "
                    "depth and cutoff (mirror_corridor.toml against max_depth 96, cut-off 0), "
                    "shadow-samples (cornell_box_classic.toml's area light against 1024 shadow rays), "
                    "gather (the radiosity pass's final-gather rays; cornell_box_classic.toml against its "
                    "shipped path-traced reference).")
    p.add_argument("scene", nargs="?", help="scene file (.toml); default: edge_rich.toml for spp, "
                                            "mirror_corridor.toml for depth and cutoff, cornell_box_classic.toml "
                                            "for shadow-samples and gather")
    p.add_argument("--knob", choices=KNOBS, default="spp", help="what to sweep (default spp)")
    p.add_argument("--values", help="comma-separated settings to sweep (default: spp 1,2,4,…,64; "
                                    "depth 0,1,2,3,4,5,6,8,12,16,24; cutoff 0.3,0.1,…,1e-5)")
    p.add_argument("--reference", type=float,
                   help="the reference setting: spp (default 1024), max_depth (default 96), cut-off (default 0), "
                        "shadow samples (default 1024) or gather rays (default 256; another scene than the "
                        "classic box only)")
    p.add_argument("--width", type=int, help="image width (default: the scene's; 128 for shadow-samples)")
    p.add_argument("--height", type=int, help="image height (default: the scene's; 128 for shadow-samples)")
    p.add_argument("--spp", type=int, help="samples per pixel for the depth, cutoff and shadow-samples sweeps "
                                           "(default 1) and the gather sweep (default 16)")
    p.add_argument("--repeat", type=int, default=3, help="time each setting as the best of this many runs (default 3)")
    add_output_args(p)
    p.set_defaults(func=run_study)
    return p


def run_study(args) -> int:
    """Run ``raytrace study`` from parsed arguments; returns the exit status (0, or 2 on bad input)."""
    from raytrace.scene.schema import SceneError
    try:
        for target, exts in ((args.output, (".csv", ".json")), (args.plot, (".png",))):
            if target and os.path.splitext(target)[1].lower() not in exts:
                raise ValueError(f"{target}: expected {' or '.join(exts)}")
        if args.repeat < 1:
            raise ValueError("--repeat must be at least 1")
        cast = float if args.knob == "cutoff" else int
        values = parse_values(args.values, cast)
        if values and args.knob in ("spp",) and min(values) < 1:
            raise ValueError("--values: spp must be ≥ 1")
        if values and args.knob == "shadow-samples" and min(values) < 1:
            raise ValueError("--values: shadow samples must be ≥ 1")
        if values and args.knob == "gather" and min(values) < 0:
            raise ValueError("--values: gather rays must be ≥ 0")
        if values and args.knob == "depth" and min(values) < 0:
            raise ValueError("--values: max_depth must be ≥ 0")
        result = run_sweep(args.knob, args.scene, values, args.reference, args.width, args.height, args.repeat,
                           args.device, args.spp, progress=not args.quiet)
    except (ValueError, OSError, SceneError) as e:
        print(f"raytrace study: error: {e}", file=sys.stderr)
        return 2
    return emit(result, args, "raytrace study")


def emit(result: dict, args, prog: str) -> int:
    """Print, write the table, the plot and the cost model as the arguments ask."""
    try:
        if not args.quiet:
            report(result)
        if args.output:
            write_table(args.output, result)
            if not args.quiet:
                print(f"wrote {args.output}", file=sys.stderr)
        if result.get("skipped"):
            print(f"{prog}: {args.knob} sweep skipped: {result['skipped']}", file=sys.stderr)
            return 0
        if args.plot and plot(args.plot, result) and not args.quiet:
            print(f"wrote {args.plot}", file=sys.stderr)
        if getattr(args, "save_model", None):
            save_model(args.save_model, result)
            if not args.quiet:
                print(f"updated {args.save_model} ({result['tool'].split()[0]}/{result['knob']})", file=sys.stderr)
    except (ValueError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    return 0


def main(argv=None) -> int:
    """Stand-alone entry (``python -m raytrace.tools.study ...``) until the CLI is wired."""
    import argparse
    ap = argparse.ArgumentParser(prog="raytrace")
    sub = ap.add_subparsers(dest="command", required=True)
    add_study_parser(sub)
    args = ap.parse_args(["study", *(sys.argv[1:] if argv is None else argv)])
    from raytrace.scene.schema import SceneError
    try:
        return args.func(args)
    except SceneError as e:
        print(f"raytrace study: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
