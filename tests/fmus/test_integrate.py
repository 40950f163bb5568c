"""The FMU-internal integrators of ``fmus.integrate`` against exact ODE solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.integrate import StepFailure, dopri5, rk4, ros34pw2

W = 2.0  # harmonic oscillator angular frequency


def decay(t, y):
    return -y


def oscillator(t, y):
    return np.array([y[1], -(W**2) * y[0]])


def oscillator_exact(t):
    return np.array([np.cos(W * t), -W * np.sin(W * t)])


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8, 1e-10])
def test_dopri5_exponential_decay_within_tolerance(rtol):
    y, h, steps = dopri5(decay, 0.0, np.array([1.0, -2.0]), 5.0, rtol, 1e-3 * rtol)
    exact = np.exp(-5.0) * np.array([1.0, -2.0])
    assert steps > 0 and h > 0
    np.testing.assert_allclose(y, exact, rtol=20 * rtol)


def test_dopri5_global_error_scales_with_tolerance():
    t1 = 3 * np.pi
    errors = []
    for rtol in (1e-5, 1e-7, 1e-9, 1e-11):
        y, _, _ = dopri5(oscillator, 0.0, np.array([1.0, 0.0]), t1, rtol, 1e-2 * rtol)
        err = np.abs(y - oscillator_exact(t1)).max()
        assert err < 100 * rtol * W  # within tolerance, relative to the state's size
        errors.append(err)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # tolerance proportionality: 100 times tighter, about 100 times more accurate
    assert np.all((ratios > 20) & (ratios < 500)), ratios


def test_dopri5_tableau_is_fifth_order_exact_for_quartic_integrand():
    # a 5th-order method integrates y' = 5 t^4 exactly (quadrature of degree 4),
    # whatever steps the error control takes
    y, _, _ = dopri5(lambda t, y: 5 * t**4 * np.ones(1), 0.0, np.zeros(1), 2.0, 1e-2, 1e-2)
    assert y[0] == pytest.approx(32.0, rel=1e-13)
    y, _, _ = dopri5(lambda t, y: 6 * t**5 * np.ones(1), 0.0, np.zeros(1), 1.0, 1e-12, 1e-12)
    assert y[0] == pytest.approx(1.0, rel=1e-10)


def test_dopri5_next_step_is_sensible_and_chaining_stays_accurate():
    y, h_next, steps = dopri5(oscillator, 0.0, np.array([1.0, 0.0]), 10.0, 1e-8, 1e-10)
    mean_step = 10.0 / steps
    assert 0.2 * mean_step < h_next < 5 * mean_step
    # communication-step-like use: 100 calls of 0.1 s each, passing the step on
    y, h, total = np.array([1.0, 0.0]), None, 0
    for k in range(100):
        y, h, n = dopri5(oscillator, 0.1 * k, y, 0.1 * (k + 1), 1e-8, 1e-10, h)
        assert 0 < h < 1.0
        total += n
    np.testing.assert_allclose(y, oscillator_exact(10.0), atol=1e-6)
    assert total <= steps + 100 + steps // 2
    # a short interval (a small communication step) does not shrink the step for the next
    _, h_short, n = dopri5(oscillator, 10.0, y, 10.001, 1e-8, 1e-10, h_next)
    assert n == 1 and h_short >= h_next
    # irregular communication steps cost little more than the steps the accuracy needs
    y, h, total = np.array([1.0, 0.0]), None, 0
    grid = np.cumsum(np.tile([0.1, 0.001], 50))
    for t0, t1 in zip(np.r_[0.0, grid[:-1]], grid):
        y, h, n = dopri5(oscillator, t0, y, t1, 1e-8, 1e-10, h)
        total += n
    np.testing.assert_allclose(y, oscillator_exact(grid[-1]), atol=1e-6)
    assert total <= steps * grid[-1] / 10.0 + 100 + 20
    # an empty interval changes nothing
    y0 = np.array([1.0, 2.0])
    y1, _, n = dopri5(oscillator, 1.0, y0, 1.0, 1e-6, 1e-9)
    assert n == 0 and np.array_equal(y1, y0) and y1 is not y0


def test_dopri5_raises_on_blow_up():
    # y' = y^2, y(0) = 1 has the solution 1 / (1 - t), which blows up at t = 1
    with np.errstate(all="ignore"), pytest.raises(StepFailure):
        dopri5(lambda t, y: y**2, 0.0, np.array([1.0]), 2.0, 1e-6, 1e-9)
    # but it reaches t = 0.9 accurately
    y, _, _ = dopri5(lambda t, y: y**2, 0.0, np.array([1.0]), 0.9, 1e-10, 1e-12)
    assert y[0] == pytest.approx(10.0, rel=1e-8)


def test_rk4_converges_at_fourth_order():
    t1 = 3 * np.pi
    errors = [
        np.abs(rk4(oscillator, 0.0, np.array([1.0, 0.0]), t1, m) - oscillator_exact(t1)).max() for m in (60, 120, 240)
    ]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 16.0, rtol=0.1)
    # and the classical tableau integrates a cubic integrand exactly in one step
    y = rk4(lambda t, y: 4 * t**3 * np.ones(1), 1.0, np.ones(1), 3.0, 1)
    assert y[0] == pytest.approx(81.0, rel=1e-14)


def test_rk4_time_dependent_rhs():
    # y' = cos t with y(0) = 0: y = sin t
    y = rk4(lambda t, y: np.array([np.cos(t)]), 0.0, np.zeros(1), 2.0, 200)
    assert y[0] == pytest.approx(np.sin(2.0), abs=1e-9)


@pytest.mark.parametrize("method", ["dopri5", "rk4", "ros34pw2"])
def test_batched_coefficients_give_the_same_solution(method):
    """y' = -y + sin(3t) written as f(t, y) and split as f(row, y) with rows of sin(3t)
    evaluated for a whole step at once: the same numbers, to rounding (for ros34pw2 its
    linearisation's rows and a try's stages' rows, each in one call of the coefficients)."""

    def plain(t, y):
        return -y + np.sin(3 * t)

    def split(row, y):
        return -y + row

    y0 = np.array([1.0, -0.5])
    if method == "dopri5":
        a, _, n_a = dopri5(plain, 0.0, y0, 2.0, 1e-8, 1e-10)
        b, _, n_b = dopri5(split, 0.0, y0, 2.0, 1e-8, 1e-10, coefficients=lambda t: np.sin(3 * t))
        assert n_a == n_b > 5
    elif method == "ros34pw2":
        calls = []

        def coefficients(times):
            calls.append(times.size)
            return np.sin(3 * times)

        a, _, n_a = ros34pw2(plain, 0.0, y0, 2.0, 1e-8, 1e-10, batch=lambda times, ys: plain(times[:, None], ys))
        b, _, n_b = ros34pw2(
            split, 0.0, y0, 2.0, 1e-8, 1e-10, batch=lambda rows, ys: split(rows[:, None], ys), coefficients=coefficients
        )
        assert n_a == n_b > 5 and calls.count(2 + 2 + 3) == n_b  # y, 2 columns, t + dt; 3 stages
    else:
        a = rk4(plain, 0.0, y0, 2.0, 40)
        b = rk4(split, 0.0, y0, 2.0, 40, coefficients=lambda t: np.sin(3 * t))
    np.testing.assert_allclose(b, a, rtol=1e-13)
    # and that is the solution: y = (y0 - y_p(0)) e^-t + y_p(t), y_p = (sin 3t - 3 cos 3t) / 10
    exact = (y0 + 0.3) * np.exp(-2.0) + (np.sin(6.0) - 3 * np.cos(6.0)) / 10
    np.testing.assert_allclose(b, exact, rtol=1e-6)


def test_ros34pw2_is_third_order_on_a_nonautonomous_problem():
    """Fixed steps (loose tolerance, step guess kept): the error shrinks 8 times per halving."""

    def f(t, y):
        return np.array([-y[0] + np.sin(3 * t), y[0] * y[1] - t])

    reference, _, _ = dopri5(f, 0.0, np.array([1.0, 0.5]), 1.0, 1e-13, 1e-15)
    errors = []
    for n in (10, 20, 40):
        y = np.array([1.0, 0.5])
        for i in range(n):
            y, _, _ = ros34pw2(f, i / n, y, (i + 1) / n, 1e3, 1e3, h=1.0 / n)
        errors.append(np.abs(y - reference).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 2.7) & (orders < 3.5)), orders


