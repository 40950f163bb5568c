"""Parameter sweeps, the report's "batch-run simulations": many cases of one command or
one system, run in parallel on local worker processes or a Dask cluster, into one table.

A sweep runs a *study*: a command of the ``simuun`` command line that
:data:`simuun.cli.SWEEPABLE` registers (``swim``, ``crawl``, ``centering``), or a system file
(``.ssp``/``.ssd``), run the way ``simuun run`` runs it. A case gives a value to each
varied column: an option of the command without its dashes (``amplitude``,
``lambda-t``) or, for a system, a ``component.variable`` (``[*]`` allowed, applied as
``--set``). Every case becomes an argument vector that the command's own parser reads
and the command's own set-up turns into a system, so a case runs exactly as the command
would run it alone.

Build-time choices (the options that choose the FMUs, e.g. the number of links) group
the cases. Before dispatching, the parent sets up one case of each group, which builds
that group's FMUs (:func:`simuun.build.build_fmu`), so the workers only reuse them; on a
Dask cluster whose workers are other machines, each machine builds a group's FMUs once
into its own cache, keyed by the hash of their sources, under a lock, see
:func:`run_case`. The same set-ups give the table's columns: the varied columns, the
figures :func:`~simuun.metrics.summary` gives (what ``simuun run --json`` prints),
``wall_time_s``, ``status`` (``ok`` or ``error``) and ``error`` (the one-line message).

The table is a CSV file written by one sweep at a time (an exclusive lock beside it).
Rows are appended as cases finish, each one whole line in one write followed by an
fsync, so a killed sweep keeps every finished row and never leaves half a row; a resumed
sweep keeps the rows that succeeded and runs the other cases.
"""

from __future__ import annotations

import argparse
import csv
import fcntl
import io
import itertools
import multiprocessing
import os
import signal
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from orchestrator.errors import SimuunError
from orchestrator.files import write_atomically
from orchestrator.master import SimulationInterrupted, simulate
from orchestrator.progress import Progress
from orchestrator.results import write_results
from orchestrator.system import parse_boolean

from .metrics import gait_law, summary, summary_names
from .roles import Roles

Case = dict[str, str]  # column -> value as text; an empty value leaves the command's default
TAIL = ("wall_time_s", "status", "error")
RESULTS = "results"         # the column naming each case's results file (with results=DIR)
TEXT_COLUMNS = ("status", "error", RESULTS)
MAX_CASES = 1_000_000


# -- cases ---------------------------------------------------------------------------
def parse_vary(spec: str) -> tuple[str, list[str]]:
    """``NAME=VALUES`` of ``--vary``: the name and its values as text. VALUES is a comma
    list (``10,20,30``) or an inclusive range ``START:STOP:STEP`` (``10:80:10``), whose
    values are computed in decimal so that ``0.5:2.5:0.5`` gives ``2.5`` exactly."""
    name, eq, text = spec.partition("=")
    name = name.strip()
    if not eq or not name:
        raise SimuunError(f"--vary '{spec}' is not of the form OPTION=VALUES (e.g. amplitude=10:80:10)")
    return name, parse_values(name, text)


