"""Monolithic swimmer: the explicit-gait swimmer as one ODE, the reference for co-simulation.

The same equations the co-simulated system splits over three FMUs (body chain, fluid
drag, explicit gait) are integrated here as a single ODE, with the drag evaluated inside
the right-hand side, so there is no coupling error at all:

* body (report section 2.1): the free-floating chain of :mod:`fmus.body_chain.dynamics`
  in prescribed-motion mode, state ``y = (c, theta_1, c', L)`` (centre of mass, head
  heading, centre-of-mass velocity, angular momentum about the centre of mass);
* fluid drag (section 3.1, eq. 1): ``F_T = -lambda_T sgn(v_T) v_T^2`` and
  ``F_N = -lambda_N sgn(v_N) v_N^2`` at each link centre, or optionally the same law per
  unit length integrated along each link (:func:`fmus.drag_model.forces.distributed_drag`);
* explicit gait (section 3.2.1, eq. 3): ``phi_i(t) = A_i sin(2 pi f t + i phi_lag) - psi``,
  or its variations ``sigma_i [A_i sin(2 pi f t + k_i phi_lag) - psi]`` (:mod:`fmus.cpg.gait`).

``scipy.integrate.solve_ivp`` integrates it with tight tolerances and samples it on a
uniform output grid; the mean swimming velocity U obtained from this run is what the
co-simulation's U is measured against.
"""

from __future__ import annotations

import cmath
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from math import pi, radians
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from fmus.body_chain.dynamics import Chain, link_inertia
from fmus.cpg.gait import GAITS, joint_motion, joint_pattern
from fmus.cpg.muscle import MuscleGains, joint_torque
from fmus.cpg.neural import Network, load_config
from fmus.drag_model.forces import distributed_drag, point_drag
from fmus.drag_model.friction import GroundFriction
from orchestrator.system import System

from .crawlers import Crawler
from .metrics import SwimmingMetrics, middle_links, undulation_metrics
from .roles import Roles
from .swimmers import Swimmer

# solve_ivp's methods by name
Method = Literal["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"]


@dataclass
class SwimmerParams:
    """Explicit-gait swimmer. Scalars apply to every link (or joint); sequences give one
    value per link (mass, length, width, lambda_t, lambda_n) or per joint (amplitude).

    Defaults: the report's seven-link smooth body (lambda_T = 1, lambda_N = 10 kg/m) with
    A = 30 deg, f = 1 Hz, phi_lag = 2 pi / N, psi = 0 and the SPEC's default links.
    """

    n_links: int = 7
    link_length: float | ArrayLike = 0.1  # m
    link_mass: float | ArrayLike = 0.1  # kg
    link_width: float | ArrayLike = 0.0  # m (0: uniform rod)
    shape: str = "cylinder"  # 'cylinder' or 'rectangle'
    lambda_t: float | ArrayLike = 1.0  # kg/m, eq. 1
    lambda_n: float | ArrayLike = 10.0  # kg/m, eq. 1
    amplitude: float | ArrayLike = radians(30)  # rad, A_i of eq. 3
    frequency: float = 1.0  # Hz, f of eq. 3
    phase_lag: float | None = None  # rad, phi_lag of eq. 3 (None: 2 pi / N)
    offset: float = 0.0  # rad, psi of eq. 3
    law: str = GAITS[0]  # joint law, fmus.cpg.gait
    distributed: bool = False  # drag integrated along each link

    @classmethod
    def of(cls, model: Swimmer | Crawler) -> SwimmerParams:
        """The body and gait of the co-simulated :class:`~simuun.swimmers.Swimmer` (or of
        :class:`~simuun.crawlers.Crawler`, in the default fluid), its defaults of None resolved."""
        model = model.resolved()
        drag: dict[str, Any] = (
            {}
            if isinstance(model, Crawler)
            else dict(lambda_t=model.lambda_t, lambda_n=model.lambda_n, distributed=model.distributed_drag)
        )
        assert model.offset is not None  # resolved
        return cls(
            n_links=model.n_links,
            link_length=model.link_length,
            link_mass=model.link_mass,
            amplitude=model.amplitude,
            frequency=model.frequency,
            phase_lag=model.phase_lag,
            offset=model.offset,
            law=model.law,
            **drag,
        )

    def per_link(self, value: float | ArrayLike) -> NDArray:
        return np.broadcast_to(np.asarray(value, dtype=float), (self.n_links,)).copy()

    @property
    def lag(self) -> float:
        return 2 * pi / self.n_links if self.phase_lag is None else float(self.phase_lag)

    def joint_amplitudes(self) -> NDArray:
        return np.broadcast_to(np.asarray(self.amplitude, dtype=float), (self.n_links - 1,)).copy()

    def chain(self) -> Chain:
        mass, length = self.per_link(self.link_mass), self.per_link(self.link_length)
        return Chain(mass, length, link_inertia(mass, length, self.per_link(self.link_width), self.shape))


