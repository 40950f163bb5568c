"""Physics checks of the planar chain (report section 2.1) and the monolithic swimmer.

Every reference in this file is computed independently of ``fmus.body_chain.dynamics``:
link positions and velocities are built by walking the chain joint by joint from the
head, momentum and kinetic energy are summed link by link, and the accelerations come
from a Newton-Euler formulation in maximal coordinates with joint reaction forces.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from fmus.body_chain import dynamics
from fmus.body_chain.dynamics import Chain, PrescribedStep, TorqueKernel, compiled_chain, link_inertia
from fmus.body_chain.environment import fluid, input_polynomial, spring_damper_power, torque_rhs_with_environment
from fmus.cpg.gait import joint_motion
from fmus.drag_model.forces import FluidDragLaw, distributed_drag, point_drag
from fmus.integrate import dopri5, rk4
from simuun.build import compile_kernel
from simuun.monolithic import SwimmerParams, simulate_swimmer, swimmer_rhs

# -- independent reference mechanics ------------------------------------------------


def unit(theta: NDArray) -> NDArray:
    return np.column_stack((np.cos(theta), np.sin(theta)))


def normal(theta: NDArray) -> NDArray:
    return np.column_stack((-np.sin(theta), np.cos(theta)))


def cross(a: NDArray, b: NDArray) -> NDArray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def walk(mass, length, com, com_vel, theta, omega) -> tuple[NDArray, NDArray]:
    """Link centres and velocities built joint by joint from the head: the tail end of
    link i (centre - l_i/2 e_i) is the head end of link i+1 (centre + l_{i+1}/2 e_{i+1});
    then the whole chain is shifted so that its centre of mass is ``com`` (``com_vel``)."""
    e, nrm = unit(theta), normal(theta)
    p = np.zeros((len(mass), 2))
    v = np.zeros((len(mass), 2))
    for i in range(len(mass) - 1):
        p[i + 1] = p[i] - length[i] / 2 * e[i] - length[i + 1] / 2 * e[i + 1]
        v[i + 1] = v[i] - length[i] / 2 * omega[i] * nrm[i] - length[i + 1] / 2 * omega[i + 1] * nrm[i + 1]
    p += com - mass @ p / mass.sum()
    v += com_vel - mass @ v / mass.sum()
    return p, v


def momentum_about_com(mass, inertia, p, v, omega) -> float:
    """sum_i m_i (r_i x v_i) + I_i omega_i with r_i, v_i relative to the centre of mass."""
    c = mass @ p / mass.sum()
    vc = mass @ v / mass.sum()
    return float(np.sum(mass * cross(p - c, v - vc)) + inertia @ omega)


def kinetic_energy(mass, inertia, v, omega) -> float:
    return float(0.5 * mass @ np.sum(v**2, axis=1) + 0.5 * inertia @ omega**2)


def momentum_scale(mass, inertia, p, v, omega) -> float:
    """Sum of the magnitudes of the terms in the angular momentum (for relative checks)."""
    c = mass @ p / mass.sum()
    return float(np.sum(mass * np.linalg.norm(p - c, axis=1) * np.linalg.norm(v, axis=1)) + inertia @ np.abs(omega))


def newton_euler(mass, length, inertia, theta, omega, force, torque, joint_torque=None, joint_acc=None):
    """Accelerations of the chain from Newton-Euler in maximal coordinates.

    Unknowns: link-centre accelerations a_i, angular accelerations alpha_i, joint reaction
    forces R_j (the force of link j on link j+1 at joint j) and, when ``joint_acc`` is
    prescribed, the joint torques u_j (u_j acts +u_j on link j+1 and -u_j on link j).
    Equations: m_i a_i = F_i + R_{i-1} - R_i; I_i alpha_i = tau_i + torques of the
    reactions about the centre + u_{i-1} - u_i; joint points coincide at acceleration level:
    a_i - l_i/2 (alpha_i n_i - omega_i^2 e_i) = a_{i+1} + l_{i+1}/2 (alpha_{i+1} n_{i+1}
    - omega_{i+1}^2 e_{i+1}).
    """
    n = len(mass)
    e, nrm = unit(theta), normal(theta)
    prescribed = joint_acc is not None
    nu = 3 * n + 2 * (n - 1) + (n - 1 if prescribed else 0)
    ia = lambda i: 2 * i  # noqa: E731  a_i (x, y)
    ial = lambda i: 2 * n + i  # noqa: E731  alpha_i
    ir = lambda j: 3 * n + 2 * j  # noqa: E731  R_j (x, y)
    iu = lambda j: 3 * n + 2 * (n - 1) + j  # noqa: E731  u_j
    rows, rhs = [], []

    def row():
        r = np.zeros(nu)
        rows.append(r)
        return r

    u = np.zeros(n - 1) if joint_torque is None else np.asarray(joint_torque, float)
    for i in range(n):
        for k in range(2):  # translation
            r = row()
            r[ia(i) + k] = mass[i]
            if i > 0:
                r[ir(i - 1) + k] = -1.0
            if i < n - 1:
                r[ir(i) + k] = 1.0
            rhs.append(force[i, k])
        r = row()  # rotation about the centre
        r[ial(i)] = inertia[i]
        b = torque[i]
        if i > 0:  # +R_{i-1} at the head end, arm +l_i/2 e_i: arm x R
            arm = length[i] / 2 * e[i]
            r[ir(i - 1)] -= -arm[1]
            r[ir(i - 1) + 1] -= arm[0]
            if prescribed:
                r[iu(i - 1)] = -1.0
            else:
                b += u[i - 1]
        if i < n - 1:  # -R_i at the tail end, arm -l_i/2 e_i: arm x (-R_i) = (l_i/2 e_i) x R_i
            arm = length[i] / 2 * e[i]
            r[ir(i)] -= -arm[1]
            r[ir(i) + 1] -= arm[0]
            if prescribed:
                r[iu(i)] = 1.0
            else:
                b -= u[i]
        rhs.append(b)
    for j in range(n - 1):  # joint constraints
        for k in range(2):
            r = row()
            r[ia(j) + k] = 1.0
            r[ia(j + 1) + k] = -1.0
            r[ial(j)] = -length[j] / 2 * nrm[j, k]
            r[ial(j + 1)] = -length[j + 1] / 2 * nrm[j + 1, k]
            rhs.append(-length[j] / 2 * omega[j] ** 2 * e[j, k] - length[j + 1] / 2 * omega[j + 1] ** 2 * e[j + 1, k])
    if prescribed:
        for j in range(n - 1):
            r = row()
            r[ial(j + 1)], r[ial(j)] = 1.0, -1.0
            rhs.append(joint_acc[j])
    x = np.linalg.solve(np.array(rows), np.array(rhs))
    acc = x[: 2 * n].reshape(n, 2)
    alpha = x[2 * n : 3 * n]
    return acc, alpha, (x[iu(0) : iu(0) + n - 1] if prescribed else None)


def random_chain(rng, n, width=0.0):
    mass = rng.uniform(0.05, 0.4, n)
    length = rng.uniform(0.05, 0.2, n)
    inertia = link_inertia(mass, length, width)
    return Chain(mass, length, inertia), mass, length, inertia


def headings(theta1, phi):
    return theta1 + np.concatenate(([0.0], np.cumsum(phi)))


# -- geometry and conventions ----------------------------------------------------------


def test_joints_coincide_and_com_is_mass_weighted_mean():
    rng = np.random.default_rng(1)
    for n in (2, 3, 7):
        chain, mass, length, inertia = random_chain(rng, n)
        com = rng.normal(size=2)
        theta = rng.uniform(-np.pi, np.pi, n)
        p = chain.positions(com, theta)
        e = unit(theta)
        tail = p[:-1] - length[:-1, None] / 2 * e[:-1]
        head = p[1:] + length[1:, None] / 2 * e[1:]
        np.testing.assert_allclose(tail, head, atol=1e-14)
        np.testing.assert_allclose(mass @ p / mass.sum(), com, atol=1e-14)
        # the head is link 1: its head end is the front of the chain, at p_1 + l_1/2 e_1
        p_ref, _ = walk(mass, length, com, np.zeros(2), theta, np.zeros(n))
        np.testing.assert_allclose(p, p_ref, atol=1e-14)


def test_velocities_are_time_derivatives_of_positions():
    rng = np.random.default_rng(2)
    chain, mass, length, _ = random_chain(rng, 5)
    com, vc = rng.normal(size=2), rng.normal(size=2)
    theta, omega = rng.uniform(-3, 3, 5), rng.normal(size=5)
    h = 1e-6
    fd = (chain.positions(com + h * vc, theta + h * omega) - chain.positions(com - h * vc, theta - h * omega)) / (2 * h)
    v = chain.velocities(vc, theta, omega)
    np.testing.assert_allclose(v, fd, atol=1e-8)
    # joint points move together
    e_dot = omega[:, None] * normal(theta)
    np.testing.assert_allclose(
        v[:-1] - length[:-1, None] / 2 * e_dot[:-1], v[1:] + length[1:, None] / 2 * e_dot[1:], atol=1e-14
    )
    np.testing.assert_allclose(mass @ v / mass.sum(), vc, atol=1e-14)


def test_energy_and_momentum_methods_match_link_sums():
    rng = np.random.default_rng(3)
    chain, mass, length, inertia = random_chain(rng, 6, width=0.02)
    com, vc = rng.normal(size=2), rng.normal(size=2)
    theta, omega = rng.uniform(-3, 3, 6), rng.normal(size=6)
    p, v = walk(mass, length, com, vc, theta, omega)
    assert chain.energy(vc, theta, omega) == pytest.approx(kinetic_energy(mass, inertia, v, omega), rel=1e-13)
    assert chain.angular_momentum(theta, omega) == pytest.approx(
        momentum_about_com(mass, inertia, p, v, omega), rel=1e-12
    )


def test_positive_joint_torque_increases_joint_angle():
    rng = np.random.default_rng(4)
    n = 5
    chain, *_ = random_chain(rng, n)
    theta = rng.uniform(-1, 1, n)
    y = np.concatenate((np.zeros(2), theta, np.zeros(2), np.zeros(n)))
    for j in range(n - 1):
        u = np.zeros(n - 1)
        u[j] = 0.1
        dy = chain.torque_rhs(y, u, np.zeros((n, 2)), np.zeros(n))
        alpha = dy[4 + n :]
        phi_acc = np.diff(alpha)
        assert phi_acc[j] > 0, (j, phi_acc)
        # internal torques move neither the centre of mass nor the total momentum
        np.testing.assert_allclose(dy[2 + n : 4 + n], 0.0, atol=1e-15)


def test_link_inertia_textbook_values():
    m, l, w = 0.3, 0.12, 0.04
    # uniform thin rod about its centre: m l^2 / 12
    assert link_inertia(m, l, 0.0, "cylinder") == pytest.approx(m * l**2 / 12, rel=1e-14)
    assert link_inertia(m, l, 0.0, "rectangle") == pytest.approx(m * l**2 / 12, rel=1e-14)
    # solid cylinder of diameter w about a transverse axis: m (l^2/12 + r^2/4), r = w/2
    assert link_inertia(m, l, w, "cylinder") == pytest.approx(m * (l**2 / 12 + (w / 2) ** 2 / 4), rel=1e-14)
    # rectangular plate l x w about the normal axis through its centre: m (l^2 + w^2)/12
    assert link_inertia(m, l, w, "rectangle") == pytest.approx(m * (l**2 + w**2) / 12, rel=1e-14)
    mixed = link_inertia([m, m], [l, l], [w, w], ["cylinder", "rectangle"])
    np.testing.assert_allclose(mixed, [m * (l**2 / 12 + w**2 / 16), m * (l**2 + w**2) / 12], rtol=1e-14)
    with pytest.raises(ValueError):
        link_inertia(m, l, w, "sphere")


@pytest.mark.parametrize(
    "mass, length, inertia",
    [
        ([0.1, -0.1, 0.1], [0.1, 0.1, 0.1], [1e-4, 1e-4, 1e-4]),  # negative mass
        ([0.1, 0.0, 0.1], [0.1, 0.1, 0.1], [1e-4, 1e-4, 1e-4]),  # zero mass
        ([0.1], [0.1], [1e-4]),  # one link
        ([0.1, 0.1], [0.1, 0.0], [1e-4, 1e-4]),  # zero length
        ([0.1, 0.1], [0.1, 0.1], [1e-4, -1e-4]),  # negative inertia
        ([0.1, 0.1], [0.1, np.nan], [1e-4, 1e-4]),  # not a number
        ([0.1, 0.1], [0.1, 0.1, 0.1], [1e-4, 1e-4]),  # mismatched sizes
    ],
)
def test_invalid_chains_raise(mass, length, inertia):
    with pytest.raises(ValueError):
        Chain(mass, length, inertia)


# -- equations of motion against Newton-Euler -------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 7])
def test_torque_rhs_matches_newton_euler(n):
    rng = np.random.default_rng(10 + n)
    for _ in range(5):
        chain, mass, length, inertia = random_chain(rng, n, width=rng.uniform(0, 0.05))
        theta = rng.uniform(-np.pi, np.pi, n)
        omega = rng.normal(scale=3.0, size=n)
        com, vc = rng.normal(size=2), rng.normal(size=2)
        force = rng.normal(size=(n, 2))
        torque = rng.normal(scale=0.1, size=n)
        u = rng.normal(scale=0.1, size=n - 1)
        dy = chain.torque_rhs(np.concatenate((com, theta, vc, omega)), u, force, torque)
        acc, alpha, _ = newton_euler(mass, length, inertia, theta, omega, force, torque, u)
        np.testing.assert_allclose(dy[:2], vc, atol=1e-15)
        np.testing.assert_allclose(dy[2 : 2 + n], omega, atol=1e-15)
        np.testing.assert_allclose(dy[2 + n : 4 + n], mass @ acc / mass.sum(), rtol=1e-9, atol=1e-12)
        scale = np.max(np.abs(alpha))
        np.testing.assert_allclose(dy[4 + n :], alpha, rtol=1e-9, atol=1e-10 * scale)


@pytest.mark.parametrize("n", [2, 3, 7])
def test_prescribed_mode_matches_newton_euler(n):
    """Prescribed shape: rates from L, head acceleration, L rate and actuation torques."""
    rng = np.random.default_rng(20 + n)
    for _ in range(5):
        chain, mass, length, inertia = random_chain(rng, n)
        theta1, omega1 = rng.uniform(-3, 3), rng.normal()
        phi, phi_rate, phi_acc = (rng.normal(size=n - 1), rng.normal(size=n - 1), rng.normal(size=n - 1))
        theta = headings(theta1, phi)
        omega = omega1 + np.concatenate(([0.0], np.cumsum(phi_rate)))
        com, vc = rng.normal(size=2), rng.normal(size=2)
        p, v = walk(mass, length, com, vc, theta, omega)
        momentum = momentum_about_com(mass, inertia, p, v, omega)
        force = rng.normal(size=(n, 2))
        torque = rng.normal(scale=0.1, size=n)

        theta_c, omega_c, _ = chain.prescribed_rates(theta1, momentum, phi, phi_rate)
        np.testing.assert_allclose(theta_c, theta, atol=1e-14)
        np.testing.assert_allclose(omega_c, omega, rtol=1e-12, atol=1e-12)

        y = np.array((*com, theta1, *vc, momentum))
        dy = chain.prescribed_rhs(y, phi, phi_rate, force, torque)
        external_torque = float(np.sum(cross(p - com, force)) + torque.sum())
        np.testing.assert_allclose(
            dy, [*vc, omega1, *(force.sum(0) / mass.sum()), external_torque], rtol=1e-12, atol=1e-12
        )

        acc, alpha, u_ref = newton_euler(mass, length, inertia, theta, omega, force, torque, joint_acc=phi_acc)
        u = chain.actuation_torque(theta1, momentum, phi, phi_rate, phi_acc, force, torque)
        np.testing.assert_allclose(u, u_ref, rtol=1e-9, atol=1e-10 * np.max(np.abs(u_ref)))
        # and those torques, fed to the torque-driven joints, give that acceleration
        dy_t = chain.torque_rhs(np.concatenate((com, theta, vc, omega)), u, force, torque)
        np.testing.assert_allclose(dy_t[4 + n :], alpha, rtol=1e-9, atol=1e-10 * np.max(np.abs(alpha)))


# -- conservation laws along trajectories ---------------------------------------------

GAIT = dict(amplitude=np.radians([40, 35, 30, 25]), frequency=1.3, phase_lag=1.0, offset=0.2)


def gait(t):
    return joint_motion(
        2 * np.pi * GAIT["frequency"] * t, GAIT["amplitude"], GAIT["frequency"], GAIT["phase_lag"], GAIT["offset"]
    )


def test_prescribed_undulation_without_forces_conserves_com_and_momentum():
    rng = np.random.default_rng(30)
    n = 5
    chain, mass, length, inertia = random_chain(rng, n)
    zero_f, zero_t = np.zeros((n, 2)), np.zeros(n)
    com0 = np.array([0.3, -0.2])

    def f(t, y):
        phi, rate, _ = gait(t)
        return chain.prescribed_rhs(y, phi, rate, zero_f, zero_t)

    sol = solve_ivp(
        f, (0, 2.0), np.array((*com0, 0.7, 0.0, 0.0, 0.0)), method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True
    )
    assert sol.success
    rotations = []
    for t in np.linspace(0, 2.0, 41)[1:-1]:
        y = sol.sol(t)
        phi, rate, _ = gait(t)
        theta, omega, _ = chain.prescribed_rates(y[2], y[5], phi, rate)
        p = chain.positions(y[:2], theta)
        np.testing.assert_allclose(mass @ p / mass.sum(), com0, atol=1e-12)
        p_w, v_w = walk(mass, length, y[:2], y[3:5], theta, omega)
        scale = momentum_scale(mass, inertia, p_w, v_w, omega)
        assert abs(momentum_about_com(mass, inertia, p_w, v_w, omega)) < 1e-12 * scale
        # the same from finite differences of the link positions in time
        h = 1e-5
        p_m = chain.positions(sol.sol(t - h)[:2], headings(sol.sol(t - h)[2], gait(t - h)[0]))
        p_p = chain.positions(sol.sol(t + h)[:2], headings(sol.sol(t + h)[2], gait(t + h)[0]))
        v_fd = (p_p - p_m) / (2 * h)
        np.testing.assert_allclose(v_fd, v_w, atol=1e-7 * np.max(np.abs(v_w)))
        rotations.append(y[2])
    # the shape changes do reorient the body (no momentum, yet the head heading moves)
    assert np.ptp(rotations) > 0.01


@pytest.mark.parametrize("n", [2, 7])
def test_prescribed_step_matches_newton_euler_and_integrates_like_the_full_state(n):
    """The reduced step (closed-form centre of mass, batched shape coefficients) gives the
    Newton-Euler head rate and torque about the centre of mass at every time of the step,
    and over the step lands where the full six-state ODE does."""
    rng = np.random.default_rng(40 + n)
    chain, mass, length, inertia = random_chain(rng, n)
    phi, rate, acc = rng.normal(size=(3, n - 1))
    force, torque = rng.normal(size=(n, 2)), rng.normal(scale=0.1, size=n)
    t0, h = 0.3, 0.05
    y0 = np.array((*rng.normal(size=2), rng.uniform(-3, 3), *rng.normal(size=2), rng.normal()))
    step = PrescribedStep(chain, t0, phi, rate, acc, force, torque)
    times = t0 + np.array([0.0, 0.2, 0.7, 1.0]) * h
    for s, row in zip(times, step.coefficients(times)):
        d = s - t0
        phi_s, rate_s = phi + d * rate + d * d / 2 * acc, rate + d * acc
        z = np.array((rng.uniform(-3, 3), rng.normal()))
        theta = headings(z[0], phi_s)
        omega1 = zero_momentum_rates(mass, length, inertia, theta, np.concatenate(([0.0], np.cumsum(rate_s))))[0]
        # the head rate for momentum z[1]: the zero-momentum rate plus z[1] over the
        # body's moment of inertia about its centre of mass with the shape frozen
        p, v1 = walk(mass, length, np.zeros(2), np.zeros(2), theta, np.ones(n))
        spin = momentum_about_com(mass, inertia, p, v1, np.ones(n))
        p_c = p - mass @ p / mass.sum()
        np.testing.assert_allclose(
            step.rhs(row, z), [omega1 + z[1] / spin, np.sum(cross(p_c, force)) + torque.sum()], rtol=1e-10, atol=1e-12
        )

    def full(t, y):
        d = t - t0
        return chain.prescribed_rhs(y, phi + d * rate + d * d / 2 * acc, rate + d * acc, force, torque)

    reference = solve_ivp(full, (t0, t0 + h), y0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    z, _, _ = dopri5(step.rhs, t0, y0[[2, 5]], t0 + h, 1e-10, 1e-12, coefficients=step.coefficients)
    np.testing.assert_allclose(step.state(y0, h, z), reference, rtol=1e-9, atol=1e-11)


def zero_momentum_rates(mass, length, inertia, theta, omega):
    """Shift all angular rates by one constant so the momentum about the CoM vanishes."""
    p, v = walk(mass, length, np.zeros(2), np.zeros(2), theta, omega)
    _, v1 = walk(mass, length, np.zeros(2), np.zeros(2), theta, np.ones_like(omega))
    l0 = momentum_about_com(mass, inertia, p, v, omega)
    l1 = momentum_about_com(mass, inertia, p, v1, np.ones_like(omega))
    return omega - l0 / l1


def joint_torques(t, n):
    j = np.arange(1, n)
    return 0.02 * np.sin(2 * np.pi * 1.5 * t + j) * (1 + 0.3 * j)


@pytest.mark.parametrize("momentum_zero", [True, False])
def test_torque_mode_without_forces_conserves_com_and_momentum(momentum_zero):
    rng = np.random.default_rng(31)
    n = 6
    chain, mass, length, inertia = random_chain(rng, n, width=0.02)
    theta0 = rng.uniform(-0.5, 0.5, n)
    omega0 = rng.normal(size=n)
    com0 = np.array([0.1, 0.2])
    vc0 = np.zeros(2) if momentum_zero else np.array([0.3, -0.1])
    if momentum_zero:
        omega0 = zero_momentum_rates(mass, length, inertia, theta0, omega0)
    zero_f, zero_t = np.zeros((n, 2)), np.zeros(n)
    sol = solve_ivp(
        lambda t, y: chain.torque_rhs(y, joint_torques(t, n), zero_f, zero_t),
        (0, 2.0),
        np.concatenate((com0, theta0, vc0, omega0)),
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        t_eval=np.linspace(0, 2.0, 21),
    )
    assert sol.success
    p0, v0 = walk(mass, length, com0, vc0, theta0, omega0)
    l0 = momentum_about_com(mass, inertia, p0, v0, omega0)
    shapes = []
    for t, y in zip(sol.t, sol.y.T):
        theta, omega = y[2 : 2 + n], y[4 + n :]
        p = chain.positions(y[:2], theta)
        np.testing.assert_allclose(mass @ p / mass.sum(), com0 + vc0 * t, atol=1e-12)
        p_w, v_w = walk(mass, length, y[:2], y[2 + n : 4 + n], theta, omega)
        scale = momentum_scale(mass, inertia, p_w, v_w, omega)
        assert abs(momentum_about_com(mass, inertia, p_w, v_w, omega) - l0) < 1e-12 * scale
        shapes.append(np.diff(theta))
    assert np.ptp(np.array(shapes), axis=0).max() > 0.05  # the joints did move


def test_torque_mode_with_actuation_torques_reproduces_prescribed_motion():
    """Drag on both bodies; the torque-driven one gets the prescribed one's torques."""
    rng = np.random.default_rng(32)
    n = 5
    chain, mass, length, inertia = random_chain(rng, n)
    lam_t, lam_n = 1.0, 10.0
    no_torque = np.zeros(n)

    def f(t, y):
        yp, yt = y[:6], y[6:]
        phi, rate, acc = gait(t)
        theta, omega, _ = chain.prescribed_rates(yp[2], yp[5], phi, rate)
        force_p = point_drag(theta, chain.velocities(yp[3:5], theta, omega), lam_t, lam_n)
        u = chain.actuation_torque(yp[2], yp[5], phi, rate, acc, force_p, no_torque)
        theta_t, vc_t, omega_t = yt[2 : 2 + n], yt[2 + n : 4 + n], yt[4 + n :]
        force_t = point_drag(theta_t, chain.velocities(vc_t, theta_t, omega_t), lam_t, lam_n)
        return np.concatenate(
            (chain.prescribed_rhs(yp, phi, rate, force_p, no_torque), chain.torque_rhs(yt, u, force_t, no_torque))
        )

    phi0, rate0, _ = gait(0.0)
    theta0, omega0, _ = chain.prescribed_rates(0.0, 0.0, phi0, rate0)
    y0 = np.concatenate((np.zeros(6), np.zeros(2), theta0, np.zeros(2), omega0))
    periods = 2 / GAIT["frequency"]
    sol = solve_ivp(f, (0, periods), y0, method="DOP853", rtol=1e-11, atol=1e-13, t_eval=np.linspace(0, periods, 41))
    assert sol.success
    for t, y in zip(sol.t, sol.y.T):
        phi, _, _ = gait(t)
        np.testing.assert_allclose(np.diff(y[8 : 8 + n]), phi, atol=1e-6)
        np.testing.assert_allclose(y[8], y[2], atol=1e-6)  # head heading
        np.testing.assert_allclose(y[6:8], y[:2], atol=1e-8)  # centre of mass
    assert np.linalg.norm(sol.y[:2, -1]) > 1e-3  # the drag made the body travel


