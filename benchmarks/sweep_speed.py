"""Wall time of the Fig. 10 grid (2 bodies x 9 amplitudes x 5 frequencies, 90 cases of
15 s simulated each, `simuun experiment fig10`'s cases) run by `simuun sweep`:

- one case after another in this process (``workers=1``): the baseline;
- on the local process pool (``workers=os.cpu_count()``, the default);
- on a ``dask.distributed.LocalCluster`` of 2 worker processes (one thread each);
- what a user would do without the sweep: a shell loop of ``simuun swim --json``, one
  process per case, timed on ``--loop-cases`` of the cases and scaled to the grid.

Each table is checked against the baseline's: the same figures, case by case.

    ./venv-run python benchmarks/sweep_speed.py [--stop-time 15] [--loop-cases 6]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from simuun.experiments import EXPERIMENTS
from simuun.parameters import parameters
from simuun.studies import in_case_order, run_sweep

FIGURES = ("U", "V", "efficiency", "heading_rate", "frequency_measured", "wavelength")
STUDY = EXPERIMENTS["fig10"]


def timed(label: str, cases, table: Path, stop_time: float, **options) -> tuple[float, np.ndarray]:
    start = time.perf_counter()
    outcome = run_sweep(STUDY.model, cases, table, stop_time=stop_time, options=STUDY.options, **options)
    wall = time.perf_counter() - start
    print(f"{label:38s} {wall:8.1f} s  ({outcome.ran} cases, {outcome.failed} failed)", flush=True)
    return wall, in_case_order(table, cases)


def same(a: np.ndarray, b: np.ndarray) -> bool:
    return all(np.array_equal(a[name], b[name], equal_nan=True) for name in FIGURES)


def shell_loop(cases, stop_time: float, count: int, folder: Path) -> float:
    """Seconds per case of ``simuun swim --json`` run as its own process, one after another
    (it also writes the run's CSV and trajectory plot, as it always does); the case's
    fields as the command's options, angles in degrees."""
    declared = {p.name: p for p in parameters(STUDY.model)}
    start = time.perf_counter()
    for case in cases[:count]:
        options = [
            f"{declared[name].flag}={math.degrees(value) if declared[name].angle else value!r}"
            for name, value in case.items()
        ]
        argv = [
            sys.executable,
            "-m",
            "simuun.cli",
            "swim",
            "--stop-time",
            str(stop_time),
            "--json",
            "--out",
            str(folder / "swim.csv"),
            *options,
        ]
        json.loads(subprocess.run(argv, capture_output=True, text=True, check=True).stdout.splitlines()[-1])
    return (time.perf_counter() - start) / count


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--stop-time", type=float, default=15.0, help="simulated seconds per case (default 15)")
    p.add_argument("--loop-cases", type=int, default=6, help="cases of the shell loop to time (default 6)")
    a = p.parse_args()
    from distributed import Client, LocalCluster

    cases = STUDY.all_cases()
    print(f"Fig. 10 grid: {len(cases)} cases of {a.stop_time:g} s simulated; {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="sweep_speed_") as tmp:
        tmp = Path(tmp)
        serial, reference = timed("one after another (workers=1)", cases, tmp / "serial.csv", a.stop_time, workers=1)
        pool, table = timed(f"local pool (workers={os.cpu_count()})", cases, tmp / "pool.csv", a.stop_time)
        print(f"{'':38s} same table as one after another: {same(table, reference)}")
        start = time.perf_counter()
        with (
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
            Client(cluster) as client,
        ):
            started = time.perf_counter() - start
            dask, table = timed("dask LocalCluster(2 workers)", cases, tmp / "dask.csv", a.stop_time, client=client)
        print(
            f"{'':38s} same table as one after another: {same(table, reference)}; cluster start-up "
            f"{started:.1f} s (not counted)"
        )
        loop = shell_loop(cases, a.stop_time, a.loop_cases, tmp)
    print(
        f"{'shell loop of simuun swim --json':38s} {loop * len(cases):8.1f} s  (estimated: {loop:.2f} s per "
        f"case over {a.loop_cases} cases)"
    )
    print(
        f"speed-up of the local pool over one after another: {serial / pool:.2f}x; dask: {serial / dask:.2f}x; "
        f"local pool over the shell loop: {loop * len(cases) / pool:.2f}x"
    )
    print(f"local pool: {pool:.1f} s for the grid, target < 60 s: {'met' if pool < 60 else 'missed'} on this machine")


if __name__ == "__main__":
    main()
