"""Environment forces the body evaluates from its own motion (report 2.1-2.2).

The report embeds the force model in each body segment module: every segment computes its
environment's force from its own velocity. Here the body does the same inside its
right-hand side, so the force follows the state at every stage of the integration instead
of being held over a communication step. That matters for ground friction, whose slope
near rest is ``W muS / v_eps`` (:mod:`fmus.drag_model.friction`): on a 0.1 kg link about
5000 1/s, where a force held over a step of h is unstable unless ``h dF/dv / m < 2``, i.e.
h < 0.4 ms. Evaluated inside the right-hand side and integrated by an L-stable method
(:func:`fmus.integrate.ros34pw2`), it takes steps set by accuracy alone.

An :data:`Environment` maps the headings (..., K), centre velocities (..., K, 2) and
angular rates (..., K) of K elements (links, or appendages) to the world-frame forces
(..., K, 2) and torques (..., K) on them, so one law serves any set of elements; leading
axes are a batch of states, evaluated in one call (the integrator's finite differences).
A body with parapodia (:class:`~fmus.body_chain.parapodia.ParapodialChain`) passes its
links and appendages alike, each heading the direction of the element's axis (an
appendage's from hinge to tip); its ``A`` is complex, so the products below keep ``A``
and its conjugate apart (for the plain chain they are the same).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..drag_model.friction import GroundFriction
from .dynamics import Chain

Environment = Callable[[NDArray, NDArray, NDArray], tuple[NDArray, NDArray]]


def ground(law: GroundFriction, mass: ArrayLike) -> Environment:
    """Ground friction on elements of ``mass`` (kg), normal load ``m g``; no torque."""
    mass = np.asarray(mass, dtype=float).copy()

    def forces(heading: NDArray, velocity: NDArray, omega: NDArray) -> tuple[NDArray, NDArray]:
        return law.forces(heading, velocity, mass), np.zeros(np.shape(heading))
    return forces


def link_loads(chain: Chain, environment: Environment, com_velocity: NDArray, theta: NDArray, omega: NDArray,
               force: NDArray, torque: NDArray) -> tuple[NDArray, NDArray]:
    """Force (N, 2) and torque (N,) on each link: the ``environment``'s from the links'
    motion plus the external ``force`` and ``torque``."""
    f_env, tau_env = environment(chain.axis_headings(theta), chain.velocities(com_velocity, theta, omega), omega)
    return force + f_env, torque + tau_env


class PrescribedWithEnvironment:
    """The prescribed-motion chain over one communication step, ``y = (c, theta_1, c', L)``,
    with the ``environment``'s forces from its own motion and the external loads held.

    The shape follows the second-order Taylor expansion of the joint motion given at
    ``t0``, as in :class:`~fmus.body_chain.dynamics.PrescribedStep`; the derivative is
    :meth:`Chain.prescribed_rhs` with the loads of :func:`link_loads`, computed with planar
    vectors as complex numbers to keep the numpy calls few (the integrator calls it a few
    thousand times per simulated second). Nothing depends on the centre of mass's position
    (translation invariance), and the heading ``theta_1`` enters the forces only through
    their direction, not through their steep slope in the velocities: the integrator's
    Jacobian takes only the :data:`COLUMNS` of ``c'`` and ``L``.
    """

    COLUMNS = np.array([3, 4, 5])

    def __init__(self, chain: Chain, environment: Environment, t0: float, phi: NDArray, rate: NDArray,
                 acc: NDArray, force: NDArray, torque: NDArray):
        self.chain, self.environment, self.t0 = chain, environment, t0
        # relative headings psi(d) = theta - theta_1 = psi0 + d psi1 + d^2 psi2, rates rho0 + d rho1
        self.psi0, self.psi1, self.psi2 = chain.S @ phi, chain.S @ rate, 0.5 * (chain.S @ acc)
        self.rho0, self.rho1 = self.psi1, chain.S @ acc
        self.force = np.ascontiguousarray(force, dtype=float).view(complex).ravel()
        self.torque = float(np.sum(torque))
        # row-vector forms: velocities (omega e) @ A^T, moments F @ conj(A) (A^H F as a row)
        self._velocity_map = np.ascontiguousarray(chain._A.T)
        self._moment_map = np.ascontiguousarray(chain._At.T)

    def rhs(self, t: float, y: NDArray) -> NDArray:
        """``y'`` at time ``t``."""
        return self.batch(np.array([t]), y[None, :])[0]

    def batch(self, times: NDArray, ys: NDArray) -> NDArray:
        """``y'`` for a batch of times (B,) and states (B, 6), in one pass of numpy calls
        (few of them: on a 7-link body their overhead is most of the cost)."""
        chain, d = self.chain, (times - self.t0)[:, None]
        total = np.add.reduce
        theta = ys[:, 2:3] + self.psi0 + d * (self.psi1 + d * self.psi2)
        rho = self.rho0 + d * self.rho1
        e = np.exp(1j * theta)
        hs = (e.conj() * (e @ chain._G)).real + chain.inertia                  # 1^T H (H symmetric)
        omega = rho + ((ys[:, 5] - total(hs * rho, axis=1)) / total(hs, axis=1))[:, None]   # L = 1^T H theta'
        v = (ys[:, 3] + 1j * ys[:, 4])[:, None] + 1j * ((omega * e) @ self._velocity_map)  # element centres
        f_env, tau_env = self.environment(chain.axis_headings(theta), v.view(float).reshape(v.shape + (2,)), omega)
        force = f_env.view(complex)[..., 0] + self.force
        a = total(force, axis=1) / chain.total_mass
        out = np.empty_like(ys)
        out[:, 0:2] = ys[:, 3:5]
        out[:, 2] = omega[:, 0]
        out[:, 3] = a.real
        out[:, 4] = a.imag
        # 1^T Q = sum_j n_j . (A^H F)_j + sum_i tau_i = Im(sum_j conj(e_j) (A^H F)_j) + ...
        out[:, 5] = total(e.conj() * (force @ self._moment_map), axis=1).imag + total(tau_env, axis=1) + self.torque
        return out


def torque_rhs_with_environment(chain: Chain, environment: Environment, joint_torque: NDArray, force: NDArray,
                                torque: NDArray) -> Callable[[float, NDArray], NDArray]:
    """``f(t, y)`` of the torque-driven chain, ``y = (c, theta, c', omega)``, with the
    ``environment``'s forces from its own motion (its Jacobian columns: ``y[2:]``)."""
    n = chain.n_links

    def rhs(t: float, y: NDArray) -> NDArray:
        theta, omega = y[2:2 + n], y[4 + n:]
        f, tau = link_loads(chain, environment, y[2 + n:4 + n], theta, omega, force, torque)
        return chain.torque_rhs(y, joint_torque, f, tau)
    return rhs
