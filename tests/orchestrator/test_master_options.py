"""Each master option on systems with known exact solutions, and the order of accuracy
it is meant to have.

A damped linear oscillator is split in two FMUs: a mass (state x, v; input F; no
feedthrough) that integrates exactly for a force held over the step, and a spring-damper
(inputs x, v; output F = -k x - c v, direct feedthrough). Every error left is the
coupling's, so its order in the step is the master's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.errors import SimulationError, SimuunError
from orchestrator.master import simulate
from orchestrator.settings import MasterSettings
from orchestrator.system import System
from simuun.build import build_script_fmu, set_output_dependencies

MASS = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real

class Mass(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.x, self.v, self.F = 1.0, 1.0, 0.0, 0.0
        self.register_variable(Real("m", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))
        self.register_variable(Real("F", causality=Fmi2Causality.input))

    def do_step(self, t, h):
        a = self.F / self.m                     # exact for a force held over the step
        self.x += self.v * h + 0.5 * a * h * h
        self.v += a * h
        return True
"""

SPRING = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real

class Spring(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.c, self.x, self.v = 4.0, 0.4, 0.0, 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("c", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("x", causality=Fmi2Causality.input))
        self.register_variable(Real("v", causality=Fmi2Causality.input))
        self.register_variable(Real("F", causality=Fmi2Causality.output,
                                    getter=lambda: -self.k * self.x - self.c * self.v))

    def do_step(self, t, h):
        return True
"""

GAIN = """
import math
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real

class Gain(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a, self.b, self.u, self.t = 1.0, 0.0, 0.0, 0.0
        self.register_variable(Real("a", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("b", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.a * self.u + self.b * (1 + math.sin(self.t))))

    def do_step(self, t, h):
        self.t = t + h
        return True
"""


@pytest.fixture(scope="module")
def oscillator_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("oscillator")
    mass = build_script_fmu(MASS, folder, canGetAndSetFMUstate=True)
    spring = build_script_fmu(SPRING, folder, canGetAndSetFMUstate=True)
    set_output_dependencies(mass, {"x": [], "v": []})
    set_output_dependencies(spring, {"F": ["x", "v"]})
    return mass, spring


def oscillator(fmus) -> System:
    s = System("oscillator")
    s.add_component("mass", fmus[0])
    s.add_component("spring", fmus[1])
    s.connect("mass.x", "spring.x")
    s.connect("mass.v", "spring.v")
    s.connect("spring.F", "mass.F")
    return s


def exact(t):
    """m x'' + c x' + k x = 0 with m = 1, c = 0.4, k = 4, x(0) = 1, v(0) = 0."""
    w0, zeta = 2.0, 0.1
    wd = w0 * math.sqrt(1 - zeta**2)
    return np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))


def error(fmus, step, **options) -> float:
    r = simulate(oscillator(fmus), MasterSettings(stop_time=4.0, step=step, **options), output=["mass.x"])
    return float(np.max(np.abs(r["mass.x"] - exact(r["time"]))))


def observed_order(fmus, steps=(0.02, 0.01, 0.005), **options) -> float:
    e = [error(fmus, h, **options) for h in steps]
    return math.log2(e[1] / e[2]), e


@pytest.mark.parametrize(
    "options, order",
    [
        (dict(extrapolation="constant"), 1),
        (dict(extrapolation="constant", algorithm="gauss-seidel"), 1),
        (dict(extrapolation="linear"), 2),
        (dict(extrapolation="quadratic"), 2),
        (dict(iterations=20, implicitness=0.5, coupling_tolerance=1e-12), 2),
        (dict(iterations=20, implicitness=1.0, coupling_tolerance=1e-12), 1),
    ],
)
def test_order_of_accuracy(oscillator_fmus, options, order):
    p, errors = observed_order(oscillator_fmus, **options)
    assert abs(p - order) < 0.25, (p, errors)


def test_quadratic_extrapolation_has_the_smaller_error_constant(oscillator_fmus):
    """A held input caps the order at two (the state feels the input's shape within the
    step through a double integral); the quadratic fit still cuts the error constant."""
    assert (
        error(oscillator_fmus, 0.01, extrapolation="quadratic")
        < error(oscillator_fmus, 0.01, extrapolation="linear") / 3
    )


def test_strong_coupling_converges_and_is_stable_where_explicit_is_not(oscillator_fmus):
    """A stiff spring (k = 400, c = 40): explicit coupling at this step blows up, the
    trapezoidal iteration does not, and IQN-ILS needs fewer iterations than relaxation."""

    def run(**options):
        s = oscillator(oscillator_fmus)
        s.set("spring.k", 400.0)
        s.set("spring.c", 40.0)
        return simulate(s, MasterSettings(stop_time=1.0, step=0.06, **options), output=["mass.x"])

    explicit = run()
    assert np.abs(explicit["mass.x"]).max() > 10
    quasi_newton = run(iterations=30, coupling_tolerance=1e-8)
    assert np.abs(quasi_newton["mass.x"]).max() <= 1.0 + 1e-9
    relaxed = run(iterations=500, coupling_tolerance=1e-8, acceleration="relaxation", relaxation=0.2)
    np.testing.assert_allclose(relaxed["mass.x"], quasi_newton["mass.x"], atol=1e-6)
    assert quasi_newton["master.iterations"][1:].mean() < relaxed["master.iterations"][1:].mean()


def test_non_convergence_names_the_connection_or_reduces_the_step(oscillator_fmus):
    s = oscillator(oscillator_fmus)
    s.set("spring.k", 400.0)
    with pytest.raises(
        SimulationError, match=r"coupling did not converge in 2 iterations at t=0 .*spring\.F -> mass\.F"
    ):
        simulate(s, MasterSettings(stop_time=0.5, step=0.1, iterations=2, coupling_tolerance=1e-12))
    with pytest.warns(UserWarning, match="halving it"):
        r = simulate(
            s,
            MasterSettings(
                stop_time=0.5,
                step=0.1,
                iterations=3,
                coupling_tolerance=1e-3,
                on_divergence="reduce",
                acceleration="relaxation",
            ),
            output=["mass.x"],
        )
    assert len(r) == 6 and np.all(np.isfinite(r["mass.x"]))


def test_adaptive_step_meets_tighter_tolerances_with_more_steps(oscillator_fmus):
    runs = {}
    for tol in (1e-2, 1e-3, 1e-4):
        r = simulate(
            oscillator(oscillator_fmus),
            MasterSettings(stop_time=4.0, step=0.01, adaptive=True, tolerance=tol, extrapolation="linear"),
            output=["mass.x"],
        )
        runs[tol] = (float(np.max(np.abs(r["mass.x"] - exact(r["time"])))), len(r), r)
    errors = [runs[t][0] for t in (1e-2, 1e-3, 1e-4)]
    counts = [runs[t][1] for t in (1e-2, 1e-3, 1e-4)]
    assert errors[0] > errors[1] > errors[2] and counts[0] < counts[1] < counts[2]
    r = runs[1e-3][2]
    steps = r["master.step_size"][1:]
    np.testing.assert_allclose(np.diff(r["time"]), steps, rtol=1e-9)  # the history is the steps taken
    assert steps.max() > 3 * steps.min()  # and it adapted


def test_adaptive_steps_land_on_output_times(oscillator_fmus):
    r = simulate(
        oscillator(oscillator_fmus),
        MasterSettings(stop_time=2.0, step=0.01, output_interval=0.25, adaptive=True, tolerance=1e-3),
        output=["mass.x"],
    )
    np.testing.assert_allclose(r["time"], np.arange(9) * 0.25, atol=1e-12)


def test_adaptive_steps_are_never_shorter_than_min_step(oscillator_fmus):
    """Landing on output times and on the stop time takes no step below min_step: the
    last output (2.0) is skipped for the stop time, only 0.01 later."""
    r = simulate(
        oscillator(oscillator_fmus),
        MasterSettings(stop_time=2.01, step=0.025, output_interval=0.25, adaptive=True, tolerance=1e-9, min_step=0.02),
        output=["mass.x"],
    )
    assert r["master.step_size"][1:].min() >= 0.02 * (1 - 1e-9)
    np.testing.assert_allclose(r["time"], [*np.arange(8) * 0.25, 2.01], atol=1e-12)


@pytest.fixture(scope="module")
def gain_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gains")
    with_state = build_script_fmu(GAIN, folder / "a", canGetAndSetFMUstate=True)
    set_output_dependencies(with_state, {"y": ["u"]})
    without = build_script_fmu(GAIN, folder / "b")
    set_output_dependencies(without, {"y": ["u"]})
    return with_state, without


def gain_loop(first, second) -> System:
    s = System("loop")
    s.add_component("g1", first)
    s.add_component("g2", second)
    s.set("g1.a", 0.5)
    s.set("g1.b", 1.0)
    s.set("g2.a", -0.8)
    s.set("g2.b", 0.2)
    s.connect("g1.y", "g2.u")
    s.connect("g2.y", "g1.u")
    return s


def test_algebraic_loop_is_solved_at_every_communication_point(gain_fmus):
    """y1 = 0.5 y2 + s, y2 = -0.8 y1 + 0.2 s with s = 1 + sin t: y1 = 1.1 s / 1.4."""
    r = simulate(gain_loop(gain_fmus[0], gain_fmus[0]), MasterSettings(stop_time=2.0, step=0.1))
    s = 1 + np.sin(r["time"])
    np.testing.assert_allclose(r["g1.y"], 1.1 * s / 1.4, rtol=1e-9)
    np.testing.assert_allclose(r["g2.y"], -0.8 * r["g1.y"] + 0.2 * s, rtol=1e-9)


def test_algebraic_loop_without_rollback_is_refused_by_name(gain_fmus):
    with pytest.raises(
        SimuunError,
        match=r"algebraic loop through g1\.y, g2\.y cannot be solved: component 'g2' "
        r"cannot save and restore its state",
    ):
        simulate(gain_loop(gain_fmus[0], gain_fmus[1]), MasterSettings(stop_time=1.0, step=0.1))


def test_options_needing_rollback_are_refused_for_fmus_that_cannot(gain_fmus):
    s = System("one")
    s.add_component("g", gain_fmus[1])
    for options in (dict(iterations=3), dict(adaptive=True)):
        with pytest.raises(SimuunError, match="component 'g' cannot save and restore its state"):
            simulate(s, MasterSettings(stop_time=1.0, step=0.1, **options))


def test_settings_are_checked():
    for options, message in (
        (dict(extrapolation="cubic"), "extrapolation must be one of"),
        (dict(iterations=-1), "iterations must be >= 0"),
        (dict(adaptive="maybe"), "adaptive must be true or false"),
        (dict(step=0.02, output_interval=0.03), "whole multiple"),
    ):
        with pytest.raises(SimuunError, match=message):
            MasterSettings(**options)
    stored = MasterSettings(step=0.02, extrapolation="quadratic", iterations=4, adaptive=True).as_dict()
    assert MasterSettings.from_dict(stored) == MasterSettings(
        step=0.02, extrapolation="quadratic", iterations=4, adaptive=True
    )


ALARM = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real

class Alarm(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.at, self.rang = 0.35, 0.0
        self.register_variable(Real("at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("rang", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        self.rang = float(t + h >= self.at)
        return True
"""


@pytest.fixture(scope="module")
def alarmed_oscillator(oscillator_fmus, tmp_path_factory):
    alarm = build_script_fmu(ALARM, tmp_path_factory.mktemp("alarm"), canGetAndSetFMUstate=True)
    set_output_dependencies(alarm, {"rang": []})
    s = oscillator(oscillator_fmus)
    s.add_component("alarm", alarm)
    return s


def test_stop_when_ends_the_run_at_the_first_point_its_signal_is_set(alarmed_oscillator):
    """The alarm rings at t >= 0.35: fixed steps of 0.1 end at 0.4, recorded there though it
    is no output time (every 0.3 s), with the oscillator where a full run has it; adaptive
    steps end at their first point past 0.35. The stop signal is read even when not asked for."""
    full = simulate(alarmed_oscillator, MasterSettings(stop_time=1.0, step=0.1), output=["mass.x"])
    r = simulate(
        alarmed_oscillator,
        MasterSettings(stop_time=1.0, step=0.1, output_interval=0.3, stop_when="alarm.rang"),
        output=["mass.x"],
    )
    np.testing.assert_allclose(r["time"], [0.0, 0.3, 0.4], atol=1e-12)
    np.testing.assert_allclose(r["mass.x"], full["mass.x"][[0, 3, 4]], rtol=1e-12)
    assert r["alarm.rang"].tolist() == [0.0, 0.0, 1.0]
    a = simulate(
        alarmed_oscillator,
        MasterSettings(stop_time=1.0, step=0.01, adaptive=True, tolerance=1e-3, stop_when="alarm.rang"),
        output=["mass.x"],
    )
    assert a["time"][-1] >= 0.35 > a["time"][-2] and a["alarm.rang"][-1] == 1.0
    stored = MasterSettings(stop_when="alarm.rang").as_dict()
    assert MasterSettings.from_dict(stored).stop_when == "alarm.rang"


def test_stop_when_must_name_an_output(alarmed_oscillator):
    for name, message in (
        ("alarm.at", "stop_when: 'alarm.at' is not a numeric output"),
        ("mass.*", "stop_when must name one output, 'mass.\\*' names 2"),
    ):
        with pytest.raises(SimuunError, match=message):
            simulate(alarmed_oscillator, MasterSettings(stop_time=1.0, step=0.1, stop_when=name))


@pytest.mark.parametrize("order", [1, 2])
def test_extrapolation_is_exact_on_polynomials_of_its_order_at_every_spacing(order):
    """The held value is the mean over the step of the polynomial through the last points,
    so a polynomial of the extrapolation's order is predicted exactly: over fixed steps
    (whose spacings repeat, their weights remembered), over a pattern of steps (one spacing
    followed by steps of two lengths) and over steps that all differ (more spacings than
    are remembered)."""
    from orchestrator.coupling import Extrapolator

    def p(t):  # a polynomial of degree `order`, two signals
        return np.array([1.0 - 2.0 * t + (0.5 * t * t if order == 2 else 0.0), 3.0 * t**order])

    def mean_over(t, h):  # its exact mean over [t, t + h]
        if order == 1:
            return p(t + h / 2)
        return np.array(
            [1.0 - 2.0 * (t + h / 2) + 0.5 * (t * t + t * h + h * h / 3), 3.0 * (t * t + t * h + h * h / 3)]
        )

    rng = np.random.default_rng(3)
    for steps in (np.full(400, 0.01), np.tile([0.01, 0.01, 0.02], 133), rng.uniform(0.001, 0.02, 400)):
        e, t = Extrapolator(order), 0.0
        for h in steps:
            e.push(t, p(t))
            if e.reached_order == order:
                np.testing.assert_allclose(e.mean(h), mean_over(t, h), rtol=1e-9, atol=1e-12)
                np.testing.assert_allclose(e.at(h), p(t + h), rtol=1e-9, atol=1e-12)
            t += h
