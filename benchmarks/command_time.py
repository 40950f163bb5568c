"""Where the time of one ``simuun swim`` command goes, with a warm FMU cache.

First the whole command, ``python -m simuun swim --out DIR/swim.csv`` in a new process
(its wall time and its CPU time, best of ``--repeat``), beside a bare interpreter and an
interpreter that only imports the command. Then the same work in this process, phase by
phase, as ``simuun swim`` does it: build the system (the FMUs come from the cache),
co-simulate, judge the run (U, V, frequency), write the CSV and its metadata, import
matplotlib and draw the trajectories. CPU times are printed beside wall times because
the machine may be shared: another program's load stretches wall time, far less CPU time.

    ./venv-run python benchmarks/command_time.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def child(command: list[str], repeat: int) -> tuple[float, float]:
    """Best wall and CPU time (user + system) of ``repeat`` runs of ``command``."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        wall = min(wall, time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = min(cpu, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return wall, cpu


class Phases:
    """Wall and CPU time of each phase, in order."""

    def __init__(self):
        self.rows: list[tuple[str, float, float]] = []

    def run(self, name: str, work, *args):
        wall, cpu = time.perf_counter(), time.process_time()
        value = work(*args)
        self.rows.append((name, time.perf_counter() - wall, time.process_time() - cpu))
        return value


def phases(folder: Path) -> Phases:
    """``simuun swim``'s work, phase by phase, in this process (imports first)."""
    p = Phases()
    modules = p.run("import simuun (numpy, fmpy, orchestrator)", lambda: (
        __import__("simuun.cli"), __import__("simuun.figures")))
    del modules
    from orchestrator import simulate
    from orchestrator.results import write_metadata, write_results
    from simuun.cli import _cache_dir
    from simuun.figures import plot_trajectories
    from simuun.metrics import summary
    from simuun.roles import Roles
    from simuun.swimmers import Swimmer

    swimmer = Swimmer()
    system = p.run("build the system (FMUs from the cache)", swimmer.system, _cache_dir())
    result = p.run("co-simulate 15 s", simulate, system, swimmer.settings())
    p.run("U, V, frequency", summary, result, system)
    csv = folder / "swim.csv"
    p.run("write the CSV and its metadata", lambda: (write_results(result, csv), write_metadata(result, system, csv)))
    p.run("import matplotlib", lambda: (__import__("matplotlib.figure"), __import__("matplotlib.backends.backend_agg")))
    p.run("draw and save the trajectories", plot_trajectories, result, Roles.of(system), folder / "swim.png")
    return p


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each command; the best is kept")
    args = ap.parse_args()
    python = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        swim = [python, "-m", "simuun", "swim", "--out", str(folder / "cli.csv")]
        subprocess.run(swim, check=True, stdout=subprocess.DEVNULL)  # the FMU cache warm
        print(f"load average {os.getloadavg()[0]:.2f}; best of {args.repeat}")
        print(f"{'':44s} {'wall (s)':>9s} {'CPU (s)':>8s}")
        for label, command in (("python -c pass", [python, "-c", "pass"]),
                               ("python -c 'import simuun.cli'", [python, "-c", "import simuun.cli"]),
                               ("simuun swim (the whole command)", swim)):
            wall, cpu = child(command, args.repeat)
            print(f"{label:44s} {wall:9.3f} {cpu:8.3f}")
        print("\nin this process, as the command does it:")
        p = phases(folder)
        for name, wall, cpu in p.rows:
            print(f"  {name:42s} {wall:9.3f} {cpu:8.3f}")
        print(f"  {'sum':42s} {sum(r[1] for r in p.rows):9.3f} {sum(r[2] for r in p.rows):8.3f}")


if __name__ == "__main__":
    main()
