"""Wall time per simulated second: the CPG swimmer beside the explicit-gait swimmer.

All are the report's smooth 7-link body co-simulated through their FMUs in this process
with the master settings `simuun swim` gives each (``settings()``, 15 s): the explicit gait
(gait and prescribed-motion body carrying its fluid, 6 steps per period), neural control
(CPG with 20 oscillators and muscles, torque-driven body carrying its fluid, Gauss-Seidel at
0.0125 s) and neural control with the drag model beside the body (``coupling="separate"``,
Jacobi at 0.00625 s). The best of ``--repeat`` runs is kept, in wall and in CPU time
(which other programs' load on a shared machine disturbs less); the CPG swimmer's time
is also split by FMU: the time each spends integrating its own equations.

    ./venv-run python benchmarks/cpg_speed.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import tempfile
import time
from pathlib import Path

from orchestrator import simulate
from simuun.metrics import swimming_metrics
from simuun.swimmers import SWIM_SETTINGS, CpgSwimmer, Swimmer


def best_times(system, settings, repeat: int) -> tuple[float, float, float, float]:
    """Best wall and CPU time of ``repeat`` runs, and the run's U and wave frequency."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = simulate(system, settings)
        wall, cpu = min(wall, time.perf_counter() - start), min(cpu, time.process_time() - start_cpu)
    m = swimming_metrics(result, system)
    return wall, cpu, m.U, m.frequency


def fmu_shares(system, settings) -> dict[str, float]:
    """Seconds each FMU spends integrating over its steps (the slaves' ``advance``, found by
    the physics package it lives in), from one profiled run."""
    profile = cProfile.Profile()
    profile.runcall(simulate, system, settings)
    shares: dict[str, float] = {}
    for (filename, _, function), (_, _, _, cumulative, _) in pstats.Stats(profile).stats.items():
        if function == "advance" and "/resources/" in filename:
            package = Path(filename).parent.name
            shares[package] = shares.get(package, 0.0) + cumulative
    return shares


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per swimmer; the best is kept")
    args = ap.parse_args()
    stop = SWIM_SETTINGS.stop_time
    print(f"{stop:g} s simulated, {SWIM_SETTINGS.algorithm}; best of {args.repeat}")
    header = (
        f"{'swimmer':24s} {'step (s)':>9s} {'wall (s)':>9s} {'x real time':>12s} {'CPU (s)':>8s} "
        f"{'x real time':>12s} {'U (m/s)':>9s} {'f (Hz)':>7s}"
    )
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        rows = {}
        for name, swimmer in (
            ("explicit gait", Swimmer()),
            ("neural control (CPG)", CpgSwimmer()),
            ("CPG, drag model beside", CpgSwimmer(coupling="separate")),
        ):
            system, settings = swimmer.system(Path(tmp)), swimmer.settings()
            wall, cpu, u, f = best_times(system, settings, args.repeat)
            rows[name] = cpu
            print(
                f"{name:24s} {settings.step:9.5f} {wall:9.3f} {stop / wall:11.1f}x {cpu:8.3f} {stop / cpu:11.1f}x "
                f"{u:+9.4f} {f:7.3f}"
            )
        print(f"CPG / explicit (CPU): {rows['neural control (CPG)'] / rows['explicit gait']:.2f}")
        shares = fmu_shares(CpgSwimmer().system(Path(tmp)), CpgSwimmer().settings())
        print(
            "CPG swimmer, integration time per FMU (one profiled run, so slower): "
            + ", ".join(f"{k} {v:.2f} s" for k, v in sorted(shares.items()))
        )


if __name__ == "__main__":
    main()
