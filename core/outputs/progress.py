"""A progress bar on stderr for long runs (the CLI's; QGIS has its own feedback)."""

import sys
import time

__all__ = ["ProgressBar"]


class ProgressBar:
    """Progress bar on stderr, drawn only on a terminal and after a moment."""

    def __init__(self, enabled, stream=None, delay=0.4, width=30):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.delay, self.width = delay, width
        self.t0 = time.monotonic()
        self.span = (0.0, 1.0)
        self.label = "reducing"
        self.drawn = False
        self.last = -1

    def stage(self, label, lo, hi):
        self.label, self.span = label, (lo, hi)
        self(0.0)

    def __call__(self, fraction):
        if not self.enabled:
            return
        lo, hi = self.span
        f = min(max(lo + (hi - lo) * float(fraction), 0.0), 1.0)
        if not self.drawn and time.monotonic() - self.t0 < self.delay:
            return
        pct = int(round(100 * f))
        if pct == self.last and self.drawn:
            return
        self.last = pct
        n = int(round(self.width * f))
        self.stream.write(f"\r{self.label:<9} [{'#' * n}{'.' * (self.width - n)}] {pct:3d}%")
        self.stream.flush()
        self.drawn = True

    def close(self):
        if self.enabled and self.drawn:
            self.stream.write("\r" + " " * (self.width + 18) + "\r")
            self.stream.flush()