@dataclass
class SwimmerRun:
    """Samples of a monolithic run on a uniform time grid."""

    time: NDArray  # (T,)
    position: NDArray  # (T, N, 2) link centres
    heading: NDArray  # (T, N) link headings theta_i
    velocity: NDArray  # (T, N, 2) link centre velocities
    angular_rate: NDArray  # (T, N)
    com: NDArray  # (T, 2) centre of mass
    com_velocity: NDArray  # (T, 2)
    nfev: int  # right-hand side evaluations
    wall_time: float  # s, integration and sampling

    @property
    def joint_angle(self) -> NDArray:
        return np.diff(self.heading, axis=1)

    @property
    def _middle(self) -> NDArray:
        return np.array(middle_links(self.position.shape[1])) - 1

    @property
    def middle(self) -> NDArray:
        """(T, 2) centre of the middle link; for even N the midpoint of the two middle
        links' centres (SPEC, mean swimming velocity)."""
        return self.position[:, self._middle].mean(axis=1)

    def metrics(self, link_lengths: ArrayLike) -> SwimmingMetrics:
        """U, V, ``|U/V|`` and heading rate of this run, by the co-simulation's own analysis."""
        return undulation_metrics(
            self.time, self.middle, self.heading[:, self._middle].mean(axis=1), self.joint_angle, link_lengths
        )


