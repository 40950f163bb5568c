"""A sweep's table (simuun.tables): every row is written whole or not at all, and a write
that fails (a full disk) is reported in one line naming the table, which keeps its whole
rows for a resume. Runs are 2 s swims (0.1 s each)."""

from __future__ import annotations

import csv
import errno
import io
import os
import re
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.errors import SimuunError
from simuun.cli import main
from simuun.tables import Table, read_rows, read_table

AMPLITUDES = [10 + 3.75 * k for k in range(9)]   # degrees: 9 cases, up to the fastest amplitude
SWEEP = ["sweep", "swim", "--stop-time", "2", "--vary", "amplitude=10:40:3.75"]


def cells_of(path: Path) -> list[list[str]]:
    """The table's lines, header first, as lists of cells (every line whole)."""
    text = path.read_text()
    assert text.endswith("\n")
    return list(csv.reader(io.StringIO(text)))


def same_rows(rows: list[list[str]], whole: list[list[str]]) -> None:
    """Each of ``rows`` is the row of the same case in ``whole``, cell by cell but the wall time."""
    header = whole[0]
    timed = header.index("wall_time_s")
    by_case = {row[0]: row for row in whole[1:]}
    for row in rows:
        assert len(row) == len(header)
        expected = by_case[row[0]]
        assert row[:timed] + row[timed + 1:] == expected[:timed] + expected[timed + 1:], row[0]


def error_line(capsys) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1, err
    return err[0]


@pytest.fixture(scope="module")
def whole(tmp_path_factory, fmu_dir) -> Path:
    """The table of an uninterrupted sweep, 9 amplitudes, from the command line."""
    table = tmp_path_factory.mktemp("whole") / "t.csv"
    assert main([*SWEEP, "--fmu-dir", str(fmu_dir), "--workers", "1", "--out", str(table)]) == 0
    rows = read_table(table)
    # the runs are real: the body swims against its wave, faster with a larger amplitude
    assert set(rows["status"]) == {"ok"} and (rows["U"] > 0).all()
    assert list(np.degrees(rows["amplitude"])) == pytest.approx(AMPLITUDES)
    assert (np.diff(rows["U"]) > 0).all()
    return table


# -- writing ---------------------------------------------------------------------------
# the workers of the limited sweep write their FMUs' unpacked files elsewhere, so they are
# not held to the table's limit: only the sweep's own process, which writes the table, is
WORKERS_UNLIMITED = """
import resource, sys
if "--multiprocessing-fork" in sys.orig_argv:
    hard = resource.getrlimit(resource.RLIMIT_FSIZE)[1]
    resource.setrlimit(resource.RLIMIT_FSIZE, (hard, hard))
"""


def test_a_full_disk_stops_the_sweep_naming_the_table_which_keeps_whole_rows(whole, fmu_dir, tmp_path):
    """The sweep's process may write files of at most the size of the table's recorded
    configuration (SIGXFSZ ignored, so that a write past it is cut short, then fails with
    EFBIG): the table takes some of the 9 rows, then the sweep stops, saying so."""
    table = tmp_path / "t.csv"
    limit = (whole.parent / "t.csv-study.json").stat().st_size   # the same study: the same configuration
    assert whole.stat().st_size > limit + 200                    # so that the table cannot hold all its rows
    hooks = tmp_path / "hooks"
    hooks.mkdir()
    (hooks / "sitecustomize.py").write_text(WORKERS_UNLIMITED)

    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    proc = subprocess.run([sys.executable, "-m", "simuun.cli", *SWEEP, "--fmu-dir", str(fmu_dir), "--workers", "2",
                           "--out", str(table)], capture_output=True, text=True, timeout=300, preexec_fn=limited,
                          env={**os.environ, "PYTHONPATH": str(hooks)})
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    found = re.fullmatch(rf"simuun: error: {re.escape(str(table))}: cannot write a row \(File too large\); the "
                         r"table keeps its (\d+) whole rows?, resume runs the rest", proc.stderr.strip())
    assert found, proc.stderr
    rows = cells_of(table)
    assert rows[0] == cells_of(whole)[0] and len(rows) - 1 == int(found[1])
    assert 1 <= len(rows) - 1 < len(AMPLITUDES)
    same_rows(rows[1:], cells_of(whole))
    assert table.stat().st_size <= limit


