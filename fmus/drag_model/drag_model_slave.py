"""FMI adapter for the fluid drag of :mod:`fmus.drag_model.forces` (eq. 1).

Stateless: every output is direct feedthrough of the link poses and velocities. The
coefficients are ``lambda_t`` and ``lambda_n`` for all links, scaled per link by
``link[i].scale_t`` and ``link[i].scale_n`` (:mod:`.fluid`).
"""

from __future__ import annotations

import numpy as np

from ..slave import ArraySlave
from .fluid import FluidDrag


class DragModelSlave(FluidDrag, ArraySlave):
    n_links: int = 7
    description = "Resistive fluid drag on each link (SIMUUN force model, report eq. 1)"

    def declare_variables(self) -> None:
        self.declare_drag()
        self._vr_pose, self._vr_out = self.declare_link_environment("drag")

    def start(self) -> None:
        self.check_drag()

    def advance(self, t: float, h: float) -> None:
        pass  # no state

    def compute_outputs(self) -> None:
        pose = self.real[self._vr_pose].reshape(-1, 4)
        force, torque = self.drag(pose[:, 0], pose[:, 1:3], pose[:, 3])
        self.publish(self._vr_out, np.column_stack((force, torque)).ravel())
