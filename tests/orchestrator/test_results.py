"""Result files: CSV written atomically, so that runs sharing a file never mix it."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from fmpy.util import read_csv, write_csv

from orchestrator.files import OutputError
from orchestrator.results import Recorder, write_results


def result(seed: int, rows: int = 2000) -> np.ndarray:
    """A result like the master's, with values that tell the writers apart."""
    recorder = Recorder(["body.link[1].x", "body.link[1].y", "drag.link[1].fx"], rows)
    values = np.random.default_rng(seed).normal(size=(rows, 3))
    for k in range(rows):
        recorder.record(0.01 * k, values[k])
    return recorder.result()


def test_a_result_survives_the_csv(tmp_path):
    written = result(0, rows=50)
    read = read_csv(write_results(written, tmp_path / "run" / "results.csv"))
    assert read.dtype.names == written.dtype.names
    for name in written.dtype.names:
        assert np.array_equal(read[name], written[name])


def test_the_csv_is_the_one_fmpy_writes(tmp_path):
    """Our row writer gives fmpy's text to the byte, odd values included."""
    written = result(1, rows=40)
    odd = [np.nan, np.inf, -np.inf, -0.0, 1e-300, 1e16, 1e-5, 0.1, 123456789.125, -2.5e-7]
    written["body.link[1].x"][: len(odd)] = odd
    write_csv(tmp_path / "fmpy.csv", written)
    assert write_results(written, tmp_path / "ours.csv").read_bytes() == (tmp_path / "fmpy.csv").read_bytes()


def test_concurrent_writes_leave_one_whole_csv_and_no_temporary(tmp_path):
    results = [result(seed) for seed in range(4)]
    references = [write_results(r, tmp_path / "alone" / f"{k}.csv").read_bytes() for k, r in enumerate(results)]
    path = tmp_path / "shared" / "results.csv"
    start = threading.Barrier(len(results))

    def write_often(r: np.ndarray) -> None:
        start.wait()  # all at once, so that the writes overlap
        for _ in range(3):
            write_results(r, path)

    with ThreadPoolExecutor(len(results)) as pool:
        list(pool.map(write_often, results))  # re-raises what a writer raised
    assert path.read_bytes() in references  # one writer's file, whole
    assert [p.name for p in path.parent.iterdir()] == ["results.csv"]


def test_a_file_that_cannot_be_written_is_named(tmp_path):
    (tmp_path / "taken").write_text("a file, not a folder")
    with pytest.raises(OutputError, match=r"taken/results\.csv: cannot be written \(.+\)$"):
        write_results(result(0, rows=2), tmp_path / "taken" / "results.csv")
    assert [p.name for p in tmp_path.iterdir()] == ["taken"]
