"""A study's output: its table (CSV or JSON), its plot (log–log error against time), its entry in a
cost-model file (``raytrace/data/cost_models.json`` is the one ``--quality`` and ``--time-budget``
read) and the short table printed on the terminal."""
from __future__ import annotations

import csv
import io
import json
import os
import sys

import numpy as np

from raytrace.fits import describe_fit
from raytrace.render.film import atomic_write


def _chmod_default(path: str) -> None:
    """atomic_write's temporary file is private (0600): give the result the usual mode."""
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(path, 0o666 & ~umask)
    except OSError:  # pragma: no cover
        pass


def _jsonable(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def write_table(path: str, result: dict) -> str:
    """Write ``result`` as JSON (everything) or CSV (one row per setting, with ``#`` header lines
    giving the reference, the metric and the fits; read it with ``pandas.read_csv(p, comment="#")``)."""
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


def check_plot_writer(path: str | None):
    """A ValueError, before a sweep, when ``--plot`` is asked for without matplotlib to draw it."""
    if not path:
        return
    try:
        import matplotlib  # noqa: F401  (optional: the ``study`` extra)
    except ImportError:
        raise ValueError(f"{path}: --plot needs matplotlib (pip install matplotlib, or the 'study' extra)") from None


def plot(path: str, result: dict, quiet: bool = False) -> bool:
    """Left: log–log error against time, one line per series, each point labelled with its
    setting and the knee ringed. Right: error against the knob's setting. Returns False (and says
    so) when matplotlib is not installed."""
    try:   # matplotlib is an optional extra (``study``): imported only here, so tables need no matplotlib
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
    ``<tool>/<knob>``: the file :mod:`raytrace.render.quality` and :mod:`radiosity.quality` read."""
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
                     "read by raytrace.render.quality and radiosity.quality. See docs/accuracy.md.")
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
