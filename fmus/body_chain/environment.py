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
    load = law.normal_load(mass)

    def forces(heading: NDArray, velocity: NDArray, omega: NDArray) -> tuple[NDArray, NDArray]:
        return law.forces_under(heading, velocity, load), np.zeros(heading.shape)
    return forces


def link_loads(chain: Chain, environment: Environment, com_velocity: NDArray, theta: NDArray, omega: NDArray,
               force: NDArray, torque: NDArray) -> tuple[NDArray, NDArray]:
    """Force (N, 2) and torque (N,) on each link: the ``environment``'s from the links'
    motion plus the external ``force`` and ``torque``."""
    f_env, tau_env = environment(chain.axis_headings(theta), chain.velocities(com_velocity, theta, omega), omega)
    return force + f_env, torque + tau_env


def higher_derivatives(interval: float, rate: NDArray, acc: NDArray, rate_before: NDArray,
                       acc_before: NDArray) -> tuple[NDArray, NDArray]:
    """The jerk and snap at ``t`` of the quartic joint motion with the ``rate`` and ``acc``
    given at ``t`` that had ``rate_before`` and ``acc_before`` an ``interval`` earlier: the
    fourth-order expansion's terms (exact for a quartic; a backward difference of the
    accelerations alone is only first-order accurate in the jerk). With ``tau = interval``,
    ``acc_before = acc - tau j + tau^2 s / 2`` and ``rate_before = rate - tau acc + tau^2 j / 2
    - tau^3 s / 6``."""
    da = acc_before - acc
    dr = rate_before - rate + interval * acc
    jerk = (6.0 * dr + 2.0 * interval * da) / interval**2
    return jerk, 2.0 * (da + interval * jerk) / interval**2


