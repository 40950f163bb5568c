"""Explicit joint-angle control, eq. 3 of the report (section 3.2.1):

phi_i(t) = A_i sin(2 pi f t + i phi_lag) - psi,    i = 1 .. N-1
"""

from __future__ import annotations

import numpy as np
import pytest

from fmus.cpg.gait import joint_motion, wavelength


def motion_at(t, amplitude, frequency, lag, offset):
    return joint_motion(2 * np.pi * frequency * t, amplitude, frequency, lag, offset)


def test_values_at_known_phases():
    amp = np.array([0.1, 0.2, 0.3])
    # phase 0, lag pi/2: sin(pi/2), sin(pi), sin(3 pi/2) = 1, 0, -1
    angle, _, _ = joint_motion(0.0, amp, 1.0, np.pi / 2, 0.0)
    np.testing.assert_allclose(angle, [0.1, 0.0, -0.3], atol=1e-15)
    # phase pi/2: sin(pi), sin(3 pi/2), sin(2 pi) = 0, -1, 0
    angle, rate, acc = joint_motion(np.pi / 2, amp, 2.0, np.pi / 2, 0.05)
    np.testing.assert_allclose(angle, [-0.05, -0.25, -0.05], atol=1e-15)
    # where the sine is 0 the rate is extreme (A w cos), where it is +-1 the rate is 0
    w = 2 * np.pi * 2.0
    np.testing.assert_allclose(rate, [-0.1 * w, 0.0, 0.3 * w], atol=1e-14)
    np.testing.assert_allclose(acc, [0.0, 0.2 * w**2, 0.0], atol=1e-12)
    # a scalar-like single joint
    angle, _, _ = joint_motion(np.pi / 6 - 0.4, [2.0], 1.0, 0.4, 0.0)
    np.testing.assert_allclose(angle, [1.0], atol=1e-15)  # 2 sin(pi/6)


@pytest.mark.parametrize("frequency, lag, offset", [(1.0, 2 * np.pi / 7, 0.0), (2.3, -0.7, 0.2), (0.4, 1.9, -0.1)])
def test_rate_and_acceleration_are_time_derivatives(frequency, lag, offset):
    amp = np.radians([30, 20, 45, 10, 60])
    h = 1e-5
    for t in np.linspace(0, 3, 13):
        a_m, r_m, _ = motion_at(t - h, amp, frequency, lag, offset)
        a_0, r_0, acc = motion_at(t, amp, frequency, lag, offset)
        a_p, r_p, _ = motion_at(t + h, amp, frequency, lag, offset)
        scale = 2 * np.pi * frequency
        np.testing.assert_allclose(r_0, (a_p - a_m) / (2 * h), atol=1e-8 * scale)
        np.testing.assert_allclose(acc, (r_p - r_m) / (2 * h), atol=1e-7 * scale**2)
        np.testing.assert_allclose(acc, (a_p - 2 * a_0 + a_m) / h**2, atol=1e-3 * scale**2)


def crest_times(lag, frequency=1.0, n_joints=6):
    """Time of the maximum of each joint angle within one period, on a fine grid."""
    t = np.linspace(0, 1 / frequency, 100_001)[:-1]
    angles, _, _ = joint_motion(2 * np.pi * frequency * t[:, None], np.full(n_joints, 0.5), frequency, lag, 0.0)
    return t[np.argmax(angles, axis=0)], 1 / frequency


@pytest.mark.parametrize("lag", [2 * np.pi / 7, 0.3, 1.5])
def test_wave_runs_from_tail_to_head_for_positive_lag(lag):
    """Report: the wave propagates from link N to link 1 for phi_lag > 0: joint i+1 (nearer
    the tail) reaches its crest before joint i, by phi_lag / (2 pi f)."""
    f = 1.3
    t_max, period = crest_times(lag, f)
    lead = np.mod(t_max[:-1] - t_max[1:], period)  # how long after joint i+1 joint i peaks
    np.testing.assert_allclose(lead, lag / (2 * np.pi * f), atol=2 * period / 100_000)
    assert np.all(lead < period / 2)


