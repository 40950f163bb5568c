"""Explicit joint-angle control: the travelling wave of eq. 3 (report section 3.2.1) and
the two variations of it that section 4 names, in-place rotation and parallel parking;
and the parapodial stroke phase-locked to the wave (sections 2.1, 2.3, Fig. 3-f).

Every gait is eq. 3 with each joint's phase index ``k_i`` and sign ``sigma_i`` chosen:

    phi_i(t) = sigma_i [A_i sin(2 pi f t + k_i phi_lag) - psi],    i = 1 .. N-1

- ``travelling`` (eq. 3 itself): ``k_i = i``, ``sigma_i = 1``. The wave runs from link N
  to link 1 when ``phi_lag > 0``; ``phi_lag = +-2 pi / N`` puts one wavelength on the body;
  ``psi`` bends the body into an arc and turns it.
- ``parking``: ``k_i = min(i, N - i)``, ``sigma_i = 1``. The rear half-body is the mirror
  image of the front half in the line across the middle of the body (``phi_{N-i} = phi_i``):
  two waves running in opposite directions, each half bent by ``psi`` into one arc. The
  mirror cancels the halves' pushes along the body axis and their turning moments and adds
  their pushes across it: the body moves sideways with its middle link's heading fixed.
- ``rotation``: ``k_i = min(i, N - i)``, ``sigma_i = sgn(N - 2 i)`` (0 for the middle
  joint of an even N). The rear half is the front half turned by 180 degrees about the
  middle of the body (``phi_{N-i} = -phi_i``): an S-shape whose halves push in opposite
  directions. The point symmetry cancels their forces and adds their turning moments: the
  body turns with its centre of mass fixed.

A sinusoid's half-period shift mirrors the shape in the body axis (``phi(t + 1/2f) =
-phi(t)`` when ``psi = 0``), which averages sideways pushes and turning moments to zero,
so rotation and parking need ``psi != 0``; its sign sets their direction, and swapping
the drag coefficients' ratio lambda_N/lambda_T across 1 reverses it (section 4).

When ``A``, ``f`` or ``psi`` change in closed loop, the phase ``2 pi f t`` is replaced by
the integral of ``2 pi f``, so a change of frequency bends the phase instead of making
the angle jump.

The stroke of the appendages of link i, on the left (+) and mirrored on the right (-):

    alpha_i(t) = +-A_p sin(2 pi f t + i phi_lag + phi_p)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

GAITS = ("travelling", "rotation", "parking")


def joint_pattern(gait: str, n_joints: int) -> tuple[NDArray, NDArray]:
    """The phase indices ``k_i`` and signs ``sigma_i`` of ``gait``'s joints, i = 1 .. N-1."""
    i = np.arange(1, n_joints + 1)
    n_links = n_joints + 1
    if gait == "travelling":
        return i, np.ones(n_joints)
    mirrored = np.minimum(i, n_links - i)  # joints N - i and i move alike
    if gait == "parking":
        return mirrored, np.ones(n_joints)
    if gait == "rotation":
        return mirrored, np.sign(n_links - 2 * i).astype(float)
    raise ValueError(f"gait must be one of {', '.join(GAITS)}, got {gait!r}")


def joint_motion(
    phase: float | NDArray,
    amplitude: ArrayLike,
    frequency: float,
    phase_lag: float,
    offset: float,
    gait: str = "travelling",
) -> tuple[NDArray, NDArray, NDArray]:
    """Angle, rate and acceleration of each joint (eq. 3 or a variation) at oscillator ``phase``.

    Rate and acceleration are the exact derivatives for constant ``A``, ``f`` and ``psi``.
    """
    amplitude = np.asarray(amplitude, dtype=float)
    k, sign = joint_pattern(gait, amplitude.size)
    arg = phase + phase_lag * k
    w = 2 * np.pi * frequency
    s, c = np.sin(arg), np.cos(arg)
    a = sign * amplitude
    return a * s - sign * offset, a * w * c, -a * w**2 * s


def stroke_motion(
    phase: float, links: ArrayLike, amplitude: float, frequency: float, phase_lag: float, stroke_phase: float
) -> tuple[NDArray, NDArray, NDArray]:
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
