"""One run of the explicit-gait swimmer (sections 3.1, 3.2.1, 4): the smooth 7-link body
(lambda_T = 1, lambda_N = 10 kg/m) at A = 45 deg and f = 1.5 Hz, its figures, its results
as CSV and its trajectories.

    ./venv-run python examples/swimmer.py

Prints U, V = f w and |U/V| (the numbers of ``simuun swim --amplitude 45 --frequency 1.5
--json``) and writes ``results/swimmer.csv`` (beside it ``swimmer.csv-metadata.json``, the
columns' units and descriptions) and ``results/swimmer.png``. The FMUs are built once into
this machine's cache (``simuun.build.default_fmu_dir()``) and reused.
"""

import math
import os

import simuun

stop_time = float(os.environ.get("SIMUUN_EXAMPLE_STOP_TIME", 15))  # s; the tests shorten it

run = simuun.Swimmer(amplitude=math.radians(45), frequency=1.5).run(stop_time=stop_time)
m = run.metrics
print(f"U = {m.U:+.4f} m/s, V = {m.V:.4f} m/s, |U/V| = {m.efficiency:.4f} ({run.wall_time:.2f} s of wall time)")
print("wrote", run.to_csv("results/swimmer.csv"), "and", run.plot("results/swimmer.png"))
