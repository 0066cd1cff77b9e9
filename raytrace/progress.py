"""Progress on long work: a bar on a terminal, a periodic line elsewhere (logs, CI)."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, label: str, total: int, enabled: bool = True, stream=None):
        self.label, self.total, self.enabled = label, max(total, 1), enabled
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
                self.stream.write(f"\r{self.label} [{bar}] {pct:3d}% {now - self.start:6.1f}s")
                self.stream.flush()
        elif now - self.last >= 2.0 or done >= self.total:
            self.stream.write(f"{self.label}: {pct}% ({now - self.start:.1f}s)\n")
            self.last = now
        self.last_pct = pct

    def close(self):
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
