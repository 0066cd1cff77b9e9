"""A study's result: the dict every study fills (tool, knob, machine, date, series, notes), the
fits and knee each series gets, and how a scene's path is shown in it."""
from __future__ import annotations

import datetime
import os

from raytrace.fits import FITTERS, fit_power, knee_index
from raytrace.tools.study.timing import machine


def new_result(tool: str, knob: str, **kw) -> dict:
    """A study's result: ``tool``, ``knob``, the fields given, this machine and today's date, and no
    series or notes yet."""
    return {"tool": tool, "knob": knob, **kw, "machine": machine(),
            "date": datetime.date.today().isoformat(), "series": [], "notes": []}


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


def display_path(path) -> str:
    """A scene file's path relative to the working directory when it lies below it, else as given;
    ``<scene>`` for a scene given as a dict or a Scene."""
    if not isinstance(path, str):
        return "<scene>"
    try:
        rel = os.path.relpath(path)
        return rel if not rel.startswith("..") else path
    except ValueError:  # pragma: no cover
        return path

