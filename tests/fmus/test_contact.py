"""Solid walls: the penalty contact of :mod:`fmus.drag_model.contact`, checked against
forces worked out by hand, the far-side rule, and its stability held over a step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.drag_model.contact import WallContact, continued_ends, coupling_spectral_radius, segment_gaps

K, C, MU, H = 1.0e4, 10.0, 0.3, 0.01
WIDTH, LENGTH, MASS = 0.04, 0.1, 0.1
WALL = np.array([[-1.0, 0.0], [1.0, 0.0]])  # the x axis, the body above it


def _contact(walls=(WALL,), n=1, fraction=1.0) -> WallContact:
    walls = [np.asarray(w, dtype=float) for w in walls]
    segments = np.vstack([np.hstack((w[:-1], w[1:])) for w in walls])
    return WallContact(segments, continued_ends(walls), [LENGTH] * n, [WIDTH] * n, K, C, MU, MASS, fraction)


def _rod_mass(arm_across: float) -> float:
    """The mass a free thin rod (MASS, LENGTH) offers a push whose line passes ``arm_across``
    from its centre: from F = m a + the torque F d spinning it, I = m l^2 / 12."""
    return 1.0 / (1.0 / MASS + arm_across**2 / (MASS * LENGTH**2 / 12))


def _push(depth: float, rate: float, m: float) -> float:
    """The implicit penalty of the module's docstring, worked out for one contact."""
    return max(0.0, (K * (depth + H * rate) + C * rate) / (1 + (H * C + H * H * K) / m))


def test_segment_gaps_by_hand():
    a = np.array([[0.0, 1.0, 2.0, 1.0], [0.0, -1.0, 2.0, 1.0]])
    b = np.array([[1.0, 0.0, 1.0, 0.5], [3.0, 0.0, 4.0, 0.0]])
    np.testing.assert_allclose(segment_gaps(a, b), [0.5, math.sqrt(2)], atol=1e-12)
    np.testing.assert_allclose(segment_gaps(a, b[::-1]), [math.sqrt(2), 0.0], atol=1e-12)  # crossing


def test_a_link_lying_on_a_wall_is_pushed_straight_out_at_both_ends():
    """Lying along the wall, overlapping it by 5 mm and at rest: a push at each end, each
    worked with half the mass the rod offers there (a quarter of its mass), no torque and
    no friction."""
    contact = _contact(fraction=0.5)
    depth = 0.005
    c = contact.forces([0.0], [WIDTH / 2 - depth], [0.0], [0.0], [0.0], [0.0], H)
    assert c.count[0] == 2 and c.depth[0] == pytest.approx(depth)
    assert _rod_mass(LENGTH / 2) == pytest.approx(MASS / 4)
    np.testing.assert_allclose(c.force[0], [0.0, 2 * _push(depth, 0.0, 0.5 * 0.5 * MASS / 4)], rtol=1e-12, atol=1e-12)
    assert c.torque[0] == pytest.approx(0.0, abs=1e-12)


def test_a_tilted_link_touches_at_its_lower_end_with_a_moment_and_friction():
    """Tilted by 30 degrees, its lower end 4 mm into the wall, moving down and along it:
    the push follows the rate of penetration, the friction opposes the sliding and is
    bounded by mu F_N and by half the force that would stop it in a step (each with the mass
    the rod offers in its direction), and both act at
    the end, giving a moment about the centre."""
    contact = _contact()
    tilt, depth, vx, vy = math.radians(30), 0.004, 0.2, -0.05
    y = WIDTH / 2 - depth + 0.5 * LENGTH * math.sin(tilt)  # the tail end (lower) 4 mm in
    c = contact.forces([0.0], [y], [tilt], [vx], [vy], [0.0], H)
    assert c.count[0] == 1
    # the push's line passes the centre at the end's x, the friction's at its height
    push = _push(depth, -vy, _rod_mass(0.5 * LENGTH * math.cos(tilt)))
    grip = min(MU * push, 0.5 * _rod_mass(0.5 * LENGTH * math.sin(tilt) + WIDTH / 2) * abs(vx) / H)
    np.testing.assert_allclose(c.force[0], [-grip, push], rtol=1e-12)
    arm = np.array([-0.5 * LENGTH * math.cos(tilt), -0.5 * LENGTH * math.sin(tilt) - WIDTH / 2])
    assert c.torque[0] == pytest.approx(arm[0] * push - arm[1] * (-grip), rel=1e-12)


