"""A sweep's table: a CSV file of one row per case, written by one sweep at a time,
and the configuration its rows were computed under, recorded beside it.

Rows are appended as cases finish, each one whole line written and fsynced before the next
(a write that fails, a full disk say, is cut back off), so a table holds only whole rows
and a killed sweep keeps every finished one.

Its columns are the varied fields, the figures of the runs, ``wall_time_s``, ``status``
(one of :data:`STATUSES`), ``error``, ``note`` and optionally ``results`` (a file name). Reading
checks every row against them and drops a damaged one, naming its line in a
:class:`DamagedRowWarning`: a line that cannot be parsed (a NUL byte, text that is not
UTF-8, an open quote), with the wrong number of cells, cut short, with an unknown status,
without its wall time, with text in a column of numbers, or repeating an earlier row.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import warnings
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, NoReturn

import numpy as np

from orchestrator.errors import SimuunError
from orchestrator.files import write_atomically

if TYPE_CHECKING:
    import pandas

TAIL = ("wall_time_s", "status", "error", "note")
RESULTS = "results"  # the column naming each case's results file (with results=DIR)
TEXT_COLUMNS = ("status", "error", "note", RESULTS)
# a case's outcome: it ran, it failed, it ran out of time, its worker died
OK, ERROR, TIMEOUT, CRASHED = "ok", "error", "timeout", "crashed"
STATUSES = (OK, ERROR, TIMEOUT, CRASHED)


class DamagedRowWarning(UserWarning):
    """A damaged row of a sweep's table, dropped on reading; the message names the table,
    the row's line and the fault: ``t.csv line 7: dropped (U is 'garbage', not a number)``."""


def cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):  # numbers, so the column stays numeric
        return str(int(value))
    if isinstance(value, (float, np.floating)):  # numpy's repr reads np.float64(...) since numpy 2
        return repr(float(value))  # round-trips: the table holds the very number computed
    if isinstance(value, (tuple, list)):  # one per link or joint
        return " ".join(cell(v) for v in value)
    return str(value)


def _lines(rows: Sequence[Sequence[str]]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


class CheckedRows(NamedTuple):
    """A table read and checked: its header, its sound rows, and the damaged ones dropped
    as ``(line number, fault)``, the header being line 1."""

    header: list[str]
    rows: list[dict[str, str]]
    dropped: list[tuple[int, str]]


def check_rows(path: str | Path) -> CheckedRows:
    """Read a sweep's table and check every row against its columns (the module's
    docstring lists the faults); a table without a sound header is refused."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SimuunError(f"{path}: cannot be read as a sweep table ({exc.strerror or exc})") from None
    lines = data.split(b"\n")
    cut = lines.pop()  # what follows the last end of line: nothing, unless a write was cut short
    if not lines:
        raise SimuunError(f"{path}: not a sweep table (no header line)")
    header, fault = _parse(lines[0])
    if not header:
        raise SimuunError(f"{path}: not a sweep table (its header line: {fault or 'empty'})")
    repeated = [name for name in header if header.count(name) > 1]
    if repeated:
        raise SimuunError(f"{path}: not a sweep table (column {repeated[0]} appears twice)")
    dropped: list[tuple[int, str]] = []
    parsed: list[tuple[int, dict[str, str]]] = []
    for number, line in enumerate(lines[1:], start=2):
        cells, fault = _parse(line)
        if cells is not None:
            row = dict(zip(header, cells))
            fault = f"{len(cells)} cells for {len(header)} columns" if len(cells) != len(header) else _tail_fault(row)
        if fault is None:
            parsed.append((number, row))
        else:
            dropped.append((number, fault))
    numeric = _number_columns(header, [row for _, row in parsed])
    kept: list[dict[str, str]] = []
    seen: dict[tuple[str, ...], int] = {}
    for number, row in parsed:
        fault = next(
            (
                f"{name} is {_quote(row[name])}, not a number"
                for name in numeric
                if row[name] and not _is_numbers(row[name])
            ),
            None,
        )
        if fault is None:  # the case's values and figures: a row written twice, or the case run twice
            first = seen.setdefault(tuple(row[name] for name in header if name not in (*TAIL, RESULTS)), number)
            fault = f"repeats line {first}" if first != number else None
        if fault is None:
            kept.append(row)
        else:
            dropped.append((number, fault))
    if cut:
        dropped.append((len(lines) + 1, "cut short, without its end of line"))
    return CheckedRows(header, kept, sorted(dropped))


def _parse(line: bytes) -> tuple[list[str] | None, str | None]:
    """One line's cells, or None and why it cannot be parsed: each line on its own, so
    that a damaged one (an open quote, say) takes no other with it."""
    if b"\0" in line:
        return None, "a NUL byte"
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError:
        return None, "not UTF-8 text"
    try:
        return next(csv.reader([text], strict=True)), None
    except csv.Error as exc:
        return None, f"not CSV: {exc}"


def _tail_fault(row: Mapping[str, str]) -> str | None:
    """What is wrong with a row's status, wall time or results file (those of them its
    table has: one written by hand may lack some), if anything."""
    status, wall_time = row.get("status"), row.get("wall_time_s")
    if status is not None and status not in STATUSES:
        return f"status is {_quote(status)}, not one of {', '.join(STATUSES)}"
    if wall_time is not None and (wall_time or status == "ok") and _number(wall_time) is None:  # a case run is timed
        return f"wall_time_s is {_quote(wall_time)}, not a number"
    name = row.get(RESULTS, "")
    if name and (Path(name).name != name or name in (".", "..")):  # a file in the results folder
        return f"{RESULTS} is {_quote(name)}, not a file name"
    return None


def _number_columns(header: Sequence[str], rows: Sequence[Mapping[str, str]]) -> list[str]:
    """The columns of varied fields and figures whose cells are mostly numbers, where a
    cell of text is damage. A figure is a number (or empty, where a case gives none); a
    varied field a number, one per link, or text, and a column of text holds a number
    only where a text value happens to read as one."""
    numeric = []
    for name in header:
        if name in (*TAIL, RESULTS):
            continue
        filled = [row[name] for row in rows if row[name]]
        if 2 * sum(map(_is_numbers, filled)) > len(filled):
            numeric.append(name)
    return numeric


def _number(text: str) -> float | None:
    try:
        return float(text) if text.strip() == text else None
    except ValueError:
        return None


def _is_numbers(text: str) -> bool:
    """A cell of one number, or of several separated by spaces (one per link or joint)."""
    return all(_number(word) is not None for word in text.split(" "))


def _quote(text: str, limit: int = 40) -> str:
    return repr(text if len(text) <= limit else text[:limit] + "...")


def read_rows(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """A table's header and its sound rows (:func:`check_rows`, without the damaged ones)."""
    header, rows, _ = check_rows(path)
    return header, rows


