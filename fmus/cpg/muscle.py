"""Antagonistic spring-damper muscles: motoneuron activity to joint torque (report 3.2.2, Fig. 6).

Ekeberg's muscle model (Biol. Cybern. 69:363-374, 1993; Ekeberg & Grillner, Phil. Trans.
R. Soc. B 354:895-902, 1999, the report's [14]) puts one muscle on each side of a joint.
Each acts as a spring whose stiffness grows with its activation plus a tonus, and the
pair as a damper; the bending torque towards the left is

    T_left = alpha (M_L - M_R) - beta (M_L + M_R + gamma) bend_left - delta d(bend_left)/dt

with M_L, M_R the left and right motoneuron outputs: the active term from their
difference, the stiffness from their sum plus the tonus gamma, the damping from the
joint rate.

Sign convention (SPEC): the body's joint angle is ``phi_i = theta_{i+1} - theta_i`` and a
positive joint torque increases it. With link axes pointing to the head and the normal
``n_i`` to the left, ``phi_i < 0`` bends the body concave to the left: the left muscle,
shortened, bends the joint towards negative ``phi``. So ``bend_left = -phi`` and the joint
torque the body takes is ``u = -T_left``::

    u = alpha (M_R - M_L) - beta (M_L + M_R + gamma) phi - delta phi'

For non-negative gains and activities the stiffness term always pulls ``phi`` back to
zero and the damping term always opposes ``phi'``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class MuscleGains:
    """alpha (N m per unit activity), beta (N m/rad per unit activity), gamma (tonus, in
    units of activity), delta (N m s/rad)."""

    alpha: float
    beta: float
    gamma: float
    delta: float

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "gamma", "delta"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"muscle gain {name} must be a non-negative number, got {value}")


def spring_damper(m_left: ArrayLike, m_right: ArrayLike, gains: MuscleGains) -> tuple[NDArray, NDArray, float]:
    """The muscle pair as an active torque ``alpha (M_R - M_L)``, a stiffness
    ``beta (M_L + M_R + gamma)`` and a damping ``delta``: ``u = active - stiffness phi - damping phi'``."""
    m_left, m_right = np.asarray(m_left, dtype=float), np.asarray(m_right, dtype=float)
    return gains.alpha * (m_right - m_left), gains.beta * (m_left + m_right + gains.gamma), gains.delta


def joint_torque(
    m_left: ArrayLike, m_right: ArrayLike, angle: ArrayLike, rate: ArrayLike, gains: MuscleGains
) -> NDArray:
    """Torque on each joint (positive increases ``phi``) from its pair of muscles."""
    return spring_damper_torque(spring_damper(m_left, m_right, gains), angle, rate)


def spring_damper_torque(spring: tuple[NDArray, NDArray, float], angle: ArrayLike, rate: ArrayLike) -> NDArray:
    """The torque of the muscles' spring-damper ``(active, stiffness, damping)`` at the
    joint's ``angle`` and ``rate``."""
    active, stiffness, damping = spring
    return active - stiffness * np.asarray(angle, dtype=float) - damping * np.asarray(rate, dtype=float)
