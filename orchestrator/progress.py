"""A minimal progress bar on standard error, redrawn at most a few times a second."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int, label: str, stream=sys.stderr, interval: float = 0.25):
        self.total, self.label, self.stream, self.interval = total, label, stream, interval
        self.start = time.perf_counter()
        self._last = 0.0

    def update(self, done: int, note: str = "") -> None:
        """Redraw with ``done`` of the total done; ``note`` (e.g. how many failed) follows the bar."""
        now = time.perf_counter()
        if now - self._last < self.interval and done < self.total:
            return
        self._last = now
        fraction = done / self.total
        width = 30
        filled = int(width * fraction)
        elapsed = now - self.start
        eta = elapsed / fraction - elapsed if fraction > 0 else 0.0
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] "
                          f"{100 * fraction:5.1f}% {note} {elapsed:5.1f}s elapsed, {eta:5.1f}s left")
        self.stream.flush()

    def close(self, note: str = "") -> None:
        self.update(self.total, note)
        self.stream.write("\n")
        self.stream.flush()
