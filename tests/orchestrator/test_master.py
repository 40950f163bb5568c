"""The master's behaviour on real systems: results and their files, failures."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv

from orchestrator.errors import SimulationError
from orchestrator.master import MasterSettings, simulate
from orchestrator.results import write_results
from orchestrator.system import System
from simuun.build import build_script_fmu
from simuun.swimmers import Swimmer


def test_results_round_trip_through_fmpy_csv(fmu_dir, tmp_path):
    system = Swimmer(coupling="separate").system(fmu_dir)   # the drag model's outputs too
    result = simulate(system, MasterSettings(stop_time=1.0, step=0.01, output_interval=0.05),
                      output=["body.link[*].x", "drag.link[4].fx", "gait.phase"])
    assert result.dtype.names[:2] == ("time", "body.link[1].x")
    assert len(result.dtype.names) == 1 + 7 + 2
    np.testing.assert_allclose(result["time"], np.linspace(0, 1, 21), atol=1e-12)
    np.testing.assert_allclose(result["gait.phase"], 2 * np.pi * result["time"], atol=1e-9)
    back = read_csv(write_results(result, tmp_path / "r.csv"))
    assert back.dtype.names == result.dtype.names
    np.testing.assert_allclose(back["body.link[4].x"], result["body.link[4].x"], rtol=1e-12)


FAILING = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Real

class Fragile(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        self.y = t + h
        if t + h > 0.5 + 1e-9:
            self.y = float("nan") if self.mode == "nan" else self.y
            return self.mode == "nan"
        return True
"""


@pytest.mark.parametrize("mode", ["fail", "nan"])
def test_failing_component_stops_the_run_and_keeps_results(mode, tmp_path):
    fmu = build_script_fmu(FAILING.replace("self.mode", repr(mode)), tmp_path / mode)
    system = System("fragile")
    system.add_component("fragile", fmu)
    workdir = tmp_path / "work"
    workdir.mkdir()
    with pytest.raises(SimulationError) as info:
        simulate(system, MasterSettings(stop_time=1.0, step=0.1), workdir=workdir)
    assert list(workdir.iterdir()) == []  # the unpacked FMUs are gone, nothing else was written
    message = str(info.value)
    assert "'fragile'" in message
    assert ("fmi2DoStep at t=0.5" in message) if mode == "fail" else ("output 'y' is nan at t=0.6" in message)
    kept = info.value.result
    np.testing.assert_allclose(kept["time"], np.arange(6) * 0.1, atol=1e-12)
    np.testing.assert_allclose(kept["fragile.y"], kept["time"], atol=1e-12)
