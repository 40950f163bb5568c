"""Sweeps on a Dask cluster of real processes on this machine: a scheduler and workers
started as ``dask scheduler`` and ``dask worker`` (a nanny where a test needs one) and
killed as a cluster's machines die (SIGKILL). A lost worker's cases run elsewhere, a case
that kills its workers is recorded as crashed, a cluster left without workers is said and
waited for or ends the sweep, and an interrupt cancels the cases. Each table is compared,
cell by cell, with a local sweep of the same cases."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from orchestrator.errors import SimuunError
from simuun import Swimmer, sweep
from simuun.tables import read_table

distributed = pytest.importorskip("distributed")
from dask_cases import Fatal, Slow  # noqa: E402 - the workers import it by this name too

BIN = Path(sys.executable).parent  # dask and simuun, as installed with this Python
HERE = Path(__file__).resolve().parent
STOP = 2.0  # simulated seconds: a case computes in about 0.1 s
DEGREES = range(10, 70, 5)  # 12 cases, as --vary amplitude=10:65:5 gives them
AMPLITUDES = [math.radians(a) for a in DEGREES]
# the scheduler unpickles the cases too (Dask sends it the task graph): both it and the
# workers import dask_cases from this folder
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH")]))}


def same_rows(table, reference) -> None:
    """``table`` has the very cells of ``reference`` (both in case order), but the wall times."""
    assert list(table.columns) == list(reference.columns)
    assert len(table) == len(reference)
    for name in reference.columns:
        if name != "wall_time_s":
            numbers = reference[name].dtype.kind == "f"
            assert np.array_equal(table[name], reference[name], equal_nan=numbers), name


def rows_in(path: Path) -> int:
    return max(path.read_text().count("\n") - 1, 0) if path.exists() else 0


def until(condition: Callable[[], object], seconds: float, what: str) -> float:
    """Wait for ``condition``; return when it held (time.monotonic)."""
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, f"no {what} within {seconds:g} s"
        time.sleep(0.02)
    return time.monotonic()


@pytest.fixture(scope="module")
def reference(fmu_dir):
    """The cases run one after another in this process, never interrupted."""
    table = sweep(Swimmer(), vary={"amplitude": AMPLITUDES}, stop_time=STOP, fmu_dir=fmu_dir, workers=1)
    assert set(table["status"]) == {"ok"}
    return table


def start_scheduler(log: Path) -> tuple[subprocess.Popen, str]:
    """A scheduler process, listening, and its address. It gives up on a case after 2
    workers died running it (Dask's default: 4), and gives each worker only the case it
    runs, so that a worker that dies takes no other case's count of deaths with it."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {
        **ENV,
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",
        "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0",
    }
    with open(log, "w") as err:
        proc = subprocess.Popen(
            [BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,
        )
    address = f"tcp://127.0.0.1:{port}"
    try:
        with distributed.Client(address, timeout=30):  # it listens
            pass
    except BaseException:
        kill(proc)
        raise
    return proc, address


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory) -> Iterator[str]:
    """The address of a scheduler the module's tests share."""
    proc, address = start_scheduler(tmp_path_factory.mktemp("dask") / "scheduler.log")
    yield address
    kill(proc)


@pytest.fixture(scope="module")
def client(scheduler):
    with distributed.Client(scheduler, timeout=30) as c:
        yield c


@pytest.fixture
def workers(scheduler, client, tmp_path) -> Iterator[Callable[..., list[subprocess.Popen]]]:
    """``workers(n, nanny=False)`` starts n workers of one thread and waits until the
    scheduler has them; every one started is killed at the end."""
    started: list[subprocess.Popen] = []

    def start(n: int = 1, nanny: bool = False) -> list[subprocess.Popen]:
        before = len(client.nthreads())
        new = []
        for _ in range(n):
            with open(tmp_path / f"worker{len(started)}.log", "w") as err:
                new.append(
                    subprocess.Popen(
                        [
                            BIN / "dask",
                            "worker",
                            scheduler,
                            "--nthreads",
                            "1",
                            "--nworkers",
                            "1",
                            "--nanny" if nanny else "--no-nanny",
                            "--no-dashboard",
                        ],
                        env=ENV,
                        stdout=subprocess.DEVNULL,
                        stderr=err,
                        start_new_session=True,
                    )
                )
            started.append(new[-1])
        client.wait_for_workers(before + n, timeout=60)
        return new

    yield start
    for proc in started:  # a nanny's session holds its worker too
        kill(proc)
    until(lambda: not client.nthreads(), 10, "scheduler without workers")


