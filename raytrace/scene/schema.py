"""Reading plain scene data (a TOML file or a dict) with one-line errors.

Every problem is raised as :class:`SceneError` whose message names the source (file or ``<dict>``)
and the dotted key, e.g. ``scene.toml: materials.red.kd: 1.3 is outside [0, 1]``. The command line
prints that line and exits with status 2; nothing raises a traceback at the user.
"""
from __future__ import annotations

import math
import reprlib
from typing import Any

import numpy as np

from raytrace.limits import FLOAT32_MAX, MAX_INTEGER
from raytrace.numerics import srgb_decode

#: Messages quote values and keys cut to a readable length (a 2-million-character key, a
#: 5,000-deep nested array, a 401-digit integer are shown by their start).
MAX_QUOTE = 60
_repr = reprlib.Repr()
_repr.maxstring = _repr.maxother = _repr.maxlong = MAX_QUOTE
_repr.maxlist = _repr.maxtuple = _repr.maxdict = 6
_repr.maxlevel = 3


def short(v: Any) -> str:
    """``repr(v)`` cut to a readable length, whatever its size or depth."""
    try:
        r = _repr.repr(v)
    except Exception:  # noqa: BLE001 - a hostile __repr__
        r = f"<{type(v).__name__}>"
    return r if len(r) <= 2 * MAX_QUOTE else r[:2 * MAX_QUOTE] + "…"


def cut(text: str, n: int = 200) -> str:
    """One line of at most ``n`` characters."""
    text = " ".join(str(text).split("\n"))
    return text if len(text) <= n else text[:n] + "…"


class SceneError(ValueError):
    """A scene that cannot be loaded; the message is one line naming the source and the key."""


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def fits_float32(x) -> bool:
    """Is the number (int or float, any size) finite once it is a float32? (False for NaN, ±inf,
    1e39 and a 401-digit integer.)"""
    try:
        return abs(x) <= FLOAT32_MAX
    except (TypeError, OverflowError):
        return False


def number_problem(v, lo=-math.inf, hi=math.inf, integer=False, lo_open=False) -> str | None:
    """Why ``v`` is not a number of the kind a scene key or a setting takes, or None: an integer
    (not a bool) of at most ``MAX_INTEGER`` with ``integer``, else any int or float; finite in
    float32; within [lo, hi] (lo excluded with ``lo_open``)."""
    if integer:
        if not isinstance(v, (int, np.integer)) or isinstance(v, (bool, np.bool_)):
            return f"expected an integer, got {short(v)}"
        if abs(v) > MAX_INTEGER:
            return f"{short(v)} is too large (the limit is {MAX_INTEGER})"
    elif not _is_number(v):
        return f"expected a number, got {short(v)}"
    if not fits_float32(v):
        return f"{short(v)} is not finite in float32 (|x| ≤ {FLOAT32_MAX:.4g})"
    if v < lo or v > hi or (lo_open and v == lo):
        return f"{short(v)} is outside {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    return None


def check_setting(name: str, v, lo=-math.inf, hi=math.inf, integer=False, lo_open=False):
    """``v`` when it passes :func:`number_problem` (the rule of a scene's keys), None as it is; else a
    ValueError ``name: problem``. For the settings given to the API and on the command line
    (``name`` e.g. "cutoff (--cutoff)")."""
    if v is None:
        return None
    problem = number_problem(v, lo, hi, integer, lo_open)
    if problem:
        raise ValueError(f"{name}: {problem}")
    return int(v) if integer else float(v)