def test_ros34pw2_is_l_stable_where_dopri5_must_crawl():
    """y' = -k (y - cos t), k = 1e5, on its slow solution: the implicit method takes steps
    set by the slow motion, the explicit pair steps below its stability limit 3.3 / k."""
    k = 1e5

    def f(t, y):
        return -k * (y - np.cos(t))

    def slow(t):
        return k * (k * np.cos(t) + np.sin(t)) / (k * k + 1)

    y, _, steps = ros34pw2(f, 0.0, np.array([slow(0.0)]), 1.0, 1e-6, 1e-9)
    assert y[0] == pytest.approx(slow(1.0), rel=1e-6) and steps < 60
    _, _, explicit = dopri5(f, 0.0, np.array([slow(0.0)]), 0.01, 1e-6, 1e-9)
    assert explicit > 0.5 * 0.01 * k / 3.3  # about 300 steps in 0.01 s


def test_ros34pw2_only_differences_the_columns_it_is_told():
    calls = []

    def f(t, y):
        calls.append(1)
        return np.array([-y[1], -1e4 * y[1], 0.0])  # depends on y[1] only

    y, _, steps = ros34pw2(f, 0.0, np.array([0.0, 1.0, 2.0]), 0.1, 1e-6, 1e-9, columns=np.array([1]))
    assert y[1] == pytest.approx(np.exp(-1e3), abs=1e-9) and y[2] == 2.0
    assert y[0] == pytest.approx(-1e-4 * (1 - np.exp(-1e3)), rel=1e-5)
    # per step: f, the one column, df/dt and 3 stages; a rejected try 3 more stages
    assert steps * 6 <= len(calls) <= steps * 6 + 3 * 10


