"""Explicit joint-angle control: the travelling wave of eq. 3 (report section 3.2.1),
and the parapodial stroke phase-locked to it (sections 2.1, 2.3):

    phi_i(t)   = A_i sin(2 pi f t + i phi_lag) - psi,    i = 1 .. N-1
    alpha_i(t) = +-A_p sin(2 pi f t + i phi_lag + phi_p)  on the left (+) and right (-)
                 appendage of link i

The wave runs from link N to link 1 when ``phi_lag > 0``; ``phi_lag = +-2 pi / N`` puts
one wavelength on the body. When ``A``, ``f`` or ``psi`` change in closed loop, the phase
``2 pi f t`` is replaced by the integral of ``2 pi f``, so a change of frequency bends
the phase instead of making the angle jump.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def joint_motion(phase: float, amplitude: ArrayLike, frequency: float, phase_lag: float,
                 offset: float) -> tuple[NDArray, NDArray, NDArray]:
    """Angle, rate and acceleration of each joint (eq. 3) at oscillator ``phase``.

    Rate and acceleration are the exact derivatives for constant ``A``, ``f`` and ``psi``.
    """
    amplitude = np.asarray(amplitude, dtype=float)
    arg = phase + phase_lag * np.arange(1, amplitude.size + 1)
    w = 2 * np.pi * frequency
    s, c = np.sin(arg), np.cos(arg)
    return amplitude * s - offset, amplitude * w * c, -amplitude * w**2 * s


def stroke_motion(phase: float, links: ArrayLike, amplitude: float, frequency: float, phase_lag: float,
                  stroke_phase: float) -> tuple[NDArray, NDArray, NDArray]:
    """Angle, rate and acceleration of each appendage joint at oscillator ``phase``: the
    stroke ``alpha_i = A_p sin(phase + i phi_lag + phi_p)`` of link ``i`` in ``links`` on the
    left, mirrored (``-alpha_i``) on the right, so the pair sweeps towards the tail and
    back together. Interleaved per link, left first; exact derivatives for constant inputs."""
    arg = phase + phase_lag * np.asarray(links, dtype=float) + stroke_phase
    w = 2 * np.pi * frequency
    sides = np.array([1.0, -1.0])
    s, c = (np.outer(f(arg), sides).ravel() for f in (np.sin, np.cos))
    return amplitude * s, amplitude * w * c, -amplitude * w**2 * s


def wavelength(link_length: float, phase_lag: float) -> float:
    """Length (m) of one body wave along equal links: ``2 pi / |phi_lag|`` links."""
    if phase_lag == 0:
        return float("inf")
    return link_length * 2 * np.pi / abs(phase_lag)
