"""FMI adapter for the centering controller (:mod:`fmus.cpg.centering`, report eq. 4-5, Fig. 14).

Built per number of sensor pairs M (it fixes the inputs ``sensor[j].left``/``.right``).
Parameters: ``k`` (eq. 4 gain, the report's 0.029), ``q[j]`` (eq. 5 weights, 1), ``drive``
(the nominal tonic drive, 1), ``limit`` (bound on |k S|), ``k_psi``, ``tau_psi`` and
``psi_max`` (the explicit gait's law psi = -k_psi (S + tau_psi dS/dt), eq. 3's offset),
``window`` (S averaged over this many seconds, 0: none; dS/dt is taken between means this
far apart), ``fade_in`` (psi is 0 until dS/dt is known, then fades in over this many
seconds), ``psi_rate`` (psi follows its law at most this fast, rad/s), ``d_min``.
Outputs: ``S`` (1/m), ``tonic_left``, ``tonic_right`` (to a CPG's inputs of the same
names) and ``offset`` (psi in rad, to a gait's ``offset_in``).

The outputs are the controller's state: S is sampled from the inputs at the start of
each communication step and held (or lagged) over it, so they do not feed the inputs
through directly. A gait's joint angles do depend directly on its offset, and a
prescribed body's link poses on the joint angles; without this one-step hold, sensing
and steering would form an algebraic loop.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..slave import ArraySlave
from .centering import D_MIN, MovingAverage, WindowRate, distance_metric, offset_law, tonic_inputs


class CenteringSlave(ArraySlave):
    n_links: int = 7
    sensor_links: tuple[int, ...] = (1, 1)
    description = "Centering controller: tonic drives I_L, I_R from distance sensors (report eq. 4-5)"

    def declare_variables(self) -> None:
        d = self.declare
        pairs = range(1, len(self.sensor_links) + 1)
        d("k", "parameter", 0.029, "eq. 4 gain k (m): I_L = drive - k S, I_R = drive + k S", tunable=True, unit="m")
        for j in pairs:
            d(f"q[{j}]", "parameter", 1.0, f"eq. 5 weight q_{j} of sensor pair {j}", tunable=True, unit="1")
        d("drive", "parameter", 1.0, "nominal tonic drive of both sides", tunable=True, unit="1")
        d("limit", "parameter", 1.0, "bound on |k S| (1 keeps the drives within [0, 2 drive])", tunable=True, unit="1")
        d(
            "k_psi",
            "parameter",
            0.0,
            "explicit gait law psi = -k_psi S (rad m); > 0 turns a head-first swimmer away from the nearer wall",
            tunable=True,
            unit="rad.m",
        )
        d(
            "tau_psi",
            "parameter",
            0.0,
            "derivative time of the explicit gait law (s): psi = -k_psi (S + tau_psi dS/dt)",
            tunable=True,
            unit="s",
        )
        d("psi_max", "parameter", 0.3, "bound on |psi| (rad)", tunable=True, unit="rad")
        d(
            "window",
            "parameter",
            0.0,
            "S is averaged over the last window seconds (e.g. one period of the body "
            "wave, 1/f); 0: the latest sample, held over each step",
            unit="s",
        )
        d(
            "fade_in",
            "parameter",
            5.0,
            "psi fades in linearly over this many seconds once dS/dt is known "
            "(after two windows), so that the gait's offset does not start with a jump",
            tunable=True,
            unit="s",
        )
        d(
            "psi_rate",
            "parameter",
            0.2,
            "psi follows its law at most this fast (rad/s): eq. 3's offset bends "
            "every joint at once, so a quick change of psi whips the tail sideways (into a wall)",
            tunable=True,
            unit="rad/s",
        )
        d("d_min", "parameter", D_MIN, "floor of each weighted distance sum (m)", unit="m")
        for j in pairs:
            d(f"sensor[{j}].left", "input", 1.0, f"left distance of pair {j} (m)", unit="m")
            d(f"sensor[{j}].right", "input", 1.0, f"right distance of pair {j} (m)", unit="m")
        d("S", "output", 0.0, "eq. 5 distance metric (1/m), > 0 when the left wall is nearer", unit="1/m")
        d("tonic_left", "output", 1.0, "tonic drive of the left side I_L, eq. 4", unit="1")
        d("tonic_right", "output", 1.0, "tonic drive of the right side I_R, eq. 4", unit="1")
        d("offset", "output", 0.0, "psi for the explicit gait's offset_in (rad)", unit="rad")
        self._vr_left = self.vrs([f"sensor[{j}].left" for j in pairs])
        self._vr_right = self.vrs([f"sensor[{j}].right" for j in pairs])
        self._vr_q = self.vrs([f"q[{j}]" for j in pairs])
        self._vr_out = self.vrs(["S", "tonic_left", "tonic_right", "offset"])

    def _check(self) -> None:
        for name in ("k", "drive", "limit", "k_psi", "tau_psi", "psi_max", "window", "fade_in", "psi_rate", "d_min"):
            if not math.isfinite(float(self.value(name))):
                raise ValueError(f"{name} must be a finite number, got {self.value(name)}")
        for name in ("limit", "tau_psi", "psi_max", "window", "fade_in", "psi_rate"):
            if self.value(name) < 0:
                raise ValueError(f"{name} must be non-negative, got {self.value(name)}")
        if not self.value("d_min") > 0:
            raise ValueError(f"d_min must be positive, got {self.value('d_min')}")
        q = self.real[self._vr_q]
        if not np.all(np.isfinite(q)) or np.any(q < 0) or not np.any(q > 0):
            raise ValueError(f"the weights q must be non-negative and not all zero, got {q.tolist()}")

    def start(self) -> None:
        self._check()
        self.s, self.s_rate, self.psi = 0.0, 0.0, 0.0
        self.active, self.fade = 0.0, 0.0  # time since dS/dt is known (s), psi's fade-in factor
        self.average = MovingAverage(float(self.value("window")))
        self.rate = WindowRate(float(self.value("window")))

    def _metric(self) -> float:
        return distance_metric(
            self.real[self._vr_left], self.real[self._vr_right], self.real[self._vr_q], float(self.value("d_min"))
        )

    def advance(self, t: float, h: float) -> None:
        self._check()  # the gains are tunable
        s = self.average.add(self._metric(), h)
        # dS/dt between full-window means one window apart; none (0) before: S was 0 before
        # the first sample only by convention, and a partial window's mean moves with the
        # phase of the head's yaw.
        rate = self.rate.add(s, h) if self.average.full else None
        self.s_rate = rate if rate is not None else 0.0
        self.s = s
        if rate is not None:  # psi fades in once both terms of its law are known
            fade_in = float(self.value("fade_in"))
            self.fade = min(1.0, self.active / fade_in) if fade_in > 0 else 1.0
            self.active += h
        v = self.value
        law = self.fade * offset_law(self.s, self.s_rate, float(v("k_psi")), float(v("tau_psi")), float(v("psi_max")))
        reach = float(v("psi_rate")) * h
        self.psi += float(np.clip(law - self.psi, -reach, reach))

    def compute_outputs(self) -> None:
        v = self.value
        left, right = tonic_inputs(self.s, float(v("k")), float(v("limit")), float(v("drive")))
        self.publish(self._vr_out, np.array([self.s, left, right, self.psi]))

    def save_state(self) -> Any:
        return {
            "s": self.s,
            "s_rate": self.s_rate,
            "psi": self.psi,
            "samples": list(self.average.samples),
            "rate_samples": list(self.rate.samples),
            "active": self.active,
            "fade": self.fade,
        }

    def restore_state(self, state: Any) -> None:
        self.s, self.s_rate, self.psi = state["s"], state["s_rate"], state["psi"]
        self.average.samples = list(state["samples"])
        self.rate.samples = list(state["rate_samples"])
        self.active, self.fade = state["active"], state["fade"]