def _report(path: Path, dropped: Sequence[tuple[int, str]]) -> None:
    for line, fault in dropped:
        warnings.warn(f"{path} line {line}: dropped ({fault})", DamagedRowWarning, stacklevel=3)


class Table:
    """A sweep's CSV table, written by one sweep at a time.

    :meth:`open` takes an exclusive lock (``.NAME.lock`` beside the table, released
    when the sweep ends, killed or not) and writes the header; :meth:`append` adds one
    row as one line, then fsyncs it. A write that fails raises :class:`SimuunError`
    naming the table and leaves the table as it was before it.
    """

    def __init__(self, path: str | Path, columns: Sequence[str]):
        self.path, self.columns = Path(path), list(columns)
        self._lock: int | None = None
        self._fd: int | None = None
        self._rows = 0  # whole rows in the file, for the message of a write that fails

    def open(
        self,
        resume: bool = False,
        overwrite: bool = False,
        configuration: Mapping[str, str] | None = None,
        keep: Collection[str] = ("ok",),
    ) -> list[dict[str, str]]:
        """Lock the table and start it; return the rows it keeps. An existing table is
        refused unless ``resume`` (keep its sound rows whose status is one of ``keep``;
        its columns and its ``configuration``, recorded beside it, must be this sweep's)
        or ``overwrite``. The damaged rows of a resumed table are dropped, each with a
        :class:`DamagedRowWarning`."""
        if self.path.is_dir():
            raise SimuunError(f"{self.path}: is a folder; out names the table's CSV file")
        self._take_lock()
        try:
            kept = self._start(resume, overwrite, configuration, keep)
        except BaseException:
            self.close()
            raise
        self._rows = len(kept)
        return kept

    def _start(
        self, resume: bool, overwrite: bool, configuration: Mapping[str, str] | None, keep: Collection[str]
    ) -> list[dict[str, str]]:
        kept: list[dict[str, str]] = []
        if self.path.exists() and not overwrite:
            if not resume:
                raise SimuunError(
                    f"{self.path}: the table exists; resume runs only the cases it lacks (remove it to start again)"
                )
            header, rows, dropped = check_rows(self.path)
            if header != self.columns:
                raise SimuunError(
                    f"{self.path}: its columns ({', '.join(header)}) are not this sweep's "
                    f"({', '.join(self.columns)}); give another out"
                )
            if configuration is not None:
                _same_configuration(self.path, read_configuration(self.path), configuration)
            _report(self.path, dropped)
            kept = [row for row in rows if row["status"] in keep]
        body = _lines([self.columns] + [[row[c] for c in self.columns] for row in kept])
        # the table first: should its configuration then not be written, the rows it keeps
        # are still those of the configuration recorded, never rows claimed by a new one
        write_atomically(self.path, lambda tmp: tmp.write_text(body, encoding="utf-8"))
        if configuration is not None:
            text = json.dumps(dict(configuration), indent=1) + "\n"
            write_atomically(configuration_path(self.path), lambda tmp: tmp.write_text(text, encoding="utf-8"))
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except OSError as exc:
            raise SimuunError(f"{self.path}: cannot be opened to append rows ({exc.strerror or exc})") from None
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
            raise SimuunError(
                f"{self.path}: another sweep (process {holder}) is writing this table; "
                "wait for it to end or give another out"
            ) from None
        try:  # who holds it, for the message of a sweep refused
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except OSError as exc:
            os.close(fd)
            raise SimuunError(f"{lock}: cannot record this sweep in the table's lock ({exc.strerror or exc})") from None
        self._lock = fd

    def append(self, row: Mapping[str, object]) -> None:
        """Write ``row`` (column -> value) as one line and fsync it, or, when a write
        fails, cut the table back to its length before it and raise
        :class:`SimuunError`."""
        unknown = set(row) - set(self.columns)
        if unknown:  # the figures a system gives must be known before it runs (summary_names)
            raise ValueError(f"{self.path}: a row has columns the table lacks: {', '.join(sorted(unknown))}")
        cells = [cell(row.get(c)) for c in self.columns]
        broken = next((c for c, text in zip(self.columns, cells) if "\n" in text or "\0" in text), None)
        if broken is not None:  # reading takes a row per line and drops a line with a NUL
            raise SimuunError(
                f"{self.path}: the {broken} of a row holds a line break or a NUL; a row of the "
                "table is one line of text"
            )
        line = memoryview(_lines([cells]).encode("utf-8"))
        assert self._fd is not None, "append on a table that is not open"
        size = os.fstat(self._fd).st_size
        try:
            while line:  # a write may take only part of the line (a disk filling up)
                line = line[os.write(self._fd, line) :]
            os.fsync(self._fd)
        except OSError as exc:
            self._cut_back(size, exc)
        self._rows += 1

    def _cut_back(self, size: int, fault: OSError) -> NoReturn:
        """Cut the table back to ``size`` bytes after a write failed with ``fault``; raise."""
        reason = fault.strerror or str(fault)
        assert self._fd is not None  # a write to it just failed
        try:
            os.ftruncate(self._fd, size)
        except OSError as exc:  # what is left of the row is a line that reading drops
            raise SimuunError(
                f"{self.path}: cannot write a row ({reason}), nor cut the part written "
                f"({exc.strerror or exc}); reading drops it, resume runs the rest"
            ) from None
        raise SimuunError(
            f"{self.path}: cannot write a row ({reason}); the table keeps its {self._rows} whole "
            f"row{'s' * (self._rows != 1)}, resume runs the rest"
        ) from None

    def close(self) -> None:
        for fd in (self._fd, self._lock):  # closing the lock's descriptor releases it
            if fd is not None:
                os.close(fd)
        self._fd = self._lock = None


