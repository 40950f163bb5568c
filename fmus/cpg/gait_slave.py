"""FMI adapter for the explicit gaits of :mod:`fmus.cpg.gait` (eq. 3 and its variations).

The parameter ``law`` chooses the gait (travelling, rotation or parking); the others give
the open-loop gait; the inputs ``amplitude_in``, ``frequency_in``
and ``offset_in`` are added to them (to every joint's amplitude for the first), so a
controller can change A, f and psi in closed loop. The phase is integrated, so a
change of frequency never makes an angle jump.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..slave import ArraySlave
from .gait import GAITS, joint_motion, joint_pattern

JOINT_OUTPUTS = ("angle", "rate", "acceleration")


class GaitSlave(ArraySlave):
    n_links: int = 7
    description = ("Explicit gait phi_i = sigma_i [A_i sin(2 pi f t + k_i phi_lag) - psi]: the travelling wave "
                   "of report eq. 3, in-place rotation or parallel parking")

    def declare_variables(self) -> None:
        n, d = self.n_links, self.declare
        for i in range(1, n):
            d(f"joint[{i}].amplitude", "parameter", float(np.radians(30)), "amplitude A_i (rad)", unit="rad")
        d("frequency", "parameter", 1.0, "frequency f (Hz)", unit="Hz")
        d("phase_lag", "parameter", float(2 * np.pi / n), "phase lag phi_lag between joints (rad)", unit="rad")
        d("offset", "parameter", 0.0, "angular offset psi (rad), steers", unit="rad")
        d("law", "parameter", GAITS[0], "joint law: " + ", ".join(GAITS) + " (fmus.cpg.gait)")
        d("amplitude_in", "input", 0.0, "added to every joint amplitude (rad)", unit="rad")
        d("frequency_in", "input", 0.0, "added to the frequency (Hz)", unit="Hz")
        d("offset_in", "input", 0.0, "added to the offset (rad)", unit="rad")
        # eq. 3: the angle moves with A and psi at once; its derivatives with A and f
        # (the phase, integrated, follows f only through the state)
        feedthrough = {"angle": ["amplitude_in", "offset_in"], "rate": ["amplitude_in", "frequency_in"],
                       "acceleration": ["amplitude_in", "frequency_in"]}
        for i in range(1, n):
            for q, unit in zip(JOINT_OUTPUTS, ("rad", "rad/s", "rad/s2")):
                d(f"joint[{i}].{q}", "output", 0.0, f"joint {q} ({unit})", unit=unit, depends_on=feedthrough[q])
        d("phase", "output", 0.0, "oscillator phase 2 pi integral of f (rad)", unit="rad")
        joints = range(1, n)
        self._vr_amp = self.vrs([f"joint[{i}].amplitude" for i in joints])
        self._vr_in = self.vrs(["amplitude_in", "frequency_in", "offset_in"])
        self._vr_out = self.vrs([f"joint[{i}].{q}" for i in joints for q in JOINT_OUTPUTS])

    def _command(self) -> tuple[np.ndarray, float, float]:
        d_amp, d_freq, d_off = self.real[self._vr_in]
        return (self.real[self._vr_amp] + d_amp, self.value("frequency") + d_freq,
                self.value("offset") + d_off)

    def start(self) -> None:
        if not self.value("frequency") >= 0:
            raise ValueError(f"frequency must be non-negative, got {self.value('frequency')}")
        joint_pattern(str(self.value("law")), self.n_links - 1)   # refuses an unknown law
        self.phase = 2 * np.pi * self.value("frequency") * self.time  # eq. 3 at the start time

    def advance(self, t: float, h: float) -> None:
        self.phase += 2 * np.pi * self._command()[1] * h

    def compute_outputs(self) -> None:
        amplitude, frequency, offset = self._command()
        angle, rate, acc = joint_motion(self.phase, amplitude, frequency, self.value("phase_lag"), offset,
                                       str(self.value("law")))
        self.publish(self._vr_out, np.column_stack((angle, rate, acc)).ravel())
        self.real[self._vr["phase"]] = self.phase

    def save_state(self) -> Any:
        return self.phase

    def restore_state(self, state: Any) -> None:
        self.phase = state
