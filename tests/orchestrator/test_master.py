"""The co-simulated swimmer against an independent monolithic integration, and the
master's behaviour: algorithms, invariances of the model, results, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.util import read_csv

from simuun.monolithic import SwimmerParams, simulate_swimmer
from simuun.metrics import swimming_metrics
from orchestrator.errors import SimulationError
from orchestrator.master import MasterSettings, simulate
from simuun.swimmers import SWIM_SETTINGS, Swimmer, link_lengths
from orchestrator.results import write_results
from orchestrator.system import System

from conftest import build_python_fmu


def monolithic_result(run) -> np.ndarray:
    """The monolithic run laid out like co-simulation results, for the same analysis."""
    n = run.position.shape[1]
    names = ["time"] + [f"body.link[{i}].{q}" for i in range(1, n + 1) for q in ("x", "y", "theta")]
    names += [f"body.joint[{i}].angle" for i in range(1, n)]
    out = np.empty(len(run.time), dtype=[(name, float) for name in names])
    out["time"] = run.time
    for i in range(n):
        out[f"body.link[{i + 1}].x"] = run.position[:, i, 0]
        out[f"body.link[{i + 1}].y"] = run.position[:, i, 1]
        out[f"body.link[{i + 1}].theta"] = run.heading[:, i]
    for i in range(n - 1):
        out[f"body.joint[{i + 1}].angle"] = run.joint_angle[:, i]
    return out


def cosim_U(swimmer: Swimmer, fmu_dir, settings: MasterSettings = SWIM_SETTINGS, **kw) -> float:
    system = swimmer.system(fmu_dir)
    result = simulate(system, settings, **kw)
    return swimming_metrics(result, link_lengths(system)).U


def reference_U(swimmer: Swimmer, stop_time: float = 15.0) -> float:
    params = SwimmerParams(n_links=swimmer.n_links, link_length=swimmer.link_length,
                           link_mass=swimmer.link_mass, lambda_t=swimmer.lambda_t,
                           lambda_n=swimmer.lambda_n, amplitude=swimmer.amplitude,
                           frequency=swimmer.frequency, phase_lag=swimmer.phase_lag,
                           offset=swimmer.offset)
    run = simulate_swimmer(params, stop_time=stop_time, rtol=1e-9, atol=1e-11)
    return swimming_metrics(monolithic_result(run), [swimmer.link_length] * swimmer.n_links).U


CASES = {
    "smooth, A=30": Swimmer(),
    "smooth, A=60": Swimmer(amplitude=math.radians(60)),
    "rough, A=30": Swimmer(lambda_t=10.0, lambda_n=1.0),
    "rough, A=60": Swimmer(lambda_t=10.0, lambda_n=1.0, amplitude=math.radians(60)),
    "eel of section 6": Swimmer.eel(),
}


@pytest.mark.parametrize("name", CASES)
def test_default_cosimulation_matches_monolithic_integration(name, fmu_dir):
    swimmer = CASES[name]
    u, u_ref = cosim_U(swimmer, fmu_dir), reference_U(swimmer)
    assert abs(u_ref) > 0.02  # it swims
    assert abs(u / u_ref - 1) < 0.005, (u, u_ref)


def test_smooth_body_swims_against_the_wave_and_rough_body_with_it(fmu_dir):
    """Report section 3.1: lambda_N/lambda_T > 1 eel-like (U > 0), < 1 polychaete-like."""
    settings = MasterSettings(stop_time=6.0, step=0.01)
    assert cosim_U(Swimmer(), fmu_dir, settings) > 0.1
    assert cosim_U(Swimmer(lambda_t=10.0, lambda_n=1.0, amplitude=math.radians(60)), fmu_dir, settings) < -0.1


def test_U_over_f_is_independent_of_frequency(fmu_dir):
    """With quadratic drag the equations are invariant under t -> t/f, so U/f is exact
    once the communication step and the stop time scale with the period too."""
    ratios = [cosim_U(Swimmer(frequency=f), fmu_dir, MasterSettings(stop_time=8.0 / f, step=0.01 / f)) / f
              for f in (0.5, 1.0, 2.0)]
    assert ratios[0] > 0.1
    np.testing.assert_allclose(ratios, ratios[1], rtol=1e-5)


def test_U_depends_only_on_drag_to_mass_ratio(fmu_dir):
    """Scaling both lambdas and every mass by one factor leaves the motion unchanged."""
    settings = MasterSettings(stop_time=6.0, step=0.01)
    base = cosim_U(Swimmer(), fmu_dir, settings)
    scaled = cosim_U(Swimmer(lambda_t=3.0, lambda_n=30.0, link_mass=0.3), fmu_dir, settings)
    assert base > 0.1
    assert scaled == pytest.approx(base, rel=1e-6)


def test_jacobi_and_gauss_seidel_agree_on_the_swimmer(fmu_dir):
    settings = dict(stop_time=6.0, step=0.01)
    u_j = cosim_U(Swimmer(), fmu_dir, MasterSettings(**settings, algorithm="jacobi"))
    u_gs = cosim_U(Swimmer(), fmu_dir, MasterSettings(**settings, algorithm="gauss-seidel"))
    assert u_gs == pytest.approx(u_j, rel=1e-3)


def test_coupling_error_shrinks_with_the_step(fmu_dir):
    """Constant inputs over a step: the error in U is first order in the step."""
    u_ref = reference_U(Swimmer(), stop_time=6.0)
    errors = [abs(cosim_U(Swimmer(), fmu_dir, MasterSettings(stop_time=6.0, step=h)) / u_ref - 1)
              for h in (0.02, 0.01)]
    assert errors[1] < errors[0]
    assert 1.6 < errors[0] / errors[1] < 2.5


def test_results_round_trip_through_fmpy_csv(fmu_dir, tmp_path):
    system = Swimmer().system(fmu_dir)
    result = simulate(system, MasterSettings(stop_time=1.0, step=0.01, output_interval=0.05),
                      output=["body.link[*].x", "drag.link[4].fx", "gait.phase"])
    assert result.dtype.names[:2] == ("time", "body.link[1].x")
    assert len(result.dtype.names) == 1 + 7 + 2
    np.testing.assert_allclose(result["time"], np.linspace(0, 1, 21), atol=1e-12)
    np.testing.assert_allclose(result["gait.phase"], 2 * np.pi * result["time"], atol=1e-9)
    back = read_csv(write_results(result, tmp_path / "r.csv"))
    assert back.dtype.names == result.dtype.names
    np.testing.assert_allclose(back["body.link[4].x"], result["body.link[4].x"], rtol=1e-12)


def test_body_outputs_are_consistent_with_the_gait(fmu_dir):
    """After each step the body's joint angles are the gait's, at the same time."""
    system = Swimmer().system(fmu_dir)
    result = simulate(system, MasterSettings(stop_time=0.5, step=0.01),
                      output=["gait.joint[*].angle", "body.joint[*].angle", "body.com.x", "body.com.y"])
    for i in range(1, 7):
        np.testing.assert_allclose(result[f"body.joint[{i}].angle"], result[f"gait.joint[{i}].angle"], atol=1e-12)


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
    fmu = build_python_fmu(tmp_path / mode, FAILING.replace("self.mode", repr(mode)))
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