def test_ros34pw2_linearises_in_one_batch_call_when_given_one():
    """The same steps with the finite differences of f evaluated as one batch."""

    def f(t, y):
        return np.array([-1e3 * (y[0] - np.cos(t)), y[0] - y[1]])

    singles = []

    def batch(times, ys):
        singles.append(len(times))
        return np.array([f(t, y) for t, y in zip(times, ys)])

    plain = ros34pw2(f, 0.0, np.array([1.0, 0.0]), 0.5, 1e-6, 1e-9)
    batched = ros34pw2(f, 0.0, np.array([1.0, 0.0]), 0.5, 1e-6, 1e-9, batch=batch)
    np.testing.assert_array_equal(batched[0], plain[0])
    assert batched[2] == plain[2] == len(singles) and set(singles) == {4}  # y, 2 columns, t + dt


@pytest.mark.parametrize("rows", [False, True])
def test_ros34pw2_takes_an_analytic_jacobian_for_the_same_steps(rows):
    """Given ``linearised`` (f and its exact Jacobian), the steps are the finite differences'
    to their accuracy, with or without coefficient rows (here the time itself)."""

    def f(t, y):
        return np.array([-1e3 * (y[0] - np.cos(t)) * (1 + y[1] ** 2), y[0] - y[1]])

    def linearised(t, y):
        return f(t, y), np.array([[-1e3 * (1 + y[1] ** 2), -2e3 * (y[0] - np.cos(t)) * y[1]], [1.0, -1.0]])

    given = {"coefficients": lambda times: list(times)} if rows else {}
    differenced = ros34pw2(f, 0.0, np.array([1.0, 0.3]), 0.5, 1e-6, 1e-9)
    analytic = ros34pw2(f, 0.0, np.array([1.0, 0.3]), 0.5, 1e-6, 1e-9, linearised=linearised, **given)
    np.testing.assert_allclose(analytic[0], differenced[0], rtol=1e-8)
    assert analytic[2] == differenced[2]


@pytest.mark.parametrize("method", ["dopri5", "rk4"])
def test_a_quadrature_rides_along_without_touching_the_state(method):
    """The integral of g(t, y) = y^2 + t on y' = -y (y = exp(-t)): (1 - e^-2) / 2 + 1/2 over
    [0, 1], to the method's accuracy, and y bit for bit what it is without the quadrature."""

    def f(t, y):
        return -y

    def g(times, states):
        return np.column_stack((states[:, 0] ** 2 + times, np.ones_like(times)))

    integral = np.zeros(2)
    if method == "dopri5":
        plain, *_ = dopri5(f, 0.0, np.array([1.0]), 1.0, 1e-8, 1e-10)
        y, *_ = dopri5(f, 0.0, np.array([1.0]), 1.0, 1e-8, 1e-10, quadrature=g, integral=integral)
    else:
        plain = rk4(f, 0.0, np.array([1.0]), 1.0, 20)
        y = rk4(f, 0.0, np.array([1.0]), 1.0, 20, quadrature=g, integral=integral)
    np.testing.assert_array_equal(y, plain)
    np.testing.assert_allclose(integral, [(1 - math.exp(-2)) / 2 + 0.5, 1.0], rtol=1e-7)