def configuration_path(table: str | Path) -> Path:
    """Where a sweep's table keeps the configuration its rows were computed under."""
    table = Path(table)
    return table.with_name(table.name + "-study.json")


def read_configuration(table: str | Path) -> dict[str, str] | None:
    """The configuration recorded beside ``table`` (None when there is none)."""
    path = configuration_path(table)
    if not path.is_file():
        return None
    try:
        found = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SimuunError(f"{path}: not a sweep's configuration ({exc})") from None
    if not isinstance(found, dict) or not all(isinstance(v, str) for v in found.values()):
        raise SimuunError(f"{path}: not a sweep's configuration (an object of texts)")
    return found


def _same_configuration(table: Path, recorded: Mapping[str, str] | None, wanted: Mapping[str, str]) -> None:
    """Refuse to resume ``table`` under another configuration than the one its rows had,
    naming the first difference."""
    if recorded is None:
        raise SimuunError(
            f"{table}: the configuration its rows were computed under is not recorded "
            f"({configuration_path(table).name} is missing), so they cannot be resumed; give another "
            "out, or overwrite it"
        )
    for key in sorted(set(recorded) | set(wanted)):
        if recorded.get(key) != wanted.get(key):
            raise SimuunError(
                f"{table}: its rows were computed with {key} = {recorded.get(key, 'none')}, this sweep "
                f"has {wanted.get(key, 'none')}; resume continues only the same study (give another "
                "out, or overwrite it)"
            )


def read_table(path: str | Path) -> pandas.DataFrame:
    """A sweep's table as a pandas DataFrame: numbers as floats (an empty cell as NaN),
    ``status``, ``error``, ``results`` and other columns that are not all numbers as text.
    Its damaged rows are dropped, each with a :class:`DamagedRowWarning`."""
    import pandas

    path = Path(path)
    header, rows, dropped = check_rows(path)
    _report(path, dropped)
    data: dict[str, list[Any]] = {}
    for name in header:
        cells = [row[name] for row in rows]
        numbers = None if name in TEXT_COLUMNS else _numbers(cells)
        data[name] = cells if numbers is None else numbers
    return pandas.DataFrame(data, columns=header)


def _numbers(cells: Sequence[str]) -> list[float] | None:
    """The cells as floats (an empty one as NaN), or None when one is not a number."""
    values = [_number(c) if c else np.nan for c in cells]
    numbers = [v for v in values if v is not None]
    return None if len(numbers) < len(values) else numbers
