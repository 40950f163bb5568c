"""A parameter study in Python: the smooth swimmer's U and |U/V| over amplitude and
frequency, twelve runs on two worker processes, into one table.

    ./venv-run python examples/sweep.py

Each case is ``simuun.Swimmer().replace(amplitude=..., frequency=...)`` (angles in radians);
the table, one row per case, is written to ``results/sweep.csv`` as the cases finish. Run
again, the script keeps the rows that succeeded and runs only the cases missing
(``resume``; remove the table to start afresh, after changing the stop time say). The
workers are started by importing this script anew, hence the main guard.
"""

import os

import numpy as np

import simuun

stop_time = float(os.environ.get("SIMUUN_EXAMPLE_STOP_TIME", 15))  # s; the tests shorten it

if __name__ == "__main__":
    table = simuun.sweep(
        simuun.Swimmer(),
        vary={"amplitude": np.radians([15, 30, 45, 60]), "frequency": [1.0, 1.5, 2.0]},
        stop_time=stop_time,
        workers=2,
        out="results/sweep.csv",
        resume=True,
    )
    shown = table.assign(amplitude_deg=np.degrees(table["amplitude"]))
    print(shown[["amplitude_deg", "frequency", "U", "V", "efficiency", "wall_time_s", "status"]].to_string(index=False))