@pytest.mark.parametrize("with_forces", [False, True])
def test_torque_mode_energy_balance(with_forces):
    """Kinetic energy change = work of the joint torques (+ external forces and torques)."""
    rng = np.random.default_rng(33)
    n = 5
    chain, mass, length, inertia = random_chain(rng, n, width=0.03)
    f_amp = rng.normal(scale=0.05, size=(n, 2))
    t_amp = rng.normal(scale=0.005, size=n)

    def loads(t, theta, vc, omega):
        if not with_forces:
            return np.zeros((n, 2)), np.zeros(n)
        v = chain.velocities(vc, theta, omega)
        force = point_drag(theta, v, 1.0, 10.0) + f_amp * np.cos(3.0 * t)
        return force, t_amp * np.sin(2.0 * t)

    def f(t, y):
        state = y[:-1]
        theta, vc, omega = state[2 : 2 + n], state[2 + n : 4 + n], state[4 + n :]
        u = joint_torques(t, n)
        force, torque = loads(t, theta, vc, omega)
        v = chain.velocities(vc, theta, omega)  # checked against walk() above
        power = u @ np.diff(omega) + np.sum(force * v) + torque @ omega
        return np.append(chain.torque_rhs(state, u, force, torque), power)

    theta0, omega0 = rng.uniform(-0.5, 0.5, n), rng.normal(size=n)
    vc0 = np.array([0.2, -0.1])
    y0 = np.concatenate((np.zeros(2), theta0, vc0, omega0, [0.0]))
    sol = solve_ivp(f, (0, 3.0), y0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=np.linspace(0, 3.0, 31))
    assert sol.success

    def energy(y):
        theta, vc, omega = y[2 : 2 + n], y[2 + n : 4 + n], y[4 + n : -1]
        _, v = walk(mass, length, y[:2], vc, theta, omega)
        return kinetic_energy(mass, inertia, v, omega)

    e0 = energy(sol.y[:, 0])
    work = sol.y[-1]
    change = np.array([energy(y) - e0 for y in sol.y.T])
    scale = max(e0, np.max(np.abs(work)))
    np.testing.assert_allclose(change, work, atol=1e-10 * scale)
    assert np.ptp(work) > 1e-3 * scale  # there was work to balance


