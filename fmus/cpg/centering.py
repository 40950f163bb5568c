"""The centering behaviour (report section 5, eq. 4-5), inspired by bees flying through gaps.

With M sensor pairs reading ``d_L,j`` (left) and ``d_R,j`` (right), eq. 5::

    S = 1 / sum_j q_j d_L,j  -  1 / sum_j q_j d_R,j

is positive when the left wall is the nearer (in 1/m for distances in metres). Eq. 4
turns it into the CPG's tonic drives::

    I_L = 1 - k S,    I_R = 1 + k S,    k > 0

so a nearer left wall drives the right side harder, and our CPG swimmer turns towards
the side driven harder (``tests/test_cpg_swimming.py``): away from the nearer wall.

The explicit gait (eq. 3) steers through its offset psi instead. Its sign was measured
(``tests/test_centering.py``): for the smooth 7-link body swimming head first (the wave
running head to tail, ``phase_lag < 0``), psi > 0 (mean joint angle < 0, the body bent
concave to the left, as by stronger left muscles) turns it counter-clockwise, to the
left. The second law is therefore::

    psi = -k_psi (S + tau_psi dS/dt),   |psi| <= psi_max,   k_psi > 0

again turning away from the nearer wall. (A body swimming tail first, ``phase_lag > 0``,
turns the other way for the same psi and would need ``k_psi < 0``.) The report states
no such law; what ours adds, and why:

* psi sets the heading's rate of turn, so the offset from the midline is (about) the
  double integral of psi: ``psi = -k_psi S`` alone leaves the swimmer oscillating
  between the walls, undamped. The derivative term, with ``tau_psi`` of a few seconds,
  damps it.
* At A = 30 degrees the head yaws by about +/-50 degrees each period, and the readings
  with it (the 45 degree rays point now almost along a wall, now almost at it), so S is
  averaged over one period of the wave (:class:`MovingAverage`), and dS/dt is taken
  between two such means one period apart (:class:`WindowRate`), not from one step to
  the next. psi bends the whole body at once (its effect on the head's heading is
  immediate), and a step-to-step rate feeds that straight back: at k_psi tau_psi above
  about 0.05 rad s m the loop rings with a period of about 4 s.
* Both terms are known only after two periods; until then psi is 0, and it then fades
  in linearly (over ``fade_in`` in :mod:`.centering_slave`): a partial window's mean
  moves with the phase of the head's yaw, and a sudden psi swings the tail (0.7 m
  behind the head) towards the wall as the body turns away from it.

Two safeguards the report does not state: each weighted sum is floored at ``d_min`` (a
reading of zero would divide by zero), and ``|k S|`` is limited to ``limit`` (1 keeps
both tonic drives within [0, 2]; a negative drive means nothing to a neuron).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

D_MIN = 1e-3  # m


def distance_metric(d_left: ArrayLike, d_right: ArrayLike, q: ArrayLike, d_min: float = D_MIN) -> float:
    """Eq. 5: S = 1/sum q_j d_L,j - 1/sum q_j d_R,j (1/m)."""
    q = np.asarray(q, dtype=float)
    left = max(float(np.dot(q, np.asarray(d_left, dtype=float))), d_min)
    right = max(float(np.dot(q, np.asarray(d_right, dtype=float))), d_min)
    return 1.0 / left - 1.0 / right


def tonic_inputs(s: float, k: float, limit: float = 1.0, drive: float = 1.0) -> tuple[float, float]:
    """Eq. 4: I_L = drive - k S, I_R = drive + k S, with |k S| <= limit."""
    u = float(np.clip(k * s, -limit, limit))
    return drive - u, drive + u


def offset_law(s: float, s_rate: float, k_psi: float, tau: float, psi_max: float) -> float:
    """The explicit gait's steering: psi = -k_psi (S + tau dS/dt) (rad), |psi| <= psi_max."""
    return float(np.clip(-k_psi * (s + tau * s_rate), -psi_max, psi_max))


class MovingAverage:
    """Mean of a sampled signal over the last ``window`` seconds.

    Each sample is held over the step that follows it, so the mean weights it with that
    step's length; a window of 0 passes the latest sample through. Averaging over one
    period of the body wave removes the swing the head's yaw gives the readings.
    """

    def __init__(self, window: float):
        self.window = float(window)
        self.samples: list[tuple[float, float]] = []  # (held for h seconds, value), newest last

    @property
    def full(self) -> bool:
        """Whether the samples held span the whole window (always, for a window of 0)."""
        if self.window <= 0:
            return bool(self.samples)
        return sum(h for h, _ in self.samples) >= self.window * (1 - 1e-9)

    def add(self, value: float, h: float) -> float:
        self.samples.append((float(h), float(value)))
        if self.window <= 0:
            self.samples = self.samples[-1:]
            return float(value)
        total, weighted, keep = 0.0, 0.0, 0
        for h_k, v_k in reversed(self.samples):
            w = min(h_k, self.window - total)
            if w <= 0:
                break
            total += w
            weighted += w * v_k
            keep += 1
        self.samples = self.samples[-keep:]
        return weighted / total if total > 0 else float(value)


class WindowRate:
    """Rate of a sampled signal over the last ``window`` seconds, (x(t) - x(t - window)) / window.

    Each sample is held over the step that follows it, as in :class:`MovingAverage`; the
    rate is None until the samples span the window. A window of 0 gives the one-step
    difference. Applied to S averaged over one wave period, this differences two periods'
    means a period apart: a reading moves the rate by h / window**2 instead of 1 / window,
    so the rate does not pass on the quick swing the offset psi itself gives the head's
    heading (psi bends the whole body at once).
    """

    def __init__(self, window: float):
        self.window = float(window)
        self.samples: list[tuple[float, float]] = []  # (held for h seconds, value), newest last

    def add(self, value: float, h: float) -> float | None:
        rate, age = None, 0.0
        for k in range(len(self.samples) - 1, -1, -1):
            age += self.samples[k][0]
            if age >= self.window * (1 - 1e-9) and age > 0:
                rate = (float(value) - self.samples[k][1]) / age
                self.samples = self.samples[k:]
                break
        self.samples.append((float(h), float(value)))
        return rate
