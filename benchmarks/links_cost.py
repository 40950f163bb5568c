"""Cost of one communication step of the explicit-gait swimmer against its number of links.

The smooth body of 7, 20, 50 and 100 links of 0.1 m and 0.1 kg (``--coupling separate``:
gait, prescribed-motion body and drag FMUs, ``SWIM_SETTINGS``; ``embedded``: the gait and
the body carrying its drag, ``Swimmer.settings()``), at a fixed step of ``--step`` s, 0.002
by default, at which the drag coupling of the longest body is stable too; every size takes
the same steps. A step's cost is the wall time of a run of ``--steps`` steps less that of a
one-step run (unpacking, loading and initialising the FMUs), divided by the steps; the
best of ``--repeat``. Printed beside it: the cost per link and the growth from the
smallest body, to compare with the growth in links. Times are the process's CPU time
(the FMUs run in this process; helper threads count too), which the load of other
programs on a shared machine disturbs far less than wall time.

    ./venv-run python benchmarks/links_cost.py [--steps 300] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from orchestrator import simulate
from simuun.swimmers import COUPLINGS, Swimmer

SIZES = (7, 20, 50, 100)


def best_wall(system, settings, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.process_time()
        simulate(system, settings, output=["body.com.x"])
        best = min(best, time.process_time() - start)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="communication steps of each timed run")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each; the best is kept")
    ap.add_argument("--step", type=float, default=0.002, help="communication step (s)")
    ap.add_argument("--coupling", choices=COUPLINGS, default="separate", help="where the drag is evaluated")
    args = ap.parse_args()
    step = args.step
    print(f"{args.steps} steps of {step:g} s, {args.coupling} drag; best of {args.repeat}")
    print(f"{'links':>6s} {'us per step':>12s} {'us per link':>12s} {'cost / 7-link cost':>19s} {'links / 7':>10s}")
    with tempfile.TemporaryDirectory() as tmp:
        first = None
        for n in SIZES:
            swimmer = Swimmer(n_links=n, coupling=args.coupling)
            system = swimmer.system(Path(tmp))
            run = replace(swimmer.settings(), step=step, stop_time=args.steps * step)
            one = replace(swimmer.settings(), step=step, stop_time=step)
            simulate(system, one)  # warm: the first load of these FMUs
            per_step = (best_wall(system, run, args.repeat) - best_wall(system, one, args.repeat)) / (args.steps - 1)
            first = first or per_step
            print(
                f"{n:6d} {1e6 * per_step:12.1f} {1e6 * per_step / n:12.2f} {per_step / first:19.2f} "
                f"{n / SIZES[0]:10.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
