"""Simulation results: a numpy structured array with ``time`` and ``component.variable``.

The layout is fmpy's (``fmpy.simulate_fmu`` returns the same kind of array), so
``fmpy.util.write_csv`` and ``fmpy.util.read_csv`` work on it, and so does a
spreadsheet on the CSV.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy.util import write_csv

from .errors import SimulationError
from .files import write_atomically


# Results live in memory until the run ends: a run planning more is refused before it
# starts, and one that grows beyond (adaptive steps) stops with the rows it has.
MAX_RESULT_BYTES = 2 * 1024**3
FEWER_ROWS = "record every n-th step (output interval), fewer outputs, or a shorter run"


def max_rows(columns: int) -> int:
    """The most rows of ``columns`` doubles that fit in :data:`MAX_RESULT_BYTES`."""
    return MAX_RESULT_BYTES // (8 * columns)


class Recorder:
    """Collects rows of the recorded signals at output times into a preallocated array of
    ``capacity`` rows, which doubles when full, up to :func:`max_rows`."""

    def __init__(self, names: list[str], capacity: int):
        self.names = names
        self.max_rows = max_rows(len(names) + 1)
        self.data = np.empty((max(1, min(capacity, self.max_rows)), len(names) + 1))
        self.rows = 0

    def record(self, t: float, values: np.ndarray) -> None:
        if self.rows == len(self.data):  # a caller asked for more rows than it planned
            if self.rows >= self.max_rows:
                raise SimulationError(f"the results reached the limit of {MAX_RESULT_BYTES / 1e9:.3g} GB "
                                      f"({self.rows} rows of {self.data.shape[1]} columns) at t={t:g}: "
                                      + FEWER_ROWS)
            grown = np.empty((min(2 * self.rows, self.max_rows), self.data.shape[1]))
            grown[: self.rows] = self.data
            self.data = grown
        self.data[self.rows, 0] = t
        self.data[self.rows, 1:] = values
        self.rows += 1

    def result(self) -> np.ndarray:
        rows = self.rows  # the watchdog may read while the main thread records
        dtype = np.dtype([("time", np.float64)] + [(n, np.float64) for n in self.names])
        out = np.empty(rows, dtype=dtype)
        for i, name in enumerate(dtype.names):
            out[name] = self.data[:rows, i]
        return out


def write_results(result: np.ndarray, path: str | Path) -> Path:
    """Write results as CSV (header ``"time","body.link[1].x",...``), atomically.

    Runs writing the same file at once leave one whole CSV, the last one renamed over
    it (see :func:`~orchestrator.files.write_atomically`); a failure is an
    :class:`~orchestrator.files.OutputError` naming the file.
    """
    return write_atomically(path, lambda tmp: write_csv(tmp, result))
