"""The fluid drag's FMI variables, shared by the adapters that apply eq. 1 (the drag model
alone, the environment of drag and wall contact, and the body carrying its fluid,
:mod:`fmus.body_chain.environment`): coefficients ``lambda_t`` and ``lambda_n`` for all
links, scaled per link by ``link[i].scale_t`` and ``link[i].scale_n``, and the choice of the
centre-point or the distributed form (:mod:`.forces`), all turned into one
:class:`~.forces.FluidDragLaw`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .forces import FluidDragLaw

if TYPE_CHECKING:  # the slave the mixin goes into, as type checkers see it
    from ..slave import ArraySlave

    _Slave = ArraySlave
else:
    _Slave = object


class FluidDrag(_Slave):
    """Mixin for an :class:`~fmus.slave.ArraySlave` with ``n_links`` links."""

    def declare_drag(self, prefix: str = "", lengths: bool = True, tunable: bool = True) -> None:
        """The drag's parameters, each name after ``prefix``; ``lengths``: the links' own
        ``link[i].length`` too (an FMU that knows the links' lengths otherwise passes them to
        :meth:`drag_law`); ``tunable``: the coefficients may change between steps."""
        n, d, p = self.n_links, self.declare, prefix
        self._drag_prefix = prefix
        d(f"{p}lambda_t", "parameter", 1.0, "tangential drag coefficient lambda_T (kg/m)", tunable=tunable, unit="kg/m")
        d(f"{p}lambda_n", "parameter", 10.0, "normal drag coefficient lambda_N (kg/m)", tunable=tunable, unit="kg/m")
        d(f"{p}distributed", "parameter", False, "integrate the drag along each link (adds a torque)")
        for i in range(1, n + 1):
            d(f"{p}link[{i}].scale_t", "parameter", 1.0, "factor on lambda_t for this link", tunable=tunable, unit="1")
            d(f"{p}link[{i}].scale_n", "parameter", 1.0, "factor on lambda_n for this link", tunable=tunable, unit="1")
            if lengths:
                d(f"link[{i}].length", "parameter", 0.1, "link length (m), for the distributed drag", unit="m")
        links = range(1, n + 1)
        self._vr_scale = self.vrs([f"{p}link[{i}].scale_{q}" for q in ("t", "n") for i in links])
        self._vr_length = self.vrs([f"link[{i}].length" for i in links])
        # the Real values the law is made of: setting one makes drag() build it anew
        self._drag_vrs = {self._vr[f"{p}lambda_t"], self._vr[f"{p}lambda_n"], *self._vr_scale.tolist()}
        self._law: FluidDragLaw | None = None

    def drag_law(self, length: NDArray | None = None) -> FluidDragLaw:
        """Eq. 1 with the parameters' values now, on links of ``length`` (m; None: the
        ``link[i].length`` parameters); a negative coefficient or factor, or a length that
        is not positive, is a ValueError."""
        p = self._drag_prefix
        scale_t, scale_n = self.real[self._vr_scale].reshape(2, -1)
        lambda_t, lambda_n = self.real[self._vr[f"{p}lambda_t"]], self.real[self._vr[f"{p}lambda_n"]]
        if not (lambda_t >= 0 and lambda_n >= 0 and np.all(scale_t >= 0) and np.all(scale_n >= 0)):
            raise ValueError("drag coefficients and their per-link factors must be non-negative")
        length = self.real[self._vr_length] if length is None else np.asarray(length, dtype=float)
        if np.any(~(length > 0)):
            raise ValueError(f"link lengths must be positive, got {length}")
        return FluidDragLaw(lambda_t * scale_t, lambda_n * scale_n, length, bool(self.value(f"{p}distributed")))

    def check_drag(self) -> None:
        """Build the law from the parameters as they start (a bad value is a ValueError)."""
        self._law = self.drag_law()

    def inputs_set(self, vrs: NDArray) -> None:
        # the coefficients are tunable: the law is rebuilt, and checked, when next used
        if self._law is not None and not self._drag_vrs.isdisjoint(vrs.tolist()):
            self._law = None
        super().inputs_set(vrs)

    def drag(self, heading: NDArray, velocity: NDArray, omega: NDArray) -> tuple[NDArray, NDArray]:
        """Eq. 1 on every link: world-frame forces (N, 2) and torques (N,), by the law of the
        parameters' latest values (building it costs more than applying it on 7 links)."""
        if self._law is None:
            self._law = self.drag_law()
        return self._law.forces(heading, velocity, omega)
