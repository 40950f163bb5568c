"""Ground friction on the links of a crawling body (report section 2.2).

The report names the effects (Coulomb friction that depends on the direction of motion,
stiction, viscous friction) but gives no equation; simuun uses this one (SPEC, "Crawling
friction"), so that runs compare. Per element (a link, or an appendage), with its centre
velocity split into ``v_T = v . e`` (towards the head) and ``v_N = v . n`` and the normal
load ``W = m g``::

    F_d = -W [muC_d + (muS_d - muC_d) exp(-(v_d / v_S)^2)] tanh(v_d / v_eps) - c_d v_d,   d in {T, N}

with ``muS_d = r_S muC_d``; the tangential Coulomb coefficient is ``muC_T+`` when
``v_T > 0`` (moving head-first) and ``muC_T-`` when ``v_T < 0``. The ``tanh`` is the
smooth stand-in for ``sgn`` that an ODE solver can take, and the Stribeck term makes the
force peak at about ``W muS`` just above ``v_eps`` (stiction) before it falls to the
Coulomb level ``W muC`` past ``v_S``. Near ``v = 0`` its slope is ``W muS / v_eps``: with
the default ``v_eps`` = 1 mm/s, a stiff force (see the body's embedded environment,
:mod:`fmus.body_chain.environment`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from math import exp as _exp  # bound once: element runs thousands of times per simulated second
from math import tanh as _tanh
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class NormalLoad:
    """The Coulomb forces of the law on K elements, signed as they act, (K, 2) each in the
    (T, N) columns: ``backward = -W (muC_T-, muC_N)``, and ``forward_step = -W (muC_T+ - muC_T-, 0)``
    added where ``v_d > 0``."""

    backward: NDArray
    forward_step: NDArray


class CoefficientError(ValueError):
    """A coefficient of the law out of its range; ``name`` is the coefficient's."""

    def __init__(self, name: str, fault: str):
        super().__init__(f"{name} {fault}")
        self.name = name


# coefficients that must be positive rather than only non-negative (they divide)
_POSITIVE = ("stribeck_velocity", "regularisation_velocity")


def _coefficient(default: float, unit: str, meaning: str) -> Any:
    return field(default=default, metadata={"unit": unit, "meaning": meaning})


