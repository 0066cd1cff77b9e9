"""Timing for the studies: the best of repeated runs, round-robin over the settings, and a short
description of the machine the times were measured on."""
from __future__ import annotations

import math
import os
import platform
import time

import numpy as np
import warp as wp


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
    return {"cpu": cpu, "cores": os.cpu_count(), "arch": platform.machine(), "memory_gib": mem,
            "os": platform.system(), "python": platform.python_version(), "numpy": np.__version__,
            "warp": wp.config.version}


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
