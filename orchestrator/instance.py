"""A running FMU instance, driven through fmpy's ctypes bindings with little overhead.

fmpy's convenience methods build new ctypes arrays on every call. A master makes the
same calls with the same value references at every step, so here value references and
value buffers are allocated once (:class:`RealBatch`) and the raw FMI functions are
called directly, checking the status ourselves.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from .archive import MAX_UNPACKED_BYTES, extract_archive, unpacked_size
from .errors import ArchiveError, SimulationError
from .system import Component

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class ComponentError(SimulationError):
    """An FMI call returned discard, error or fatal."""


@dataclass
class LogBook:
    """FMU log messages, by instance name."""

    messages: dict[str, list[tuple[str, str]]] = field(default_factory=dict)

    def add(self, instance: str, status: int, message: str) -> None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        self.messages.setdefault(instance, []).append((label, message))

    def last_problem(self, instance: str) -> str | None:
        for label, message in reversed(self.messages.get(instance, [])):
            if label in ("warning", "discard", "error", "fatal"):
                return message
        return None


def _callbacks(log: LogBook) -> fmi2CallbackFunctions:
    def logger(
        env: object, instance_name: bytes | None, status: int, category: bytes | None, message: bytes | None
    ) -> None:
        log.add((instance_name or b"").decode(errors="replace"), status, (message or b"").decode(errors="replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:  # fmpy's proxy formats printf-style messages before they reach Python
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(callbacks))
    except Exception:  # noqa: BLE001 - without the proxy, messages stay unformatted
        pass
    return callbacks


class RealBatch:
    """Preallocated value references and values for one repeated getReal/setReal.

    ``values``, when given, is the float64 buffer to read into and send from (a
    contiguous slice of the master's signals, so that a get needs no copy); otherwise
    the batch has its own."""

    def __init__(self, instance: Instance, vrs: list[int], values: np.ndarray | None = None):
        self.instance = instance
        self.n = len(vrs)
        self.vr = (ctypes.c_uint32 * self.n)(*vrs)
        self.values = np.zeros(self.n) if values is None else values
        if self.values.shape != (self.n,) or self.values.dtype != np.float64 or not self.values.flags.c_contiguous:
            raise ValueError("a batch's buffer must be a contiguous float64 vector of one value per reference")
        self._ptr = self.values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def get(self) -> np.ndarray:
        if self.n:
            inst = self.instance
            status = inst._get_real(inst.handle, self.vr, self.n, self._ptr)
            if status > 1:
                raise inst.failure("fmi2GetReal", status)
        return self.values

    def set(self, values: np.ndarray) -> None:
        self.values[:] = values
        self.send()

    def send(self) -> None:
        """Set the inputs to the values in the buffer."""
        if self.n:
            inst = self.instance
            inst.inputs_written()
            status = inst._set_real(inst.handle, self.vr, self.n, self._ptr)
            if status > 1:
                raise inst.failure("fmi2SetReal", status)


class Instance:
    """One instantiated FMU of a :class:`~orchestrator.system.Component`."""

    def __init__(
        self, component: Component, unzip_dir: Path, log: LogBook, max_unpacked_bytes: int = MAX_UNPACKED_BYTES
    ):
        """Unpack the component's FMU into ``unzip_dir``, a new folder the caller names
        (never after the component: a name is text from a file), with at most
        ``max_unpacked_bytes``, and load it."""
        self.name = component.name
        self.component = component
        self.log = log
        model = component.model
        try:
            extract_archive(model.path, unzip_dir, max_unpacked_bytes=max_unpacked_bytes)
        except ArchiveError as exc:
            raise ArchiveError(f"component '{self.name}': {exc}") from None
        self.unpacked_bytes = unpacked_size(unzip_dir)
        self.fmu = FMU2Slave(
            guid=model.guid,
            unzipDirectory=str(unzip_dir),
            modelIdentifier=model.model_identifier,
            instanceName=self.name,
        )
        self._callbacks = _callbacks(log)  # kept alive: the FMU calls back into it
        functions = self.fmu._functions
        self._get_real = functions["fmi2GetReal"]
        self._set_real = functions["fmi2SetReal"]
        self._do_step = functions["fmi2DoStep"]
        self.handle = None
        self.time = 0.0
        self.broken = 0  # 1: failed with an error, 2: with a fatal error
        # FMI 2.0: outputs change only by a step, an input or a state set; inputs only when set.
        # Counting both lets the exchange skip reading outputs, or writing inputs, unchanged.
        self.version = 0  # outputs may have changed
        self.inputs_version = 0  # inputs were written

    def inputs_written(self) -> None:
        self.version += 1
        self.inputs_version += 1

    # -- error handling -----------------------------------------------------------
    def failure(self, function: str, status: int | str) -> ComponentError:
        # after an error an FMU may only be freed; after a fatal error not even that
        if status in (3, 4, "failed"):
            self.broken = max(self.broken, 2 if status == 4 else 1)
        label = _STATUS[status] if isinstance(status, int) and status < len(_STATUS) else status
        detail = self.log.last_problem(self.name)
        return ComponentError(
            f"component '{self.name}' failed in {function} at t={self.time:g} "
            f"({label})" + (f": {detail}" if detail else "")
        )

    def _guard(self, function: str, call: Callable[..., Any], *args: Any) -> Any:
        before = len(self.log.messages.get(self.name, []))
        try:
            result = call(*args)
        except Exception as exc:  # fmpy raises FMICallException (and plain Exception on instantiate)
            status = getattr(exc, "status", "failed")
            raise self.failure(function, status) from None
        # Some exporters (pythonfmu among them) cannot return an error from every call
        # and log it instead; an error logged by the call is its failure.
        logged = self.log.messages.get(self.name, [])[before:]
        if any(label in ("error", "fatal") for label, _ in logged):
            raise self.failure(function, "logged an error")
        return result

    # -- life cycle -----------------------------------------------------------------
    def instantiate(self) -> None:
        self._guard("fmi2Instantiate", self.fmu.instantiate, False, self._callbacks, True)
        self.handle = self.fmu.component

    def set_values(self, values: Mapping[str, object]) -> None:
        """Set start values of any type, by variable name."""
        self.inputs_written()
        by_type: dict[str, tuple[list[int], list[object]]] = {}
        for name, value in values.items():
            var = self.component.model.variables[name]
            vrs, vals = by_type.setdefault(var.type, ([], []))
            vrs.append(var.value_reference)
            vals.append(value)
        setters = {
            "Real": self.fmu.setReal,
            "Integer": self.fmu.setInteger,
            "Enumeration": self.fmu.setInteger,
            "Boolean": self.fmu.setBoolean,
            "String": self.fmu.setString,
        }
        for kind, (vrs, vals) in by_type.items():
            self._guard(f"fmi2Set{'Integer' if kind == 'Enumeration' else kind}", setters[kind], vrs, vals)

    def get_values(self, kind: str, vrs: list[int]) -> list[Any]:
        getters = {
            "Real": self.fmu.getReal,
            "Integer": self.fmu.getInteger,
            "Enumeration": self.fmu.getInteger,
            "Boolean": self.fmu.getBoolean,
            "String": self.fmu.getString,
        }
        values: list[Any] = self._guard(f"fmi2Get{kind}", getters[kind], vrs)
        return values

    def setup(self, start_time: float, stop_time: float) -> None:
        self.time = start_time
        self._guard("fmi2SetupExperiment", self.fmu.setupExperiment, None, start_time, stop_time)

    def enter_initialization(self) -> None:
        self.version += 1
        self._guard("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        self.version += 1
        self._guard("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        self.version += 1
        status = self._do_step(self.handle, t, h, 1)  # the prototype converts the floats
        if status > 1:
            raise self.failure("fmi2DoStep", status)
        self.time = t + h

    def get_state(self) -> Any:
        """The FMU's state: fmpy's opaque pointer to it."""
        return self._guard("fmi2GetFMUstate", self.fmu.getFMUstate)

    def set_state(self, state: Any) -> None:
        self.inputs_written()
        self._guard("fmi2SetFMUstate", self.fmu.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        self._guard("fmi2FreeFMUstate", self.fmu.freeFMUstate, state)

    def terminate(self) -> None:
        if self.handle is not None and not self.broken:
            self.fmu.fmi2Terminate(self.handle)

    def free(self) -> None:
        if self.handle is not None and self.broken < 2:
            self.fmu.freeInstance()
        self.handle = None
