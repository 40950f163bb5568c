"""How to couple the stiff ground friction: error in U and wall time of each choice.

The crawler (``simuun crawl``'s default 7-link body, explicit gait A = 30 deg, f = 1 Hz,
the SPEC's friction law with its defaults) is run, in one process, as:

1. the monolithic reference: the whole ODE by LSODA at rtol 1e-8 (``simuun.monolithic``);
2. ``embedded`` (``simuun crawl``'s default): the body evaluates the friction inside its
   right-hand side and integrates it with ROS34PW2, at 0.01 s communication steps, and at
   the swimmer's 0.025 s;
3. the same embedded force integrated by the body's explicit Dormand-Prince pair;
4. ``separate``: a friction FMU beside the body, its forces held over each step, at the
   step ``Crawler.stable_step()`` chooses (half the stability limit of a lone link), at
   1 ms (above the limit) and at 0.01 s with the master's strong coupling (iterated,
   backward-Euler weighting, IQN-ILS), which makes the held force implicit;

and, for the scale of the machine's speed at the time, ``simuun swim``'s default swimmer
(15 s; 0.67 s on a quiet machine, README "Accuracy and speed").

    ./venv-run python benchmarks/crawl_coupling.py [--stop-time 6]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from orchestrator.errors import SimuunError
from orchestrator.master import simulate
from simuun.crawlers import Crawler
from simuun.metrics import MetricsUnavailable, swimming_metrics
from simuun.monolithic import crawler_reference_metrics
from simuun.swimmers import Swimmer


def cosim(crawler: Crawler, fmu_dir: Path, stop_time: float, **changes) -> tuple[float, float]:
    """U and wall time of one co-simulated run (``changes``: master settings, or
    ``body_integrator``); the FMUs are unpacked and warm first, as in a long run."""
    system = crawler.system(fmu_dir)
    integrator = changes.pop("body_integrator", None)
    if integrator is not None:
        system.set("body.integrator", integrator)
    settings = replace(crawler.settings(), stop_time=stop_time, **changes)
    simulate(system, replace(settings, stop_time=min(stop_time, 20 * settings.step)))
    start = time.perf_counter()
    result = simulate(system, settings)
    return swimming_metrics(result, system).U, time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=6.0, help="simulated seconds per run (default 6)")
    args = ap.parse_args()
    stop = args.stop_time
    embedded, separate = Crawler(), Crawler(coupling="separate")
    start = time.perf_counter()
    u_ref = crawler_reference_metrics(embedded, stop, rtol=1e-8).U
    print(f"{stop:g} s simulated; monolithic LSODA rtol 1e-8: U = {u_ref:+.6f} m/s "
          f"in {time.perf_counter() - start:.2f} s")
    runs = [
        ("embedded, ROS34PW2 (simuun crawl)", embedded, {}),
        ("embedded, ROS34PW2", embedded, {"step": 0.025}),
        ("embedded, body's dopri5", embedded, {"body_integrator": "dopri5"}),
        ("separate FMU, held force", separate, {}),
        ("separate FMU, held force", separate, {"step": 0.001}),
        ("separate FMU, iterated implicit", separate,
         {"step": 0.01, "iterations": 30, "implicitness": 1.0, "coupling_tolerance": 1e-4}),
    ]
    header = f"{'coupling':36s} {'step (s)':>9s} {'U (m/s)':>10s} {'error in U':>11s} {'wall (s)':>9s} {'x real time':>12s}"
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        swimmer = Swimmer()
        system = swimmer.system(Path(tmp))
        simulate(system, replace(swimmer.settings(), stop_time=0.5))
        start = time.perf_counter()
        simulate(system, swimmer.settings())
        print(f"for scale: simuun swim's default swimmer, 15 s simulated, {time.perf_counter() - start:.3f} s")
        for name, crawler, changes in runs:
            step = changes.get("step", crawler.settings().step)
            try:
                u, wall = cosim(crawler, Path(tmp), stop, **changes)
            except (SimuunError, MetricsUnavailable) as exc:
                print(f"{name:36s} {step:9.3g}   failed: {str(exc).splitlines()[0][:90]}")
                continue
            print(f"{name:36s} {step:9.3g} {u:+10.6f} {100 * abs(u / u_ref - 1):10.3f}% {wall:9.2f} {stop / wall:11.1f}x")


if __name__ == "__main__":
    main()
