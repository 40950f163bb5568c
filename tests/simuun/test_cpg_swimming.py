"""Neural control of swimming (report 3.2.2): the CPG FMU drives a torque-actuated 7-link
body in water. Straight with equal tonic inputs, turning with unequal ones, and both the
smooth and the rough body locomote. Runs are 6 s (about 20 CPG cycles); the measures use
the whole cycles of the last 3 s, once the start-up transient has gone."""

from __future__ import annotations

import math

import pytest

from orchestrator.errors import SimuunError
from simuun.metrics import swimming_metrics
from simuun.monolithic import cpg_reference_metrics
from simuun.swimmers import CpgSwimmer


def metrics(swimmer: CpgSwimmer, fmu_dir):
    """Six seconds under the swimmer's own settings (its body steps after the CPG)."""
    run = swimmer.run(6.0, fmu_dir=fmu_dir)
    return swimming_metrics(run.result, run.system)


def degrees_per_cycle(heading_rate: float, frequency: float) -> float:
    return math.degrees(heading_rate / frequency)


def test_equal_tonic_inputs_swim_straight_against_the_wave(fmu_dir, tmp_path):
    """``CpgSwimmer().run()`` (``simuun swim --control cpg``): the smooth body
    (lambda_N/lambda_T = 10) moves opposite to its head-to-tail wave (U > 0), keeps its
    heading to well under 1 degree per cycle, and the metrics report the CPG's rhythm and
    the joint amplitudes (rad) it produced."""
    run = CpgSwimmer().run(6.0, fmu_dir=fmu_dir)
    summary = run.metrics
    assert summary.U > 0.1
    assert abs(degrees_per_cycle(summary.heading_rate, summary.frequency)) < 1.0
    assert summary.cpg_frequency == pytest.approx(summary.frequency, rel=0.01)  # the body follows
    assert 2.0 < summary.cpg_frequency < 5.0
    amplitudes = summary.joint_amplitudes
    assert len(amplitudes) == 6 and all(math.radians(10) < a < math.radians(60) for a in amplitudes), amplitudes
    assert run.plot(tmp_path / "cpg.png").stat().st_size > 10_000


def test_unequal_tonic_inputs_turn_left_and_harder_with_a_larger_difference(fmu_dir):
    """Prediction from the model: I_L > I_R strengthens the left motoneurons (Fig. 8), the
    left muscles then bend the joints concave-left on average (phi < 0), and a smooth body
    swimming head first curves to the left: counter-clockwise, heading rate > 0."""
    small = metrics(CpgSwimmer(tonic_left=1.1, tonic_right=0.9), fmu_dir)
    large = metrics(CpgSwimmer(tonic_left=1.3, tonic_right=0.7), fmu_dir)
    turn_small = degrees_per_cycle(small.heading_rate, small.frequency)
    turn_large = degrees_per_cycle(large.heading_rate, large.frequency)
    assert turn_small > 0.3
    assert turn_large > 2 * turn_small
    assert small.U > 0.1 and large.U > 0.1  # still swimming head first


def test_rough_body_swims_with_the_wave(fmu_dir):
    """lambda_T = 10, lambda_N = 1 (polychaete-like): the same neural wave drives the body
    along the wave's direction, tail first (U < 0), and straight."""
    m = metrics(CpgSwimmer(lambda_t=10.0, lambda_n=1.0), fmu_dir)
    assert m.U < -0.03
    assert m.phase_lag < 0  # the wave still runs head to tail
    assert abs(degrees_per_cycle(m.heading_rate, m.frequency)) < 1.0


def test_the_rough_body_turns_sharpest_with_its_drives_at_0_and_1_5_and_the_same_way_as_at_0_and_2(fmu_dir):
    """The rough body, tail first, turns weakly under the CPG, and not monotonically in the
    drives (docs/centering.md, "The rough body under the CPG"): at the bound of eq. 4's nominal drive 1,
    0 and 2, it turns counter-clockwise, as at 0 and 1.5 (the bound of the drive 0.75 that
    centering gives it), which turn it faster, and still tail first. The drag model beside
    the body, as in centering."""
    rough = {"lambda_t": 10.0, "lambda_n": 1.0, "coupling": "separate"}
    wide = metrics(CpgSwimmer(tonic_left=0.0, tonic_right=2.0, **rough), fmu_dir)
    sharp = metrics(CpgSwimmer(tonic_left=0.0, tonic_right=1.5, **rough), fmu_dir)
    assert wide.heading_rate > 0
    assert sharp.heading_rate > 2 * wide.heading_rate
    assert sharp.U < -0.02 and wide.U < -0.02


@pytest.fixture(scope="module")
def reference_u(fmu_dir):
    """U over 2 s of each body's equations integrated as one ODE (neurons, muscles on the
    current joint state, body, drag), to a tolerance whose own error in U is 1e-5 of it:
    one run per body, whichever coupling co-simulates it."""
    cache: dict[tuple[float, float], float] = {}

    def of(swimmer: CpgSwimmer) -> float:
        key = (swimmer.lambda_t, swimmer.lambda_n)
        if key not in cache:
            cache[key] = cpg_reference_metrics(
                swimmer.system(fmu_dir), stop_time=2.0, rtol=1e-6, atol=1e-8, method="RK45"
            ).U
        return cache[key]

    return of


@pytest.mark.parametrize(
    "swimmer",
    [CpgSwimmer(), CpgSwimmer(lambda_t=10.0, lambda_n=1.0), CpgSwimmer(coupling="separate")],
    ids=["smooth", "rough", "smooth-separate"],
)
def test_simuun_swim_s_settings_stay_within_a_tenth_of_a_percent_of_the_monolithic_integration(
    swimmer, fmu_dir, reference_u
):
    """``CpgSwimmer.settings()`` (the fluid in the body, Gauss-Seidel; or the drag model
    beside it, Jacobi): U over 2 s (six CPG cycles) against the monolithic integration."""
    u = swimmer.run(2.0, fmu_dir=fmu_dir).metrics.U
    u_ref = reference_u(swimmer)
    assert abs(u_ref) > 0.05  # it swims
    assert abs(u / u_ref - 1) < 0.001, (u, u_ref)


def test_an_unknown_body_integrator_is_refused_by_name():
    with pytest.raises(SimuunError, match="body_integrator must be one of rk4, dopri5, got 'euler'"):
        CpgSwimmer(body_integrator="euler")
