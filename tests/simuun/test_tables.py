"""A sweep's table (simuun.tables): every row is written whole or not at all, and a write
that fails (a full disk) is reported in one line naming the table, which keeps its whole
rows for a resume; reading drops a damaged row, naming its line, and reads the others as
numbers; an ``out`` that is a folder is refused as one; and ``import simuun`` works from a
folder holding folders named fmus and orchestrator. Runs are 2 s swims (0.1 s each)."""

from __future__ import annotations

import csv
import errno
import io
import math
import os
import re
import resource
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import simuun
from orchestrator.errors import SimuunError
from simuun import Swimmer, sweep
from simuun.cli import main
from simuun.tables import STATUSES, DamagedRowWarning, Table, check_rows, read_rows, read_table

REPO = Path(simuun.__file__).resolve().parent.parent
AMPLITUDES = [10 + 3.75 * k for k in range(9)]  # degrees: 9 cases, up to the fastest amplitude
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
        assert row[:timed] + row[timed + 1 :] == expected[:timed] + expected[timed + 1 :], row[0]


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
    limit = (whole.parent / "t.csv-study.json").stat().st_size  # the same study: the same configuration
    assert whole.stat().st_size > limit + 200  # so that the table cannot hold all its rows
    hooks = tmp_path / "hooks"
    hooks.mkdir()
    (hooks / "sitecustomize.py").write_text(WORKERS_UNLIMITED)

    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    proc = subprocess.run(
        [sys.executable, "-m", "simuun.cli", *SWEEP, "--fmu-dir", str(fmu_dir), "--workers", "2", "--out", str(table)],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=limited,
        env={**os.environ, "PYTHONPATH": str(hooks)},
    )
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    found = re.fullmatch(
        rf"simuun: error: {re.escape(str(table))}: cannot write a row \(File too large\); the "
        r"table keeps its (\d+) whole rows?, resume runs the rest",
        proc.stderr.strip(),
    )
    assert found, proc.stderr
    rows = cells_of(table)
    assert rows[0] == cells_of(whole)[0] and len(rows) - 1 == int(found[1])
    assert 1 <= len(rows) - 1 < len(AMPLITUDES)
    same_rows(rows[1:], cells_of(whole))
    assert table.stat().st_size <= limit


