"""Coupling numerics of the master: input prediction and fixed-point acceleration.

FMI 2.0 Co-Simulation holds an input constant over a communication step. Holding the
value at the start of the step lags the coupling by half a step (first order). Holding
instead the mean over the step of a polynomial extrapolated from past communication
points cancels that lag (:class:`Extrapolator`): linear extrapolation gives second
order. No held value can do better, because a state driven through a double integral
feels the input's shape within the step; quadratic extrapolation still shrinks the
error constant.

Strong coupling repeats a step from saved FMU states until the coupled values agree.
The plain fixed-point iteration ``x <- H(x)`` may converge slowly or diverge on stiff
coupling; :class:`Relaxation` damps it and :class:`IQNILS` (interface quasi-Newton with
inverse Jacobian from a least-squares model, Degroote et al. 2009, equivalent to
Anderson mixing) builds a secant model of the inverse Jacobian from the iterates.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

EXTRAPOLATIONS = {"constant": 0, "linear": 1, "quadratic": 2}


class Extrapolator:
    """Predicts coupled values over the next step from the last accepted points.

    The extrapolating polynomial through the last ``order + 1`` points is linear in
    their values, so a prediction is one product of the stored values with weights
    that depend on the times alone (its Lagrange form, computed on Python floats). The
    weights are kept for the spacings met: fixed steps meet a dozen or two, the same to
    the bit, over a whole run."""

    _KEPT_WEIGHTS = 256  # spacings remembered; adaptive steps meet new ones all the time

    def __init__(self, order: int):
        self.order = order
        self.times: list[float] = []  # newest first
        self.values = np.empty((order + 1, 0))  # row k: the values at times[k]
        self._weights_for: dict[tuple[tuple[float, ...], float, bool], NDArray[np.float64]] = {}

    def push(self, t: float, values: NDArray[np.float64]) -> None:
        # a rolled-back step or a re-initialisation at the same time replaces the point
        stale = 0
        while stale < len(self.times) and self.times[stale] >= t:
            stale += 1
        if stale:
            del self.times[:stale]
            self.values[: len(self.times)] = self.values[stale : stale + len(self.times)]
        if self.values.shape[1] != len(values):
            self.values = np.empty((self.order + 1, len(values)))
            self.times.clear()
        kept = min(len(self.times), self.order)
        if kept:
            self.values[1 : kept + 1] = self.values[:kept]
        self.values[0] = values
        self.times[kept:] = []
        self.times.insert(0, t)

    @property
    def latest(self) -> NDArray[np.float64]:
        """The values at the newest point."""
        latest: NDArray[np.float64] = self.values[0]
        return latest

    def _weights(self, h: float, mean: bool) -> NDArray[np.float64]:
        """Weight of each stored point in the polynomial's value at ``t_k + h`` or, with
        ``mean``, in its mean over ``[t_k, t_k + h]``."""
        s = tuple(t - self.times[0] for t in self.times)  # times after the newest point
        key = (s, h, mean)
        weights = self._weights_for.get(key)
        if weights is None:
            if len(self._weights_for) >= self._KEPT_WEIGHTS:
                self._weights_for.clear()
            weights = self._weights_for[key] = np.array(self._lagrange_weights(s, h, mean))
        return weights

    @staticmethod
    def _lagrange_weights(s: tuple[float, ...], h: float, mean: bool) -> list[float]:
        weights = []
        for j, sj in enumerate(s):
            coefficients = [1.0]  # of the Lagrange basis polynomial in powers of (t - t_k)
            for i, si in enumerate(s):
                if i != j:
                    scaled = [c / (sj - si) for c in coefficients]
                    coefficients = [a - si * b for a, b in zip([0.0] + scaled, scaled + [0.0])]
            weights.append(sum(c * h**p / ((p + 1) if mean else 1) for p, c in enumerate(coefficients)))
        return weights

    def mean(self, h: float) -> NDArray[np.float64]:
        """Mean over ``[t_k, t_k + h]`` of the extrapolating polynomial (the held value)."""
        mean: NDArray[np.float64] = np.dot(self._weights(h, mean=True), self.values[: len(self.times)])
        return mean

    def at(self, h: float) -> NDArray[np.float64]:
        """The extrapolating polynomial at ``t_k + h``: the prediction the step is checked against."""
        value: NDArray[np.float64] = np.dot(self._weights(h, mean=False), self.values[: len(self.times)])
        return value

    @property
    def reached_order(self) -> int:
        return max(len(self.times) - 1, 0)


class Relaxation:
    """``x <- x + omega (H(x) - x)``."""

    def __init__(self, omega: float = 0.5):
        if not 0 < omega <= 1:
            raise ValueError(f"relaxation factor must be in (0, 1], got {omega}")
        self.omega = omega

    def reset(self) -> None:
        pass

    def update(self, x: NDArray[np.float64], hx: NDArray[np.float64]) -> NDArray[np.float64]:
        return x + self.omega * (hx - x)


class IQNILS:
    """IQN-ILS: ``x <- H(x) + W c`` with ``c`` the least-squares solution of ``V c = -r``,
    where the columns of ``V`` and ``W`` are differences of residuals ``r = H(x) - x``
    and of ``H(x)`` over this step's iterations. The first update is relaxed."""

    def __init__(self, omega: float = 0.5, columns: int = 20):
        self.omega, self.columns = omega, columns
        self.reset()

    def reset(self) -> None:
        self._r: list[NDArray[np.float64]] = []
        self._hx: list[NDArray[np.float64]] = []

    def update(self, x: NDArray[np.float64], hx: NDArray[np.float64]) -> NDArray[np.float64]:
        r = hx - x
        self._r.append(r)
        self._hx.append(hx)
        if len(self._r) == 1:
            return x + self.omega * r
        self._r, self._hx = self._r[-self.columns - 1 :], self._hx[-self.columns - 1 :]
        v = np.column_stack([self._r[-1] - ri for ri in self._r[:-1]])
        w = np.column_stack([self._hx[-1] - hi for hi in self._hx[:-1]])
        c, *_ = np.linalg.lstsq(v, -r, rcond=None)
        return hx + w @ c


ACCELERATIONS = {"relaxation": Relaxation, "iqn-ils": IQNILS}


def scaled_norm(residual: NDArray[np.float64], reference: NDArray[np.float64], rtol: float, atol: float) -> float:
    """Largest residual relative to ``atol + rtol |reference|`` (<= 1 means converged)."""
    if residual.size == 0:
        return 0.0
    return float(np.max(np.abs(residual) / (atol + rtol * np.abs(reference))))
