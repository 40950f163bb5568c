"""Physics checks of the chain with parapodia (report section 2.1, Fig. 3-f).

The references are independent of :mod:`fmus.body_chain.parapodia`: element centres are
built by walking the links from the head and then out along each side's hinge and
appendage with plain trigonometry, velocities are their central differences, momentum
about the centre of mass is summed element by element, and the work of the joint
torques and of the drag is integrated alongside the motion.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from fmus.body_chain.dynamics import Chain, PrescribedStep, link_inertia
from fmus.body_chain.parapodia import ParapodialChain, appendage_inertia
from fmus.cpg.gait import joint_motion, stroke_motion
from fmus.drag_model.forces import point_drag
from simuun.build import BuildError, FmuSpec, build_fmu

N = 3
CARRIERS = (1, 3)
LINK_MASS, LINK_LENGTH, LINK_WIDTH = np.full(N, 0.1), np.full(N, 0.1), np.array([0.02, 0.03, 0.025])
P_MASS = np.array([0.01, 0.012, 0.02, 0.015])
P_LENGTH = np.array([0.04, 0.05, 0.03, 0.06])
P_WIDTH = np.array([0.01, 0.0, 0.02, 0.01])


def body() -> ParapodialChain:
    return ParapodialChain(
        LINK_MASS,
        LINK_LENGTH,
        link_inertia(LINK_MASS, LINK_LENGTH, LINK_WIDTH),
        LINK_WIDTH,
        CARRIERS,
        P_MASS,
        P_LENGTH,
        P_WIDTH,
    )


def shape(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sigma = (phi, alpha) with rates and accelerations: a body wave and a mirrored stroke."""
    phase = 2 * np.pi * t
    body_wave = joint_motion(phase, [0.6, 0.5], 1.0, 2 * np.pi / N, 0.1)
    stroke = stroke_motion(phase, CARRIERS, 0.7, 1.0, 2 * np.pi / N, 0.4)
    return tuple(np.concatenate((b, s)) for b, s in zip(body_wave, stroke))