def test_a_row_written_halfway_when_the_disk_fills_is_cut_off_and_resume_runs_the_rest(
    whole, fmu_dir, tmp_path, monkeypatch, capsys
):
    """The third row's write takes half the line, the rest fails with ENOSPC."""
    table = tmp_path / "t.csv"
    real = os.write
    writes = []

    def write(fd: int, data: bytes) -> int:
        if not (table.exists() and os.path.samestat(os.fstat(fd), os.stat(table))):
            return real(fd, data)  # the lock's process number
        writes.append(len(data))
        if len(writes) == 3:
            return real(fd, bytes(data[: len(data) // 2]))
        if len(writes) == 4:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    argv = [*SWEEP, "--fmu-dir", str(fmu_dir), "--workers", "1", "--out", str(table)]
    monkeypatch.setattr(os, "write", write)
    assert main(argv) == 1
    assert error_line(capsys) == (
        f"simuun: error: {table}: cannot write a row (No space left on device); the "
        "table keeps its 2 whole rows, resume runs the rest"
    )
    assert writes[3] == writes[2] - writes[2] // 2  # the second write was for the rest of the line
    rows = cells_of(table)
    assert [float(row[0]) for row in rows[1:]] == pytest.approx(np.radians(AMPLITUDES[:2]))  # in case order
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
    monkeypatch.setattr(os, "write", lambda fd, data: real(fd, bytes(data[:7])))  # 7 bytes a call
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
    with pytest.raises(
        SimuunError,
        match=re.escape(
            f"{tmp_path / 't.csv'}: cannot write a row (Input/output error); the table keeps its 1 whole row, resume"
        ),
    ):
        table.append(rows[1])
    table.close()
    assert cells_of(tmp_path / "t.csv") == cells_of(whole)[:2]


@pytest.mark.parametrize("failing", ["t.csv", "t.csv-study.json"])
def test_a_table_or_configuration_that_cannot_be_written_is_named_and_the_table_stays(
    whole, tmp_path, monkeypatch, failing
):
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
    with pytest.raises(
        SimuunError, match=re.escape(f"{tmp_path / failing}: cannot be written (No space left on device)")
    ):
        Table(path, header).open(resume=True, configuration=configuration)
    assert cells_of(path) == cells_of(whole)
    monkeypatch.undo()
    table = Table(path, header)  # the lock was released
    assert len(table.open(resume=True, configuration=configuration)) == len(rows)
    table.close()


def test_a_cell_with_a_line_break_is_refused_before_it_is_written(tmp_path):
    table = Table(tmp_path / "t.csv", ["walls", "U", "wall_time_s", "status", "error"])
    table.open()
    with pytest.raises(SimuunError, match="the walls of a row holds a line break"):
        table.append({"walls": '{"walls":\n[]}', "U": 0.1, "wall_time_s": 0.1, "status": "ok", "error": ""})
    table.close()
    assert (tmp_path / "t.csv").read_text() == "walls,U,wall_time_s,status,error\n"


# -- reading ---------------------------------------------------------------------------
def damaged(whole: Path, folder: Path) -> tuple[Path, dict[int, str]]:
    """The table ``whole`` with damaged lines: the line number of each and the fault read."""
    lines = whole.read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    u = header.index("U")

    def changed(line: str, column: int, value: str) -> str:
        cells = line.rstrip("\n").split(",")
        cells[column] = value
        return ",".join(cells) + "\n"

    cut = lines[4][: len(lines[4]) // 2]
    lines[2] = changed(lines[2], u, "garbage")  # line 3
    lines[3] = lines[3].replace(".", "\0", 1)  # line 4
    lines[4] = cut + "\n"  # line 5
    lines[5] = lines[5].rstrip("\n") + ",1.0\n"  # line 6
    lines.insert(7, lines[6])  # line 8 repeats 7
    lines[8] = changed(lines[8], header.index("status"), "finished")  # line 9
    lines[9] = changed(lines[9], header.index("wall_time_s"), "")  # line 10: ok, untimed
    lines[-1] = lines[-1][:-9]  # line 11: no end of line
    path = folder / "damaged.csv"
    path.write_text("".join(lines))
    faults = {
        3: "U is 'garbage', not a number",
        4: "a NUL byte",
        5: f"{cut.count(',') + 1} cells for {len(header)} columns",
        6: f"{len(header) + 1} cells for {len(header)} columns",
        8: "repeats line 7",
        9: "status is 'finished', not one of ok, error, timeout, crashed",
        10: "wall_time_s is '', not a number",
        11: "cut short",
    }
    return path, faults


def test_damaged_rows_are_dropped_named_by_line_and_the_rest_read_as_numbers(whole, tmp_path):
    path, faults = damaged(whole, tmp_path)
    with pytest.warns(DamagedRowWarning) as caught:
        t = read_table(path)
    messages = [str(w.message) for w in caught]
    assert len(messages) == len(faults)
    for message, (line, fault) in zip(messages, sorted(faults.items())):
        assert message.startswith(f"{path} line {line}: dropped ({fault}"), message
    # the sound rows are lines 2 and 7, the first and sixth cases, their U as numbers
    assert t["U"].dtype == float and t["amplitude"].dtype == float
    assert list(np.degrees(t["amplitude"])) == pytest.approx([AMPLITUDES[0], AMPLITUDES[5]])
    assert list(t["U"]) == list(read_table(whole)["U"][[0, 5]])
    assert [line for line, _ in check_rows(path).dropped] == sorted(faults)


def test_a_resumed_sweep_drops_the_damaged_rows_says_so_and_runs_their_cases_again(whole, fmu_dir, tmp_path, capsys):
    path, faults = damaged(whole, tmp_path)
    (tmp_path / "damaged.csv-study.json").write_bytes((whole.parent / "t.csv-study.json").read_bytes())
    assert main([*SWEEP, "--fmu-dir", str(fmu_dir), "--workers", "1", "--out", str(path), "--resume"]) == 0
    captured = capsys.readouterr()
    said = captured.err.splitlines()  # one line per row dropped
    assert len(said) == len(faults)
    for message, (line, fault) in zip(said, sorted(faults.items())):
        assert message.startswith(f"simuun: {path} line {line}: dropped ({fault}"), message
    assert "9 cases: 7 run, 2 kept from before, 0 failed" in captured.out
    rows = cells_of(path)
    assert len(rows) == 1 + len(AMPLITUDES)
    same_rows(rows[1:], cells_of(whole))


def write_table(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text).lstrip())
    return path


def test_cells_are_checked_against_their_columns(tmp_path):
    """A varied text field stays text and a field of one number per link stays; a figure may
    be empty (a corridor's exit not reached); a failed case has no figures and may have no
    wall time; text in a column of numbers is damage."""
    path = write_table(
        tmp_path / "t.csv",
        """
        law,amplitude,U,exit_time,wall_time_s,status,error
        travelling,0.1 0.2 0.3,0.05,,0.1,ok,
        rotation,0.2,0.01,3.5,0.1,ok,
        parking,0.3,,,,crashed,"worker died, signal 9"
        travelling,0.4,fast,,0.1,ok,
        travelling,0.5,,,0.0,timeout,ran out of time
        """,
    )
    with pytest.warns(DamagedRowWarning, match=re.escape(f"{path} line 5: dropped (U is 'fast', not a number)")):
        t = read_table(path)
    assert list(t["law"]) == ["travelling", "rotation", "parking", "travelling"]
    assert list(t["amplitude"]) == ["0.1 0.2 0.3", "0.2", "0.3", "0.5"]  # one per link: text
    assert t["U"].dtype == float and math.isnan(t["U"][2]) and t["U"][0] == 0.05
    assert math.isnan(t["exit_time"][0]) and t["exit_time"][1] == 3.5
    assert list(t["status"]) == ["ok", "ok", "crashed", "timeout"] and math.isnan(t["wall_time_s"][2])


@pytest.mark.parametrize(
    "text, fault",
    [
        ("", "no header line"),
        ("a,U,U,wall_time_s,status,error\n", "column U appears twice"),
        ("a\0,wall_time_s,status,error\n", "its header line: a NUL byte"),
    ],
)
def test_a_file_without_a_sweep_tables_header_is_refused(tmp_path, text, fault):
    (tmp_path / "t.csv").write_text(text)
    with pytest.raises(SimuunError, match=re.escape(f"{tmp_path / 't.csv'}: not a sweep table ({fault}")):
        read_table(tmp_path / "t.csv")


def test_resume_keeps_the_rows_of_the_statuses_asked(tmp_path):
    columns = ["a", "U", "wall_time_s", "status", "error"]
    lines = [
        f"{k},{'0.1' if status == 'ok' else ''},0.5,{status},{'' if status == 'ok' else 'x'}"
        for k, status in enumerate(STATUSES)
    ]
    for keep, expected in [(("ok",), ["ok"]), (("ok", "timeout", "crashed"), ["ok", "timeout", "crashed"])]:
        path = write_table(tmp_path / "t.csv", "\n".join([",".join(columns), *lines]) + "\n")
        table = Table(path, columns)
        kept = table.open(resume=True, keep=keep)
        table.close()
        assert [row["status"] for row in kept] == expected
        assert [row["status"] for row in read_rows(path)[1]] == expected  # the table holds just them


def test_an_out_that_is_a_folder_is_refused_as_one(tmp_path, fmu_dir, capsys):
    folder = tmp_path / "results"
    folder.mkdir()
    assert main([*SWEEP, "--fmu-dir", str(fmu_dir), "--out", str(folder)]) == 1
    assert error_line(capsys) == f"simuun: error: {folder}: is a folder; out names the table's CSV file"
    with pytest.raises(SimuunError, match=re.escape(f"{folder}: is a folder")):
        sweep(Swimmer(), vary={"amplitude": [0.2]}, stop_time=2, fmu_dir=fmu_dir, workers=1, out=folder, overwrite=True)
    assert list(tmp_path.iterdir()) == [folder] and not any(folder.iterdir())


# -- importing -------------------------------------------------------------------------
# the setuptools editable install's import hook: simuun's packages found after the path
# (not on it), as by default where several top-level packages sit in the project's root
AS_EDITABLE_HOOK = f"""
import importlib.util, sys
from pathlib import Path
root = Path({str(REPO)!r})
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != root]
class Hook:
    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if name in ("fmus", "orchestrator", "simuun"):
            return importlib.util.spec_from_file_location(name, root / name / "__init__.py")
sys.meta_path.append(Hook)
"""
IMPORTS = """
import simuun, simuun.build, fmus, orchestrator
print(fmus.__file__, orchestrator.__file__, simuun.__file__, simuun.build.PACKAGE_ROOT)
"""


@pytest.fixture
def shadowing(tmp_path) -> Path:
    """A working folder holding a folder of FMUs named fmus and one named orchestrator."""
    for name in ("fmus", "orchestrator"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "Body.fmu").write_bytes(b"PK\x05\x06" + bytes(18))  # an empty zip
    return tmp_path


@pytest.mark.parametrize("install", ["as installed", "as setuptools' editable hook"])
def test_simuun_imports_its_own_packages_beside_folders_named_like_them(shadowing, install):
    code = (AS_EDITABLE_HOOK if install != "as installed" else "") + IMPORTS
    proc = subprocess.run([sys.executable, "-c", code], cwd=shadowing, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [
        str(REPO / "fmus" / "__init__.py"),
        str(REPO / "orchestrator" / "__init__.py"),
        str(REPO / "simuun" / "__init__.py"),
        str(REPO / "fmus"),
    ]


def test_a_python_package_named_fmus_in_the_working_folder_is_refused_in_one_line(shadowing):
    (shadowing / "fmus" / "__init__.py").write_text("")
    proc = subprocess.run(
        [sys.executable, "-c", "import simuun"], cwd=shadowing, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 1
    assert proc.stderr.splitlines()[-1] == (
        f"ImportError: {shadowing / 'fmus'}: a Python package named fmus comes "
        f"before simuun's own ({REPO / 'fmus'}) on the import path; rename it or "
        "work from another folder"
    )