def test_a_row_written_halfway_when_the_disk_fills_is_cut_off_and_resume_runs_the_rest(whole, fmu_dir, tmp_path,
                                                                                      monkeypatch, capsys):
    """The third row's write takes half the line, the rest fails with ENOSPC."""
    table = tmp_path / "t.csv"
    real = os.write
    writes = []

    def write(fd: int, data: bytes) -> int:
        if not (table.exists() and os.path.samestat(os.fstat(fd), os.stat(table))):
            return real(fd, data)   # the lock's process number
        writes.append(len(data))
        if len(writes) == 3:
            return real(fd, bytes(data[: len(data) // 2]))
        if len(writes) == 4:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    argv = [*SWEEP, "--fmu-dir", str(fmu_dir), "--workers", "1", "--out", str(table)]
    monkeypatch.setattr(os, "write", write)
    assert main(argv) == 1
    assert error_line(capsys) == (f"simuun: error: {table}: cannot write a row (No space left on device); the "
                                  "table keeps its 2 whole rows, resume runs the rest")
    assert writes[3] == writes[2] - writes[2] // 2   # the second write was for the rest of the line
    rows = cells_of(table)
    assert [float(row[0]) for row in rows[1:]] == pytest.approx(np.radians(AMPLITUDES[:2]))   # in case order
    same_rows(rows[1:], cells_of(whole))

    monkeypatch.undo()
    assert main([*argv, "--resume"]) == 0
    assert "9 cases: 7 run, 2 kept from before, 0 failed" in capsys.readouterr().out
    rows = cells_of(table)
    assert len(rows) == 1 + len(AMPLITUDES)
    same_rows(rows[1:], cells_of(whole))


def test_a_row_the_system_writes_in_pieces_is_written_whole(whole, tmp_path, monkeypatch):
    header, rows = read_rows(whole)
    real = os.write
    monkeypatch.setattr(os, "write", lambda fd, data: real(fd, bytes(data[:7])))   # 7 bytes a call
    table = Table(tmp_path / "t.csv", header)
    table.open()
    for row in rows[:3]:
        table.append(row)
    table.close()
    assert cells_of(tmp_path / "t.csv") == cells_of(whole)[:4]


def test_a_row_whose_fsync_fails_is_cut_off(whole, tmp_path, monkeypatch):
    header, rows = read_rows(whole)
    table = Table(tmp_path / "t.csv", header)
    table.open()
    table.append(rows[0])

    def fsync(fd: int) -> None:
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(SimuunError, match=re.escape(f"{tmp_path / 't.csv'}: cannot write a row (Input/output error); "
                                                    "the table keeps its 1 whole row, resume")):
        table.append(rows[1])
    table.close()
    assert cells_of(tmp_path / "t.csv") == cells_of(whole)[:2]


@pytest.mark.parametrize("failing", ["t.csv", "t.csv-study.json"])
def test_a_table_or_configuration_that_cannot_be_written_is_named_and_the_table_stays(whole, tmp_path, monkeypatch,
                                                                                     failing):
    """Resuming a table rewrites it (its kept rows) and its configuration; when either cannot
    be written the error names that file, and the table keeps its rows."""
    header, rows = read_rows(whole)
    path = tmp_path / "t.csv"
    path.write_bytes(whole.read_bytes())
    configuration = {"model": "Swimmer"}
    (tmp_path / "t.csv-study.json").write_text('{"model": "Swimmer"}')
    real = Path.write_text

    def write_text(self: Path, *args, **kwargs):
        if self.name.startswith(f".{Path(failing).stem}.") and self.name.endswith(Path(failing).suffix):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", write_text)
    with pytest.raises(SimuunError, match=re.escape(f"{tmp_path / failing}: cannot be written (No space left on "
                                                    "device)")):
        Table(path, header).open(resume=True, configuration=configuration)
    assert cells_of(path) == cells_of(whole)
    monkeypatch.undo()
    table = Table(path, header)   # the lock was released
    assert len(table.open(resume=True, configuration=configuration)) == len(rows)
    table.close()
