"""Set-up steps that have to be simulated, kept apart from the builders, which only wire.

Each is a named step the caller runs before building, cached per process: a sweep or a
test that builds the same set-up many times measures it once.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from orchestrator.master import simulate

from .swimmers import SWIM_SETTINGS, Swimmer


def explicit_gait_drift(swimmer: Swimmer, fmu_dir: str | Path) -> float:
    """Direction (rad) the explicit-gait ``swimmer`` travels in when started from rest with
    its head link at heading 0.

    The gait starts at full amplitude with the body bent by eq. 3 at t = 0, and the
    head's yaw (about +/-40 degrees at A = 30 degrees) starts away from its mean, so the
    body swims off at an angle (-38 degrees for the report's body). Three wave periods in
    open water measure it: the centre of mass's displacement over the last two. Starting
    at heading ``h - drift`` then makes ``h`` the direction of travel, as it is for the
    CPG swimmer, which starts straight and at rest.
    """
    return _drift(swimmer, str(Path(fmu_dir).resolve()))


@lru_cache(maxsize=64)
def _drift(swimmer: Swimmer, fmu_dir: str) -> float:
    period = 1.0 / swimmer.frequency
    run = simulate(
        swimmer.system(fmu_dir), replace(SWIM_SETTINGS, stop_time=3 * period), output=["body.com.x", "body.com.y"]
    )
    i, j = int(np.searchsorted(run["time"], period)), len(run) - 1
    return float(math.atan2(run["body.com.y"][j] - run["body.com.y"][i], run["body.com.x"][j] - run["body.com.x"][i]))
