"""Swimmers for the tests of sweeps on Dask (tests/simuun/test_dask.py), in a module of
their own so that the test's Dask workers import them by name (this folder is on their
``PYTHONPATH``) when they unpickle a case."""

from __future__ import annotations

import math
import os
import signal
import time
from typing import Any

from simuun import Swimmer
from simuun.runs import Run

PAUSE = 0.3  # seconds a Slow case waits before it runs
DEADLY = math.radians(35)  # a Fatal case with a larger amplitude kills its process


class Slow(Swimmer):
    """A swimmer whose run first waits :data:`PAUSE` seconds: a worker killed while the
    sweep is under way is then most likely in the middle of a case."""

    def run(self, *args: Any, **kwargs: Any) -> Run:
        time.sleep(PAUSE)
        return super().run(*args, **kwargs)


class Fatal(Swimmer):
    """A swimmer whose run, at an amplitude above :data:`DEADLY`, kills the process that
    runs it the way the kernel's out-of-memory killer would (SIGKILL: no cleanup, no
    exception)."""

    def run(self, *args: Any, **kwargs: Any) -> Run:
        if self.amplitude > DEADLY:
            os.kill(os.getpid(), signal.SIGKILL)
        return super().run(*args, **kwargs)
