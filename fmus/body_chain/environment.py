"""Environment forces the body evaluates from its own motion (report 2.1-2.2).

The report embeds the force model in each body segment module: every segment computes its
environment's force from its own velocity. Here the body does the same inside its
right-hand side, so the force follows the state at every stage of the integration instead
of being held over a communication step. That matters for ground friction, whose slope
near rest is ``W muS / v_eps`` (:mod:`fmus.drag_model.friction`): on a 0.1 kg link about
5000 1/s, where a force held over a step of h is unstable unless ``h dF/dv / m < 2``, i.e.
h < 0.4 ms. Evaluated inside the right-hand side and integrated by an L-stable method
(:func:`fmus.integrate.ros34pw2`), it takes steps set by accuracy alone.

An :data:`Environment` maps the headings (K,), centre velocities (K, 2) and angular rates
(K,) of K elements (links, or appendages) to the world-frame forces (K, 2) and torques
(K,) on them, so one law serves any set of elements: a body with parapodia
(:class:`~fmus.body_chain.parapodia.ParapodialChain`) passes its links and appendages
alike, each heading the direction of the element's axis (an appendage's from hinge to tip).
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
    no_torque = np.zeros(mass.size)

    def forces(heading: NDArray, velocity: NDArray, omega: NDArray) -> tuple[NDArray, NDArray]:
        return law.forces(heading, velocity, mass), no_torque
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
        # relative headings psi(d) = theta - theta_1 = [1, d, d^2] @ psi, rates rho(d) = [1, d] @ rho
        self.psi = np.stack((chain.S @ phi, chain.S @ rate, 0.5 * (chain.S @ acc)))
        self.rho = np.stack((chain.S @ rate, chain.S @ acc))
        self.force = np.ascontiguousarray(force, dtype=float).view(complex).ravel()
        self.torque = torque
        self._ones = np.ones_like(chain.inertia)   # one per element: links, and appendages if any

    def rhs(self, t: float, y: NDArray) -> NDArray:
        chain, d = self.chain, t - self.t0
        theta = y[2] + self.psi[0] + d * (self.psi[1] + d * self.psi[2])
        rho = self.rho[0] + d * self.rho[1]
        e = np.exp(1j * theta)
        hs = chain.mass_matrix_product(e, self._ones)               # 1^T H
        omega = rho + (y[5] - hs @ rho) / hs.sum()                  # L = 1^T H theta'
        v = complex(y[3], y[4]) + 1j * (chain._A @ (omega * e))     # link-centre velocities
        f_env, tau_env = self.environment(chain.axis_headings(theta), v.view(float).reshape(-1, 2), omega)
        force = f_env.view(complex).ravel() + self.force
        a = force.sum() / chain.total_mass
        # 1^T Q = sum_j n_j . (A^T F)_j + sum_i tau_i = Im(sum_j conj(e_j) (A^T F)_j) + ...
        moment = np.vdot(e, chain._At @ force).imag + tau_env.sum() + self.torque.sum()
        return np.array((y[3], y[4], omega[0], a.real, a.imag, moment))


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
