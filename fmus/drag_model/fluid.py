"""The fluid drag's FMI variables, shared by the adapters that apply eq. 1 (the drag model
alone, and the environment of drag and wall contact): coefficients ``lambda_t`` and
``lambda_n`` for all links, scaled per link by ``link[i].scale_t`` and ``link[i].scale_n``,
and the choice of the centre-point or the distributed form (:mod:`.forces`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .forces import distributed_drag, point_drag


class FluidDrag:
    """Mixin for an :class:`~fmus.slave.ArraySlave` with ``n_links`` links."""

    def declare_drag(self) -> None:
        n, d = self.n_links, self.declare
        d("lambda_t", "parameter", 1.0, "tangential drag coefficient lambda_T (kg/m)", tunable=True, unit="kg/m")
        d("lambda_n", "parameter", 10.0, "normal drag coefficient lambda_N (kg/m)", tunable=True, unit="kg/m")
        d("distributed", "parameter", False, "integrate the drag along each link (adds a torque)")
        for i in range(1, n + 1):
            d(f"link[{i}].scale_t", "parameter", 1.0, "factor on lambda_t for this link", tunable=True, unit="1")
            d(f"link[{i}].scale_n", "parameter", 1.0, "factor on lambda_n for this link", tunable=True, unit="1")
            d(f"link[{i}].length", "parameter", 0.1, "link length (m), for the distributed drag", unit="m")
        links = range(1, n + 1)
        self._vr_scale = self.vrs([f"link[{i}].scale_{q}" for q in ("t", "n") for i in links])
        self._vr_length = self.vrs([f"link[{i}].length" for i in links])

    def check_drag(self) -> None:
        scales = self.real[self._vr_scale]
        lengths = self.real[self._vr_length]
        if not (self.value("lambda_t") >= 0 and self.value("lambda_n") >= 0 and np.all(scales >= 0)):
            raise ValueError("drag coefficients and their per-link factors must be non-negative")
        if np.any(~(lengths > 0)):
            raise ValueError(f"link lengths must be positive, got {lengths}")

    def drag(self, heading: NDArray, velocity: NDArray, omega: NDArray) -> tuple[NDArray, NDArray]:
        """Eq. 1 on every link: world-frame forces (N, 2) and torques (N,)."""
        scale_t, scale_n = self.real[self._vr_scale].reshape(2, -1)
        lambda_t = self.real[self._vr["lambda_t"]] * scale_t
        lambda_n = self.real[self._vr["lambda_n"]] * scale_n
        if self.value("distributed"):
            return distributed_drag(heading, velocity, omega, self.real[self._vr_length], lambda_t, lambda_n)
        return point_drag(heading, velocity, lambda_t, lambda_n), np.zeros(len(heading))