def parse_values(name: str, text: str) -> list[str]:
    """The values of ``--vary NAME=TEXT`` as text, see :func:`parse_vary`."""
    where = f"--vary {name}={text}"
    if ":" not in text:
        values = [v.strip() for v in text.split(",")]
        if any(not v for v in values):
            raise SimuunError(f"{where}: an empty value in the list (values are separated by commas)")
        return values
    parts = text.split(":")
    if len(parts) != 3:
        raise SimuunError(f"{where}: a range is START:STOP:STEP, e.g. 10:80:10")
    try:
        start, stop, step = (Decimal(p.strip()) for p in parts)
    except InvalidOperation:
        raise SimuunError(f"{where}: START, STOP and STEP of a range must be numbers") from None
    if not all(d.is_finite() for d in (start, stop, step)):
        raise SimuunError(f"{where}: START, STOP and STEP of a range must be finite")
    if not step > 0:
        raise SimuunError(f"{where}: the STEP of a range must be positive")
    if stop < start:
        raise SimuunError(f"{where}: the range ends ({stop}) before it starts ({start})")
    count = int((stop - start) // step) + 1
    if count > MAX_CASES:
        raise SimuunError(f"{where}: {count} values; a sweep takes at most {MAX_CASES} cases")
    return [str(start + k * step) for k in range(count)]


def read_cases(path: str | Path) -> list[Case]:
    """The cases of a CSV file: a header of column names, then one case per row; an empty
    cell leaves that option at the command's default."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # spreadsheets may write a byte-order mark
    except OSError as exc:
        raise SimuunError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise SimuunError(f"{path}: not a UTF-8 text file") from None
    reader = csv.reader(io.StringIO(text))
    header: list[str] | None = None
    cases: list[Case] = []
    try:
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            cells = [cell.strip() for cell in row]
            if header is None:
                if not all(cells):
                    raise SimuunError(f"{path}: line {reader.line_num}: an empty column name")
                repeated = [c for c in cells if cells.count(c) > 1]
                if repeated:
                    raise SimuunError(f"{path}: line {reader.line_num}: column '{repeated[0]}' appears twice")
                header = cells
                continue
            if len(cells) != len(header):
                raise SimuunError(f"{path}: line {reader.line_num}: {len(cells)} values for "
                                  f"{len(header)} columns ({', '.join(header)})")
            if len(cases) == MAX_CASES:
                raise SimuunError(f"{path}: more than {MAX_CASES} cases")
            cases.append(dict(zip(header, cells)))
    except csv.Error as exc:
        raise SimuunError(f"{path}: line {reader.line_num}: {exc}") from None
    if header is None:
        raise SimuunError(f"{path}: no header line of column names")
    if not cases:
        raise SimuunError(f"{path}: a header but no cases")
    return cases


def combine(vary: Sequence[tuple[str, Sequence[str]]] = (), table: Sequence[Case] | None = None) -> list[Case]:
    """Every case of the table (``--cases``) with every combination of the varied values
    (the last varied name changing fastest); refused when a name is varied twice or a
    case repeats another."""
    names = [name for name, _ in vary]
    columns = list(table[0]) if table else []
    for i, name in enumerate(names):
        if name in names[:i] or name in columns:
            raise SimuunError(f"--vary {name}: '{name}' is varied twice")
    total = max(len(table or ()), 1) * int(np.prod([len(values) for _, values in vary]))
    if total > MAX_CASES:
        raise SimuunError(f"{total} cases; a sweep takes at most {MAX_CASES}")
    cases = [{**base, **dict(zip(names, combo))} for base in (table or [{}])
             for combo in itertools.product(*(values for _, values in vary))]
    if not cases or not cases[0]:
        raise SimuunError("nothing to sweep: give --vary OPTION=VALUES or --cases FILE.csv")
    seen: dict[tuple[str, ...], int] = {}
    for k, case in enumerate(cases, start=1):
        first = seen.setdefault(tuple(case.values()), k)
        if first != k:
            raise SimuunError(f"case {k} repeats case {first} ({describe(case)})")
    return cases


def describe(case: Case) -> str:
    return ", ".join(f"{name}={value}" for name, value in case.items())


# -- studies -------------------------------------------------------------------------
def _cli():
    # the command line imports this module for ``simuun sweep``: importing it at the top
    # would be circular
    from . import cli
    return cli


@dataclass(frozen=True)
class CommandStudy:
    """The cases of one ``simuun`` command: ``command`` with the options ``fixed`` (an
    argument vector), and per case one option per column (``--set`` for a
    ``component.variable`` column, when the command takes ``--set``)."""

    command: str
    fixed: tuple[str, ...] = ()

    def _actions(self) -> dict[str, argparse.Action]:
        return _cli().command_parser(self.command)._option_string_actions

    def check(self, columns: Sequence[str]) -> None:
        """Refuse columns the command has no option for, and options that write one run's files."""
        cli, actions = _cli(), self._actions()
        parsed = self.options({})
        for dest in cli.RUN_OUTPUTS:
            default = cli.command_parser(self.command).get_default(dest)
            if getattr(parsed, dest, default) != default:
                flag = "--" + dest.replace("_", "-")
                raise SimuunError(f"{flag} writes the files of one run; a sweep writes one table "
                                  "(give its --out; --results DIR keeps each case's results)")
        for name in columns:
            if "." in name and "--set" in actions:
                continue
            action = actions.get(f"--{name}")
            if action is None or action.dest in cli.RUN_OUTPUTS or action.dest == "help":
                options = sorted(a[2:] for a, act in actions.items() if a.startswith("--")
                                 and act.dest not in cli.RUN_OUTPUTS and act.dest != "help")
                hint = _closest(name, options)
                raise SimuunError(f"'simuun {self.command}' has no option --{name}"
                                  + (f"; did you mean {hint}?" if hint else f" (see 'simuun {self.command} --help')"))

    def argv(self, case: Mapping[str, str]) -> list[str]:
        actions = self._actions()
        return [self.command, *self.fixed,
                *(arg for name, value in case.items() for arg in option_args(actions, name, value))]

    def options(self, case: Mapping[str, str]) -> argparse.Namespace:
        """The command's options for ``case``; a value the command refuses is a SimuunError."""
        return _cli().parse_command(self.argv(case))

    def setup(self, case: Mapping[str, str], workdir: Path):
        """The system and master settings the command runs for ``case`` (``workdir``: a
        scratch folder to keep while the system runs)."""
        return _cli().SWEEPABLE[self.command].setup(self.options(case), workdir)

    def group(self, case: Mapping[str, str]) -> tuple:
        """The case's build-time choices and the options that choose its figures: cases that
        share them share their FMUs and their figures."""
        args = self.options(case)
        sweepable = _cli().SWEEPABLE[self.command]
        return tuple(_hashable(getattr(args, dest)) for dest in sweepable.build_options + sweepable.figure_options)


def option_args(actions: Mapping[str, argparse.Action], name: str, value: str) -> list[str]:
    """The arguments that give option ``name`` (without dashes) the text ``value``."""
    if value == "":
        return []
    if "." in name and "--set" in actions:
        return ["--set", f"{name}={value}"]
    action = actions[f"--{name}"]
    if action.nargs == 0:  # a flag: given or not
        try:
            return [f"--{name}"] if parse_boolean(value) else []
        except ValueError:
            raise SimuunError(f"--{name} is a flag: give true or false, got '{value}'") from None
    if action.nargs in ("+", "*") or isinstance(action.nargs, int):
        return [f"--{name}", *value.split()]
    return [f"--{name}={value}"]


def _hashable(value):
    return tuple(value) if isinstance(value, list) else value


def _closest(name: str, names: Sequence[str]) -> str | None:
    import difflib
    close = difflib.get_close_matches(name, names, n=1)
    return close[0] if close else None


def study_of(target: str | Path, fixed: Sequence[str] = ()) -> CommandStudy:
    """The study ``simuun sweep TARGET`` runs: a registered command, or a system file."""
    commands = sorted(name for name in _cli().SWEEPABLE if name != "run")
    if str(target) in commands:
        return CommandStudy(str(target), tuple(fixed))
    path = Path(target)
    if path.suffix.lower() in (".ssp", ".ssd"):
        if not path.is_file():
            raise SimuunError(f"{path}: no such system file")
        return CommandStudy("run", (str(path.resolve()), *fixed))
    raise SimuunError(f"'{target}' is neither a command a sweep can run ({', '.join(commands)}) "
                      "nor an .ssp/.ssd system file")


# -- one case ------------------------------------------------------------------------
# A worker process runs one case at a time, whatever threads its host gives it (a Dask
# worker may run several tasks at once): pythonfmu runs each FMU's Python in the worker's
# own interpreter.
_ONE_AT_A_TIME = threading.Lock()


def flatten(figures: Mapping[str, object]) -> dict[str, object]:
    """A summary as table cells: a list figure as ``name[1]``, ``name[2]``, ..."""
    cells: dict[str, object] = {}
    for name, value in figures.items():
        if isinstance(value, (list, tuple)):
            cells.update({f"{name}[{i}]": v for i, v in enumerate(value, start=1)})
        else:
            cells[name] = value
    return cells


def run_case(study: CommandStudy, case: Case, results: str | None = None) -> dict[str, object]:
    """Set up, simulate and judge one case in this process; return its figures (the
    ``summary``), ``wall_time_s``, ``status`` and ``error``. A case that fails is returned
    with status ``error`` and the message; an interrupt is raised.

    ``results``: a CSV file for the case's recorded outputs. The FMUs come from the
    command's FMU folder (``--fmu-dir``, by default this machine's cache), built there
    first if this machine has not built them yet.
    """
    start = time.perf_counter()
    with _ONE_AT_A_TIME, tempfile.TemporaryDirectory(prefix="simuun_case_") as workdir:
        try:
            system, settings = study.setup(case, Path(workdir))
            result = simulate(system, settings)
            row: dict[str, object] = flatten(summary(result, system)) if Roles.of(system) else {}
            if results is not None:
                write_results(result, results)
            row.update(status="ok", error="")
        except SimulationInterrupted:
            raise
        except SimuunError as exc:
            row = {"status": "error", "error": _one_line(str(exc))}
        except Exception as exc:  # noqa: BLE001 - whatever one case does wrong is that case's row
            row = {"status": "error", "error": _one_line(f"{type(exc).__name__}: {exc}")}
    row["wall_time_s"] = time.perf_counter() - start
    return row


def _one_line(text: str) -> str:
    return " ".join(text.split())


# -- the table -----------------------------------------------------------------------
def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):  # numbers, so the column stays numeric
        return str(int(value))
    if isinstance(value, float):  # numpy's too, whose repr reads np.float64(...) since numpy 2
        return repr(float(value))  # round-trips: the table holds the very number computed
    return str(value)


