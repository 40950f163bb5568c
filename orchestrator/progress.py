"""A minimal progress bar on standard error, redrawn at most a few times a second.

The bar is also redrawn by a timer thread, so that its clock keeps going while one
long call (an FMU set-up, a communication step of a stiff FMU) holds the main thread:
a frozen bar would look like a hung program.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


class Progress:
    def __init__(self, total: int, label: str, stream: TextIO = sys.stderr, interval: float = 0.25):
        self.total, self.label, self.stream, self.interval = total, label, stream, interval
        self.start = time.perf_counter()
        self.done = 0
        self.note = ""
        self._last = 0.0
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._ticker = threading.Thread(target=self._tick, name="simuun-progress", daemon=True)
        self._ticker.start()

    def update(self, done: int, note: str = "") -> None:
        """Redraw with ``done`` of the total done; ``note`` (e.g. how many failed) follows the bar."""
        self.done, self.note = done, note
        now = time.perf_counter()
        if now - self._last < self.interval and done < self.total:
            return
        self._draw(now)

    def _tick(self) -> None:
        while not self._closed.wait(1.0):
            self._draw(time.perf_counter())

    def _draw(self, now: float) -> None:
        with self._lock:
            self._last = now
            fraction = self.done / self.total
            width = 30
            filled = int(width * fraction)
            elapsed = now - self.start
            eta = f"{elapsed / fraction - elapsed:5.1f}s left" if fraction > 0 else "   ...  "
            self.stream.write(
                f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] "
                f"{100 * fraction:5.1f}% {self.note} {elapsed:5.1f}s elapsed, {eta}"
            )
            self.stream.flush()

    def close(self, note: str | None = None) -> None:
        """Draw the bar as it ends (short of 100 % when the run stopped early), then a newline."""
        if note is not None:
            self.note = note
        self._closed.set()
        self._ticker.join()
        self._draw(time.perf_counter())
        self.stream.write("\n")
        self.stream.flush()
