"""FMI adapter for the neural CPG (:mod:`fmus.cpg.neural`) and its muscles
(:mod:`fmus.cpg.muscle`): report section 3.2.2, Figs. 6-8.

Built per number of links N (the body has N-1 joints); the number of segmental
oscillators is the bundled default configuration's (20), since it fixes the
``segment[k]`` outputs; a configuration file given in the ``config`` parameter must have
as many.

Inputs ``tonic_left`` and ``tonic_right`` are the tonic drives of the two sides (the
report's I_L, I_R of eq. 4, nominally 1), ``joint[i].angle`` and ``joint[i].rate`` the body's
joint state. Within a communication step the neural ODE is integrated with the tonic
inputs held. Outputs: every motoneuron's activity ``segment[k].left``/``.right`` (a
function of the neural state only) and the muscle torques ``joint[i].torque``, which also
depend, directly, on that joint's angle and rate; the same muscles as a spring-damper
whose coefficients are functions of the state alone (``joint[i].active_torque``,
``.stiffness``, ``.damping``), for a body that applies them at its own angles and rates
within a step (the torque-mode body chain's ``joint[i].stiffness`` and ``.damping``).
With ``midpoint_outputs`` the active torque and stiffness at the middle of the last step
too (``joint[i].active_torque_mid``, ``.stiffness_mid``): the motoneurons' activity is cut at
zero, and a body interpolating the muscles through the middle of a step as well as its ends
keeps the accuracy of half the step (:mod:`fmus.body_chain.body_chain_slave`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..slave import ArraySlave
from .lamprey import DEFAULT_CONFIG
from .muscle import MuscleGains, spring_damper, spring_damper_torque
from .neural import NEURAL_KERNEL, Network, load_config


class CpgSlave(ArraySlave):
    n_links: int = 7
    n_segments: int = DEFAULT_CONFIG["segments"]
    description = "Neural CPG of leaky-integrator oscillators driving antagonistic muscles (report section 3.2.2)"

    def declare_variables(self) -> None:
        d = self.declare
        d("config", "parameter", "", "CPG configuration JSON file; empty: the bundled default (fmus/cpg/lamprey.py)")
        d("alpha", "parameter", 0.3, "muscle active gain alpha (N m per unit activity)", unit="N.m")
        d("beta", "parameter", 0.3, "muscle stiffness gain beta (N m/rad per unit activity)", unit="N.m/rad")
        d("gamma", "parameter", 1.0, "muscle tonus gamma (units of activity)", unit="1")
        d("delta", "parameter", 0.005, "muscle damping delta (N m s/rad)", unit="N.m.s/rad")
        d(
            "left_bias",
            "parameter",
            0.1,
            "initial excitatory state of the left neurons (breaks the left-right symmetry so the oscillation starts)",
            unit="1",
        )
        self.declare_integrator(rtol=1e-4, atol=1e-6, fixed_step=0.0025)  # activities are of order 1
        d(
            "midpoint_outputs",
            "parameter",
            False,
            "integrate each step in two halves and publish the muscles' "
            "active torque and stiffness at its middle too (joint[i].active_torque_mid, .stiffness_mid), for a "
            "body that interpolates through them",
        )
        d("tonic_left", "input", 1.0, "tonic drive of the left side (I_L)", unit="1")
        d("tonic_right", "input", 1.0, "tonic drive of the right side (I_R)", unit="1")
        joints = range(1, self.n_links)
        for i in joints:
            d(f"joint[{i}].angle", "input", 0.0, "joint angle phi_i (rad)", unit="rad")
            d(f"joint[{i}].rate", "input", 0.0, "joint rate (rad/s)", unit="rad/s")
        for k in range(1, self.n_segments + 1):
            d(f"segment[{k}].left", "output", 0.0, f"left motoneuron activity of segment {k}", unit="1")
            d(f"segment[{k}].right", "output", 0.0, f"right motoneuron activity of segment {k}", unit="1")
        for i in joints:  # the muscles' stiffness and damping act on the joint's own state
            d(
                f"joint[{i}].torque",
                "output",
                0.0,
                "muscle torque on joint i, positive increases phi_i (N m)",
                unit="N.m",
                depends_on=[f"joint[{i}].angle", f"joint[{i}].rate"],
            )
        for i in joints:  # the same muscles as a spring-damper, for a body to apply at its own angles
            d(
                f"joint[{i}].active_torque",
                "output",
                0.0,
                "muscle torque on joint i at phi_i = 0 and phi_i' = 0: alpha (M_R - M_L) (N m)",
                unit="N.m",
            )
            d(
                f"joint[{i}].stiffness",
                "output",
                0.0,
                "muscle stiffness on joint i: beta (M_L + M_R + gamma) (N m/rad)",
                unit="N.m/rad",
            )
            d(f"joint[{i}].damping", "output", 0.0, "muscle damping on joint i: delta (N m s/rad)", unit="N.m.s/rad")
        for i in joints:  # with midpoint_outputs, half a step back (else the same as at its end)
            d(
                f"joint[{i}].active_torque_mid",
                "output",
                0.0,
                "active_torque at the middle of the last step (N m)",
                unit="N.m",
            )
            d(
                f"joint[{i}].stiffness_mid",
                "output",
                0.0,
                "stiffness at the middle of the last step (N m/rad)",
                unit="N.m/rad",
            )
        self._vr_tonic = self.vrs(["tonic_left", "tonic_right"])
        self._vr_angle = self.vrs([f"joint[{i}].angle" for i in joints])
        self._vr_rate = self.vrs([f"joint[{i}].rate" for i in joints])
        self._vr_motoneurons = self.vrs(
            [f"segment[{k}].{s}" for k in range(1, self.n_segments + 1) for s in ("left", "right")]
        )
        self._vr_torque = self.vrs([f"joint[{i}].torque" for i in joints])
        self._vr_spring_damper = self.vrs(
            [f"joint[{i}].{q}" for q in ("active_torque", "stiffness", "damping") for i in joints]
        )
        self._vr_midpoint = self.vrs([f"joint[{i}].{q}_mid" for q in ("active_torque", "stiffness") for i in joints])

    def start(self) -> None:
        config = load_config(str(self.value("config")))
        if config.segments != self.n_segments:
            raise ValueError(
                f"cpg config: segments must be {self.n_segments} for this FMU (its outputs "
                f"are segment[1..{self.n_segments}]), got {config.segments}"
            )
        self.network = Network(config, NEURAL_KERNEL)
        self.joint_segments = np.array(config.joint_map(self.n_links - 1)) - 1
        self.gains = MuscleGains(*(float(self.value(k)) for k in ("alpha", "beta", "gamma", "delta")))
        self.stepper = self.integrator()
        self._spring: tuple[np.ndarray, np.ndarray, float] | None = None  # the muscles in the current state
        left_bias = float(self.value("left_bias"))
        if not math.isfinite(left_bias):
            raise ValueError(f"left_bias must be a finite number, got {left_bias}")
        self.y = self.network.initial_state(left_bias)
        self._midpoint: np.ndarray | None = None  # the neural state half a step back, if kept

    def advance(self, t: float, h: float) -> None:
        if self.value("midpoint_outputs"):
            self._midpoint = self._integrate(t, self.y, t + h / 2)
            self.y = self._integrate(t + h / 2, self._midpoint, t + h)
        else:
            self.y = self._integrate(t, self.y, t + h)
        self._spring = None
        if not np.all(np.isfinite(self.y)):
            raise ArithmeticError("the neural state is no longer finite")

    def _integrate(self, t0: float, y0: np.ndarray, t1: float) -> np.ndarray:
        tonic, stepper = self.real[self._vr_tonic], self.stepper
        if stepper.method == "dopri5":  # through the compiled kernel, where the FMU carries one
            y1, stepper.h_next = self.network.integrate(tonic, t0, y0, t1, stepper.rtol, stepper.atol, stepper.h_next)
            return y1
        return stepper.step(self.network.field(tonic), t0, y0, t1)

    def _muscles(self, motoneurons: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The joints' muscles' active torques, stiffnesses and damping from every motoneuron's
        activity (segments, 2)."""
        driving = motoneurons[self.joint_segments]
        return spring_damper(driving[:, 0], driving[:, 1], self.gains)

    def compute_outputs(self) -> None:
        # the outputs of the state once per state; the torque again whenever the joint inputs change
        if self._spring is None:
            motoneurons = self.network.motoneuron_output(self.y)  # (segments, 2)
            self.publish(self._vr_motoneurons, motoneurons.ravel())
            self._spring = active, stiffness, damping = self._muscles(motoneurons)
            self.publish(self._vr_spring_damper, np.concatenate((active, stiffness, np.full(len(active), damping))))
            if self._midpoint is not None:
                active, stiffness, _ = self._muscles(self.network.motoneuron_output(self._midpoint))
            self.publish(self._vr_midpoint, np.concatenate((active, stiffness)))
        self.publish(
            self._vr_torque, spring_damper_torque(self._spring, self.real[self._vr_angle], self.real[self._vr_rate])
        )

    def save_state(self) -> Any:
        return {"y": self.y, "h_next": self.stepper.h_next, "midpoint": self._midpoint}

    def restore_state(self, state: Any) -> None:
        self.y, self.stepper.h_next, self._midpoint = state["y"], state["h_next"], state["midpoint"]
        self._spring = None
