"""The CPG swimmer's error in U against its monolithic integration, by coupling and step.

The default CPG swimmer (or the rough one, ``--rough``) co-simulated through its FMUs for
``--stop-time`` s at several communication steps: carrying its fluid in the body (the
default, ``CpgSwimmer().settings()``: Gauss-Seidel, the body following the quadratic
through the muscles' last three inputs), and with the drag model beside the body (Jacobi,
the drag forces predicted by linear extrapolation and the muscles' active torque and
stiffness either held over the step or predicted the same way; and, first, the whole
muscle torque held over the step, ``CpgSwimmer(muscles="torque")``), against
``simuun.monolithic.cpg_reference_metrics`` (the same equations as one ODE, RK45 at
``--rtol``). CPU times beside each run.

    ./venv-run python benchmarks/cpg_accuracy.py [--stop-time 6] [--rough] [--rtol 1e-7]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from orchestrator import simulate
from simuun.build import default_fmu_dir
from simuun.metrics import swimming_metrics
from simuun.monolithic import cpg_reference_metrics
from simuun.swimmers import DRAG_FORCES, CpgSwimmer


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=6.0, help="simulated seconds")
    ap.add_argument("--rough", action="store_true", help="the rough body (lambda_T = 10, lambda_N = 1)")
    ap.add_argument("--rtol", type=float, default=1e-7, help="the monolithic integration's tolerance")
    args = ap.parse_args()
    body = {"lambda_t": 10.0, "lambda_n": 1.0} if args.rough else {}
    embedded, swimmer = CpgSwimmer(**body), CpgSwimmer(coupling="separate", **body)
    system = swimmer.system(default_fmu_dir())
    start = time.process_time()
    reference = cpg_reference_metrics(system, args.stop_time, rtol=args.rtol, atol=args.rtol * 1e-2, method="RK45")
    print(f"monolithic U {reference.U:+.6f} m/s (RK45 rtol {args.rtol:g}, {time.process_time() - start:.1f} s CPU)")
    settings = swimmer.settings()
    held_torque = replace(swimmer, muscles="torque")
    print(f"{'muscles':>10s} {'step (s)':>9s} {'U (m/s)':>10s} {'error':>9s} {'CPU (s)':>8s}")
    step = embedded.settings().step
    cases = [(embedded.system(default_fmu_dir()), embedded.settings(), "in body", [2 * step, step, step / 2])]
    cases += [(held_torque.system(default_fmu_dir()), held_torque.settings(), "torque", [0.01])]
    cases += [
        (system, replace(settings, predict=predict), label, sorted({0.01, 0.0075, 0.005, settings.step}, reverse=True))
        for predict, label in ((DRAG_FORCES, "held"), (settings.predict, "predicted"))
    ]
    for system, base, label, steps in cases:
        for step in steps:
            run = replace(base, stop_time=args.stop_time, step=step)
            start = time.process_time()
            try:
                u = swimming_metrics(simulate(system, run), system).U
            except Exception as exc:  # noqa: BLE001 - a step that diverges is a result here
                print(f"{label:>10s} {step:9.5f} diverged: {str(exc)[:60]}")
                continue
            print(
                f"{label:>10s} {step:9.5f} {u:+10.6f} {100 * (u / reference.U - 1):+8.4f}% "
                f"{time.process_time() - start:8.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