# -- the monolithic swimmer -------------------------------------------------------------


def mean_velocity(run, t_from):
    """Displacement rate of the middle link over whole periods from ``t_from`` to the end,
    resolved along the mean heading of the middle link (along, across)."""
    i = np.searchsorted(run.time, t_from - 1e-9)
    d = run.middle[-1] - run.middle[i]
    duration = run.time[-1] - run.time[i]
    mean_heading = run.heading[i:, run.heading.shape[1] // 2].mean()
    e = np.array([np.cos(mean_heading), np.sin(mean_heading)])
    return float(d @ e) / duration, float(cross(e, d)) / duration


@pytest.mark.parametrize("distributed", [False, True])
def test_monolithic_rhs_matches_chain_and_drag_modules(distributed):
    masses = [0.1, 0.2, 0.1, 0.3, 0.1, 0.2, 0.15]
    params = SwimmerParams(
        link_mass=masses,
        link_length=[0.1, 0.12, 0.08, 0.1, 0.1, 0.09, 0.11],
        lambda_t=0.7,
        lambda_n=[8, 9, 10, 11, 12, 13, 14],
        offset=0.1,
        amplitude=np.radians([30, 35, 40, 35, 30, 25]),
        frequency=1.7,
        distributed=distributed,
    )
    chain = params.chain()
    rhs = swimmer_rhs(params, chain)
    rng = np.random.default_rng(40)
    for _ in range(10):
        t, y = rng.uniform(0, 5), rng.normal(size=6)
        phi, rate, _ = joint_motion(2 * np.pi * 1.7 * t, params.joint_amplitudes(), 1.7, 2 * np.pi / 7, 0.1)
        theta, omega, _ = chain.prescribed_rates(y[2], y[5], phi, rate)
        v = chain.velocities(y[3:5], theta, omega)
        if distributed:
            force, torque = distributed_drag(theta, v, omega, chain.length, 0.7, params.per_link(params.lambda_n))
        else:
            force = point_drag(theta, v, 0.7, params.per_link(params.lambda_n))
            torque = np.zeros(7)
        ref = chain.prescribed_rhs(y, phi, rate, force, torque)
        np.testing.assert_allclose(rhs(t, y), ref, rtol=1e-11, atol=1e-11 * np.abs(ref).max())


@pytest.fixture(scope="module")
def smooth_run():
    return simulate_swimmer(SwimmerParams(), stop_time=5.0)


def test_monolithic_starts_at_rest_and_samples_are_consistent(smooth_run):
    run = smooth_run
    params = SwimmerParams()
    mass = params.per_link(params.link_mass)
    inertia = link_inertia(mass, params.per_link(params.link_length), 0.0)
    assert run.time[0] == 0 and run.time[-1] == pytest.approx(5.0)
    np.testing.assert_allclose(np.diff(run.time), 0.01, rtol=1e-9)
    np.testing.assert_allclose(run.com[0], 0.0, atol=1e-15)
    assert run.heading[0, 0] == 0.0
    # at rest: no momentum at t = 0 although the shape is already changing
    np.testing.assert_allclose(mass @ run.velocity[0] / mass.sum(), 0.0, atol=1e-15)
    p, v, w = run.position[0], run.velocity[0], run.angular_rate[0]
    assert abs(momentum_about_com(mass, inertia, p, v, w)) < 1e-14
    assert np.max(np.abs(w)) > 0.1
    # the shape follows eq. 3
    phi, _, _ = joint_motion(2 * np.pi * run.time[:, None], params.joint_amplitudes(), 1.0, 2 * np.pi / 7, 0.0)
    np.testing.assert_allclose(run.joint_angle, phi, atol=1e-12)
    # positions are the links of one chain, velocities their time derivatives
    e = unit(run.heading.ravel()).reshape(run.heading.shape + (2,))
    np.testing.assert_allclose(
        run.position[:, :-1] - 0.05 * e[:, :-1], run.position[:, 1:] + 0.05 * e[:, 1:], atol=1e-12
    )
    v_fd = (run.position[2:] - run.position[:-2]) / 0.02
    np.testing.assert_allclose(run.velocity[1:-1], v_fd, atol=2e-3 * np.abs(run.velocity).max())
    w_fd = (run.heading[2:] - run.heading[:-2]) / 0.02
    np.testing.assert_allclose(run.angular_rate[1:-1], w_fd, atol=2e-3 * np.abs(run.angular_rate).max())
    assert run.nfev > 0 and run.wall_time > 0


def test_smooth_body_swims_against_the_wave(smooth_run):
    """lambda_N / lambda_T = 10: the body moves opposite to the travelling wave (report 3.1,
    4). With phi_lag > 0 the wave runs from link N to link 1, i.e. along +e, towards the
    head, so the body swims tail first; the report's speed at A = 30 deg, f = 1 Hz is
    roughly 0.2 m/s."""
    along, across = mean_velocity(smooth_run, 2.0)
    assert -0.5 < along < -0.05
    assert abs(across) < 0.05 * abs(along)
    i = np.searchsorted(smooth_run.time, 2.0)
    assert np.ptp(smooth_run.middle[i:, 0]) > 0.3 or np.ptp(smooth_run.middle[i:, 1]) > 0.3
    # no steering offset: no net turning after the start
    mid = smooth_run.heading[:, 3]
    assert abs(mid[i : i + 100].mean() - mid[-100:].mean()) < 1e-3


def test_rough_body_swims_with_the_wave_and_slower():
    """lambda_N / lambda_T = 0.1: the tangential drag propels, and the body moves along the
    wave (polychaete-like, negative U), slowly at A = 30 deg (report Fig. 10)."""
    rough = simulate_swimmer(SwimmerParams(lambda_t=10.0, lambda_n=1.0), stop_time=4.0, rtol=1e-9, atol=1e-11)
    smooth = simulate_swimmer(SwimmerParams(), stop_time=4.0, rtol=1e-9, atol=1e-11)
    u_rough, _ = mean_velocity(rough, 2.0)
    u_smooth, _ = mean_velocity(smooth, 2.0)
    assert u_rough > 0.01
    assert u_rough < 0.5 * abs(u_smooth)


def test_swimming_velocity_depends_only_on_drag_to_mass_ratio():
    base = SwimmerParams(link_mass=[0.1, 0.12, 0.1, 0.08, 0.1, 0.11, 0.09])
    k = 3.7
    scaled = SwimmerParams(
        link_mass=[k * m for m in base.link_mass], lambda_t=k * base.lambda_t, lambda_n=k * base.lambda_n
    )
    u = [mean_velocity(simulate_swimmer(p, stop_time=4.0), 1.0) for p in (base, scaled)]
    assert abs(u[0][0]) > 0.05
    assert u[1][0] == pytest.approx(u[0][0], rel=1e-6)
    assert u[1][1] == pytest.approx(u[0][1], abs=1e-6 * abs(u[0][0]))
    # while the drag to mass ratio itself does change the speed
    heavier = SwimmerParams(link_mass=[k * m for m in base.link_mass])
    u_heavy, _ = mean_velocity(simulate_swimmer(heavier, stop_time=4.0, rtol=1e-8, atol=1e-10), 1.0)
    assert abs(u_heavy - u[0][0]) > 1e-3 * abs(u[0][0])


def test_joint_spring_damper_stores_and_dissipates_energy():
    """Joints with stiffness k and damping c and no other load: kinetic energy plus the
    springs' sum k phi^2 / 2 falls at the rate sum c phi'^2 (and the body keeps its
    momentum), integrated independently of how torque_rhs applies them."""
    rng = np.random.default_rng(5)
    n = 5
    chain, mass, length, inertia = random_chain(rng, n, width=0.02)
    k, c = rng.uniform(0.05, 0.2, n - 1), rng.uniform(0.001, 0.004, n - 1)
    none = np.zeros(n - 1)

    def f(t, y):
        state = y[:-1]
        omega = state[4 + n :]
        return np.append(chain.torque_rhs(state, none, np.zeros((n, 2)), np.zeros(n), k, c), c @ np.diff(omega) ** 2)

    theta0, omega0 = rng.uniform(-0.5, 0.5, n), rng.normal(size=n)
    y0 = np.concatenate((np.zeros(2), theta0, [0.1, 0.0], omega0, [0.0]))
    sol = solve_ivp(f, (0, 1.0), y0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=np.linspace(0, 1.0, 11))
    assert sol.success

    def energy(y):
        theta, vc, omega = y[2 : 2 + n], y[2 + n : 4 + n], y[4 + n : -1]
        _, v = walk(mass, length, y[:2], vc, theta, omega)
        return kinetic_energy(mass, inertia, v, omega) + 0.5 * k @ np.diff(theta) ** 2

    total = np.array([energy(y) + y[-1] for y in sol.y.T])  # energy plus what was dissipated
    np.testing.assert_allclose(total, total[0], rtol=1e-9)
    assert sol.y[-1, -1] > 0.1 * energy(sol.y[:, 0])  # the dampers took a good part
    np.testing.assert_allclose(sol.y[2 + n : 4 + n].T, [[0.1, 0.0]] * len(sol.t), atol=1e-12)


# -- the compiled torque-driven chain ---------------------------------------------------------


@pytest.fixture(scope="module")
def chain_kernel(tmp_path_factory):
    """``chain_kernel.c`` compiled as a body FMU's build compiles it."""
    library = tmp_path_factory.mktemp("kernel") / "chain_kernel.so"
    assert compile_kernel(Path(dynamics.__file__).with_name("chain_kernel.c"), library), "no C compiler"
    return compiled_chain(ctypes.CDLL(str(library)))


@pytest.mark.parametrize("carries_fluid", [False, True], ids=["loads", "fluid"])
def test_compiled_rk4_steps_are_the_numpy_chains(chain_kernel, carries_fluid):
    """TorqueKernel.rk4 against fmus.integrate.rk4 on torque_rhs_with_environment: unequal
    links, joints whose active torque and stiffness follow a quadratic over the step with a
    damping, external loads, and with the fluid eq. 1 at the link centres: the same state to
    round-off, in a motion fast enough that the terms matter (it moves every coordinate)."""
    rng = np.random.default_rng(3)
    n = 7
    mass, length = rng.uniform(0.05, 0.15, n), rng.uniform(0.08, 0.12, n)
    chain = Chain(mass, length, link_inertia(mass, length, 0.01))
    # speeds of a swimmer's: RK4 at these steps is then stable under the drag's damping
    y = np.concatenate((rng.normal(size=2), rng.normal(size=n), 0.3 * rng.normal(size=2 + n)))
    muscle = rng.normal(size=(3, 2 * (n - 1))) * np.array([[0.1], [2.0], [30.0]])
    muscle[0, n - 1 :] = rng.uniform(0.1, 1.0, n - 1)  # stiffnesses at the start, positive
    damping, force, torque = rng.uniform(0, 0.01, n - 1), rng.normal(size=(n, 2)) * 0.1, rng.normal(size=n) * 0.01
    law = FluidDragLaw(np.full(n, 1.0), np.full(n, 10.0), length)
    environment = fluid(law) if carries_fluid else None
    reference = rk4(
        torque_rhs_with_environment(chain, environment, 0.0, muscle, force, torque, damping), 0.0, y, 0.02, 3
    )
    kernel = TorqueKernel(chain, chain_kernel, law.point_coefficients if carries_fluid else None)
    compiled = kernel.rk4(y, 0.02, 3, muscle, damping, force, torque)
    np.testing.assert_allclose(compiled, reference, rtol=1e-12, atol=1e-13)
    assert np.all(np.abs(reference - y) > 1e-6)
    held = kernel.rk4(y, 0.02, 3, muscle[:1], damping, force, torque)  # one row: held over the step
    reference = rk4(
        torque_rhs_with_environment(chain, environment, 0.0, muscle[:1], force, torque, damping), 0.0, y, 0.02, 3
    )
    np.testing.assert_allclose(held, reference, rtol=1e-12, atol=1e-13)
    # the joints' work over the step: the kernel's against numpy's quadrature on the same stages
    work, numpy_work = np.zeros(2), np.zeros(2)
    stepped = kernel.rk4(y, 0.02, 3, muscle, damping, force, torque, work=work)
    np.testing.assert_array_equal(stepped, compiled)  # the work feeds nothing back
    rhs = torque_rhs_with_environment(chain, environment, 0.0, muscle, force, torque, damping)
    power = spring_damper_power(chain, 0.0, muscle, damping)
    rk4(rhs, 0.0, y, 0.02, 3, quadrature=power, integral=numpy_work)
    np.testing.assert_allclose(work, numpy_work, rtol=1e-12, atol=1e-15)
    assert abs(work[0]) > 1e-6 and work[1] >= work[0]


def test_input_polynomial_goes_through_the_inputs_given():
    """The polynomial through the last inputs, in the time since the step's start: exact
    for a quadratic given at three points (after the start, as the step's end, too), held
    for one."""

    def quadratic(t: float) -> NDArray:
        return np.array([1.0 + 2.0 * t - 30.0 * t * t, -0.5 + 4.0 * t * t])

    t0, h = 1.25, 0.0125
    for times in ((t0 - 2 * h, t0 - h, t0), (t0 - h, t0, t0 + h)):
        coefficients = input_polynomial([(t, quadratic(t)) for t in times], t0)
        for d in (0.0, 0.3 * h, h):
            np.testing.assert_allclose((d ** np.arange(3)) @ coefficients, quadratic(t0 + d), rtol=1e-11, atol=1e-13)
    np.testing.assert_array_equal(input_polynomial([(t0 + h, quadratic(t0))], t0), quadratic(t0)[None])