@pytest.fixture
def simuun_sweep(scheduler, fmu_dir, tmp_path) -> Iterator[Callable[..., subprocess.Popen]]:
    """``simuun_sweep(*options, stderr=FILE)`` starts ``simuun sweep`` of the 12 cases on
    the scheduler into ``tmp_path/t.csv``; one still running at the end is killed."""
    started: list[subprocess.Popen] = []

    def start(*options: str, stderr: object = subprocess.PIPE) -> subprocess.Popen:
        argv = [
            BIN / "simuun",
            "sweep",
            "swim",
            "--vary",
            "amplitude=10:65:5",
            "--stop-time",
            str(STOP),
            "--fmu-dir",
            str(fmu_dir),
            "--out",
            str(tmp_path / "t.csv"),
            "--scheduler",
            scheduler,
            "--no-progress",
            *options,
        ]
        started.append(subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=stderr, text=True, start_new_session=True))
        return started[-1]

    yield start
    for proc in started:
        kill(proc)


def waiting(client) -> int:
    """The cases on ``client``'s scheduler waiting for a worker."""
    return client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.unrunnable) + len(dask_scheduler.queued))


def kill(proc: subprocess.Popen) -> None:
    """Kill a process the tests started, with what it started (each leads its own session:
    a nanny's worker dies with it)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:  # gone, and its group with it
        pass
    proc.wait(timeout=10)


def test_a_lost_workers_cases_run_on_the_other(client, workers, reference, fmu_dir, tmp_path):
    """One of two workers is killed in the middle of a case; the sweep finishes on the
    other, its table the uninterrupted one."""
    started = workers(2)
    pids = client.run(os.getpid)  # worker address -> its process
    by_pid = {proc.pid: proc for proc in started}
    out = tmp_path / "t.csv"
    killed: dict[str, int] = {}
    ended = threading.Event()

    def kill_a_busy_worker() -> None:
        # once cases have finished (both workers have imported simuun) and each worker
        # is in the middle of one (a Slow case waits before it runs)
        while not ended.is_set() and not killed:
            busy = sorted(address for address, keys in client.processing().items() if keys)
            if rows_in(out) >= 2 and len(busy) == 2:
                kill(by_pid[pids[busy[0]]])
                killed.update(rows=rows_in(out))
            time.sleep(0.01)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    try:
        table = sweep(
            Slow(),
            vary={"amplitude": AMPLITUDES},
            stop_time=STOP,
            fmu_dir=fmu_dir,
            out=out,
            client=client,
            no_workers="end",
        )  # ends, should the other worker die too
    finally:
        ended.set()
        killer.join()
    assert killed and killed["rows"] < len(AMPLITUDES), "the worker was not killed in the middle of the sweep"
    assert len(client.nthreads()) == 1
    same_rows(table, reference)


def test_a_case_that_kills_its_workers_is_recorded_and_the_others_run(client, workers, fmu_dir, tmp_path, capsys):
    """The first case kills its worker each time it runs; the nanny restarts it, and
    after the second death the case is a crashed row, and the other cases run."""
    workers(1, nanny=True)
    amplitudes = [math.radians(a) for a in (40, 10, 20, 30)]
    table = sweep(
        Fatal(), vary={"amplitude": amplitudes}, stop_time=STOP, fmu_dir=fmu_dir, out=tmp_path / "t.csv", client=client
    )
    assert list(table["status"]) == ["crashed", "ok", "ok", "ok"]
    assert table["error"][0].startswith("its worker died 2 times running this case (the last was tcp://")
    assert np.isnan(table["U"][0]) and np.isnan(table["wall_time_s"][0])
    assert (table["U"][1:] > 0).all() and set(table["error"][1:]) == {""}
    assert "Traceback" not in capsys.readouterr().err


def test_with_no_worker_left_the_sweep_ends_or_waits_and_resumes(scheduler, workers, simuun_sweep, reference, tmp_path):
    """``--no-workers end``: killing the only worker ends the sweep within 10 s, naming
    the cases not run, the finished rows kept. Resumed (waiting, the default) with no
    worker, the sweep says so within 10 s, and with a new worker it completes the table."""
    out = tmp_path / "t.csv"
    (worker,) = workers(1)
    with open(tmp_path / "err1", "w+") as err:
        proc = simuun_sweep("--no-workers", "end", stderr=err)
        until(lambda: rows_in(out) >= 1, 60, "row")
        kill(worker)
        killed = time.monotonic()
        proc.wait(timeout=30)
        ended = time.monotonic() - killed
        err.seek(0)
        message = err.read()
    done = rows_in(out)
    assert 1 <= done < 12, "the worker was not killed in the middle of the sweep"
    assert proc.returncode == 1 and ended < 10, (proc.returncode, ended)
    assert message == (
        f"simuun: error: no Dask worker is connected to {scheduler}; {12 - done} of 12 cases were "
        "not run (the finished ones are kept; --resume runs the rest)\n"
    )
    before = out.read_text()
    assert set(read_table(out)["status"]) == {"ok"}

    with open(tmp_path / "err2", "w+") as err:
        started = time.monotonic()
        proc = simuun_sweep("--resume", "--json", stderr=err)
        said = until(lambda: "waiting for one" in (tmp_path / "err2").read_text(), 15, "message") - started
        workers(1)
        stdout, _ = proc.communicate(timeout=60)
        err.seek(0)
        lines = err.read().splitlines()
    assert proc.returncode == 0 and said < 10, (proc.returncode, said)
    assert lines == [
        f"simuun: no Dask worker is connected to {scheduler}; waiting for one (--no-workers end to stop instead)",
        f"simuun: a Dask worker is connected to {scheduler}; the sweep goes on",
    ]
    outcome = json.loads(stdout.splitlines()[-1])
    assert outcome == {**outcome, "cases": 12, "kept": done, "ran": 12 - done, "failed": 0}
    assert out.read_text().startswith(before)
    same_rows(read_table(out).sort_values("amplitude").reset_index(drop=True), reference)


def test_an_interrupt_cancels_the_cases_at_once(client, simuun_sweep, tmp_path):
    """SIGINT while the sweep waits for its cases (here: for a worker): it ends within a
    second, as interrupted, and the scheduler holds none of its cases any more."""
    assert not client.nthreads()
    proc = simuun_sweep()
    until(lambda: waiting(client) == 12, 60, "12 cases waiting on the scheduler")
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, stderr = proc.communicate(timeout=30)
    took = time.monotonic() - sent
    assert proc.returncode == 130 and took < 1, (proc.returncode, took, stderr)
    assert (
        stderr
        == f"simuun: interrupted by SIGINT; the finished cases are in {tmp_path / 't.csv'} (resume runs the rest)\n"
    )
    assert waiting(client) == 0


def test_a_lost_scheduler_ends_the_sweep(fmu_dir, tmp_path):
    """The client cancels every case when it loses its scheduler: the sweep ends, naming
    the cases not run, instead of recording them as failed."""
    proc, address = start_scheduler(tmp_path / "scheduler.log")
    try:
        with distributed.Client(address, timeout=1) as client:

            def kill_the_scheduler() -> None:  # while the cases wait for a worker
                until(lambda: waiting(client) == 12, 60, "12 cases waiting on the scheduler")
                kill(proc)

            killer = threading.Thread(target=kill_the_scheduler)
            killer.start()
            with pytest.raises(
                SimuunError,
                match=f"^lost the connection to the Dask scheduler at {address}; 12 of 12 cases were not run",
            ):
                sweep(
                    Swimmer(),
                    vary={"amplitude": AMPLITUDES},
                    stop_time=STOP,
                    fmu_dir=fmu_dir,
                    out=tmp_path / "t.csv",
                    client=client,
                    no_workers="end",
                )  # ends anyway, if not killed
            killer.join()
    finally:
        kill(proc)
