"""One case of a study, run in a worker: the model run, its figures as the table's cells."""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from typing import Any

from orchestrator.errors import SimuunError
from orchestrator.master import SimulationInterrupted, SimulationTimeout
from orchestrator.results import write_results

from .model import Model
from .tables import ERROR, OK, TIMEOUT

# A worker process runs one case at a time, whatever threads its host gives it (a Dask
# worker may run several tasks at once): pythonfmu runs each FMU's Python in the worker's
# own interpreter.
_ONE_AT_A_TIME = threading.Lock()


def flatten(figures: Mapping[str, object]) -> dict[str, object]:
    """Figures as table cells: a list figure as ``name[1]``, ``name[2]``, ..."""
    cells: dict[str, object] = {}
    for name, value in figures.items():
        if isinstance(value, (list, tuple)):
            cells.update({f"{name}[{i}]": v for i, v in enumerate(value, start=1)})
        elif not isinstance(value, dict):
            cells[name] = value
    return cells


def run_case(
    model: Model,
    stop_time: float | None,
    options: Mapping[str, Any],
    fmu_dir: str | None,
    results: str | None = None,
    time_limit: float | None = None,
) -> dict[str, object]:
    """Run one case in this process; return its figures, ``wall_time_s``, ``status``,
    ``error`` and ``note``, as ``simuun swim --json`` would: a run whose figures cannot be
    computed (too short for U, a body that does not undulate) is ``ok`` with a ``note``
    saying why. A case that fails has status ``error`` and the message, one past
    ``time_limit`` seconds ``timeout``; an interrupt is raised. ``results``: a CSV file
    for the case's recorded outputs."""
    start = time.perf_counter()
    with _ONE_AT_A_TIME:
        try:
            run = model.run(stop_time, fmu_dir=fmu_dir, time_limit=time_limit, **options)
            metrics = run.metrics
            row: dict[str, object] = flatten(metrics.as_dict())
            if results is not None:
                write_results(run.result, results)
            row.update(status=OK, error="", note=metrics.note or "")
        except SimulationInterrupted:
            raise
        except SimulationTimeout as exc:
            row = {"status": TIMEOUT, "error": one_line(str(exc))}
        except SimuunError as exc:
            row = {"status": ERROR, "error": one_line(str(exc))}
        except Exception as exc:  # noqa: BLE001 - whatever one case does wrong is that case's row
            row = {"status": ERROR, "error": one_line(f"{type(exc).__name__}: {exc}")}
    row["wall_time_s"] = time.perf_counter() - start
    return row


def one_line(text: str) -> str:
    return " ".join(text.split())
