"""A thin, fast base for our pythonfmu Co-Simulation slaves.

pythonfmu calls one Python getter or setter per scalar; a 7-link body has about a
hundred variables, so that dominates a communication step. Here every Real lives in
one numpy vector indexed by value reference, so ``fmi2GetReal`` and ``fmi2SetReal`` are
single fancy-indexing operations. Subclasses declare their variables with
:meth:`ArraySlave.declare`, each output with the inputs it depends on directly (its
``<ModelStructure>`` entry) and each Real with its unit (:data:`fmus.units.UNITS`), read
inputs and parameters by name and write outputs through :meth:`ArraySlave.publish`.

An instance starts from the start values of its FMU's own ``modelDescription.xml``
(FMI 2.0: a variable's start is its value after ``fmi2Instantiate``), which are the
declared ones unless a tool rewrote them, as ``orchestrator.ssp.write_ssp`` does in the
FMU copies it stores, so that a tool applying no parameter bindings runs the stored values.

The whole internal state (every Real plus what :meth:`save_state` returns) is saved
and restored by ``fmi2GetFMUstate``/``fmi2SetFMUstate``, not just the registered
variables that pythonfmu would save by default.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from .integrate import StepIntegrator
from .units import LINK_UNITS, UNITS
from .workarounds import guard_interpreter_exit

ENVIRONMENT_INPUTS = ("theta", "vx", "vy", "omega")  # the link motion an environment FMU reads


def _parse_start(kind: type, text: str) -> float | bool | int | str:
    """A start attribute's text as a value of the Python type ``kind`` (XML Schema forms)."""
    if kind is bool:
        if text not in ("true", "false", "1", "0"):
            raise ValueError(text)
        return text in ("true", "1")
    return kind(text)


_CAUSALITY = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input, "output": Fmi2Causality.output}
_TYPES = {float: Real, bool: Boolean, int: Integer, str: String}


