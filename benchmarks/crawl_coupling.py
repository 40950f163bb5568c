"""How to couple the stiff ground friction: error in U and the cost of each choice.

The crawler (``simuun crawl``'s default 7-link body, explicit gait A = 30 deg, f = 1 Hz,
the SPEC's friction law with its defaults) is run, in one process, as:

1. the monolithic reference: the whole ODE by LSODA at rtol 1e-8 (``simuun.monolithic``);
2. ``embedded`` (``simuun crawl``'s default): the body evaluates the friction inside its
   right-hand side and integrates it with ROS34PW2 (rtol 1e-6, atol 1e-5, in its compiled
   kernel), at 0.04 s communication steps (the body expands the joint motion to fifth
   order), at 0.025 s and 0.05 s, at the earlier tolerances rtol 3e-3, atol 1e-4 and rtol
   1e-3, atol 1e-5;
3. the same embedded force integrated by the body's explicit Dormand-Prince pair;
4. ``separate``: a friction FMU beside the body, its forces held over each step, at the
   step ``Crawler.stable_step()`` chooses (half the stability limit of a lone link), at
   1 ms (above the limit) and at 0.01 s with the master's strong coupling (iterated,
   backward-Euler weighting, IQN-ILS), which makes the held force implicit;

and, for the scale of the machine's speed at the time, ``simuun swim``'s default swimmer
(15 s, docs/performance.md). Each run prints its wall
time and its CPU time (``time.process_time``: on a machine shared with other work it
varies less than the wall time), and the multiple of real time by each.

``--spread N`` runs ``simuun crawl``'s default N more times with both body tolerances
scaled alike by factors evenly spaced from 0.9 to 1.1 (as rounding or a small change of the
code would shift the steps), and prints each error in U and their RMS and largest: how far
one run's agreement with the reference can be trusted.

``--rtol`` and ``--atol`` replace the default coupling's body tolerances (``simuun crawl``'s);
``--python`` builds the FMUs as where no C compiler is found (the body's steps in Python,
not its compiled kernel; FMUs of one kind share their modules within a process, so this
takes a process of its own).

    ./venv-run python benchmarks/crawl_coupling.py [--stop-time 6] [--isotropic] [--default-only] [--spread 5]
        [--rtol 1e-6 --atol 1e-5] [--python]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np

from fmus.drag_model.friction import GroundFriction
from orchestrator.errors import SimuunError
from orchestrator.master import simulate
from simuun.crawlers import EMBEDDED_ATOL, EMBEDDED_RTOL, Crawler
from simuun.metrics import MetricsUnavailable, swimming_metrics
from simuun.monolithic import crawler_reference_metrics
from simuun.swimmers import Swimmer

BODY = ("integrator", "rtol", "atol")  # changes that go to the body FMU, as body_<name>


def cosim(crawler: Crawler, fmu_dir: Path, stop_time: float, **changes) -> tuple[float, float, float]:
    """U, wall and CPU time of one co-simulated run (``changes``: master settings, or
    ``body_integrator``, ``body_rtol``, ``body_atol``); the FMUs are unpacked and warm
    first, as in a long run."""
    system = crawler.system(fmu_dir)
    for name in BODY:
        if f"body_{name}" in changes:
            system.set(f"body.{name}", changes.pop(f"body_{name}"))
    settings = replace(crawler.settings(), stop_time=stop_time, **changes)
    simulate(system, replace(settings, stop_time=min(stop_time, 20 * settings.step)))
    start, cpu = time.perf_counter(), time.process_time()
    result = simulate(system, settings)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return swimming_metrics(result, system).U, wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=6.0, help="simulated seconds per run (default 6)")
    ap.add_argument(
        "--isotropic",
        action="store_true",
        help="isotropic friction, 0.4 in every direction (default: the SPEC's anisotropic defaults)",
    )
    ap.add_argument(
        "--default-only",
        action="store_true",
        help="only simuun crawl's default coupling against the reference (and the swimmer for scale)",
    )
    ap.add_argument(
        "--spread",
        type=int,
        default=0,
        metavar="N",
        help="also run the default coupling N times with its body tolerances scaled by 0.9 to 1.1 (default 0: not)",
    )
    ap.add_argument(
        "--rtol",
        type=float,
        default=EMBEDDED_RTOL,
        help=f"the default coupling's body rtol, scaled by --spread (default {EMBEDDED_RTOL:g}, simuun crawl's)",
    )
    ap.add_argument(
        "--atol",
        type=float,
        default=EMBEDDED_ATOL,
        help=f"the default coupling's body atol, scaled by --spread (default {EMBEDDED_ATOL:g}, simuun crawl's)",
    )
    ap.add_argument(
        "--python",
        action="store_true",
        help="build the FMUs without their compiled kernels, as where no C compiler is found",
    )
    args = ap.parse_args()
    if args.python:
        mock.patch("simuun.build.c_compiler", lambda: None).start()
    if not (args.rtol > 0 and args.atol > 0):
        ap.error(f"--rtol and --atol must be positive, got {args.rtol:g} and {args.atol:g}")
    if args.spread < 0:
        ap.error(f"--spread must be a non-negative count, got {args.spread}")
    stop = args.stop_time
    law = GroundFriction(mu_t_forward=0.4, mu_t_backward=0.4, mu_n=0.4) if args.isotropic else GroundFriction()
    embedded, separate = Crawler(friction=law), Crawler(friction=law, coupling="separate")
    start, cpu = time.perf_counter(), time.process_time()
    u_ref = crawler_reference_metrics(embedded, stop, rtol=1e-8).U
    print(
        f"{stop:g} s simulated; monolithic LSODA rtol 1e-8: U = {u_ref:+.6f} m/s "
        f"in {time.perf_counter() - start:.2f} s wall, {time.process_time() - cpu:.2f} s CPU"
    )
    tolerances = {"body_rtol": args.rtol, "body_atol": args.atol}
    runs = [
        ("embedded, ROS34PW2 (simuun crawl)", embedded, dict(tolerances)),
        ("embedded, ROS34PW2", embedded, {"step": 0.025, **tolerances}),
        ("embedded, ROS34PW2", embedded, {"step": 0.05, **tolerances}),
        ("embedded, ROS34PW2 rtol 3e-3 atol 1e-4", embedded, {"body_rtol": 3e-3, "body_atol": 1e-4}),
        ("embedded, ROS34PW2 rtol 1e-3 atol 1e-5", embedded, {"body_rtol": 1e-3, "body_atol": 1e-5}),
        (
            "embedded, body's dopri5 rtol 3e-3 atol 1e-4",
            embedded,
            {"body_integrator": "dopri5", "body_rtol": 3e-3, "body_atol": 1e-4},
        ),
        ("separate FMU, held force", separate, {}),
        ("separate FMU, held force", separate, {"step": 0.001}),
        (
            "separate FMU, iterated implicit",
            separate,
            {"step": 0.01, "iterations": 30, "implicitness": 1.0, "coupling_tolerance": 1e-4},
        ),
    ][: 1 if args.default_only else None]
    header = (
        f"{'coupling':40s} {'step (s)':>9s} {'U (m/s)':>10s} {'error in U':>11s} {'wall (s)':>9s} "
        f"{'CPU (s)':>8s} {'x real time (wall, CPU)':>24s}"
    )
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        swimmer = Swimmer()
        system = swimmer.system(Path(tmp))
        simulate(system, replace(swimmer.settings(), stop_time=0.5))
        start, cpu = time.perf_counter(), time.process_time()
        simulate(system, swimmer.settings())
        print(
            f"for scale: simuun swim's default swimmer, 15 s simulated, {time.perf_counter() - start:.3f} s wall, "
            f"{time.process_time() - cpu:.3f} s CPU"
        )
        for name, crawler, changes in runs:
            step = changes.get("step", crawler.settings().step)
            try:
                u, wall, cpu = cosim(crawler, Path(tmp), stop, **changes)
            except (SimuunError, MetricsUnavailable) as exc:
                print(f"{name:40s} {step:9.3g}   failed: {str(exc).splitlines()[0][:90]}")
                continue
            print(
                f"{name:40s} {step:9.3g} {u:+10.6f} {100 * abs(u / u_ref - 1):10.3f}% {wall:9.2f} {cpu:8.2f} "
                f"{stop / wall:14.1f}x {stop / cpu:7.1f}x",
                flush=True,
            )
        if args.spread:
            spread(embedded, Path(tmp), stop, u_ref, args.spread, args.rtol, args.atol)


def spread(crawler: Crawler, fmu_dir: Path, stop: float, u_ref: float, runs: int, rtol: float, atol: float) -> None:
    """The error in U of ``runs`` runs of ``crawler`` with its body's ``rtol`` and ``atol`` scaled by
    factors from 0.9 to 1.1, printed one per line, then their RMS and largest."""
    errors = []
    for factor in np.linspace(0.9, 1.1, runs) if runs > 1 else [1.0]:
        u, *_ = cosim(crawler, fmu_dir, stop, body_rtol=rtol * factor, body_atol=atol * factor)
        errors.append(100 * (u / u_ref - 1))
        print(f"tolerances x {factor:.3f}: U = {u:+.6f} m/s, error {errors[-1]:+.3f} %", flush=True)
    errors = np.array(errors)
    print(
        f"spread over {runs} runs: RMS error {np.sqrt(np.mean(errors**2)):.3f} %, largest {np.abs(errors).max():.3f} %"
    )


if __name__ == "__main__":
    main()