@dataclass(frozen=True)
class GroundFriction:
    """The coefficients of the law (module docstring), SI units; defaults from the SPEC."""

    mu_t_forward: float = _coefficient(
        0.1, "1", "tangential Coulomb coefficient muC_T+ when moving head-first (v_T > 0)"
    )
    mu_t_backward: float = _coefficient(
        0.2, "1", "tangential Coulomb coefficient muC_T- when moving tail-first (v_T < 0)"
    )
    mu_n: float = _coefficient(0.4, "1", "normal Coulomb coefficient muC_N")
    stiction_ratio: float = _coefficient(1.3, "1", "stiction ratio r_S = muS / muC")
    stribeck_velocity: float = _coefficient(0.01, "m/s", "Stribeck velocity v_S")
    regularisation_velocity: float = _coefficient(0.001, "m/s", "regularisation velocity v_eps of tanh(v / v_eps)")
    viscous_t: float = _coefficient(0.0, "N.s/m", "tangential viscous coefficient c_T")
    viscous_n: float = _coefficient(0.0, "N.s/m", "normal viscous coefficient c_N")
    gravity: float = _coefficient(9.81, "m/s2", "gravitational acceleration g (normal load W = m g)")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _POSITIVE and not (value > 0 and np.isfinite(value)):
                raise CoefficientError(f.name, f"must be positive, got {value}")
            if not (value >= 0 and np.isfinite(value)):
                raise CoefficientError(f.name, f"must be a non-negative number, got {value}")
        # derived constants, set past the frozen guard (declared here: not dataclass fields)
        self._viscous: NDArray[np.float64]
        self._scalars: tuple[float, float, float]
        object.__setattr__(self, "_viscous", np.array((self.viscous_t, self.viscous_n)))
        # the scalar law's constants (element): -1 / v_S^2, 1 / v_eps, r_S - 1
        object.__setattr__(
            self,
            "_scalars",
            (-1.0 / self.stribeck_velocity**2, 1.0 / self.regularisation_velocity, self.stiction_ratio - 1.0),
        )

    def forces(self, heading: NDArray, velocity: NDArray, mass: ArrayLike) -> NDArray:
        """World-frame friction forces (..., K, 2) on K elements of ``mass`` (kg) with these
        headings (..., K) and centre velocities (..., K, 2); leading axes are a batch."""
        return self.forces_under(
            np.asarray(heading, dtype=float), np.ascontiguousarray(velocity, dtype=float), self.normal_load(mass)
        )

    def normal_load(self, mass: ArrayLike) -> NormalLoad:
        """The Coulomb forces ``W muC_d`` (:class:`NormalLoad`) of elements of ``mass`` (kg),
        normal load ``W = m g``."""
        weight = np.asarray(mass, dtype=float)[:, None] * self.gravity
        backward = weight * np.array((self.mu_t_backward, self.mu_n))
        return NormalLoad(-backward, backward - weight * np.array((self.mu_t_forward, self.mu_n)))

    def forces_under(self, heading: NDArray, velocity: NDArray, load: NormalLoad) -> NDArray:
        """:meth:`forces` under the normal ``load`` (:meth:`normal_load`), for a caller that
        evaluates it often on the same elements: float ``heading`` and C-contiguous float
        ``velocity`` arrays."""
        e = np.exp(1j * heading)  # e_i; n_i = i e_i
        world = self.on_axes(e, velocity.view(complex)[..., 0], load)
        return world.view(float).reshape(world.shape + (2,))

    def on_axes(self, axis: NDArray, velocity: NDArray, load: NormalLoad) -> NDArray:
        """:meth:`forces_under` with planar vectors as complex numbers: the forces (..., K)
        on elements with the axes ``e_i`` (..., K) and centre velocities (..., K)."""
        # (v_T + i v_N) = v conj(e_i); the float view interleaves v_T, v_N per element
        v = velocity * axis.conj()
        return self.link_frame(v.view(float).reshape(v.shape + (2,)), load).view(complex)[..., 0] * axis

    def link_frame(self, v: NDArray, load: NormalLoad) -> NDArray:
        """``(F_T, F_N)`` (..., K, 2) from ``(v_T, v_N)`` (..., K, 2) under the normal ``load``."""
        # -W muC_d, the direction-dependent coefficient by adding the step where v_d > 0:
        # fewer and cheaper numpy calls than np.where (this runs thousands of times per
        # simulated second inside a body's integration)
        coulomb = load.backward + (v > 0) * load.forward_step
        stribeck = 1.0 + (self.stiction_ratio - 1.0) * np.exp((v * v) * (-1.0 / self.stribeck_velocity**2))
        force = coulomb * stribeck * np.tanh(v * (1.0 / self.regularisation_velocity))
        if self.viscous_t or self.viscous_n:
            force -= self._viscous * v
        return force

    def element(
        self, v: complex, backward_t: float, backward_n: float, forward_step: float, slopes: bool = False
    ) -> tuple[complex, float, float]:
        """The law on one element, in Python numbers: the force ``F_T + i F_N`` from the
        velocity ``v_T + i v_N`` (``backward_t``, ``backward_n``, ``forward_step``: the
        element's :class:`NormalLoad` entries), and with ``slopes`` the slopes ``dF_T/dv_T``,
        ``dF_N/dv_N`` (else zeros; closed form: ``F_d = C g tanh(v_d / v_eps) - c_d v_d``
        with ``g = 1 + (r_S - 1) exp(-(v_d / v_S)^2)`` has ``dF_d/dv_d = C (g (1 - tanh^2) /
        v_eps - 2 (r_S - 1) exp(..) v_d tanh / v_S^2) - c_d``; at ``v_T = 0`` the one for
        ``v_T < 0``).

        The same law as :meth:`link_frame`, for a caller that evaluates it element by
        element: the grounded body's integration (:class:`fmus.body_chain.environment.GroundedStep`),
        where a numpy call on a few elements costs more than the arithmetic."""
        stribeck_scale, inverse_eps, excess = self._scalars
        v_t, v_n = v.real, v.imag
        coulomb_t = backward_t + forward_step if v_t > 0 else backward_t
        peak_t, peak_n = excess * _exp(v_t * v_t * stribeck_scale), excess * _exp(v_n * v_n * stribeck_scale)
        sign_t, sign_n = _tanh(v_t * inverse_eps), _tanh(v_n * inverse_eps)
        force = complex(
            coulomb_t * (1.0 + peak_t) * sign_t - self.viscous_t * v_t,
            backward_n * (1.0 + peak_n) * sign_n - self.viscous_n * v_n,
        )
        if not slopes:
            return force, 0.0, 0.0
        slope_t = (
            coulomb_t
            * ((1.0 + peak_t) * (1.0 - sign_t * sign_t) * inverse_eps + 2.0 * stribeck_scale * peak_t * v_t * sign_t)
            - self.viscous_t
        )
        slope_n = (
            backward_n
            * ((1.0 + peak_n) * (1.0 - sign_n * sign_n) * inverse_eps + 2.0 * stribeck_scale * peak_n * v_n * sign_n)
            - self.viscous_n
        )
        return force, slope_t, slope_n

    @classmethod
    def of(cls, values: dict[str, float]) -> GroundFriction:
        """The law from ``values`` by parameter name (missing ones: the defaults)."""
        return cls(**{name: float(values[name]) for name, *_ in PARAMETERS if name in values})


# (name, default, unit, meaning) of each coefficient, as the FMUs declare them as parameters
# (every coefficient has a float default: _coefficient)
PARAMETERS: tuple[tuple[str, float, str, str], ...] = tuple(
    (f.name, cast(float, f.default), f.metadata["unit"], f.metadata["meaning"]) for f in fields(GroundFriction)
)
