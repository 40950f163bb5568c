"""Running a sweep's cases on a Dask cluster (``dask.distributed``), one case per task."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

from .cases import row_of, run_case

if TYPE_CHECKING:
    from .model import Model


def run_cases(jobs: list[tuple[int, Model, str | None]], stop_time: float | None, options: Mapping[str, Any],
              fmu_dir: str, client: Any) -> Iterator[tuple[int, dict[str, object]]]:
    """Run the jobs ``(case number, model, results file)`` on the Dask cluster of
    ``client``; yield their rows as they finish."""
    from distributed import as_completed as dask_completed
    futures = [client.submit(run_case, model, stop_time, options, fmu_dir, results, pure=False)
               for _, model, results in jobs]
    number = {future.key: k for future, (k, _, _) in zip(futures, jobs)}
    try:
        for future in dask_completed(futures):
            yield number[future.key], row_of(future)
    finally:
        client.cancel(futures)