def _lines(rows: Sequence[Sequence[str]]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


def _read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """A table's header and rows; a last line without its end (a write cut short) is dropped."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SimuunError(f"{path}: cannot be read as a sweep table ({exc})") from None
    text = text[: text.rfind("\n") + 1]
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise SimuunError(f"{path}: not a sweep table (no header line)")
    header = rows[0]
    return header, [dict(zip(header, row)) for row in rows[1:] if len(row) == len(header)]


class Table:
    """A sweep's CSV table, written by one sweep at a time.

    :meth:`open` takes an exclusive lock (``.NAME.lock`` beside the table, released
    when the sweep ends, killed or not) and writes the header; :meth:`append` adds one
    row as one line in one write, then fsyncs it.
    """

    def __init__(self, path: str | Path, columns: Sequence[str]):
        self.path, self.columns = Path(path), list(columns)
        self._lock: int | None = None
        self._fd: int | None = None

    def open(self, resume: bool = False, overwrite: bool = False) -> list[dict[str, str]]:
        """Lock the table and start it; return the rows it keeps. An existing table is
        refused unless ``resume`` (keep its rows that succeeded; its columns must be this
        sweep's) or ``overwrite``."""
        self._take_lock()
        kept: list[dict[str, str]] = []
        if self.path.exists() and not overwrite:
            if not resume:
                raise SimuunError(f"{self.path}: the table exists; --resume runs only the cases it lacks "
                                  "(remove it to start again)")
            header, rows = _read_rows(self.path)
            if header != self.columns:
                raise SimuunError(f"{self.path}: its columns ({', '.join(header)}) are not this sweep's "
                                  f"({', '.join(self.columns)}); give another --out")
            kept = [row for row in rows if row["status"] == "ok"]
        body = _lines([self.columns] + [[row[c] for c in self.columns] for row in kept])
        write_atomically(self.path, lambda tmp: tmp.write_text(body, encoding="utf-8"))
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        return kept

    def _take_lock(self) -> None:
        lock = self.path.with_name(f".{self.path.name}.lock")
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise SimuunError(f"{self.path}: cannot be written ({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise SimuunError(f"{self.path}: another sweep (process {holder}) is writing this table; "
                              "wait for it to end or give another --out") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._lock = fd

    def append(self, row: Mapping[str, object]) -> None:
        unknown = set(row) - set(self.columns)
        if unknown:  # the figures a system gives must be known before it runs (summary_names)
            raise ValueError(f"{self.path}: a row has columns the table lacks: {', '.join(sorted(unknown))}")
        line = _lines([[_cell(row.get(c)) for c in self.columns]]).encode("utf-8")
        os.write(self._fd, line)
        os.fsync(self._fd)

    def close(self) -> None:
        for fd in (self._fd, self._lock):  # closing the lock's descriptor releases it
            if fd is not None:
                os.close(fd)
        self._fd = self._lock = None


def read_table(path: str | Path) -> np.ndarray:
    """A sweep's table as a numpy structured array, one field per column: numbers as
    float64 (an empty cell as NaN); ``status``, ``error``, ``results`` and varied columns
    that are not all numbers as text."""
    path = Path(path)
    header, rows = _read_rows(path)
    fields, data = [], []
    for name in header:
        cells = [row[name] for row in rows]
        numbers = None if name in TEXT_COLUMNS else _numbers(cells)
        if numbers is None:
            fields.append((name, f"U{max([len(c) for c in cells] + [1])}"))
            data.append(cells)
        else:
            fields.append((name, np.float64))
            data.append(numbers)
    table = np.empty(len(rows), dtype=fields)
    for (name, _), values in zip(fields, data):
        table[name] = values
    return table


def _numbers(cells: Sequence[str]) -> list[float] | None:
    try:
        return [float(c) if c else np.nan for c in cells]
    except ValueError:
        return None


# -- running ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepOutcome:
    """How a sweep went: cases in all, run now, kept from the table, failed, wall time."""

    table: Path
    cases: int
    ran: int
    kept: int
    failed: int
    wall_time_s: float

    def as_dict(self) -> dict[str, object]:
        return {"table": str(self.table), "cases": self.cases, "ran": self.ran, "kept": self.kept,
                "failed": self.failed, "wall_time_s": self.wall_time_s}


def run_sweep(study: CommandStudy, cases: Sequence[Case], out: str | Path, *, workers: int | None = None,
              client=None, resume: bool = False, overwrite: bool = False, results: str | Path | None = None,
              progress: bool = False) -> SweepOutcome:
    """Run every case of ``study`` not yet in the table ``out`` and append its row.

    ``workers``: local worker processes (default :func:`os.cpu_count`; 1 runs the cases in
    this process, one after another); ``client``: a ``dask.distributed.Client`` to run
    them on instead. ``results``: a folder for each case's recorded outputs,
    ``case_NNNN.csv`` by case number (column ``results``).
    """
    start = time.perf_counter()
    if workers is not None and workers < 1:
        raise SimuunError(f"--workers must be at least 1, got {workers}")
    varied = list(cases[0])
    study.check(varied)
    rows: dict[int, dict[str, object]] = {}        # cases refused before running
    figures = _prepare(study, cases, rows)
    # a figure named like a varied option (the wave frequency measured, when the gait's
    # frequency is varied) keeps both: the figure as NAME_measured
    renamed = {name: f"{name}_measured" for name in figures if name in varied}
    columns = varied + [renamed.get(n, n) for n in figures] + list(TAIL) + ([RESULTS] if results is not None else [])
    table = Table(out, columns)
    try:
        kept = table.open(resume=resume, overwrite=overwrite)
        done = {tuple(row[c] for c in varied) for row in kept}
        todo = [k for k, case in enumerate(cases) if tuple(case.values()) not in done]
        files = {k: str(Path(results) / f"case_{k + 1:04d}.csv") for k in todo} if results is not None else {}
        if results is not None:
            Path(results).mkdir(parents=True, exist_ok=True)
        bar = Progress(len(todo), "sweep") if progress and todo else None
        failed = 0

        def record(k: int, row: dict[str, object]) -> None:
            nonlocal failed
            failed += row["status"] != "ok"
            cell = {RESULTS: Path(files[k]).name} if k in files and row["status"] == "ok" else {}
            table.append({**cases[k], **{renamed.get(n, n): v for n, v in row.items()}, **cell})
            if bar:
                bar.update(finished, f"{finished}/{len(todo)} cases, {failed} failed,")

        finished = 0
        for k in [k for k in todo if k in rows]:
            finished += 1
            record(k, rows[k])
        jobs = [(k, cases[k], files.get(k)) for k in todo if k not in rows]
        for k, row in _execute(study, jobs, workers or os.cpu_count() or 1, client):
            finished += 1
            record(k, row)
        if bar:
            bar.close(f"{finished}/{len(todo)} cases, {failed} failed,")
    except KeyboardInterrupt:
        raise SimulationInterrupted(f"interrupted; the finished cases are in {out} (--resume runs the rest)") from None
    finally:
        table.close()
    return SweepOutcome(Path(out), len(cases), len(todo), len(kept), failed, time.perf_counter() - start)


def _prepare(study: CommandStudy, cases: Sequence[Case], refused: dict[int, dict[str, object]]) -> list[str]:
    """Set up one case of each group of build-time choices in this process, which builds
    the group's FMUs before any worker needs them; return the figures the groups' systems
    give (the table's columns). Cases the command refuses go into ``refused`` as rows."""
    groups: dict[tuple, list[int]] = {}
    for k, case in enumerate(cases):
        try:
            groups.setdefault(study.group(case), []).append(k)
        except SimuunError as exc:
            refused[k] = {"status": "error", "error": _one_line(str(exc)), "wall_time_s": 0.0}
    names: list[str] = []
    for members in groups.values():
        for k in members:
            with tempfile.TemporaryDirectory(prefix="simuun_case_") as workdir:
                try:
                    system, _ = study.setup(cases[k], Path(workdir))
                except SimuunError as exc:
                    refused[k] = {"status": "error", "error": _one_line(str(exc)), "wall_time_s": 0.0}
                    continue
            roles = Roles.of(system)
            names += [n for n in (summary_names(roles, gait_law(system, roles)) if roles else []) if n not in names]
            break
    return names


def _ignore_interrupts() -> None:
    # Ctrl-C reaches the whole process group: the parent stops the sweep, and a worker
    # waiting for its next case must not die with a traceback of its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _execute(study: CommandStudy, jobs: list[tuple[int, Case, str | None]], workers: int,
             client) -> Iterator[tuple[int, dict[str, object]]]:
    """Run the jobs ``(case number, case, results file)``; yield their rows as they finish."""
    if not jobs:
        return
    if client is not None:
        yield from _on_dask(study, jobs, client)
    elif workers == 1:
        for k, case, results in jobs:
            yield k, run_case(study, case, results)
    else:
        context = multiprocessing.get_context("spawn")  # workers start clean, holding no lock of ours
        with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=context, initializer=_ignore_interrupts) as pool:
            futures = {pool.submit(run_case, study, case, results): k for k, case, results in jobs}
            try:
                for future in as_completed(futures):
                    yield futures[future], _row_of(future)
            finally:
                for future in futures:
                    future.cancel()


