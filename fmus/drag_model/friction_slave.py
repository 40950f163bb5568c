"""FMI adapter for the ground friction of :mod:`fmus.drag_model.friction` (report 2.2).

The same link inputs and force outputs as the fluid drag's adapter, so a system swaps one
environment for the other. Stateless: every output is direct feedthrough of the link's
motion. The friction is stiff (slope ``W muS / v_eps`` near rest): held over a
communication step it needs steps below ``2 m / (W muS / v_eps)`` (0.4 ms for a 0.1 kg
link under the defaults); a body evaluating it itself (its ``environment`` ``friction``) does not.
"""

from __future__ import annotations

import numpy as np

from ..slave import ArraySlave
from .friction import PARAMETERS, GroundFriction


class FrictionSlave(ArraySlave):
    n_links: int = 7
    description = "Ground friction on each link: direction-dependent Coulomb, Stribeck stiction, viscous (report 2.2)"

    def declare_variables(self) -> None:
        d = self.declare
        for name, start, unit, meaning in PARAMETERS:
            d(name, "parameter", start, meaning, tunable=True, unit=unit)
        for i in range(1, self.n_links + 1):
            d(
                f"link[{i}].mass",
                "parameter",
                0.1,
                "link mass (kg), whose weight m g is the normal load",
                tunable=True,
                unit="kg",
            )
        self._vr_pose, self._vr_out = self.declare_link_environment("friction")
        self._vr_mass = self.vrs([f"link[{i}].mass" for i in range(1, self.n_links + 1)])
        self._vr_law = self.vrs([name for name, *_ in PARAMETERS])
        self._law_of: tuple[tuple[float, ...], GroundFriction] | None = None

    def _law(self) -> GroundFriction:
        """The law of the coefficients now (tunable: rebuilt when one changed)."""
        values = tuple(self.real[self._vr_law].tolist())
        if self._law_of is None or self._law_of[0] != values:
            self._law_of = values, GroundFriction(**dict(zip((name for name, *_ in PARAMETERS), values)))
        return self._law_of[1]

    def start(self) -> None:
        self._law()  # refuses bad coefficients by name
        if np.any(~(self.real[self._vr_mass] > 0)):
            raise ValueError(f"link masses must be positive, got {self.real[self._vr_mass]}")

    def advance(self, t: float, h: float) -> None:
        pass  # no state

    def compute_outputs(self) -> None:
        pose = self.real[self._vr_pose].reshape(-1, 4)
        force = self._law().forces(pose[:, 0], pose[:, 1:3], self.real[self._vr_mass])
        self.publish(self._vr_out, np.column_stack((force, np.zeros(len(force)))).ravel())
