"""Progress on long work: a bar on a terminal, a periodic line elsewhere (logs, CI); each with the
elapsed time, the rate and the time left (from the rate so far)."""
from __future__ import annotations

import sys
import time


class Progress:
    #: a bar left mid-line on a terminal (by work that was interrupted): :func:`end_line` ends it
    mid_line = None

    def __init__(self, label: str, total: int, enabled: bool = True, stream=None, unit: str = ""):
        self.label, self.total, self.enabled, self.unit = label, max(total, 1), enabled, unit
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = self.last = time.perf_counter()
        self.last_pct = -1

    def update(self, done: int):
        if not self.enabled:
            return
        now = time.perf_counter()
        pct = int(100 * done / self.total)
        if self.tty:
            if pct != self.last_pct:
                bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
                self.stream.write(f"\r{self.label} [{bar}] {pct:3d}% {self.timing(done, now)}\033[K")
                self.stream.flush()
                Progress.mid_line = self.stream
        elif now - self.last >= 2.0 or done >= self.total:
            self.stream.write(f"{self.label}: {pct}% ({self.timing(done, now)})\n")
            self.stream.flush()
            self.last = now
        self.last_pct = pct

    def timing(self, done: int, now: float | None = None) -> str:
        """``12.3s, 4.56M/s, 7.8s left``: elapsed, rate (items per second) and time left."""
        now = time.perf_counter() if now is None else now
        elapsed = now - self.start
        text = f"{elapsed:.1f}s"
        if done > 0 and elapsed > 0:
            rate = done / elapsed
            text += f", {_si(rate)}{self.unit}/s"
            if done < self.total:
                text += f", {_duration((self.total - done) / rate)} left"
        return text

    def close(self):
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
            Progress.mid_line = None


def end_line():
    """End a terminal progress bar that was left mid-line (before an ``interrupted`` message)."""
    stream, Progress.mid_line = Progress.mid_line, None
    if stream is not None:
        stream.write("\n")
        stream.flush()


def _si(x: float) -> str:
    for factor, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if x >= factor:
            return f"{x / factor:.3g}{prefix}"
    return f"{x:.3g}"


def _duration(s: float) -> str:
    if s < 60:
        return f"{s:.1f}s"
    m, s = divmod(int(round(s)), 60)
    if m < 60:
        return f"{m}m{s:02d}s"
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m"