def element_centres(com: np.ndarray, theta1: float, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres and headings (the stroke heading theta_j + alpha for an appendage) from the
    geometry: links joint to joint from the head, each appendage from its link's centre to
    the hinge at the side, then half its length out, left along n_j rotated by alpha."""
    phi, alpha = sigma[: N - 1], sigma[N - 1 :]
    theta = theta1 + np.concatenate(([0.0], np.cumsum(phi)))
    points, headings = [np.zeros(2)], list(theta)
    for i in range(N - 1):
        points.append(
            points[i]
            - LINK_LENGTH[i] / 2 * np.array([np.cos(theta[i]), np.sin(theta[i])])
            - LINK_LENGTH[i + 1] / 2 * np.array([np.cos(theta[i + 1]), np.sin(theta[i + 1])])
        )
    a = 0
    for link in CARRIERS:
        j = link - 1
        for side in (1, -1):
            normal = side * np.array([-np.sin(theta[j]), np.cos(theta[j])])
            out_angle = theta[j] + side * np.pi / 2 + alpha[a]
            points.append(
                points[j]
                + LINK_WIDTH[j] / 2 * normal
                + P_LENGTH[a] / 2 * np.array([np.cos(out_angle), np.sin(out_angle)])
            )
            headings.append(theta[j] + alpha[a])
            a += 1
    p = np.array(points)
    mass = np.concatenate((LINK_MASS, P_MASS))
    return p - mass @ p / mass.sum() + com, np.array(headings)


@pytest.fixture(scope="module")
def free_run():
    """Four seconds of body wave and stroke with no external force, tight tolerance."""
    chain = body()
    e = chain.n_elements

    def rhs(t, y):
        sigma, rate, _ = shape(t)
        return chain.prescribed_rhs(y, sigma, rate, np.zeros((e, 2)), np.zeros(e))

    y0 = [0.3, -0.2, 0.5, 0.0, 0.0, 0.0]
    return chain, solve_ivp(rhs, (0, 4), y0, rtol=1e-11, atol=1e-13, dense_output=True)


def test_positions_match_the_geometry_of_hinges_and_appendages(free_run):
    chain, run = free_run
    for t in (0.0, 0.37, 2.9):
        y = run.sol(t)
        sigma, rate, _ = shape(t)
        theta, _, _ = chain.prescribed_rates(y[2], y[5], sigma, rate)
        expected, headings = element_centres(y[:2], y[2], sigma)
        np.testing.assert_allclose(chain.positions(y[:2], theta), expected, atol=1e-14)
        np.testing.assert_allclose(theta, headings, atol=1e-14)
        axis = chain.axis_headings(theta)[N:]
        np.testing.assert_allclose(axis - theta[N:], [np.pi / 2, -np.pi / 2] * 2)


def test_free_body_keeps_its_centre_of_mass_and_zero_angular_momentum(free_run):
    """No external force: while the links undulate and the appendages stroke, the centre
    of mass stays put and the angular momentum about it (summed element by element from
    finite-difference velocities of the independent geometry) stays zero, yet the body turns."""
    chain, run = free_run
    mass, inertia = chain.mass, chain.inertia
    times = np.linspace(0.01, 3.99, 60)
    h = 1e-6

    def geometry(t):
        y = run.sol(t)
        return element_centres(y[:2], y[2], shape(t)[0])

    for t in times:
        p, theta = geometry(t)
        (p_plus, th_plus), (p_minus, th_minus) = geometry(t + h), geometry(t - h)
        v, omega = (p_plus - p_minus) / (2 * h), (th_plus - th_minus) / (2 * h)
        np.testing.assert_allclose(mass @ p / mass.sum(), [0.3, -0.2], atol=1e-10)
        r = p - mass @ p / mass.sum()
        momentum = np.sum(mass * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0])) + inertia @ omega
        scale = np.sum(mass * np.hypot(*r.T) * np.hypot(*v.T)) + np.abs(inertia @ omega)
        assert abs(momentum) < 1e-6 * scale  # the differences' rounding
        # the state's own velocities agree with the differences
        sigma, rate, _ = shape(t)
        th, om, _ = chain.prescribed_rates(*run.sol(t)[[2, 5]], sigma, rate)
        np.testing.assert_allclose(chain.velocities(np.zeros(2), th, om), v, atol=1e-7)
    assert np.ptp(run.y[2]) > 0.05  # the heading does change: the check is not vacuous


def test_zero_appendages_give_exactly_the_plain_chain():
    """Appendages of zero mass and length on every link leave the chain's equations,
    torques and link kinematics unchanged."""
    rng = np.random.default_rng(3)
    mass, length = rng.uniform(0.05, 0.2, 4), rng.uniform(0.05, 0.15, 4)
    inertia = link_inertia(mass, length, np.zeros(4))
    plain = Chain(mass, length, inertia)
    carried = ParapodialChain(
        mass, length, inertia, rng.uniform(0, 0.03, 4), (1, 2, 3, 4), np.zeros(8), np.zeros(8), np.zeros(8)
    )
    phi, rate, acc = rng.normal(size=(3, 3))
    alpha, alpha_rate, alpha_acc = rng.normal(size=(3, 8))
    force, torque = rng.normal(size=(4, 2)), rng.normal(size=4)
    loads = np.vstack((force, np.zeros((8, 2)))), np.concatenate((torque, np.zeros(8)))
    y = rng.normal(size=6)
    sigma, sigma_rate, sigma_acc = (np.concatenate(p) for p in ((phi, alpha), (rate, alpha_rate), (acc, alpha_acc)))
    np.testing.assert_allclose(
        carried.prescribed_rhs(y, sigma, sigma_rate, *loads),
        plain.prescribed_rhs(y, phi, rate, force, torque),
        rtol=1e-13,
        atol=1e-15,
    )
    motion = carried.prescribed_rates(y[2], y[5], sigma, sigma_rate)
    theta, omega, _ = plain.prescribed_rates(y[2], y[5], phi, rate)
    np.testing.assert_allclose(motion[0][:4], theta, atol=1e-15)
    np.testing.assert_allclose(motion[1][:4], omega, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(carried.positions(y[:2], motion[0])[:4], plain.positions(y[:2], theta), atol=1e-15)
    u = carried.realising_torque(motion, sigma_acc, *loads)
    np.testing.assert_allclose(
        u[:3], plain.actuation_torque(y[2], y[5], phi, rate, acc, force, torque), rtol=1e-12, atol=1e-14
    )
    np.testing.assert_allclose(u[3:], 0, atol=1e-14)  # massless appendages need no torque
    # and the step the FMU takes agrees with the plain chain's
    steps = [
        PrescribedStep(c, 0.2, s, r, a, *f)
        for c, s, r, a, f in ((plain, phi, rate, acc, (force, torque)), (carried, sigma, sigma_rate, sigma_acc, loads))
    ]
    times = np.array([0.2, 0.23, 0.25])
    np.testing.assert_allclose(steps[1].coefficients(times), steps[0].coefficients(times), rtol=1e-13, atol=1e-15)


def test_joint_torques_and_drag_balance_the_kinetic_energy():
    """Energy balance in drag: the work of the realising joint torques and of the drag on
    every element (the drag the ground truth of eq. 1 from each element's own velocity)
    equals the change of kinetic energy, integrated over two periods."""
    chain = body()
    lambda_t = np.concatenate((np.full(N, 10.0), np.full(4, 0.1)))
    lambda_n = np.concatenate((np.full(N, 1.0), np.full(4, 2.0)))

    def loads(t, y):
        sigma, rate, acc = shape(t)
        motion = chain.prescribed_rates(y[2], y[5], sigma, rate)
        theta, omega, _ = motion
        v = chain.velocities(y[3:5], theta, omega)
        force = point_drag(chain.axis_headings(theta), v, lambda_t, lambda_n)
        return sigma, rate, acc, motion, v, force

    def rhs(t, y):
        sigma, rate, acc, motion, v, force = loads(t, y)
        torque = np.zeros(chain.n_elements)
        u = chain.realising_torque(motion, acc, force, torque)
        powers = (u @ rate, np.sum(force * v))
        return np.concatenate((chain.prescribed_rhs(y[:6], sigma, rate, force, torque), powers))

    run = solve_ivp(rhs, (0, 2), np.zeros(8), rtol=1e-10, atol=1e-12)

    def energy(t, y):
        _, _, _, (theta, omega, _), v, _ = loads(t, y)
        return 0.5 * np.sum(chain.mass * np.sum(v * v, axis=1)) + 0.5 * chain.inertia @ omega**2

    change = energy(2.0, run.y[:, -1]) - energy(0.0, run.y[:, 0])
    actuation, drag = run.y[6:, -1]
    assert np.hypot(*run.y[3:5, -1]) > 1e-3 and actuation > 1e-2 and drag < -1e-2  # it swims and works
    assert abs(actuation + drag - change) < 1e-7 * actuation


def test_appendage_inertia_is_a_flat_plate():
    np.testing.assert_allclose(appendage_inertia([0.2], [0.3], [0.1]), [0.2 * (0.09 + 0.01) / 12])


@pytest.mark.parametrize("carriers, message", [((0,), "links 1..3"), ((2, 1), "increasing"), ((2, 2), "once")])
def test_bad_carriers_are_refused(carriers, message):
    with pytest.raises(ValueError, match=message):
        ParapodialChain(
            LINK_MASS,
            LINK_LENGTH,
            link_inertia(LINK_MASS, LINK_LENGTH, 0),
            LINK_WIDTH,
            carriers,
            np.zeros(2 * len(carriers)),
            np.zeros(2 * len(carriers)),
            np.zeros(2 * len(carriers)),
        )


def test_stroke_rates_are_time_derivatives_and_the_sides_mirror():
    h = 1e-5
    for t in np.linspace(0, 2, 9):
        at = [stroke_motion(2 * np.pi * 1.3 * s, (2, 5), 0.4, 1.3, -0.8, 0.6) for s in (t - h, t, t + h)]
        (a_m, r_m, _), (a_0, r_0, acc), (a_p, r_p, _) = at
        np.testing.assert_allclose(r_0, (a_p - a_m) / (2 * h), atol=1e-8 * 2 * np.pi * 1.3)
        np.testing.assert_allclose(acc, (r_p - r_m) / (2 * h), atol=1e-7 * (2 * np.pi * 1.3) ** 2)
        np.testing.assert_allclose(a_0[1::2], -a_0[::2], atol=0)  # right = -left
        np.testing.assert_allclose(a_0[::2], 0.4 * np.sin(2 * np.pi * 1.3 * t + np.array([2, 5]) * -0.8 + 0.6))


@pytest.fixture(scope="module")
def parapodial_fmus(fmu_dir):
    return {kind: build_fmu(FmuSpec(kind, 3, parapodia=(1, 3)), fmu_dir) for kind in ("body_chain", "gait")}


def test_parapodial_fmus_are_valid_and_declare_their_feedthrough(parapodial_fmus):
    for path in parapodial_fmus.values():
        assert validate_fmu(str(path)) == [], path.name
    assert parapodial_fmus["body_chain"].name == "BodyChain3PrescribedP1_3.fmu"
    md = read_model_description(str(parapodial_fmus["body_chain"]))
    deps = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}
    angles = {f"joint[{i}].angle_ref" for i in (1, 2)} | {f"parapodium[{k}].angle_ref" for k in range(1, 5)}
    assert deps["link[2].x"] == angles and deps["parapodium[3].theta"] == angles  # appendages move the COM
    assert deps["parapodium[4].angle"] == {"parapodium[4].angle_ref"}
    assert {"parapodium[2].fx", "link[1].fy", "parapodium[1].acceleration_ref"} <= deps["parapodium[1].joint_torque"]
    gait = {
        u.variable.name: {d.name for d in (u.dependencies or [])}
        for u in read_model_description(str(parapodial_fmus["gait"])).outputs
    }
    assert gait["parapodium[2].angle"] == {"stroke_amplitude_in"}
    assert gait["parapodium[2].rate"] == {"stroke_amplitude_in", "frequency_in"}


@pytest.mark.parametrize(
    "spec, message",
    [
        (dict(kind="body_chain", n_links=3, actuation="torque", parapodia=(1,)), "prescribed joint motion only"),
        (dict(kind="drag_model", n_links=3, parapodia=(1,)), "has no parapodia"),
        (dict(kind="gait", n_links=3, parapodia=(4,)), "links 1..3"),
    ],
)
def test_bad_parapodial_specs_are_refused(spec, message):
    with pytest.raises(BuildError, match=message):
        FmuSpec(**spec)


def test_mass_matrix_and_energy_agree_with_the_elements(free_run):
    """H (as a matrix and as a product) gives the kinetic energy summed element by element."""
    chain, run = free_run
    y = run.sol(1.7)
    sigma, rate, _ = shape(1.7)
    theta, omega, e = chain.prescribed_rates(y[2], y[5], sigma, rate)
    h = chain.mass_matrix(theta)
    np.testing.assert_allclose(h, h.T, atol=1e-18)
    np.testing.assert_allclose(h @ omega, chain.mass_matrix_product(e, omega), atol=1e-15)
    v = chain.velocities(y[3:5], theta, omega)
    by_element = 0.5 * np.sum(chain.mass * np.sum(v * v, axis=1)) + 0.5 * chain.inertia @ omega**2
    np.testing.assert_allclose(chain.energy(y[3:5], theta, omega), by_element, rtol=1e-12)
