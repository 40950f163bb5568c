"""Wall time of the co-simulated swimmer against the monolithic integration, same process.

For the default 7-link swimmer and the 20-link eel of section 6, forward and backward
(15 s simulated each):

1. a tight monolithic run (DOP853, rtol 1e-10) gives the reference U;
2. the co-simulation through the FMUs, with `simuun swim`'s settings for each coupling
   (``Swimmer(coupling=...).settings()``: the drag in the body, the default, or a drag
   model FMU beside it), gives U, its error against the reference, and its wall and CPU
   time (the best of ``--repeat``);
3. the monolithic integration at a ladder of tolerances (RK45, as ode45) gives the
   wall time it needs to be as accurate as the co-simulation: the fastest run whose
   error in U is no larger.

    ./venv-run python benchmarks/swimmer_speed.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from orchestrator.master import simulate
from simuun.metrics import swimming_metrics
from simuun.monolithic import SwimmerParams, simulate_swimmer
from simuun.swimmers import COUPLINGS, SWIM_SETTINGS, Swimmer


def monolithic_U(s: Swimmer, repeat: int, **tolerances) -> tuple[float, float]:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        run = simulate_swimmer(SwimmerParams.of(s), stop_time=SWIM_SETTINGS.stop_time, **tolerances)
        best = min(best, time.perf_counter() - start)
    return run.metrics([s.link_length] * s.n_links).U, best


def cosim_U(s: Swimmer, fmu_dir: Path, repeat: int) -> tuple[float, float, float]:
    """U, and the best wall and CPU times of ``repeat`` runs at ``simuun swim``'s settings."""
    system = s.system(fmu_dir)
    wall = cpu = float("inf")
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = simulate(system, s.settings())
        wall, cpu = min(wall, time.perf_counter() - start), min(cpu, time.process_time() - start_cpu)
    return swimming_metrics(result, system).U, wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement; the best is kept")
    args = ap.parse_args()
    stop = SWIM_SETTINGS.stop_time
    print(f"{stop:g} s simulated, Jacobi, simuun swim's step for each coupling; best of {args.repeat}")
    header = (
        f"{'case':30s} {'step':>7s} {'U ref (m/s)':>12s} {'cosim err':>10s} {'wall':>8s} {'x real':>7s} "
        f"{'CPU':>7s} {'x real':>7s} {'mono wall, same err':>24s} {'ratio':>6s}"
    )
    print(header)
    print("-" * len(header))
    swimmers = (
        ("7-link", Swimmer()),
        ("20-link eel forward", Swimmer.eel()),
        ("20-link eel backward", Swimmer.eel("backward")),
    )
    with tempfile.TemporaryDirectory() as tmp:
        for name, swimmer in swimmers:
            u_ref, _ = monolithic_U(swimmer, 1, rtol=1e-10, atol=1e-12, method="DOP853")
            ladder = []
            for rtol in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6):
                u_m, wall_m = monolithic_U(swimmer, args.repeat, rtol=rtol, atol=rtol * 1e-3, method="RK45")
                ladder.append((abs(u_m / u_ref - 1), wall_m, rtol))
            for coupling in COUPLINGS:
                coupled = replace(swimmer, coupling=coupling)
                simulate(coupled.system(Path(tmp)), replace(coupled.settings(), stop_time=0.1))  # built, warm
                u, wall, cpu = cosim_U(coupled, Path(tmp), args.repeat)
                err = abs(u / u_ref - 1)
                as_good = [(w, r) for e, w, r in ladder if e <= err]
                wall_m, rtol = min(as_good) if as_good else (float("nan"), float("nan"))
                print(
                    f"{name + ', ' + coupling:30s} {coupled.settings().step:7.4f} {u_ref:12.6f} {100 * err:9.4f}% "
                    f"{wall:7.3f}s {stop / wall:6.1f}x {cpu:6.3f}s {stop / cpu:6.1f}x "
                    f"{wall_m:11.3f}s (rtol {rtol:.0e}) {wall / wall_m:6.1f}"
                )
            for e, w, r in ladder:
                print(f"{'':30s}   monolithic RK45 rtol {r:.0e}: error {100 * e:.4f}%, {w:.3f} s")


if __name__ == "__main__":
    main()
