"""Simulation results: a numpy structured array with ``time`` and ``component.variable``.

The layout is fmpy's (``fmpy.simulate_fmu`` returns the same kind of array), so
``fmpy.util.write_csv`` and ``fmpy.util.read_csv`` work on it, and so does a
spreadsheet on the CSV.

What a column is (its unit and description, from the FMU that produced it) can go beside
the CSV as W3C CSV on the Web metadata, ``<file>.csv-metadata.json``, the file a CSVW
processor looks for first: one entry per column with its ``titles`` (the CSV header),
``dc:description`` and ``schema:unitText``. The CSV itself stays as it was.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np

from .errors import SimulationError, SimuunError
from .files import write_atomically
from .system import System

METADATA_SUFFIX = "-metadata.json"
_MAX_METADATA_BYTES = 16 * 1024**2  # a column entry is ~100 bytes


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
                raise SimulationError(
                    f"the results reached the limit of {MAX_RESULT_BYTES / 1e9:.3g} GB "
                    f"({self.rows} rows of {self.data.shape[1]} columns) at t={t:g}: " + FEWER_ROWS
                )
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
        assert dtype.names is not None  # a structured dtype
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


def write_csv(path: str | Path, result: np.ndarray) -> None:
    """The CSV ``fmpy.util.write_csv`` writes for ``result`` (quoted names, each number as
    the shortest text that reads back to it), written row by row from Python floats,
    two to three times faster than fmpy's value-by-value loop."""
    names = result.dtype.names
    assert names is not None, "a result array has named columns"
    columns = [result[name] for name in names]
    if any(c.dtype.kind not in "fiub" for c in columns):  # not one number per cell: fmpy's own way
        from fmpy.util import write_csv as fmpy_write_csv

        fmpy_write_csv(path, result)
        return
    with open(path, "w") as csv:
        csv.write(",".join(f'"{n}"' for n in names) + "\n")
        rows = zip(*(c.tolist() for c in columns))
        csv.writelines(",".join(map(str, row)) + "\n" for row in rows)


def select_columns(result: np.ndarray, names: list[str]) -> np.ndarray:
    """``time`` and the columns ``names`` of ``result``, as a result array of its own."""
    out = np.empty(len(result), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    for name in ("time", *names):
        out[name] = result[name]
    return out


def column_metadata(result: np.ndarray, system: System, url: str) -> dict[str, Any]:
    """CSVW metadata of ``result``, written as the CSV ``url`` (relative to the metadata):
    each column's unit and description from ``system``'s FMUs.

    A column that is no variable of the system (``master.step_size``) gets what the
    master says of it; its unit is ``s`` or none.
    """
    columns = [{"titles": "time", "dc:description": "simulated time", "schema:unitText": "s"}]
    assert result.dtype.names is not None, "a result array has named columns"
    for name in result.dtype.names[1:]:
        entry: dict[str, str] = {"titles": name}
        component, _, variable = name.partition(".")
        if component in system.components and variable in system.components[component].model.variables:
            var = system.components[component].model.variables[variable]
            if var.description:
                entry["dc:description"] = var.description
            if var.unit:
                entry["schema:unitText"] = var.unit
        elif name == "master.step_size":
            entry.update({"dc:description": "communication step taken", "schema:unitText": "s"})
        elif name == "master.iterations":
            entry["dc:description"] = "coupling iterations of the step"
        columns.append(entry)
    return {
        "@context": "http://www.w3.org/ns/csvw",
        "url": url,
        "dc:title": f"results of system '{system.name}'",
        "tableSchema": {"columns": columns},
    }


def metadata_path(csv: str | Path) -> Path:
    """Where the CSVW metadata of the CSV ``csv`` is: ``<csv>-metadata.json``."""
    csv = Path(csv)
    return csv.with_name(csv.name + METADATA_SUFFIX)


def write_metadata(result: np.ndarray, system: System, csv: str | Path) -> Path:
    """Write :func:`column_metadata` beside the CSV ``csv`` (atomically); return its path."""
    text = json.dumps(column_metadata(result, system, quote(Path(csv).name)), indent=1) + "\n"
    return write_atomically(metadata_path(csv), lambda tmp: tmp.write_text(text, encoding="utf-8"))


def read_metadata(csv: str | Path) -> dict[str, dict[str, str]]:
    """Each column's ``unit`` and ``description`` from the CSVW metadata beside ``csv``;
    empty when there is none. A metadata file that is unreadable, too large or not of
    this form is refused with :class:`~orchestrator.errors.SimuunError` naming it."""
    path = metadata_path(csv)
    if not path.is_file():
        return {}
    try:
        if path.stat().st_size > _MAX_METADATA_BYTES:
            raise SimuunError(f"{path}: more than {_MAX_METADATA_BYTES} bytes of metadata")
        columns = json.loads(path.read_text(encoding="utf-8"))["tableSchema"]["columns"]
        return {
            str(c["titles"]): {
                "unit": str(c.get("schema:unitText", "")),
                "description": str(c.get("dc:description", "")),
            }
            for c in columns
        }
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        raise SimuunError(f"{path}: not CSVW column metadata ({type(exc).__name__}: {exc})") from None
