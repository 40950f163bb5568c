"""Running a sweep's cases on a Dask cluster (``dask.distributed``), one task per case.

Dask itself reruns the cases of a lost worker on the workers left. What a sweep needs
beyond that is done here:

- a case that killed every worker it ran on (``distributed.scheduler.allowed-failures``
  + 1 of them, when Dask gives up on it) is that case's row, status ``crashed``; any other
  failure of its task is its row, status ``error``; the other cases go on;
- with no worker connected to the scheduler for :data:`GRACE` seconds the sweep says so
  on standard error, then waits for one (``no_workers="wait"``) or ends
  (``no_workers="end"``), raising :class:`~orchestrator.errors.SimuunError`: the cases
  not run are then not in the table, and a resumed sweep runs them.
"""

from __future__ import annotations

import queue
import sys
import time
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any, Literal, NoReturn, get_args

from orchestrator.errors import SimuunError
from orchestrator.master import SimulationInterrupted

from .cases import one_line, run_case
from .tables import CRASHED, ERROR

if TYPE_CHECKING:
    from .model import Model

NoWorkers = Literal["wait", "end"]
NO_WORKERS: tuple[str, ...] = get_args(NoWorkers)
POLL = 2.0  # seconds between looks at the scheduler's workers while no case finishes
# seconds with no worker seen before the sweep acts on it (the second look after the first
# that found none): a nanny restarts a worker that its case killed in a second or two,
# and the sweep must not end over that
GRACE = 3.0


def run_cases(
    jobs: list[tuple[int, Model, str | None]],
    stop_time: float | None,
    options: Mapping[str, Any],
    fmu_dir: str,
    client: Any,
    *,
    time_limit: float | None = None,
    no_workers: NoWorkers = "wait",
) -> Iterator[tuple[int, dict[str, object]]]:
    """Run the jobs ``(case number, model, results file)`` on the Dask cluster of
    ``client``; yield their rows as they finish.

    ``time_limit``: each case's wall time in seconds (see :func:`~simuun.cases.run_case`).
    ``no_workers``: with no worker connected for :data:`GRACE` seconds, ``"wait"`` for
    one or ``"end"``: raise :class:`~orchestrator.errors.SimuunError` saying how many
    cases were not run. An interrupt (:class:`KeyboardInterrupt`) cancels the cases not
    finished and is raised.
    """
    if no_workers not in NO_WORKERS:
        raise SimuunError(f"no_workers is one of {', '.join(NO_WORKERS)}, got {no_workers!r}")
    # each future is put here once, from Dask's callback thread, when it is done (finished,
    # failed or cancelled): waiting on it with a timeout leaves time to look at the workers
    done: queue.SimpleQueue[Any] = queue.SimpleQueue()
    watch = _Watch(client, no_workers, len(jobs))
    futures: list[Any] = []
    number: dict[str, int] = {}  # future's key -> case number
    try:
        for k, model, results in jobs:
            future = client.submit(
                run_case, model, stop_time, options, fmu_dir, results, time_limit=time_limit, pure=False
            )
            futures.append(future)
            number[future.key] = k
            future.add_done_callback(done.put)
        for _ in futures:
            while True:
                try:
                    future = done.get(timeout=POLL)
                    break
                except queue.Empty:
                    watch.look()
            row = _row(future, watch)
            watch.finished += 1
            yield number[future.key], row
    finally:
        client.cancel(futures)


def _row(future: Any, watch: _Watch) -> dict[str, object]:
    """The row of a done case: what :func:`run_case` returned, or how its task failed."""
    from concurrent.futures import CancelledError

    from distributed import KilledWorker

    while True:
        try:
            row = future.result(timeout=POLL)
        except TimeoutError:
            # a finished case's row is on its worker: if that worker was lost before the
            # row was fetched, Dask runs the case again, which may wait for a worker too
            # (an error of look() leaves this statement: the handlers below are the task's)
            watch.look()
        except KilledWorker as exc:
            return {
                "status": CRASHED,
                "wall_time_s": None,
                "error": f"its worker died {exc.allowed_failures + 1} times running this case (the last was "
                f"{exc.last_worker.address})",
            }
        except CancelledError as exc:
            # the client cancels every case when it loses the scheduler: the sweep's fault,
            # not the cases'
            reason = getattr(exc, "reason", "none given")
            if reason == "scheduler-connection-lost":
                watch.end(f"lost the connection to the Dask scheduler at {watch.address}")
            return {"status": ERROR, "error": f"its Dask task was cancelled (reason: {reason})", "wall_time_s": None}
        except SimulationInterrupted as exc:  # its worker was interrupted, not this sweep
            return {"status": ERROR, "error": one_line(str(exc)), "wall_time_s": None}
        except SimuunError as exc:
            return {"status": ERROR, "error": one_line(str(exc)), "wall_time_s": None}
        except Exception as exc:  # noqa: BLE001 - whatever else befell the task (unpicklable, ...) is its row
            return {"status": ERROR, "error": one_line(f"{type(exc).__name__}: {exc}"), "wall_time_s": None}
        else:
            watch.working()  # a worker ran it: the sweep goes on, if it was waiting for one
            return row


class _Watch:
    """The scheduler's workers, looked at while the sweep waits: with none connected for
    :data:`GRACE` seconds it says so and waits for one, or ends the sweep."""

    def __init__(self, client: Any, no_workers: NoWorkers, cases: int):
        self.client, self.no_workers, self.cases = client, no_workers, cases
        self.address = client.scheduler.address
        self.finished = 0  # cases whose rows were given
        self.gone_since: float | None = None  # when no worker was first seen
        self.told = False  # the user was told there is none

    def working(self) -> None:
        """A worker is connected (or ran a case)."""
        if self.told:
            _say(f"simuun: a Dask worker is connected to {self.address}; the sweep goes on")
        self.gone_since, self.told = None, False

    def look(self) -> None:
        """Ask the scheduler for its workers; with none for :data:`GRACE` seconds, say so
        or end the sweep."""
        try:
            workers = self.client.nthreads()
        except OSError as exc:
            self.end(one_line(f"lost the connection to the Dask scheduler at {self.address} ({exc})"))
        if workers:
            self.working()
            return
        now = time.monotonic()
        if self.gone_since is None:
            self.gone_since = now
        if self.told or now - self.gone_since < GRACE:
            return
        if self.no_workers == "end":
            self.end(f"no Dask worker is connected to {self.address}")
        _say(
            f"simuun: no Dask worker is connected to {self.address}; waiting for one (--no-workers end to stop instead)"
        )
        self.told = True

    def end(self, why: str) -> NoReturn:
        """End the sweep: raise why, and how many cases were not run."""
        raise SimuunError(
            f"{why}; {self.cases - self.finished} of {self.cases} cases were not run (the finished ones "
            "are kept; --resume runs the rest)"
        )


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
