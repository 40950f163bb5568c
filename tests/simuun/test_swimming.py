"""The co-simulated swimmer against an independent monolithic integration of the same
equations (:mod:`simuun.monolithic`), and the model's exact invariances through the FMUs.
The drag model beside the body (coupling ``separate``) at SWIM_SETTINGS, and the body
carrying its drag (``embedded``, the default) at ``simuun swim``'s own step."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from orchestrator import MasterSettings, simulate
from simuun.metrics import swimming_metrics
from simuun.monolithic import reference_metrics
from simuun.swimmers import SWIM_SETTINGS, Swimmer


def cosim_U(swimmer: Swimmer, fmu_dir, settings: MasterSettings = SWIM_SETTINGS) -> float:
    """U of ``swimmer`` co-simulated under master ``settings`` other than its own."""
    system = swimmer.system(fmu_dir)
    return swimming_metrics(simulate(system, settings), system).U


def own_U(swimmer: Swimmer, fmu_dir, stop_time: float) -> float:
    """U of ``swimmer`` run under its own settings (``simuun swim``'s) for ``stop_time``."""
    return swimmer.run(stop_time, fmu_dir=fmu_dir).metrics.U


@functools.cache
def _monolithic_U(swimmer: Swimmer, stop_time: float) -> float:
    return reference_metrics(swimmer, stop_time).U


def reference_U(swimmer: Swimmer, stop_time: float = 15.0) -> float:
    """The monolithic U, which knows no coupling: integrated once per swimmer and span in
    this module's process (the separate drag and ``simuun swim``'s own step share it)."""
    return _monolithic_U(replace(swimmer, coupling=None), stop_time)


# s: the span of the comparisons with the monolithic integration. The U of every case is
# steady from the first periods (over 8 s, co-simulated and monolithic, it is that over
# 15 s to 6 digits, and so is their difference), so the bounds are as strict as over 15 s
COMPARED_OVER = 8.0


CASES = {
    "smooth, A=30": Swimmer(),
    "smooth, A=60": Swimmer(amplitude=math.radians(60)),
    "rough, A=30": Swimmer(lambda_t=10.0, lambda_n=1.0),
    "rough, A=60": Swimmer(lambda_t=10.0, lambda_n=1.0, amplitude=math.radians(60)),
    "eel of section 6, forward": Swimmer.eel(),
    "eel of section 6, backward": Swimmer.eel("backward"),
}


@pytest.mark.parametrize("name", CASES)
def test_separate_drag_at_swim_settings_matches_monolithic_integration(name, fmu_dir):
    swimmer = replace(CASES[name], coupling="separate")
    u = cosim_U(swimmer, fmu_dir, replace(SWIM_SETTINGS, stop_time=COMPARED_OVER))
    u_ref = reference_U(swimmer, COMPARED_OVER)
    assert abs(u_ref) > 0.02  # it swims
    assert abs(u / u_ref - 1) < 0.005, (u, u_ref)


@pytest.mark.parametrize("name", ["smooth, A=30", "rough, A=30", "eel of section 6, backward"])
def test_simuun_swim_s_own_step_stays_within_a_tenth_of_a_percent(name, fmu_dir):
    """``Swimmer.settings()`` (what ``simuun swim`` runs: the embedded drag) takes steps
    several times SWIM_SETTINGS's; U stays within 0.1 %."""
    swimmer = CASES[name]
    assert swimmer.fluid_coupling == "embedded" and swimmer.settings().step >= 4 * SWIM_SETTINGS.step
    u = own_U(swimmer, fmu_dir, COMPARED_OVER)
    u_ref = reference_U(swimmer, COMPARED_OVER)
    assert abs(u / u_ref - 1) < 0.001, (u, u_ref)


def test_the_step_shrinks_with_the_drag_coupling_s_gain():
    """Separate drag: twice the amplitude (above 30 deg), the drag or the frequency, half
    the step. Embedded: the step follows the wave period alone."""
    base = Swimmer(amplitude=math.radians(40), coupling="separate").settings().step
    assert Swimmer(amplitude=math.radians(80), coupling="separate").settings().step == pytest.approx(base / 2)
    assert Swimmer(amplitude=math.radians(40), lambda_n=20.0, coupling="separate").settings().step == pytest.approx(
        base / 2
    )
    assert Swimmer(amplitude=math.radians(40), frequency=2.0, coupling="separate").settings().step == pytest.approx(
        base / 2
    )
    assert Swimmer(coupling="separate").settings().step == pytest.approx(0.025)
    assert Swimmer(amplitude=math.radians(80), lambda_n=20.0).settings().step == pytest.approx(1 / 6)
    assert Swimmer(frequency=2.0).settings().step == pytest.approx(1 / 12)


def test_smooth_body_swims_against_the_wave_and_rough_body_with_it(fmu_dir):
    """Report section 3.1: lambda_N/lambda_T > 1 eel-like (U > 0), < 1 polychaete-like."""
    assert own_U(Swimmer(), fmu_dir, 6.0) > 0.1
    assert own_U(Swimmer(lambda_t=10.0, lambda_n=1.0, amplitude=math.radians(60)), fmu_dir, 6.0) < -0.1


def test_U_over_f_is_independent_of_frequency(fmu_dir):
    """With quadratic drag the equations are invariant under t -> t/f, so U/f is exact
    once the communication step and the stop time scale with the period too (the body's
    embedded drag at its own step, 1 / (12 f), and the drag model beside it at 0.01 / f)."""
    ratios = [own_U(Swimmer(frequency=f), fmu_dir, 8.0 / f) / f for f in (0.5, 1.0, 2.0)]
    assert ratios[0] > 0.1
    np.testing.assert_allclose(ratios, ratios[1], rtol=1e-5)
    ratios = [
        cosim_U(Swimmer(frequency=f, coupling="separate"), fmu_dir, MasterSettings(stop_time=8.0 / f, step=0.01 / f))
        / f
        for f in (0.5, 1.0, 2.0)
    ]
    assert ratios[0] > 0.1
    np.testing.assert_allclose(ratios, ratios[1], rtol=1e-5)


def test_U_depends_only_on_drag_to_mass_ratio(fmu_dir):
    """Scaling both lambdas and every mass by one factor leaves the motion unchanged."""
    settings = replace(Swimmer().settings(), stop_time=6.0)
    base = cosim_U(Swimmer(), fmu_dir, settings)
    scaled = cosim_U(Swimmer(lambda_t=3.0, lambda_n=30.0, link_mass=0.3), fmu_dir, settings)
    assert base > 0.1
    assert scaled == pytest.approx(base, rel=1e-6)


def test_jacobi_and_gauss_seidel_agree_on_the_swimmer(fmu_dir):
    settings = dict(stop_time=6.0, step=0.01)
    separate = Swimmer(coupling="separate")  # the embedded drag has no loop between the FMUs
    u_j = cosim_U(separate, fmu_dir, MasterSettings(**settings, algorithm="jacobi"))
    u_gs = cosim_U(separate, fmu_dir, MasterSettings(**settings, algorithm="gauss-seidel"))
    assert u_gs == pytest.approx(u_j, rel=1e-3)


def test_coupling_error_shrinks_with_the_step(fmu_dir):
    """Constant inputs over a step: the separate drag's error in U is first order in the step."""
    u_ref = reference_U(Swimmer(), stop_time=6.0)
    separate = Swimmer(coupling="separate")
    errors = [abs(cosim_U(separate, fmu_dir, MasterSettings(stop_time=6.0, step=h)) / u_ref - 1) for h in (0.02, 0.01)]
    assert errors[1] < errors[0]
    assert 1.6 < errors[0] / errors[1] < 2.5


def test_body_outputs_are_consistent_with_the_gait(fmu_dir):
    """After each step the body's joint angles are the gait's, at the same time."""
    system = Swimmer().system(fmu_dir)
    result = simulate(
        system,
        MasterSettings(stop_time=0.5, step=0.01),
        output=["gait.joint[*].angle", "body.joint[*].angle", "body.com.x", "body.com.y"],
    )
    for i in range(1, 7):
        np.testing.assert_allclose(result[f"body.joint[{i}].angle"], result[f"gait.joint[{i}].angle"], atol=1e-12)


# -- the body carrying its drag (coupling embedded) -----------------------------------


def test_the_body_s_embedded_drag_is_the_drag_model_s_law():
    """One law, one function: the body and the drag model FMU build it the same way."""
    from fmus.body_chain.body_chain_slave import BodyChainSlave
    from fmus.drag_model.drag_model_slave import DragModelSlave

    assert BodyChainSlave.drag_law is DragModelSlave.drag_law


@pytest.mark.parametrize("actuation", ["prescribed", "torque"])
def test_a_pushed_body_reaches_the_terminal_velocity_of_its_embedded_drag(fmu_dir, actuation):
    """A straight body pushed by F on every link along its axis, then across it, reaches
    F = lambda v^2 (eq. 1 on every link): v = sqrt(F / lambda), within a few time constants
    m / (lambda v), 0.1 s; the distributed drag (lambda / l along the link) on links that do
    not rotate is the same; the velocity has the push's direction."""
    from orchestrator import System
    from simuun.build import FmuSpec, build_fmu

    s = System("pushed")
    s.add_component("body", build_fmu(FmuSpec("body_chain", 3, actuation), fmu_dir))
    for name, value in (
        ("environment", "fluid"),
        ("drag.lambda_t", 10.0),
        ("drag.lambda_n", 40.0),
        ("link[*].fx", 0.1),
    ):
        s.set(f"body.{name}", value)
    settings = MasterSettings(stop_time=3.0, step=0.1)
    result = simulate(s, settings, output=["body.com.vx", "body.com.vy"])
    assert result["body.com.vx"][-1] == pytest.approx(math.sqrt(0.1 / 10.0), rel=1e-5)  # the body's rtol
    assert abs(result["body.com.vy"][-1]) < 1e-12
    s.set("body.link[*].fx", 0.0)
    s.set("body.link[*].fy", -0.1)
    s.set("body.drag.distributed", True)
    result = simulate(s, settings, output=["body.com.vx", "body.com.vy"])
    assert result["body.com.vy"][-1] == pytest.approx(-math.sqrt(0.1 / 40.0), rel=1e-5)
    assert abs(result["body.com.vx"][-1]) < 1e-12


def test_embedded_and_separate_drag_follow_the_monolithic_path_at_a_small_step(fmu_dir):
    """The same swimmer, its drag in the body or in the drag model FMU beside it (the
    forces' linear extrapolation, as SWIM_SETTINGS): at a step of 2.5 ms both centre-of-mass
    paths follow the monolithic integration's over 2 s, the embedded one 100 times closer
    (8e-8 m against 1.1e-5 m)."""
    from simuun.monolithic import SwimmerParams, simulate_swimmer

    reference = simulate_swimmer(
        SwimmerParams.of(Swimmer()), stop_time=2.0, output_interval=0.0025, rtol=1e-11, atol=1e-13
    ).com
    travel = np.abs(reference[-1]).max()
    assert travel > 0.25
    for coupling, settings, tolerance in (
        ("embedded", MasterSettings(stop_time=2.0, step=0.0025), 1e-6),
        ("separate", replace(SWIM_SETTINGS, stop_time=2.0, step=0.0025), 1e-4),
    ):
        system = Swimmer(coupling=coupling).system(fmu_dir)
        result = simulate(system, settings, output=["body.com.x", "body.com.y"])
        path = np.column_stack((result["body.com.x"], result["body.com.y"]))
        assert np.abs(path - reference).max() < tolerance * travel, coupling