class PrescribedWithEnvironment:
    """The prescribed-motion chain over one communication step, ``y = (c, theta_1, c', L)``,
    with the ``environment``'s forces from its own motion and the external loads held.

    The shape follows the Taylor expansion of the joint motion given at ``t0``, as in
    :class:`~fmus.body_chain.dynamics.PrescribedStep`, to the second order, or to the fourth
    with a ``jerk`` and a ``snap`` (the body estimates them from its previous inputs,
    :func:`higher_derivatives`: the friction near stiction is steep in the link velocities
    the expansion sets); the derivative is
    :meth:`Chain.prescribed_rhs` with the loads of :func:`link_loads`. As in
    ``PrescribedStep``, everything that depends on the shape alone, a function of time, is
    evaluated for all the stages of an integration step at once (:meth:`coefficients`):
    with ``z = exp(i theta_1)`` and the relative axes ``u_j = exp(i psi_j)``, the element
    velocities are ``c' + z (B_rho + k B_1)`` with ``B_rho = i A (rho u)``, ``B_1 = i A u`` and
    ``k = theta_1' = (L - 1^T H rho) / 1^T H 1``, and ``L' = Im(conj(z) sum_i F_i conj((A u)_i))
    + sum_i tau_i``; the rest of
    :meth:`rhs` is a few numpy calls per evaluation (the integrator makes a few hundred per
    simulated second, and on a 7-link body their overhead is most of the cost). Nothing
    depends on the centre of mass's position (translation invariance), and the heading
    ``theta_1`` enters the forces only through their direction, not through their steep
    slope in the velocities: the integrator's Jacobian takes only the :data:`COLUMNS` of
    ``c'`` and ``L``.
    """

    COLUMNS = np.array([3, 4, 5])

    def __init__(self, chain: Chain, environment: Environment, t0: float, phi: NDArray, rate: NDArray,
                 acc: NDArray, force: NDArray, torque: NDArray, jerk: NDArray | None = None,
                 snap: NDArray | None = None):
        self.chain, self.environment, self.t0 = chain, environment, t0
        # relative headings psi(d) = theta - theta_1 = [1, d, .., d^4] @ psi, rates [1, d, .., d^3] @ rho
        jerk = np.zeros_like(acc) if jerk is None else jerk
        snap = np.zeros_like(acc) if snap is None else snap
        s_rate, s_acc, s_jerk, s_snap = (chain.S @ x for x in (rate, acc, jerk, snap))
        self.psi = np.stack((chain.S @ phi, s_rate, 0.5 * s_acc, s_jerk / 6, s_snap / 24))
        self.rho = np.stack((s_rate, s_acc, 0.5 * s_jerk, s_snap / 6))
        # [psi | rho](d) = [1, d, .., d^4] @ expansion in one product (rho has no d^4 term)
        self._expansion = np.concatenate((self.psi, np.vstack((self.rho, np.zeros_like(self.rho[:1])))), axis=1)
        self._orders = np.arange(len(self.psi), dtype=float)
        self.force = np.ascontiguousarray(force, dtype=float).view(complex).ravel()
        self._pushed = bool(np.any(self.force))   # external forces to add to the environment's
        self.torque = float(np.sum(torque))
        self._velocity_map = 1j * np.ascontiguousarray(chain._A.T)   # i (x @ A^T) = i A x as a row
        # u @ this: u G (for 1^T H), i A u and A u in one product
        self._products = np.concatenate((chain._G, self._velocity_map, chain._A.T), axis=1)
        n = self.n = self.psi.shape[1]
        # columns of a row of coefficients: psi, rho, B_rho = i A (rho u), B_1 = i A u, then 1 and
        # conj(A u), the rows of the two sums rhs takes of the forces, then 1^T H 1, 1^T H rho
        self._psi, self._rho, self._b_rho, self._b_1 = (slice(j * n, (j + 1) * n) for j in range(4))
        self._sums = slice(4 * n, 6 * n)
        self._hs, self._p = slice(6 * n, 6 * n + 1), slice(6 * n + 1, 6 * n + 2)

    def coefficients(self, times: NDArray) -> NDArray:
        """One row (complex, see the class docstring) for each of ``times``, shape (K, 6 E + 2)."""
        n = self.n
        shape = ((times - self.t0)[:, None] ** self._orders) @ self._expansion
        psi, rho = shape[:, :n], shape[:, n:]
        u = np.exp(1j * psi)
        products = u @ self._products
        # 1^T H = Re(conj(u) (u G)) + I (Chain.mass_matrix_product of 1, H being symmetric)
        hs = (u.conj() * products[:, :n]).real + self.chain.inertia
        total = np.add.reduce   # np.sum's Python wrapper costs as much as the sum here
        return np.concatenate((psi, rho, (rho * u) @ self._velocity_map, products[:, n:2 * n], np.ones_like(psi),
                               products[:, 2 * n:].conj(), total(hs, axis=1, keepdims=True),
                               total(hs * rho, axis=1, keepdims=True)), axis=1)

    def rhs(self, row: NDArray, ys: NDArray) -> NDArray:
        """``y'`` for one row of :meth:`coefficients` and a state (6,), or for rows (B, ...)
        and states (B, 6) alike (the integrator's batched finite differences)."""
        real = row.real
        theta_1 = ys[..., 2:3]
        z = np.exp(1j * theta_1)
        k = (ys[..., 5:6] - real[..., self._p]) / real[..., self._hs]     # theta_1'
        v = ys[..., 3:5].view(complex) + z * (row[..., self._b_rho] + k * row[..., self._b_1])
        f_env, tau_env = self.environment(self.chain.axis_headings(theta_1 + real[..., self._psi]),
                                          v.view(float).reshape(v.shape + (2,)), real[..., self._rho] + k)
        force = f_env.view(complex)[..., 0]
        if self._pushed:
            force = force + self.force
        # sum_i F_i and sum_i F_i conj((A u)_i) in one product, (..., 2, 1)
        sums = row[..., self._sums].reshape(row.shape[:-1] + (2, self.n)) @ force[..., None]
        out = np.empty_like(ys)
        out[..., 0:2] = ys[..., 3:5]
        out[..., 2:3] = k
        np.multiply(sums[..., 0, :].view(float), 1.0 / self.chain.total_mass, out=out[..., 3:5])
        # 1^T Q = sum_j n_j . (A^H F)_j + sum_i tau_i = Im(conj(z) sum_i F_i conj((A u)_i)) + ...
        out[..., 5:6] = (z.conj() * sums[..., 1, :]).imag + np.add.reduce(tau_env, axis=-1, keepdims=True) \
            + self.torque
        return out


def torque_rhs_with_environment(chain: Chain, environment: Environment, joint_torque: NDArray, force: NDArray,
                                torque: NDArray, stiffness: NDArray | None = None,
                                damping: NDArray | None = None) -> Callable[[float, NDArray], NDArray]:
    """``f(t, y)`` of the torque-driven chain, ``y = (c, theta, c', omega)``, with the
    ``environment``'s forces from its own motion (its Jacobian columns: ``y[2:]``) and
    the joints' ``stiffness`` and ``damping`` (:meth:`Chain.torque_rhs`)."""
    n = chain.n_links

    def rhs(t: float, y: NDArray) -> NDArray:
        theta, omega = y[2:2 + n], y[4 + n:]
        f, tau = link_loads(chain, environment, y[2 + n:4 + n], theta, omega, force, torque)
        return chain.torque_rhs(y, joint_torque, f, tau, stiffness, damping)
    return rhs
