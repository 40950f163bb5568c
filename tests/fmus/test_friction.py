"""The ground friction law of SPEC "Crawling friction" (fmus/drag_model/friction.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.drag_model.friction import GroundFriction

MASS = 0.1
W = MASS * 9.81


def _along(law: GroundFriction, v_t: float = 0.0, v_n: float = 0.0, heading: float = 0.0) -> tuple[float, float]:
    """(F_T, F_N) on one link of MASS with this heading moving at v_T e + v_N n."""
    e, n = np.array([math.cos(heading), math.sin(heading)]), np.array([-math.sin(heading), math.cos(heading)])
    f = law.forces(np.array([heading]), (v_t * e + v_n * n)[None, :], [MASS])[0]
    return float(f @ e), float(f @ n)


def test_the_force_opposes_the_motion_in_every_direction():
    law = GroundFriction()
    rng = np.random.default_rng(1)
    heading = rng.uniform(-math.pi, math.pi, 200)
    velocity = rng.normal(scale=0.02, size=(200, 2))
    force = law.forces(heading, velocity, np.full(200, MASS))
    assert np.all(np.einsum("ij,ij->i", force, velocity) < 0)


def test_far_above_the_stribeck_velocity_it_is_coulomb_friction_w_mu():
    law = GroundFriction()
    assert _along(law, v_t=0.5) == pytest.approx((-W * 0.1, 0.0), abs=1e-12)  # head-first: muC_T+
    assert _along(law, v_t=-0.5) == pytest.approx((+W * 0.2, 0.0), abs=1e-12)  # tail-first: muC_T-
    assert _along(law, v_n=0.5)[1] == pytest.approx(-W * 0.4, abs=1e-12)
    assert _along(law, v_n=-0.5)[1] == pytest.approx(+W * 0.4, abs=1e-12)
    assert _along(GroundFriction(gravity=1.62), v_n=0.5)[1] == pytest.approx(-MASS * 1.62 * 0.4, abs=1e-12)


def test_at_rest_no_force_and_the_slope_is_w_mu_s_over_v_eps():
    law = GroundFriction()
    assert _along(law) == (0.0, 0.0)
    dv = 1e-8
    slope_n = (_along(law, v_n=dv)[1] - _along(law, v_n=-dv)[1]) / (2 * dv)
    assert slope_n == pytest.approx(-W * 0.4 * 1.3 / 0.001, rel=1e-6)
    # tangentially the slope differs on the two sides of v_T = 0
    assert _along(law, v_t=dv)[0] / dv == pytest.approx(-W * 0.1 * 1.3 / 0.001, rel=1e-6)
    assert _along(law, v_t=-dv)[0] / -dv == pytest.approx(-W * 0.2 * 1.3 / 0.001, rel=1e-6)


def test_stiction_peaks_near_w_mu_s_just_above_v_eps_then_falls_to_coulomb():
    law = GroundFriction()
    v = np.linspace(1e-5, 0.05, 5000)
    f_n = np.array([-_along(law, v_n=x)[1] for x in v])
    peak = int(np.argmax(f_n))
    assert W * 0.4 < f_n[peak] <= W * 0.4 * 1.3
    assert f_n[peak] > W * 0.4 * 1.25  # within a few % of the stiction level
    assert 1e-3 < v[peak] < 1e-2  # between v_eps and v_S
    assert f_n[-1] == pytest.approx(W * 0.4, rel=1e-3)
    # without stiction the force only rises towards Coulomb
    flat = np.array([-_along(GroundFriction(stiction_ratio=1.0), v_n=x)[1] for x in v])
    assert np.all(np.diff(flat) >= 0) and flat[-1] == pytest.approx(W * 0.4, rel=1e-12)


def test_the_tangential_coefficient_follows_the_sign_of_v_t():
    law = GroundFriction()
    for speed in (1e-4, 2e-3, 0.03, 0.3):
        forward, backward = _along(law, v_t=speed)[0], _along(law, v_t=-speed)[0]
        assert forward / backward == pytest.approx(-0.1 / 0.2, rel=1e-12)
    swapped = GroundFriction(mu_t_forward=0.2, mu_t_backward=0.1)
    assert _along(swapped, v_t=0.3)[0] == pytest.approx(_along(law, v_t=-0.3)[0] * -1, rel=1e-12)


def test_the_law_turns_with_the_link_and_adds_the_viscous_part():
    law = GroundFriction(viscous_t=0.3, viscous_n=0.7)
    for heading in (0.0, 1.0, -2.5):
        assert _along(law, 0.004, -0.02, heading) == pytest.approx(_along(law, 0.004, -0.02), abs=1e-15)
    coulomb = GroundFriction()
    f_t, f_n = _along(law, 0.004, -0.02)
    g_t, g_n = _along(coulomb, 0.004, -0.02)
    assert (f_t - g_t, f_n - g_n) == pytest.approx((-0.3 * 0.004, 0.7 * 0.02), rel=1e-12)


@pytest.mark.parametrize(
    "field, value",
    [
        ("mu_n", -0.1),
        ("viscous_t", -1.0),
        ("stiction_ratio", math.nan),
        ("regularisation_velocity", 0.0),
        ("stribeck_velocity", -0.01),
    ],
)
def test_bad_coefficients_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        GroundFriction(**{field: value})


def test_the_element_law_is_the_array_law_and_its_slopes_are_its_derivatives():
    """GroundFriction.element (the grounded body's law, element by element) gives the same
    force as link_frame, and its closed-form slopes match central differences of that force,
    across stiction, the Stribeck fall and Coulomb sliding, on both sides of v_T = 0."""
    law = GroundFriction(viscous_t=0.3, viscous_n=0.1)
    load = law.normal_load([MASS])
    bt, bn, step = load.backward[0, 0], load.backward[0, 1], load.forward_step[0, 0]
    speeds = np.array([-0.2, -0.02, -0.004, -0.0008, -1e-4, 2e-4, 0.0007, 0.003, 0.012, 0.05])
    for v_t in speeds:
        for v_n in speeds[::-1]:
            force, slope_t, slope_n = law.element(complex(v_t, v_n), bt, bn, step, slopes=True)
            assert law.element(complex(v_t, v_n), bt, bn, step) == (force, 0.0, 0.0)
            array = law.link_frame(np.array([[[v_t, v_n]]]), load)[0, 0]
            assert (force.real, force.imag) == pytest.approx(tuple(array), rel=1e-12, abs=1e-15)
            d = 1e-7 * max(abs(v_t), abs(v_n), 1e-3)
            ahead, behind = (
                law.link_frame(np.array([[[v_t, v_n]]]) + s * np.array([[[d, 0.0]], [[0.0, d]]]), load) for s in (1, -1)
            )
            slopes = (ahead - behind)[:, 0] / (2 * d)
            assert slope_t == pytest.approx(slopes[0, 0], rel=1e-5)
            assert slope_n == pytest.approx(slopes[1, 1], rel=1e-5)
