"""The co-simulated swimmer against an independent monolithic integration of the same
equations (:mod:`simuun.monolithic`), and the model's exact invariances through the FMUs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator import MasterSettings, simulate
from simuun.metrics import swimming_metrics
from simuun.monolithic import reference_metrics
from simuun.swimmers import SWIM_SETTINGS, Swimmer


def cosim_U(swimmer: Swimmer, fmu_dir, settings: MasterSettings = SWIM_SETTINGS, **kw) -> float:
    system = swimmer.system(fmu_dir)
    return swimming_metrics(simulate(system, settings, **kw), system).U


def reference_U(swimmer: Swimmer, stop_time: float = 15.0) -> float:
    return reference_metrics(swimmer, stop_time).U


CASES = {
    "smooth, A=30": Swimmer(),
    "smooth, A=60": Swimmer(amplitude=math.radians(60)),
    "rough, A=30": Swimmer(lambda_t=10.0, lambda_n=1.0),
    "rough, A=60": Swimmer(lambda_t=10.0, lambda_n=1.0, amplitude=math.radians(60)),
    "eel of section 6, forward": Swimmer.eel(),
    "eel of section 6, backward": Swimmer.eel("backward"),
}


@pytest.mark.parametrize("name", CASES)
def test_default_cosimulation_matches_monolithic_integration(name, fmu_dir):
    swimmer = CASES[name]
    u, u_ref = cosim_U(swimmer, fmu_dir), reference_U(swimmer)
    assert abs(u_ref) > 0.02  # it swims
    assert abs(u / u_ref - 1) < 0.005, (u, u_ref)


@pytest.mark.parametrize("name", ["smooth, A=30", "rough, A=30", "eel of section 6, backward"])
def test_simuun_swim_s_own_step_stays_within_a_tenth_of_a_percent(name, fmu_dir):
    """``Swimmer.settings()`` (what ``simuun swim`` runs) takes larger steps than
    SWIM_SETTINGS where the drag coupling allows them; U stays within 0.1 %."""
    swimmer = CASES[name]
    assert swimmer.settings().step >= SWIM_SETTINGS.step
    u, u_ref = cosim_U(swimmer, fmu_dir, swimmer.settings()), reference_U(swimmer)
    assert abs(u / u_ref - 1) < 0.001, (u, u_ref)


def test_the_step_shrinks_with_the_drag_coupling_s_gain():
    """Twice the amplitude (above 30 deg), the drag or the frequency: half the step."""
    base = Swimmer(amplitude=math.radians(40)).settings().step
    assert Swimmer(amplitude=math.radians(80)).settings().step == pytest.approx(base / 2)
    assert Swimmer(amplitude=math.radians(40), lambda_n=20.0).settings().step == pytest.approx(base / 2)
    assert Swimmer(amplitude=math.radians(40), frequency=2.0).settings().step == pytest.approx(base / 2)
    assert Swimmer().settings().step == pytest.approx(0.025)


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


def test_body_outputs_are_consistent_with_the_gait(fmu_dir):
    """After each step the body's joint angles are the gait's, at the same time."""
    system = Swimmer().system(fmu_dir)
    result = simulate(system, MasterSettings(stop_time=0.5, step=0.01),
                      output=["gait.joint[*].angle", "body.joint[*].angle", "body.com.x", "body.com.y"])
    for i in range(1, 7):
        np.testing.assert_allclose(result[f"body.joint[{i}].angle"], result[f"gait.joint[{i}].angle"], atol=1e-12)
