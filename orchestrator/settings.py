"""Master algorithm options, checked once and stored with a system in its SSP annotation."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from .coupling import ACCELERATIONS, EXTRAPOLATIONS
from .errors import SystemDescriptionError
from .system import parse_boolean

ALGORITHMS = ("jacobi", "gauss-seidel")
ON_DIVERGENCE = ("error", "reduce")
MAX_STEPS = 10**9  # fixed steps in a run: days of wall time at the fastest
_RESOLUTION = 1e-12  # the shortest step, relative to the times it runs at
# the values each text setting may take
CHOICES = {
    "algorithm": ALGORITHMS,
    "extrapolation": tuple(EXTRAPOLATIONS),
    "acceleration": tuple(ACCELERATIONS),
    "on_divergence": ON_DIVERGENCE,
}


@dataclass
class MasterSettings:
    """How the master steps a system.

    Attributes
    ----------
    stop_time, start_time, step:
        Simulated interval and the communication step (the first step when adaptive).
    algorithm:
        ``jacobi`` (every component steps from the inputs at t) or ``gauss-seidel``.
    output_interval:
        Time between recorded rows, a multiple of ``step``; None records every step.
    extrapolation:
        How predicted inputs are held over a step: ``constant`` (the value at t), or the
        mean over the step of the ``linear`` or ``quadratic`` extrapolation.
    predict:
        Space-separated ``component.variable`` patterns (``*``, ``?`` and ``[*]`` allowed) of
        the inputs that extrapolation, iteration and step control act on; ``*`` is all.
    iterations:
        Strong coupling: repeat each step from saved FMU states up to this many times
        until the predicted inputs converge (0: explicit coupling).
    coupling_tolerance:
        Convergence of the iteration: largest change relative to the signals' size.
    acceleration, relaxation, implicitness:
        Fixed-point update (``iqn-ils`` or ``relaxation``), its (first) relaxation
        factor, and the weight of the end-of-step value in the held input (0.5: the
        trapezoidal rule, second order; 1: backward Euler).
    on_divergence:
        When the iteration does not converge: ``error``, or ``reduce`` (halve the step).
    adaptive, tolerance, min_step, max_step:
        Step-size control from the difference between the extrapolated and the reached
        values of the predicted inputs, with rollback of rejected steps.
    loop_iterations:
        Iteration limit for algebraic loops at a communication point.
    stop_when:
        ``component.variable`` of a numeric output: the run ends at the first
        communication point where it is non-zero (a goal reached, such as a sensor's
        ``exited``), recorded there, instead of running on to ``stop_time``; None: never.
    """

    stop_time: float = 10.0
    step: float = 0.01
    start_time: float = 0.0
    algorithm: str = "jacobi"
    output_interval: float | None = None
    extrapolation: str = "constant"
    predict: str = "*"
    iterations: int = 0
    coupling_tolerance: float = 1e-6
    acceleration: str = "iqn-ils"
    relaxation: float = 0.5
    implicitness: float = 0.5
    on_divergence: str = "error"
    adaptive: bool = False
    tolerance: float = 1e-4
    min_step: float = 1e-6
    max_step: float | None = None
    loop_iterations: int = 100
    stop_when: str | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in CHOICES:
                if value not in CHOICES[f.name]:
                    raise SystemDescriptionError(f"{f.name} must be one of {', '.join(CHOICES[f.name])}, got '{value}'")
            elif value is None or f.name in ("predict", "stop_when"):
                continue
            else:
                setattr(self, f.name, _convert(f.name, value, str(f.type)))  # the annotation's text
        for f in fields(self):  # numbers from a file may be INF or NaN: nothing finite follows
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise SystemDescriptionError(f"{f.name} must be a finite number, got {value}")
        if not self.step > 0:
            raise SystemDescriptionError(f"the communication step must be positive, got {self.step}")
        if not self.stop_time > self.start_time:
            raise SystemDescriptionError(f"stop time {self.stop_time} must come after start time {self.start_time}")
        self._check_resolution()
        for name in ("coupling_tolerance", "tolerance", "min_step"):
            if not getattr(self, name) > 0:
                raise SystemDescriptionError(f"{name} must be positive, got {getattr(self, name)}")
        if self.iterations < 0 or self.loop_iterations < 1:
            raise SystemDescriptionError("iterations must be >= 0 and loop_iterations >= 1")
        if not 0 < self.relaxation <= 1 or not 0 <= self.implicitness <= 1:
            raise SystemDescriptionError("relaxation must be in (0, 1] and implicitness in [0, 1]")
        if self.max_step is not None and not self.max_step >= self.min_step:
            raise SystemDescriptionError(f"max_step {self.max_step} is below min_step {self.min_step}")
        if self.output_interval is not None:
            ratio = self.output_interval / self.step
            if not (ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6):
                raise SystemDescriptionError(
                    f"output interval {self.output_interval} must be a whole multiple of the step {self.step}"
                )

    def _check_resolution(self) -> None:
        """Refuse steps time cannot resolve (t + h == t) and runs of more than
        :data:`MAX_STEPS` fixed steps, before anything counts or allocates them."""
        scale = max(abs(self.start_time), abs(self.stop_time))
        # min_step bounds the steps only when the master may shorten them
        shortened = self.adaptive or self.on_divergence == "reduce"
        for name in ("step", "min_step") if shortened else ("step",):
            if getattr(self, name) < _RESOLUTION * scale:
                raise SystemDescriptionError(
                    f"{name} {getattr(self, name):g} is below the resolution of times "
                    f"up to {scale:g} s (at least {_RESOLUTION * scale:g})"
                )
        span = self.stop_time - self.start_time
        if not self.adaptive and span / self.step > MAX_STEPS:
            raise SystemDescriptionError(
                f"stop time {self.stop_time:g} at step {self.step:g} takes "
                f"{span / self.step:.3g} steps, more than the limit of {MAX_STEPS:.0e}"
            )
        if self.adaptive:  # no step may be shorter than min_step: the first, the run, the outputs
            for name, value in (("step", self.step), ("the run", span), ("output_interval", self.output_interval)):
                if value is not None and value < self.min_step:
                    raise SystemDescriptionError(f"{name} {value:g} is shorter than min_step {self.min_step:g}")

    @property
    def steps(self) -> int:
        """Fixed steps to the stop time (the last may be short)."""
        return max(1, int(np.ceil((self.stop_time - self.start_time) / self.step - 1e-9)))

    @property
    def record_every(self) -> int:
        return 1 if self.output_interval is None else int(round(self.output_interval / self.step))

    @property
    def order(self) -> int:
        return EXTRAPOLATIONS[self.extrapolation]

    def as_dict(self) -> dict[str, str]:
        """Every option as text, for the SSP annotation."""
        return {k: str(v).lower() if isinstance(v, bool) else str(v) for k, v in asdict(self).items() if v is not None}

    @classmethod
    def from_dict(cls, values: dict[str, str], **overrides: object) -> MasterSettings:
        """Settings from stored text (unknown keys are an error), then ``overrides``."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise SystemDescriptionError(f"unknown master setting '{unknown[0]}'")
        merged: dict[str, Any] = dict(values)  # text or numbers: __post_init__ converts them
        merged.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**merged)


_EXPECTED = {"bool": "true or false", "int": "an integer"}  # else "a number"


def _convert(name: str, value: Any, kind: str) -> bool | int | float:
    """``value`` (text from a file or the command line, or a number) as the field's type
    (``"bool"``, ``"int"``, or a float type), refused in one line naming the setting."""
    try:
        if kind == "bool":
            return parse_boolean(value)
        if kind == "int":
            out = int(float(value)) if isinstance(value, str) else int(value)
            if float(value) != out:  # 2.5 or "2.5" is not an iteration count
                raise ValueError
            return out
        return float(value)
    except (TypeError, ValueError):
        raise SystemDescriptionError(f"{name} must be {_EXPECTED.get(kind, 'a number')}, got {value!r}") from None
