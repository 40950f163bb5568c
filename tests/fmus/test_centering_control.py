"""The centering controller (report section 5, eq. 4-5) on its own: the law by hand, and
the ``Centering<M>`` FMU that holds it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import fmu_instance
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmus.cpg.centering import MovingAverage, distance_metric, offset_law, tonic_inputs
from simuun.build import FmuSpec, build_fmu

# -- eq. 4-5 by hand ------------------------------------------------------------------


def test_distance_metric_is_eq_5():
    # left sums to 0.2 + 0.3 = 0.5 m, right to 1.0 + 1.0 = 2 m
    assert distance_metric([0.2, 0.3], [1.0, 1.0], [1.0, 1.0]) == pytest.approx(1 / 0.5 - 1 / 2.0)
    # weights: q = (2, 0) keeps only the first pair, doubled
    assert distance_metric([0.2, 0.3], [1.0, 1.0], [2.0, 0.0]) == pytest.approx(1 / 0.4 - 1 / 2.0)
    assert distance_metric([0.4, 0.4], [0.4, 0.4], [1.0, 1.0]) == 0.0  # centred: no drive
    assert distance_metric([0.0, 0.0], [1.0, 1.0], [1.0, 1.0], d_min=0.01) == pytest.approx(100 - 0.5)


def test_a_nearer_left_wall_drives_the_right_side_harder():
    s = distance_metric([0.1, 0.14], [0.5, 0.7], [1, 1])
    assert s > 0
    left, right = tonic_inputs(s, k=0.029)
    assert left == pytest.approx(1 - 0.029 * s) and right == pytest.approx(1 + 0.029 * s)
    assert tonic_inputs(100.0, k=0.029, limit=1.0) == (0.0, 2.0)  # |k S| limited
    assert offset_law(s, 0.0, k_psi=0.01, tau=0.0, psi_max=1.0) == pytest.approx(-0.01 * s)
    assert offset_law(1e6, 0.0, k_psi=0.01, tau=0.0, psi_max=0.3) == -0.3
    assert offset_law(1.0, -2.0, k_psi=0.1, tau=0.5, psi_max=1.0) == pytest.approx(0.0)


def test_moving_average_weights_each_sample_by_the_time_it_was_held():
    avg = MovingAverage(window=1.0)
    assert avg.add(2.0, 0.5) == 2.0
    assert avg.add(4.0, 0.25) == pytest.approx((2 * 0.5 + 4 * 0.25) / 0.75)
    assert avg.add(0.0, 0.5) == pytest.approx((2 * 0.25 + 4 * 0.25 + 0 * 0.5) / 1.0)  # the oldest clipped
    assert MovingAverage(0.0).add(7.0, 0.1) == 7.0


# -- the controller FMU ------------------------------------------------------------------


@pytest.fixture(scope="module")
def controller(fmu_dir):
    return build_fmu(FmuSpec("centering", 7, sensors=(1, 1)), fmu_dir)


def _instance(path, unzip, window: float = 0.0):
    md = read_model_description(str(path))
    fmu, vr = fmu_instance(path, unzip, "centering", {"window": window})
    return fmu, vr, [u.variable.name for u in md.outputs], md


def test_sensors_and_controller_fmus_pass_fmpy_validation(controller, fmu_dir):
    sensors = build_fmu(FmuSpec("sensors", 7, sensors=(1, 1)), fmu_dir)
    for path in (sensors, controller):
        assert validate_fmu(str(path)) == [], path.name


def test_controller_fmu_computes_eq_4_5_and_holds_them_over_a_step(controller, tmp_path):
    fmu, vr, outputs, md = _instance(controller, tmp_path)
    assert all(not u.dependencies for u in md.outputs)  # outputs are held state: no feedthrough
    fmu.setReal(
        [vr["sensor[1].left"], vr["sensor[2].left"], vr["sensor[1].right"], vr["sensor[2].right"]], [0.2, 0.3, 1.0, 1.0]
    )
    before = dict(zip(outputs, fmu.getReal([vr[n] for n in outputs])))
    assert before["tonic_left"] == before["tonic_right"] == 1.0  # nothing sampled yet
    fmu.doStep(0.0, 0.01)
    after = dict(zip(outputs, fmu.getReal([vr[n] for n in outputs])))
    s = 1 / 0.5 - 1 / 2.0
    assert after["S"] == pytest.approx(s)
    assert after["tonic_left"] == pytest.approx(1 - 0.029 * s)
    assert after["tonic_right"] == pytest.approx(1 + 0.029 * s)
    fmu.setReal([vr["sensor[1].left"]], [1.0])  # new reading: held until the next step
    assert fmu.getReal([vr["S"]])[0] == pytest.approx(s)
    fmu.terminate()
    fmu.freeInstance()


def test_controller_state_holds_its_averages(controller, tmp_path):
    fmu, vr, outputs, _ = _instance(controller, tmp_path, window=0.05)
    inputs = [vr[f"sensor[{j}].{side}"] for side in ("left", "right") for j in (1, 2)]

    def run(t0, steps):
        out = []
        for k in range(steps):
            t = t0 + 0.01 * k
            fmu.setReal(inputs, [0.3 + 0.1 * math.sin(7 * t), 0.4, 0.5, 0.6 + 0.1 * math.cos(5 * t)])
            fmu.doStep(t, 0.01)
            out.append(fmu.getReal([vr[n] for n in outputs]))
        return np.array(out)

    run(0.0, 30)
    state = fmu.getFMUstate()
    first = run(0.3, 30)
    fmu.setFMUstate(state)
    np.testing.assert_array_equal(run(0.3, 30), first)
    assert np.ptp(first[:, outputs.index("S")]) > 0.01  # the average did move
    fmu.terminate()
    fmu.freeInstance()
