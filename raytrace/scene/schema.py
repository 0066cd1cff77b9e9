"""Reading plain scene data (a TOML file or a dict) with one-line errors.

Every problem is raised as :class:`SceneError` whose message names the source (file or ``<dict>``)
and the dotted key, e.g. ``scene.toml: materials.red.kd: 1.3 is outside [0, 1]``. The command line
prints that line and exits with status 2; nothing raises a traceback at the user.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from raytrace.numerics import srgb_decode

class SceneError(ValueError):
    """A scene that cannot be loaded; the message is one line naming the source and the key."""


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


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
        return f"{self.path}.{k}" if self.path else k

    def fail(self, msg: str, k: str | None = None):
        where = self.key(k) if k is not None else (self.path or "(top level)")
        raise SceneError(f"{self.source}: {where}: {msg}")

    def finish(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            self.fail(f"unknown key '{unknown[0]}'", unknown[0])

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
        v = self.raw(k, required=required)
        return None if v is None else Table(self.source, self.key(k), v)

    def tables(self, k: str) -> list["Table"]:
        v = self.raw(k, default=[])
        if not isinstance(v, list):
            self.fail("expected an array of tables", k)
        return [Table(self.source, f"{self.key(k)}[{i}]", x) for i, x in enumerate(v)]

    def string(self, k: str, default: str | None = None, choices=None, required=False) -> str:
        v = self.raw(k, default, required)
        if not isinstance(v, str):
            self.fail(f"expected a string, got {v!r}", k)
        if choices is not None and v not in choices:
            self.fail(f"'{v}' is not one of {', '.join(choices)}", k)
        return v

    def boolean(self, k: str, default: bool) -> bool:
        v = self.raw(k, default)
        if not isinstance(v, bool):
            self.fail(f"expected true or false, got {v!r}", k)
        return v

    def number(self, k: str, default: float | None = None, lo=-math.inf, hi=math.inf,
               required=False, integer=False, lo_open=False) -> float:
        v = self.raw(k, default, required)
        if integer:
            if not isinstance(v, int) or isinstance(v, bool):
                self.fail(f"expected an integer, got {v!r}", k)
        elif not _is_number(v):
            self.fail(f"expected a number, got {v!r}", k)
        if not math.isfinite(v):
            self.fail(f"{v} is not finite", k)
        if v < lo or v > hi or (lo_open and v == lo):
            lo_b = "(" if lo_open else "["
            self.fail(f"{v} is outside {lo_b}{lo:g}, {hi:g}]", k)
        return int(v) if integer else float(v)

    def vector(self, k: str, n: int = 3, default=None, required=False, lo=-math.inf) -> np.ndarray:
        v = self.raw(k, default, required)
        return self.check_vector(v, n, k, lo)

    def check_vector(self, v, n, k, lo=-math.inf) -> np.ndarray:
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(_is_number(x) for x in v):
            self.fail(f"expected {n} numbers, got {v!r}", k)
        a = np.asarray(v, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            self.fail(f"{v!r} is not finite", k)
        if np.any(a < lo):
            self.fail(f"{v!r} has a component below {lo:g}", k)
        return a

    def colour(self, k: str, default=None, hi: float = 1.0, required=False) -> np.ndarray:
        """An RGB colour: [r, g, b], one number (grey) or '#rrggbb' (sRGB-encoded, made linear)."""
        v = self.raw(k, default, required)
        if isinstance(v, str):
            s = v.lstrip("#")
            if not v.startswith("#") or len(s) != 6 or any(c not in "0123456789abcdefABCDEF" for c in s):
                self.fail(f"'{v}' is not a #rrggbb colour", k)
            c = np.array([int(s[i:i + 2], 16) / 255.0 for i in (0, 2, 4)])
            rgb = srgb_decode(c)
        elif _is_number(v):
            rgb = np.full(3, float(v))
        else:
            rgb = self.check_vector(v, 3, k)
        if not np.all(np.isfinite(rgb)):
            self.fail(f"{v!r} is not finite", k)
        if np.any(rgb < 0) or np.any(rgb > hi):
            self.fail(f"{v!r} is outside [0, {hi:g}]", k)
        return rgb
