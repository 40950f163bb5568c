"""Simulation results: a numpy structured array with ``time`` and ``component.variable``.

The layout is fmpy's (``fmpy.simulate_fmu`` returns the same kind of array), so
``fmpy.util.write_csv`` and ``fmpy.util.read_csv`` work on it, and so does a
spreadsheet on the CSV.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy.util import write_csv

from .files import write_atomically


class Recorder:
    """Collects rows of the recorded signals at output times into a preallocated array."""

    def __init__(self, names: list[str], capacity: int):
        self.names = names
        self.data = np.empty((capacity, len(names) + 1))
        self.rows = 0

    def record(self, t: float, values: np.ndarray) -> None:
        if self.rows == len(self.data):  # a caller asked for more rows than it planned
            self.data = np.concatenate((self.data, np.empty_like(self.data)))
        self.data[self.rows, 0] = t
        self.data[self.rows, 1:] = values
        self.rows += 1

    def result(self) -> np.ndarray:
        dtype = np.dtype([("time", np.float64)] + [(n, np.float64) for n in self.names])
        out = np.empty(self.rows, dtype=dtype)
        for i, name in enumerate(dtype.names):
            out[name] = self.data[: self.rows, i]
        return out


def write_results(result: np.ndarray, path: str | Path) -> Path:
    """Write results as CSV (header ``"time","body.link[1].x",...``), atomically.

    Runs writing the same file at once leave one whole CSV, the last one renamed over
    it (see :func:`~orchestrator.files.write_atomically`); a failure is an
    :class:`~orchestrator.files.OutputError` naming the file.
    """
    return write_atomically(path, lambda tmp: write_csv(tmp, result))