def test_negative_lag_reverses_the_wave():
    t_max, period = crest_times(-0.6)
    lead = np.mod(t_max[1:] - t_max[:-1], period)  # now joint i peaks first
    np.testing.assert_allclose(lead, 0.6 / (2 * np.pi), atol=2 * period / 100_000)


def test_offset_shifts_the_mean_by_minus_psi():
    amp = np.radians([30, 45, 10])
    t = np.linspace(0, 1, 4000, endpoint=False)[:, None]  # one whole period at f = 1
    for psi in (0.0, 0.2, -0.35):
        angles, rates, _ = joint_motion(2 * np.pi * t, amp, 1.0, 0.8, psi)
        np.testing.assert_allclose(angles.mean(axis=0), -psi, atol=1e-12)
        np.testing.assert_allclose((angles.max(axis=0) - angles.min(axis=0)) / 2, amp, rtol=1e-5)
        # the offset is constant: it does not move
        np.testing.assert_allclose(rates.mean(axis=0), 0.0, atol=1e-10)


def test_wavelength():
    # phi_lag = 2 pi / N puts one wave on N links
    assert wavelength(0.1, 2 * np.pi / 7) == pytest.approx(0.7)
    assert wavelength(0.1, -2 * np.pi / 7) == pytest.approx(0.7)
    assert wavelength(0.011, np.pi / 10) == pytest.approx(0.22)
    assert wavelength(0.1, 0.0) == float("inf")
    # the shape repeats after one wavelength: joints 2 pi / lag apart move together
    angles, _, _ = joint_motion(0.37, np.full(12, 0.4), 1.0, 2 * np.pi / 5, 0.0)
    np.testing.assert_allclose(angles[:-5], angles[5:], atol=1e-14)


@pytest.mark.parametrize("n_joints", [6, 7])
def test_parking_mirrors_and_rotation_turns_the_front_half_onto_the_rear(n_joints):
    """Parking: phi_{N-i} = phi_i (the rear half the front half's mirror image in the line
    across the middle); rotation: phi_{N-i} = -phi_i (the front half turned by 180 degrees),
    so an odd number of joints holds the middle one straight. Both keep eq. 3's offset and
    amplitude on each half, and the front half is eq. 3's wave."""
    amp = np.radians(np.linspace(20, 40, n_joints))
    amp = 0.5 * (amp + amp[::-1])  # the same amplitude on mirrored joints
    t = np.linspace(0, 1.3, 27)[:, None]
    front = slice(0, n_joints // 2)
    for psi in (0.0, 0.3):
        wave, wave_rate, _ = joint_motion(2 * np.pi * t, amp, 1.0, 0.9, psi)
        parking, parking_rate, _ = joint_motion(2 * np.pi * t, amp, 1.0, 0.9, psi, "parking")
        rotation, rotation_rate, rotation_acc = joint_motion(2 * np.pi * t, amp, 1.0, 0.9, psi, "rotation")
        np.testing.assert_allclose(parking, parking[:, ::-1], atol=1e-15)
        np.testing.assert_allclose(parking_rate, parking_rate[:, ::-1], atol=1e-15)
        np.testing.assert_allclose(rotation, -rotation[:, ::-1], atol=1e-15)
        np.testing.assert_allclose(rotation_rate, -rotation_rate[:, ::-1], atol=1e-15)
        for law in (parking, rotation):
            np.testing.assert_allclose(law[:, front], wave[:, front], atol=1e-15)
        if n_joints % 2:
            middle = n_joints // 2
            assert not rotation[:, middle].any() and not rotation_acc[:, middle].any()
            np.testing.assert_allclose(parking[:, middle], wave[:, middle], atol=1e-15)


def test_an_unknown_law_is_refused():
    with pytest.raises(ValueError, match="gait must be one of travelling, rotation, parking, got 'crab'"):
        joint_motion(0.0, [0.1, 0.2], 1.0, 0.5, 0.0, "crab")