class Table:
    """A view of one table of the scene that tracks which keys were read.

    ``finish()`` raises on any key that was never read, so a typo is an error, not a silent default.
    """

    def __init__(self, source: str, path: str, data: Any):
        self.source, self.path = source, path
        if not isinstance(data, dict):
            self.fail(f"expected a table, got {type(data).__name__}")
        self.data, self.used = data, set()

    # -- errors -------------------------------------------------------------------------------
    def key(self, k: str) -> str:
        k = cut(k, MAX_QUOTE) if isinstance(k, str) else str(k)
        return f"{self.path}.{k}" if self.path else k

    def fail(self, msg: str, k: str | None = None):
        where = self.key(k) if k is not None else (self.path or "(top level)")
        raise SceneError(f"{cut(self.source)}: {cut(where)}: {cut(msg, 400)}")

    def finish(self):
        unknown = sorted(set(self.data) - self.used, key=str)
        if unknown:
            self.fail(f"unknown key {short(unknown[0])}", unknown[0])

    # -- typed getters --------------------------------------------------------------------------
    def has(self, k: str) -> bool:
        return k in self.data

    def raw(self, k: str, default: Any = None, required: bool = False) -> Any:
        self.used.add(k)
        if k not in self.data:
            if required:
                self.fail("missing required key", k)
            return default
        return self.data[k]

    def table(self, k: str, required: bool = False) -> "Table | None":
        if not self.has(k) and not required:
            self.used.add(k)
            return None
        return Table(self.source, self.key(k), self.raw(k, required=required))

    def tables(self, k: str) -> list["Table"]:
        v = self.raw(k, default=[])
        if not isinstance(v, list):
            self.fail("expected an array of tables", k)
        return [Table(self.source, f"{self.key(k)}[{i}]", x) for i, x in enumerate(v)]

    def string(self, k: str, default: str | None = None, choices=None, required=False) -> str:
        v = self.raw(k, default, required)
        if not isinstance(v, str):
            self.fail(f"expected a string, got {short(v)}", k)
        if choices is not None and v not in choices:
            self.fail(f"{short(v)} is not one of {', '.join(choices)}", k)
        if "\0" in v:
            self.fail("a string may not hold a NUL character", k)
        return v

    def boolean(self, k: str, default: bool) -> bool:
        v = self.raw(k, default)
        if not isinstance(v, bool):
            self.fail(f"expected true or false, got {short(v)}", k)
        return v

    def number(self, k: str, default: float | None = None, lo=-math.inf, hi=math.inf,
               required=False, integer=False, lo_open=False) -> float:
        v = self.raw(k, default, required)
        problem = number_problem(v, lo, hi, integer, lo_open)
        if problem:
            self.fail(problem, k)
        return int(v) if integer else float(v)

    def vector(self, k: str, n: int = 3, default=None, required=False, lo=-math.inf) -> np.ndarray:
        v = self.raw(k, default, required)
        return self.check_vector(v, n, k, lo)

    def check_vector(self, v, n, k, lo=-math.inf) -> np.ndarray:
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(_is_number(x) for x in v):
            self.fail(f"expected {n} numbers, got {short(v)}", k)
        if not all(fits_float32(x) for x in v):
            self.fail(f"{short(v)} is not finite in float32 (|x| ≤ {FLOAT32_MAX:.4g})", k)
        a = np.asarray([float(x) for x in v], dtype=np.float64)
        if np.any(a < lo):
            self.fail(f"{short(v)} has a component below {lo:g}", k)
        return a

    def colour(self, k: str, default=None, hi: float = 1.0, required=False) -> np.ndarray:
        """An RGB colour: [r, g, b], one number (grey) or '#rrggbb' (sRGB-encoded, made linear)."""
        v = self.raw(k, default, required)
        if isinstance(v, str):
            s = v.lstrip("#")
            if not v.startswith("#") or len(s) != 6 or any(c not in "0123456789abcdefABCDEF" for c in s):
                self.fail(f"{short(v)} is not a #rrggbb colour", k)
            c = np.array([int(s[i:i + 2], 16) / 255.0 for i in (0, 2, 4)])
            rgb = srgb_decode(c)
        elif _is_number(v):
            if not fits_float32(v):
                self.fail(f"{short(v)} is not finite in float32 (|x| ≤ {FLOAT32_MAX:.4g})", k)
            rgb = np.full(3, float(v))
        else:
            rgb = self.check_vector(v, 3, k)
        if not np.all(np.isfinite(rgb)):
            self.fail(f"{short(v)} is not finite", k)
        if np.any(rgb < 0) or np.any(rgb > hi):
            self.fail(f"{short(v)} is outside [0, {hi:g}]", k)
        return rgb
