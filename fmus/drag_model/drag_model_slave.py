"""FMI adapter for the fluid drag of :mod:`fmus.drag_model.forces` (eq. 1).

Stateless: every output is direct feedthrough of the link poses and velocities. The
coefficients are ``lambda_t`` and ``lambda_n`` for all links, scaled per link by
``link[i].scale_t`` and ``link[i].scale_n``.
"""

from __future__ import annotations

import numpy as np

from ..slave import ArraySlave
from .forces import distributed_drag, point_drag


class DragModelSlave(ArraySlave):
    n_links: int = 7
    description = "Resistive fluid drag on each link (SIMUUN force model, report eq. 1)"

    def declare_variables(self) -> None:
        n, d = self.n_links, self.declare
        d("lambda_t", "parameter", 1.0, "tangential drag coefficient lambda_T (kg/m)", tunable=True, unit="kg/m")
        d("lambda_n", "parameter", 10.0, "normal drag coefficient lambda_N (kg/m)", tunable=True, unit="kg/m")
        d("distributed", "parameter", False, "integrate the drag along each link (adds a torque)")
        for i in range(1, n + 1):
            d(f"link[{i}].scale_t", "parameter", 1.0, "factor on lambda_t for this link", tunable=True, unit="1")
            d(f"link[{i}].scale_n", "parameter", 1.0, "factor on lambda_n for this link", tunable=True, unit="1")
            d(f"link[{i}].length", "parameter", 0.1, "link length (m), for the distributed drag", unit="m")
        self._vr_pose, self._vr_out = self.declare_link_environment("drag")
        links = range(1, n + 1)
        self._vr_scale = self.vrs([f"link[{i}].scale_{q}" for q in ("t", "n") for i in links])
        self._vr_length = self.vrs([f"link[{i}].length" for i in links])

    def start(self) -> None:
        scales = self.real[self._vr_scale]
        lengths = self.real[self._vr_length]
        if not (self.value("lambda_t") >= 0 and self.value("lambda_n") >= 0 and np.all(scales >= 0)):
            raise ValueError("drag coefficients and their per-link factors must be non-negative")
        if np.any(~(lengths > 0)):
            raise ValueError(f"link lengths must be positive, got {lengths}")

    def advance(self, t: float, h: float) -> None:
        pass  # no state

    def compute_outputs(self) -> None:
        pose = self.real[self._vr_pose].reshape(-1, 4)
        scale_t, scale_n = self.real[self._vr_scale].reshape(2, -1)
        lambda_t = self.real[self._vr["lambda_t"]] * scale_t
        lambda_n = self.real[self._vr["lambda_n"]] * scale_n
        heading, velocity, omega = pose[:, 0], pose[:, 1:3], pose[:, 3]
        if self.value("distributed"):
            force, torque = distributed_drag(heading, velocity, omega, self.real[self._vr_length],
                                             lambda_t, lambda_n)
        else:
            force, torque = point_drag(heading, velocity, lambda_t, lambda_n), np.zeros(len(heading))
        self.publish(self._vr_out, np.column_stack((force, torque)).ravel())