class ArraySlave(Fmi2Slave):
    """Base class: subclasses implement :meth:`declare_variables`, :meth:`start`,
    :meth:`advance` and :meth:`compute_outputs`."""

    description = ""

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        guard_interpreter_exit(self.resources)  # clean exit in non-Python hosts, see there
        self.author = "simuun"
        self.description = type(self).description
        self._names: list[str] = []
        self._vr: dict[str, int] = {}
        self._starts: list[Any] = []
        self._is_real: list[bool] = []
        self._causality: dict[str, str] = {}
        self._dependencies: dict[str, list[str]] = {}  # each output's direct inputs
        self._units: dict[str, str] = {}  # each Real's unit
        self.other: dict[int, Any] = {}  # non-Real values by value reference
        self.declare_variables()
        self.real = np.array([v if isinstance(v, float) else 0.0 for v in self._starts])
        self._not_real = {vr for vr, real in enumerate(self._is_real) if not real}
        self._start_from_model_description()
        self.time = 0.0
        self.started = False
        self.failure: str | None = None
        self._dirty = True

    # -- declaration -------------------------------------------------------------
    def declare(
        self,
        name: str,
        causality: str,
        start: float | bool | int | str = 0.0,
        description: str = "",
        tunable: bool = False,
        depends_on: Sequence[str] = (),
        unit: str | None = None,
    ) -> int:
        """Register one scalar; the Python type of ``start`` sets the FMI type.

        ``depends_on`` names, for an output, the inputs it is direct feedthrough of; an
        output that names none is a function of the state alone. They must be declared
        already, so a mistake stops the build (which instantiates the class). ``unit``
        (Reals only) is one of :data:`fmus.units.UNITS`, ``"1"`` when dimensionless.
        """
        if unit is not None and (not isinstance(start, float) or unit not in UNITS):
            raise ValueError(
                f"{name}: unit {unit!r} "
                + (
                    "is not one of " + ", ".join(UNITS)
                    if isinstance(start, float)
                    else "given to a variable that is not Real"
                )
            )
        if depends_on and causality != "output":
            raise ValueError(f"{name}: only outputs depend on inputs (causality {causality!r})")
        unknown = [dep for dep in depends_on if self._causality.get(dep) != "input"]
        if unknown:
            raise ValueError(f"{name} depends on {unknown}, which are not inputs declared before it")
        vr = len(self._names)
        kind = _TYPES[type(start)]
        if causality == "parameter":
            variability = Fmi2Variability.tunable if tunable else Fmi2Variability.fixed
        elif kind is Real:
            variability = Fmi2Variability.continuous
        else:
            variability = Fmi2Variability.discrete
        if kind is Real:
            getter, setter = (lambda: self.real[vr]), (lambda v: self._set_real_one(vr, v))
        else:
            self.other[vr] = start
            getter, setter = (lambda: self.other[vr]), (lambda v: self.other.__setitem__(vr, v))
        start_value = start if causality != "output" else None
        var = kind(
            name,
            start=start_value,
            causality=_CAUSALITY[causality],
            variability=variability,
            description=description or None,
            getter=getter,
            setter=None if causality == "output" else setter,
        )
        self.register_variable(var, nested=False)
        self._names.append(name)
        self._vr[name] = vr
        self._starts.append(start)
        self._is_real.append(kind is Real)
        self._causality[name] = causality
        if causality == "output":
            self._dependencies[name] = list(depends_on)
        if unit is not None:
            self._units[name] = unit
        return vr

    def declare_variables(self) -> None:
        raise NotImplementedError

    def declare_integrator(self, rtol: float, atol: float, fixed_step: float) -> None:
        """Parameters choosing how a communication step is integrated (see :meth:`integrator`)."""
        d = self.declare
        d(
            "integrator",
            "parameter",
            "dopri5",
            "dopri5 (adaptive Dormand-Prince, as ode45), ros34pw2 (adaptive "
            "Rosenbrock, L-stable, for stiff forces) or rk4 (fixed step)",
        )
        d("rtol", "parameter", rtol, "dopri5 and ros34pw2 relative tolerance", unit="1")
        d("atol", "parameter", atol, "dopri5 and ros34pw2 absolute tolerance (in the units of each state)", unit="1")
        d("fixed_step", "parameter", fixed_step, "rk4 step (s); a communication step is split evenly", unit="s")

    def integrator(self) -> StepIntegrator:
        """The integrator the parameters declared by :meth:`declare_integrator` ask for."""
        return StepIntegrator(
            str(self.value("integrator")),
            float(self.value("rtol")),
            float(self.value("atol")),
            float(self.value("fixed_step")),
        )

    def declare_link_environment(
        self, what: str, inputs: tuple[str, ...] = ENVIRONMENT_INPUTS
    ) -> tuple[np.ndarray, np.ndarray]:
        """The ports every environment FMU (fluid drag, ground friction, drag and wall
        contact) has, so a system swaps one for another: each link's ``inputs`` (by default
        ``theta``, ``vx``, ``vy``, ``omega``; walls also need ``x``, ``y``) in and its ``fx``,
        ``fy``, ``torque`` out, each link's forces from its own motion. Returns the value
        references of the inputs and of the outputs, link by link."""
        d, links = self.declare, range(1, self.n_links + 1)
        for i in links:
            for q in inputs:
                d(f"link[{i}].{q}", "input", 0.0, f"link {q} (world frame)", unit=LINK_UNITS[q])
        for i in links:
            pose = [f"link[{i}].{q}" for q in inputs]
            d(f"link[{i}].fx", "output", 0.0, f"{what} force x at the link centre (N)", unit="N", depends_on=pose)
            d(f"link[{i}].fy", "output", 0.0, f"{what} force y at the link centre (N)", unit="N", depends_on=pose)
            d(
                f"link[{i}].torque",
                "output",
                0.0,
                f"{what} torque about the link centre (N m)",
                unit="N.m",
                depends_on=pose,
            )
        return (
            self.vrs([f"link[{i}].{q}" for i in links for q in inputs]),
            self.vrs([f"link[{i}].{q}" for i in links for q in ("fx", "fy", "torque")]),
        )

    def vrs(self, names: list[str]) -> np.ndarray:
        return np.array([self._vr[n] for n in names], dtype=np.intp)

    def value(self, name: str) -> Any:
        vr = self._vr[name]
        return self.real[vr] if self._is_real[vr] else self.other[vr]

    def inputs(self) -> list[str]:
        """The inputs declared so far, in declaration order."""
        return [name for name, causality in self._causality.items() if causality == "input"]

    def output_dependencies(self) -> dict[str, list[str]]:
        """The inputs each output depends on directly, as declared with it."""
        return {name: list(deps) for name, deps in self._dependencies.items()}

    def units(self) -> dict[str, str]:
        """The unit of each Real variable declared with one."""
        return dict(self._units)

    def _start_from_model_description(self) -> None:
        """Take the start values of parameters and inputs from the FMU's modelDescription.xml.

        At build time there is no FMU around the class yet (no resources): the declared
        starts stand. A start the XML gives in a form the variable's type cannot take
        is left at the declared value; the FMU's own file is trusted as far as that.
        """
        if not self.resources:
            return
        path = Path(self.resources).parent / "modelDescription.xml"
        try:
            variables = ElementTree.parse(path).getroot().find("ModelVariables")
        except (OSError, ElementTree.ParseError):
            return
        for element in () if variables is None else variables:
            name = element.get("name")
            if name is None:
                continue
            vr = self._vr.get(name)
            if vr is None or self._causality[name] == "output" or len(element) != 1:
                continue
            text = element[0].get("start")
            if text is None:
                continue
            declared = self._starts[vr]
            try:
                value = _parse_start(type(declared), text)
            except ValueError:
                continue
            if self._is_real[vr]:
                self.real[vr] = value
            else:
                self.other[vr] = value

    # -- the FMI calls -----------------------------------------------------------
    def _set_real_one(self, vr: int, value: float) -> None:
        self.real[vr] = value
        self._dirty = True

    def get_real(self, vrs: list[int]) -> list[float]:
        if not self._not_real.isdisjoint(vrs):
            raise TypeError(f"value references {sorted(self._not_real.intersection(vrs))} are not Real")
        idx = np.asarray(vrs, dtype=np.intp)
        if self._dirty and self.started:
            self.compute_outputs()
            self._dirty = False
        return self.real[idx].tolist()

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if not self._not_real.isdisjoint(vrs):
            raise TypeError(f"value references {sorted(self._not_real.intersection(vrs))} are not Real")
        idx = np.asarray(vrs, dtype=np.intp)
        self.real[idx] = values
        self._dirty = True
        self.inputs_set(idx)

    def inputs_set(self, vrs: np.ndarray) -> None:
        """Hook called after ``fmi2SetReal`` wrote ``vrs``."""

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self.time = start_time

    def enter_initialization_mode(self) -> None:
        # Fixed parameters are set by now; starting here gives the outputs their
        # initial values during initialization mode, as masters expect. pythonfmu turns
        # an exception here into a fatal error that destroys the instance and loses the
        # message, so a bad parameter is logged as an error and fails every later step.
        try:
            self.start()
        except ValueError as exc:
            self.failure = f"{self.instance_name}: {exc}"
            self.log(self.failure, Fmi2Status.error)
            return
        self.started = True
        self._dirty = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.failure:
            self.log(self.failure, Fmi2Status.error)
            return False
        try:
            self.advance(current_time, step_size)
        except (ValueError, ArithmeticError, RuntimeError) as exc:
            self.log(f"{self.instance_name}: step at t={current_time:g} failed: {exc}", Fmi2Status.error)
            return False
        self.time = current_time + step_size
        self._dirty = True  # outputs are computed when asked for, after new inputs
        return True

    # -- state save and restore ----------------------------------------------------
    def save_state(self) -> Any:
        """Internal state beyond the variables; subclasses extend."""
        return None

    def restore_state(self, state: Any) -> None:
        pass

    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "real": self.real.copy(),
            "other": dict(self.other),
            "time": self.time,
            "started": self.started,
            "internal": copy.deepcopy(self.save_state()),
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        self.real = state["real"].copy()
        self.other = dict(state["other"])
        self.time = state["time"]
        self.started = state["started"]
        self.restore_state(copy.deepcopy(state["internal"]))
        self._dirty = True

    # -- subclass hooks --------------------------------------------------------------
    def start(self) -> None:
        """Read parameters, validate them and set the initial state."""
        raise NotImplementedError

    def advance(self, t: float, h: float) -> None:
        """Integrate the internal state from ``t`` to ``t + h`` with the inputs held."""
        raise NotImplementedError

    def compute_outputs(self) -> None:
        """Write every output into ``self.real`` from the state and the current inputs."""
        raise NotImplementedError

    def publish(self, vrs: np.ndarray, values: np.ndarray) -> None:
        self.real[vrs] = values