def _on_dask(study: CommandStudy, jobs, client) -> Iterator[tuple[int, dict[str, object]]]:
    from distributed import as_completed as dask_completed
    futures = [client.submit(run_case, study, case, results, pure=False) for _, case, results in jobs]
    number = {future.key: k for future, (k, _, _) in zip(futures, jobs)}
    try:
        for future in dask_completed(futures):
            yield number[future.key], _row_of(future)
    finally:
        client.cancel(futures)


def _row_of(future) -> dict[str, object]:
    """A finished case's row; a case interrupted on its own (its worker got SIGINT) failed."""
    try:
        return future.result()
    except BrokenProcessPool as exc:
        raise SimuunError(f"a worker process died ({exc}); the finished cases are kept, "
                          "--resume runs the rest") from None
    except SimulationInterrupted as exc:
        return {"status": "error", "error": _one_line(str(exc)), "wall_time_s": 0.0}


def sweep(study: str | Path, vary: Mapping[str, str | Sequence] | None = None,
          cases: str | Path | Sequence[Mapping[str, object]] | None = None,
          fixed: Mapping[str, object] | None = None, out: str | Path | None = None, *,
          workers: int | None = None, client=None, resume: bool = False, overwrite: bool = False,
          results: str | Path | None = None, progress: bool = False) -> np.ndarray:
    """Run a parameter sweep and return its table as a numpy structured array (one row
    per case, in case order), as ``simuun sweep`` writes it.

    Parameters
    ----------
    study:
        ``"swim"``, ``"centering"`` (a command :data:`simuun.cli.SWEEPABLE` registers) or
        the path of an ``.ssp``/``.ssd`` system.
    vary:
        ``{name: values}``: a range or comma list as text (``"10:80:10"``) or a sequence
        of values; names are the command's options without dashes (``"lambda-t"``) or a
        system's ``component.variable``. Every combination is a case.
    cases:
        A CSV file of cases, or a sequence of ``{name: value}``; combined with ``vary``
        as a product.
    fixed:
        ``{name: value}`` for every case, e.g. ``{"stop-time": 4, "lambda-t": 10}``.
    out:
        The table's CSV file (default: a temporary one, removed afterwards).
    workers, client, resume, overwrite, results, progress:
        See :func:`run_sweep`; ``client`` is a ``dask.distributed.Client``.
    """
    target, all_cases = prepare(study, vary, cases, fixed)
    with tempfile.TemporaryDirectory(prefix="simuun_sweep_") as scratch:
        path = Path(out) if out is not None else Path(scratch) / "sweep.csv"
        run_sweep(target, all_cases, path, workers=workers, client=client, resume=resume, overwrite=overwrite,
                  results=results, progress=progress)
        return in_case_order(path, all_cases)