def _gait_kinematics(params: SwimmerParams, chain: Chain) -> Callable[[float, NDArray], tuple]:
    """``kinematics(t, y)``: the axes ``e_j`` (complex), angular rates and link-centre
    velocities (complex) of the body under eq. 3 in the state ``y = (c, theta_1, c', L)``."""
    n = chain.n_links
    a_mat = chain.A.astype(complex)
    g_mat = chain.G.astype(complex)
    inertia = chain.inertia
    w_gait = 2 * pi * params.frequency
    # eq. 3 summed along the chain: theta_j - theta_1 = sum_{i<j} phi_i. With
    # K_j = sum_{i<j} sigma_i A_i exp(i k_i phi_lag), the headings are
    # Im(K exp(i 2 pi f t)) - psi sum_{i<j} sigma_i and their rates 2 pi f Re(K exp(i 2 pi f t)).
    k, sigma = joint_pattern(params.law, n - 1)
    k_gait = np.concatenate(([0.0], np.cumsum(sigma * params.joint_amplitudes() * np.exp(1j * params.lag * k))))
    offset_sum = params.offset * np.concatenate(([0.0], np.cumsum(sigma)))

    def kinematics(t: float, y: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        kr = k_gait * cmath.exp(1j * w_gait * t)
        z = np.exp(1j * (kr.imag + (y[2] - offset_sum)))  # e_j
        rho = w_gait * kr.real  # theta_j' - theta_1'
        # 1^T H with H_jk = G_jk cos(theta_j - theta_k) + I_j delta_jk (G symmetric)
        hs = (z.conj() * (g_mat @ z)).real + inertia
        omega = rho + (y[5] - hs @ rho) / hs.sum()  # L = 1^T H omega
        return z, omega, complex(y[3], y[4]) + 1j * (a_mat @ (omega * z))

    return kinematics


def swimmer_rhs(params: SwimmerParams, chain: Chain | None = None) -> Callable[[float, NDArray], NDArray]:
    """Right-hand side ``f(t, y)`` of the swimmer for ``y = (c, theta_1, c', L)``.

    Per call: the gait (eq. 3) at phase ``2 pi f t``, the headings and angular rates that
    the prescribed shape and the momentum ``L`` imply, the link-centre velocities, the
    drag (eq. 1) and its resultant force and torque about the centre of mass. It computes
    what :meth:`Chain.prescribed_rhs` does with the drag of
    :func:`fmus.drag_model.forces.point_drag`, with planar vectors held as complex
    numbers (``e_j = exp(i theta_j)``, ``n_j = i e_j``) to keep the numpy calls few: the
    cost of a call is mostly per-call overhead for the few links of a swimmer.
    """
    chain = chain or params.chain()
    n = chain.n_links
    a_t = np.ascontiguousarray(chain.A.T).astype(complex)
    total_mass = chain.total_mass
    kinematics = _gait_kinematics(params, chain)
    lam_t, lam_n = params.per_link(params.lambda_t), params.per_link(params.lambda_n)
    lam_tn = np.column_stack((lam_t, lam_n)).ravel()  # matches a complex array's float view
    length = chain.length
    vdot = np.vdot

    def rhs(t: float, y: NDArray) -> NDArray:
        z, omega, v = kinematics(t, y)
        # eq. 1: (v_T + i v_N) = v conj(e); the float view interleaves v_T, v_N per link
        w = (v * z.conj()).view(float)
        force = (lam_tn * w * np.abs(w)).view(complex) * z  # minus the drag, world frame
        f_sum = force.sum() / -total_mass
        # torque about the centre of mass: sum_j n_j . (A^T F)_j = Im(sum_j conj(e_j) (A^T F)_j)
        return np.array((y[3], y[4], omega[0], f_sum.real, f_sum.imag, -vdot(z, a_t @ force).imag))

    def rhs_distributed(t: float, y: NDArray) -> NDArray:
        z, omega, v = kinematics(t, y)
        f, tau = distributed_drag(np.angle(z), v.view(float).reshape(n, 2), omega, length, lam_t, lam_n)
        force = f.view(complex).ravel()
        f_sum = force.sum() / total_mass
        return np.array((y[3], y[4], omega[0], f_sum.real, f_sum.imag, vdot(z, a_t @ force).imag + tau.sum()))

    return rhs_distributed if params.distributed else rhs


def crawler_rhs(
    params: SwimmerParams, law: GroundFriction, chain: Chain | None = None
) -> Callable[[float, NDArray], NDArray]:
    """Right-hand side ``f(t, y)`` of the explicit-gait crawler for ``y = (c, theta_1, c', L)``:
    the swimmer's kinematics (exact eq. 3, no expansion) with the ground friction ``law``
    (report 2.2, :class:`fmus.drag_model.friction.GroundFriction`) at each link centre."""
    chain = chain or params.chain()
    n = chain.n_links
    a_t = np.ascontiguousarray(chain.A.T).astype(complex)
    total_mass = chain.total_mass
    mass = chain.mass
    kinematics = _gait_kinematics(params, chain)

    def rhs(t: float, y: NDArray) -> NDArray:
        z, omega, v = kinematics(t, y)
        force = law.forces(np.angle(z), v.view(float).reshape(n, 2), mass).view(complex).ravel()
        f_sum = force.sum() / total_mass
        # torque about the centre of mass, as in swimmer_rhs
        return np.array((y[3], y[4], omega[0], f_sum.real, f_sum.imag, np.vdot(z, a_t @ force).imag))

    return rhs


def simulate_swimmer(
    params: SwimmerParams | None = None,
    stop_time: float = 15.0,
    output_interval: float = 0.01,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: Method = "DOP853",
    rhs: Callable[[float, NDArray], NDArray] | None = None,
) -> SwimmerRun:
    """Integrate the explicit-gait swimmer (eq. 1 drag, eq. 3 gait) from rest; with ``rhs``
    (e.g. :func:`crawler_rhs`) the same body under other forces.

    Initial condition: centre of mass at the origin and at rest, zero angular momentum,
    head heading 0, shape given by eq. 3 at ``t = 0``. Samples every ``output_interval``
    seconds from 0 to ``stop_time`` (both included; ``stop_time`` is rounded to a whole
    number of intervals), interpolated by the method's dense output. ``wall_time`` covers
    the integration and the sampling.
    """
    params = params or SwimmerParams()
    if not stop_time > 0 or not output_interval > 0:
        raise ValueError("stop_time and output_interval must be positive")
    start = _time.perf_counter()
    chain = params.chain()
    n_out = int(round(stop_time / output_interval))
    t_eval = np.linspace(0.0, n_out * output_interval, n_out + 1)
    sol = solve_ivp(
        rhs or swimmer_rhs(params, chain),
        (0.0, t_eval[-1]),
        np.zeros(6),
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(f"monolithic integration failed: {sol.message}")
    y = sol.y.T  # (T, 6)

    # reconstruct the body on the output grid, vectorised over time
    amp, lag = params.joint_amplitudes(), params.lag
    phi, phi_rate, _ = joint_motion(
        2 * pi * params.frequency * t_eval[:, None], amp, params.frequency, lag, params.offset, params.law
    )
    heading = y[:, 2:3] + np.concatenate((np.zeros((len(t_eval), 1)), np.cumsum(phi, axis=1)), axis=1)
    rho = np.concatenate((np.zeros((len(t_eval), 1)), np.cumsum(phi_rate, axis=1)), axis=1)
    c, s = np.cos(heading), np.sin(heading)
    cosd = c[:, :, None] * c[:, None, :] + s[:, :, None] * s[:, None, :]
    hs = np.einsum("jk,tjk->tk", chain.G, cosd) + chain.inertia
    omega = rho + ((y[:, 5] - np.einsum("tk,tk->t", hs, rho)) / hs.sum(axis=1))[:, None]
    position = np.stack((y[:, :1] + c @ chain.A.T, y[:, 1:2] + s @ chain.A.T), axis=-1)
    velocity = np.stack((y[:, 3:4] - (omega * s) @ chain.A.T, y[:, 4:5] + (omega * c) @ chain.A.T), axis=-1)
    wall = _time.perf_counter() - start
    return SwimmerRun(
        time=t_eval,
        position=position,
        heading=heading,
        velocity=velocity,
        angular_rate=omega,
        com=y[:, :2].copy(),
        com_velocity=y[:, 3:5].copy(),
        nfev=int(sol.nfev),
        wall_time=wall,
    )


def reference_metrics(
    swimmer: Swimmer, stop_time: float = 15.0, rtol: float = 1e-9, atol: float = 1e-11
) -> SwimmingMetrics:
    """The metrics of ``swimmer`` integrated monolithically, tightly by default: what the
    co-simulation's are measured against (tests, benchmarks)."""
    params = SwimmerParams.of(swimmer)
    run = simulate_swimmer(params, stop_time=stop_time, rtol=rtol, atol=atol)
    return run.metrics(params.per_link(params.link_length))


def simulate_crawler(
    params: SwimmerParams,
    law: GroundFriction,
    stop_time: float = 15.0,
    output_interval: float = 0.01,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    method: Method = "LSODA",
) -> SwimmerRun:
    """Integrate the explicit-gait crawler (ground friction ``law``, eq. 3) from rest with a
    method that switches to BDF where the friction's slope near rest makes the equations
    stiff (LSODA: three times faster here than Radau at the same tolerance)."""
    return simulate_swimmer(
        params, stop_time, output_interval, rtol, atol, method, rhs=crawler_rhs(params, law, params.chain())
    )


def crawler_reference_metrics(
    crawler: Crawler, stop_time: float = 15.0, rtol: float = 1e-8, atol: float = 1e-12
) -> SwimmingMetrics:
    """The metrics of ``crawler`` integrated monolithically, what ``simuun crawl`` is measured against."""
    params = SwimmerParams.of(crawler)
    run = simulate_crawler(params, crawler.friction, stop_time=stop_time, rtol=rtol, atol=atol)
    return run.metrics(params.per_link(params.link_length))


# -- the neural-control swimmer (section 3.2.2) -------------------------------------------


def cpg_swimmer_rhs(system: System) -> tuple[Callable[[float, NDArray], NDArray], NDArray, Chain]:
    """Right-hand side ``f(t, y)`` of :class:`~simuun.swimmers.CpgSwimmer`'s system as one
    ODE, its initial state and the body's chain, from the values the system gives its FMUs
    (set or their start values), so that the reference runs what the co-simulation runs.

    ``y = (neural state, c, theta, c', omega)``: the CPG's leaky integrators
    (:class:`fmus.cpg.neural.Network`), whose motoneurons drive the muscles of
    :mod:`fmus.cpg.muscle` on the body's current joint angles and rates, the torque-driven
    chain (:meth:`Chain.torque_rhs`) and the drag of eq. 1 on its current link velocities:
    no input is held over any interval.
    """
    roles = Roles.of(system)
    assert roles is not None  # a swimmer's system records its body
    n = roles.links
    value: Callable[[str], Any] = system.get  # FMI values: the numbers, and the shapes' and config's text
    mass = np.array([value(f"body.link[{i}].mass") for i in range(1, n + 1)], dtype=float)
    length = np.array([value(f"body.link[{i}].length") for i in range(1, n + 1)], dtype=float)
    width = np.array([value(f"body.link[{i}].width") for i in range(1, n + 1)], dtype=float)
    shapes = [str(value(f"body.link[{i}].shape")) for i in range(1, n + 1)]
    chain = Chain(mass, length, link_inertia(mass, length, width, shapes))
    network = Network(load_config(str(value("cpg.config") or "")))
    driving = network.motoneurons[np.array(network.config.joint_map(n - 1)) - 1]  # (joints, 2)
    gains = MuscleGains(*(float(value(f"cpg.{k}")) for k in ("alpha", "beta", "gamma", "delta")))
    neural = network.field((float(value("cpg.tonic_left")), float(value("cpg.tonic_right"))))
    # the drag model's values, or the body's where it carries its fluid (the embedded coupling)
    drag = "body.drag" if "drag" not in system.components else "drag"
    lambda_t = float(value(f"{drag}.lambda_t")) * np.array(
        [value(f"{drag}.link[{i}].scale_t") for i in range(1, n + 1)]
    )
    lambda_n = float(value(f"{drag}.lambda_n")) * np.array(
        [value(f"{drag}.link[{i}].scale_n") for i in range(1, n + 1)]
    )
    drag_length = (
        length
        if drag == "body.drag"
        else np.array([value(f"drag.link[{i}].length") for i in range(1, n + 1)], dtype=float)
    )
    distributed = bool(value(f"{drag}.distributed"))
    m = network.n_states

    def rhs(t: float, y: NDArray) -> NDArray:
        neurons, body = y[:m], y[m:]
        theta, v_c, omega = body[2 : 2 + n], body[2 + n : 4 + n], body[4 + n :]
        activity = network.output(neurons)[driving]
        u = joint_torque(activity[:, 0], activity[:, 1], np.diff(theta), np.diff(omega), gains)
        velocity = chain.velocities(v_c, theta, omega)
        if distributed:
            force, torque = distributed_drag(theta, velocity, omega, drag_length, lambda_t, lambda_n)
        else:
            force, torque = point_drag(theta, velocity, lambda_t, lambda_n), np.zeros(n)
        return np.concatenate((neural(t, neurons), chain.torque_rhs(body, u, force, torque)))

    com = np.array([value("body.x0"), value("body.y0")], dtype=float)
    phi0 = np.array([value(f"body.joint[{i}].angle0") for i in range(1, n)], dtype=float)
    theta0 = float(value("body.heading0")) + chain.S @ phi0
    y0 = np.concatenate((network.initial_state(float(value("cpg.left_bias"))), com, theta0, np.zeros(2 + n)))
    return rhs, y0, chain


def cpg_reference_metrics(
    system: System,
    stop_time: float = 15.0,
    output_interval: float = 0.01,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    method: Method = "DOP853",
) -> SwimmingMetrics:
    """The metrics of the CPG swimmer ``system`` integrated monolithically, tightly by
    default: what its co-simulation is measured against. The motoneurons' kinks (activity
    cut at zero) keep the steps short: 15 s take minutes at these tolerances."""
    rhs, y0, chain = cpg_swimmer_rhs(system)
    n = chain.n_links
    t_eval = np.linspace(0.0, stop_time, int(round(stop_time / output_interval)) + 1)
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"monolithic CPG swimmer integration failed: {sol.message}")
    body = sol.y[len(y0) - 4 - 2 * n :].T  # (T, 4 + 2N)
    heading = body[:, 2 : 2 + n]
    centres = body[:, None, :2] + np.stack(((np.cos(heading) @ chain.A.T), np.sin(heading) @ chain.A.T), axis=-1)
    middle = np.array(middle_links(n)) - 1
    return undulation_metrics(
        t_eval, centres[:, middle].mean(axis=1), heading[:, middle].mean(axis=1), np.diff(heading, axis=1), chain.length
    )