def test_a_free_link_feels_nothing_and_a_receding_one_is_not_pulled():
    contact = _contact()
    free = contact.forces([0.0], [0.5], [0.0], [0.0], [0.0], [0.0], H)
    assert free.count[0] == 0 and not free.force.any()
    # 1 mm in but leaving at 1 m/s: the damping would pull, the force is clipped at zero
    leaving = contact.forces([0.0], [WIDTH / 2 - 0.001], [0.0], [0.0], [1.0], [0.0], H)
    np.testing.assert_allclose(leaving.force, 0.0)


def test_a_link_past_the_wall_line_is_pushed_back_to_the_side_it_came_from():
    """Seen above the wall, then found with its centre 1 cm below the line (a step too long
    for the force to stop it): pushed up, from its deepest end, not on through."""
    contact = _contact()
    contact.remember([0.0], [0.1], [0.0])  # above, free
    c = contact.forces([0.0], [-0.01], [0.0], [0.0], [0.0], [0.0], H)
    assert c.force[0, 1] > 0 and c.depth[0] == pytest.approx(WIDTH / 2 + 0.01)
    # a link that started below the wall is pushed down instead
    below = _contact()
    below.remember([0.0], [-0.1], [0.0])
    assert below.forces([0.0], [0.01], [0.0], [0.0], [0.0], [0.0], H).force[0, 1] < 0


def test_the_joint_of_a_polyline_is_one_contact():
    """A link end on the joint of two collinear segments is pushed as by one segment."""
    joined = _contact(walls=([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]],))
    single = _contact()
    pose = ([0.05], [0.015], [0.3], [0.0], [0.0], [0.0], H)  # its tail end at about x = 0
    a, b = joined.forces(*pose), single.forces(*pose)
    assert a.count[0] == b.count[0] == 1
    np.testing.assert_allclose(a.force, b.force, rtol=1e-12, atol=1e-9)


def test_a_wall_end_poking_into_a_links_side_pushes_it_there():
    """The free end of a wall (0, 0)-(0, -1) just under the middle of a link lying across it."""
    contact = _contact(walls=([[0.0, -1.0], [0.0, 0.0]],))
    c = contact.forces([0.02], [WIDTH / 2 - 0.003], [0.0], [0.0], [0.0], [0.0], H)
    assert c.count[0] == 1
    push = _push(0.003, 0.0, _rod_mass(0.02))
    np.testing.assert_allclose(c.force[0], [0.0, push], rtol=1e-12, atol=1e-12)
    assert c.torque[0] == pytest.approx(-0.02 * push, rel=1e-12)


@pytest.mark.parametrize("mass_ratio", [1.0, 2.0, 7.0, 28.0])
def test_the_implicit_penalty_is_stable_held_over_a_step_where_the_plain_one_is_not(mass_ratio):
    """At the closed loop's step, for any mass at least m_c, with the force held or
    extrapolated linearly; the plain penalty k x + c v is unstable at the same k, c."""
    m_c = 0.025
    m = mass_ratio * m_c
    a, b = H * H * K / m, H * C / m
    for extrapolation in ("constant", "linear"):
        assert coupling_spectral_radius(a, b, mass_ratio, True, extrapolation) < 1.0
    assert coupling_spectral_radius(H * H * K / m_c, H * C / m_c, 1.0, False, "constant") > 1.0


def test_the_spectral_radius_is_that_of_a_mass_falling_on_the_wall():
    """An independent check of coupling_spectral_radius: a point-like link of mass m
    resting on the wall under a steady load, its force from WallContact held over each
    step and integrated exactly; the deviation from rest shrinks at the predicted rate."""
    m = MASS
    contact = _contact()  # m_c = 0.025 kg at each end, shared by the two
    load = -1.0  # N, pressing it into the wall
    y, v = WIDTH / 2 - 0.001, -0.1
    deviations = []
    for _ in range(300):
        contact.remember([0.0], [y], [0.0])
        f = contact.forces([0.0], [y], [0.0], [0.0], [v], [0.0], H).force[0, 1] + load
        y, v = y + v * H + 0.5 * f / m * H * H, v + f / m * H
        deviations.append((y, v))
    y_rest = deviations[-1][0]
    size = [math.hypot(y_ - y_rest, H * v_) for y_, v_ in deviations[50:150]]
    rate = (size[-1] / size[0]) ** (1 / (len(size) - 1))
    # lying flat it touches at both ends, each with half of m_c: as one contact of 2 k, 2 c and m_c
    predicted = coupling_spectral_radius(H * H * 2 * K / m, H * 2 * C / m, m / (MASS / 4), True, "constant")
    assert rate == pytest.approx(predicted, abs=0.01)
    # at rest the wall holds the load: the depth is what the effective stiffness gives
    k_eff = 2 * K / (1 + (H * C + H * H * K) / 0.0125)
    assert WIDTH / 2 - y_rest == pytest.approx(1.0 / k_eff, rel=1e-3)
