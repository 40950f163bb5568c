"""Wall time per simulated second: the CPG swimmer beside the explicit-gait swimmer.

Both are the report's smooth 7-link body co-simulated through their FMUs in this process
with `simuun swim`'s master settings (15 s, Jacobi, step 0.01 s): the explicit gait (gait,
prescribed-motion body, drag) and neural control (CPG with 20 oscillators and muscles,
torque-driven body, drag). The best of ``--repeat`` runs is kept; the CPG swimmer's time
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


def best_wall(system, repeat: int) -> tuple[float, float, float]:
    """Best wall time of ``repeat`` runs, and the run's U and wave frequency."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        result = simulate(system, SWIM_SETTINGS)
        best = min(best, time.perf_counter() - start)
    m = swimming_metrics(result, system)
    return best, m.U, m.frequency


def fmu_shares(system) -> dict[str, float]:
    """Seconds each FMU spends integrating over its steps (the slaves' ``advance``, found by
    the physics package it lives in), from one profiled run."""
    profile = cProfile.Profile()
    profile.runcall(simulate, system, SWIM_SETTINGS)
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
    print(f"{stop:g} s simulated, communication step {SWIM_SETTINGS.step:g} s, {SWIM_SETTINGS.algorithm}; "
          f"best of {args.repeat}")
    header = f"{'swimmer':22s} {'wall (s)':>9s} {'wall per sim. s':>16s} {'x real time':>12s} {'U (m/s)':>9s} {'f (Hz)':>7s}"
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        rows = {}
        for name, swimmer in (("explicit gait", Swimmer()), ("neural control (CPG)", CpgSwimmer())):
            system = swimmer.system(Path(tmp))
            wall, u, f = best_wall(system, args.repeat)
            rows[name] = wall
            print(f"{name:22s} {wall:9.3f} {wall / stop:15.4f}s {stop / wall:11.1f}x {u:+9.4f} {f:7.3f}")
        print(f"CPG / explicit: {rows['neural control (CPG)'] / rows['explicit gait']:.2f}")
        shares = fmu_shares(CpgSwimmer().system(Path(tmp)))
        print("CPG swimmer, integration time per FMU (one profiled run, so slower): "
              + ", ".join(f"{k} {v:.2f} s" for k, v in sorted(shares.items())))


if __name__ == "__main__":
    main()
