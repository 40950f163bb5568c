"""FMI adapter for the fluid drag of :mod:`fmus.drag_model.forces` (eq. 1).

Stateless: every output is direct feedthrough of the link poses and velocities. The
coefficients are ``lambda_t`` and ``lambda_n`` for all links, scaled per link by
``link[i].scale_t`` and ``link[i].scale_n`` (:mod:`.fluid`).
"""

from __future__ import annotations

import numpy as np

from ..slave import ArraySlave
from ..units import LINK_UNITS
from .fluid import FluidDrag

POSE_INPUTS = ("theta", "vx", "vy", "omega")


class DragModelSlave(FluidDrag, ArraySlave):
    n_links: int = 7
    description = "Resistive fluid drag on each link (SIMUUN force model, report eq. 1)"

    def declare_variables(self) -> None:
        n, d = self.n_links, self.declare
        self.declare_drag()
        for i in range(1, n + 1):
            for q in POSE_INPUTS:
                d(f"link[{i}].{q}", "input", 0.0, f"link {q} (world frame)", unit=LINK_UNITS[q])
        for i in range(1, n + 1):   # each link's drag follows from its own motion
            pose = [f"link[{i}].{q}" for q in POSE_INPUTS]
            d(f"link[{i}].fx", "output", 0.0, "drag force x at the link centre (N)", unit="N", depends_on=pose)
            d(f"link[{i}].fy", "output", 0.0, "drag force y at the link centre (N)", unit="N", depends_on=pose)
            d(f"link[{i}].torque", "output", 0.0, "drag torque about the link centre (N m)", unit="N.m",
              depends_on=pose)
        links = range(1, n + 1)
        self._vr_pose = self.vrs([f"link[{i}].{q}" for i in links for q in POSE_INPUTS])
        self._vr_out = self.vrs([f"link[{i}].{q}" for i in links for q in ("fx", "fy", "torque")])

    def start(self) -> None:
        self.check_drag()

    def advance(self, t: float, h: float) -> None:
        pass  # no state

    def compute_outputs(self) -> None:
        pose = self.real[self._vr_pose].reshape(-1, 4)
        force, torque = self.drag(pose[:, 0], pose[:, 1:3], pose[:, 3])
        self.publish(self._vr_out, np.column_stack((force, torque)).ravel())
