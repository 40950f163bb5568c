"""FMI adapter for the explicit gaits of :mod:`fmus.cpg.gait` (eq. 3 and its variations).

The parameter ``law`` chooses the gait (travelling, rotation or parking); the others give
the open-loop gait; the inputs ``amplitude_in``, ``frequency_in``
and ``offset_in`` are added to them (to every joint's amplitude for the first), so a
controller can change A, f and psi in closed loop. The phase is integrated, so a
change of frequency never makes an angle jump.

Built with ``parapodia`` (the links carrying a pair of appendages), it also drives the
appendage joints ``parapodium[k]`` (left and right of each carrying link, as the body
numbers them) with the stroke phase-locked to the body wave, ``alpha_i = +-A_p sin(phase
+ i phi_lag + phi_p)``; ``stroke_amplitude_in`` is added to A_p for closed loops.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..slave import ArraySlave
from .gait import GAITS, joint_motion, joint_pattern, stroke_motion

JOINT_OUTPUTS = ("angle", "rate", "acceleration")


class GaitSlave(ArraySlave):
    n_links: int = 7
    parapodia: tuple[int, ...] = ()  # the links carrying a pair of appendages
    description = (
        "Explicit gait phi_i = sigma_i [A_i sin(2 pi f t + k_i phi_lag) - psi]: the travelling wave "
        "of report eq. 3, in-place rotation or parallel parking"
    )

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
        feedthrough = {
            "angle": ["amplitude_in", "offset_in"],
            "rate": ["amplitude_in", "frequency_in"],
            "acceleration": ["amplitude_in", "frequency_in"],
        }
        for i in range(1, n):
            for q, unit in zip(JOINT_OUTPUTS, ("rad", "rad/s", "rad/s2")):
                d(f"joint[{i}].{q}", "output", 0.0, f"joint {q} ({unit})", unit=unit, depends_on=feedthrough[q])
        d("phase", "output", 0.0, "oscillator phase 2 pi integral of f (rad)", unit="rad")
        joints = range(1, n)
        self._vr_amp = self.vrs([f"joint[{i}].amplitude" for i in joints])
        self._vr_in = self.vrs(["amplitude_in", "frequency_in", "offset_in"])
        self._vr_out = self.vrs([f"joint[{i}].{q}" for i in joints for q in JOINT_OUTPUTS])
        if self.parapodia:
            self._declare_stroke()

    def _declare_stroke(self) -> None:
        d = self.declare
        d("stroke_amplitude", "parameter", float(np.radians(30)), "parapodial stroke amplitude A_p (rad)", unit="rad")
        d("stroke_phase", "parameter", 0.0, "parapodial stroke phase phi_p relative to the body wave (rad)", unit="rad")
        d("stroke_amplitude_in", "input", 0.0, "added to the stroke amplitude A_p (rad)", unit="rad")
        # as the joints': the angle moves with A_p at once, its derivatives with A_p and f
        feedthrough = {
            "angle": ["stroke_amplitude_in"],
            "rate": ["stroke_amplitude_in", "frequency_in"],
            "acceleration": ["stroke_amplitude_in", "frequency_in"],
        }
        appendages = [f"parapodium[{2 * m + s + 1}]" for m in range(len(self.parapodia)) for s in (0, 1)]
        for k, a in enumerate(appendages):
            what = f"{('left', 'right')[k % 2]} appendage joint of link {self.parapodia[k // 2]}"
            for q, unit in zip(JOINT_OUTPUTS, ("rad", "rad/s", "rad/s2")):
                d(f"{a}.{q}", "output", 0.0, f"stroke {q} of the {what} ({unit})", unit=unit, depends_on=feedthrough[q])
        self._vr_stroke = self.vrs([f"{a}.{q}" for a in appendages for q in JOINT_OUTPUTS])

    def _command(self) -> tuple[np.ndarray, float, float]:
        d_amp, d_freq, d_off = self.real[self._vr_in]
        return (self.real[self._vr_amp] + d_amp, self.value("frequency") + d_freq, self.value("offset") + d_off)

    def start(self) -> None:
        if not self.value("frequency") >= 0:
            raise ValueError(f"frequency must be non-negative, got {self.value('frequency')}")
        joint_pattern(str(self.value("law")), self.n_links - 1)  # refuses an unknown law
        self.phase = 2 * np.pi * self.value("frequency") * self.time  # eq. 3 at the start time

    def advance(self, t: float, h: float) -> None:
        self.phase += 2 * np.pi * self._command()[1] * h

    def compute_outputs(self) -> None:
        amplitude, frequency, offset = self._command()
        angle, rate, acc = joint_motion(
            self.phase, amplitude, frequency, self.value("phase_lag"), offset, str(self.value("law"))
        )
        self.publish(self._vr_out, np.column_stack((angle, rate, acc)).ravel())
        if self.parapodia:
            stroke = stroke_motion(
                self.phase,
                self.parapodia,
                self.value("stroke_amplitude") + self.real[self._vr["stroke_amplitude_in"]],
                frequency,
                self.value("phase_lag"),
                self.value("stroke_phase"),
            )
            self.publish(self._vr_stroke, np.column_stack(stroke).ravel())
        self.real[self._vr["phase"]] = self.phase

    def save_state(self) -> Any:
        return self.phase

    def restore_state(self, state: Any) -> None:
        self.phase = state