def prepare(study: str | Path, vary: Mapping[str, str | Sequence] | None = None,
            cases: str | Path | Sequence[Mapping[str, object]] | None = None,
            fixed: Mapping[str, object] | None = None) -> tuple[CommandStudy, list[Case]]:
    """The study and the cases :func:`sweep` runs, for :func:`run_sweep`."""
    table = read_cases(cases) if isinstance(cases, (str, Path)) else \
        None if cases is None else [{k: _text(v) for k, v in row.items()} for row in cases]
    ranges = [(name, parse_values(name, values) if isinstance(values, str) else [_text(v) for v in values])
              for name, values in (vary or {}).items()]
    all_cases = combine(ranges, table)
    target = study_of(study)
    target.check(list(fixed or {}))
    actions = target._actions()
    fixed_args = [arg for name, value in (fixed or {}).items() for arg in option_args(actions, name, _text(value))]
    return CommandStudy(target.command, target.fixed + tuple(fixed_args)), all_cases


def in_case_order(path: str | Path, cases: Sequence[Case]) -> np.ndarray:
    """The rows of the table at ``path`` for ``cases``, in their order, as a structured array."""
    header, rows = _read_rows(Path(path))
    varied = list(cases[0])
    index = {tuple(row[c] for c in varied): k for k, row in enumerate(rows)}
    return read_table(path)[[index[tuple(case.values())] for case in cases]]


def _text(value: object) -> str:
    """A value given in Python as the text a command line would give."""
    return repr(float(value)) if isinstance(value, (float, np.floating)) else str(value)
