"""A model's parameters, declared once beside its fields: default, unit, one-line
description and the checks its values must pass.

Every field of a model (:class:`~simuun.model.Model`) is made by :func:`parameter`, which
stores what the rest of simuun needs to know about it in the field's metadata: the
documentation (``unit``, ``doc``), the command line's options (generated from them, angles
taking degrees there), the sweeps (``build``: a value that fixes the FMUs' variables, by
which cases share their FMUs) and the checks of :func:`check_parameters`. SI units and
radians everywhere in Python.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from orchestrator.errors import SimuunError

# What a model's per-element value counts: links, or joints (one fewer)
PER = ("link", "joint")


@dataclass(frozen=True)
class Parameter:
    """What :func:`parameter` declared of one field."""

    name: str
    default: Any
    unit: str
    doc: str
    build: bool = False
    per: str | None = None
    choices: tuple[str, ...] | None = None
    bound: float | None = None
    low: float | None = None
    strict: bool = False
    option: str | None = None
    cli: bool = True
    type: str = ""

    @property
    def angle(self) -> bool:
        """Whether the value is an angle in radians (the command line takes degrees)."""
        return self.unit in ("rad", "rad/s")

    @property
    def flag(self) -> str:
        """The command-line option: ``--`` and the name with dashes, unless declared otherwise."""
        return "--" + (self.option or self.name.replace("_", "-"))


def parameter(
    default: Any,
    unit: str = "",
    doc: str = "",
    *,
    build: bool = False,
    per: str | None = None,
    choices: Sequence[str] | None = None,
    bound: float | None = None,
    low: float | None = None,
    strict: bool = False,
    option: str | None = None,
    cli: bool = True,
) -> Any:
    """A dataclass field with its default and what :class:`Parameter` records of it.

    Parameters
    ----------
    default:
        The value when none is given (None: derived from the others, as ``doc`` says).
    unit:
        SI unit (``"m"``, ``"kg"``, ``"kg/m"``, ``"Hz"``, ``"s"``, ``"rad"``, ``"1"``), empty
        for a choice, a flag or a file.
    doc:
        One line: what the value means, and what None means when that is the default.
    build:
        The value fixes the FMUs' variables (links, sensors, parapodia) or which FMUs the
        system has: cases of a sweep that share these share their FMUs and their figures.
    per:
        ``"link"`` or ``"joint"``: one number for every element, or one per element.
    choices:
        The values a text parameter may take.
    bound:
        Largest magnitude an angle can be meant to have (radians): a larger value was
        given in degrees, and is refused saying so.
    low, strict:
        Smallest value allowed (``strict``: excluded).
    option:
        The command line's option name, when it is not the field's with dashes.
    cli:
        Offered as a command-line option.
    """
    meta = {
        "parameter": dict(
            unit=unit,
            doc=doc,
            build=build,
            per=per,
            choices=tuple(choices) if choices else None,
            bound=bound,
            low=low,
            strict=strict,
            option=option,
            cli=cli,
        )
    }
    if isinstance(default, (list, dict, set)):
        raise TypeError("parameter defaults are immutable: give a tuple")
    return field(default=default, metadata=meta)


def parameters(model: Any) -> list[Parameter]:
    """The parameters of a model class or instance, in field order."""
    found = []
    for f in fields(model):
        meta = f.metadata.get("parameter")
        if meta is None or not f.init:
            continue
        default = None if f.default is MISSING else f.default
        found.append(Parameter(f.name, default, type=str(f.type), **meta))
    return found


def build_values(model: Any) -> tuple[Any, ...]:
    """The model's kind and the values that fix its FMUs (``build`` parameters)."""
    return (type(model).__name__, *(_hashable(getattr(model, p.name)) for p in parameters(model) if p.build))


def _hashable(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def describe_value(p: Parameter, value: Any) -> str:
    """A value as a person reads it: angles in degrees, the unit after the number."""
    if value is None or isinstance(value, (bool, str)):
        return str(value)
    if isinstance(value, tuple):
        return " ".join(describe_value(p, v) for v in value)
    if isinstance(value, (int, float)):
        number = math.degrees(value) if p.angle else value
        unit = {"rad": "deg", "rad/s": "deg/s"}.get(p.unit, p.unit)
        return f"{number:g}" + (f" {unit}" if unit and unit != "1" else "")
    return str(value)


def per_element(p: Parameter, value: Any, count: int) -> float | tuple[float, ...]:
    """``value`` of a per-link or per-joint parameter as one float, or as a tuple of
    ``count`` floats; anything else refused naming the parameter."""
    if isinstance(value, bool):
        raise SimuunError(f"{p.name} is a number ({p.unit}), not {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, Sequence) and not isinstance(value, str):
        try:
            values = tuple(float(v) for v in value)
        except (TypeError, ValueError):
            raise SimuunError(f"{p.name} takes numbers, got {value!r}") from None
        if len(values) == 1:
            return values[0]
        if len(values) != count:
            raise SimuunError(
                f"{p.name} takes one number for every {p.per} or one per {p.per} ({count}), got {len(values)}"
            )
        return values
    raise SimuunError(f"{p.name} takes one number or one per {p.per} ({count}), got {value!r}")


def check_value(p: Parameter, value: Any) -> None:
    """Refuse a value of ``p`` not of its declared type (a number, a whole number, true or
    false), None where the field needs a value, or one not finite, below its least value,
    not one of its choices, or an angle too large to be meant in radians."""
    kinds = {kind.strip() for kind in p.type.split("|")}
    if value is None:
        if "None" not in kinds:
            raise SimuunError(f"{p.name} needs a value ({p.doc}), got None")
        return
    if p.choices is not None:
        if value not in p.choices:
            raise SimuunError(f"{p.name} must be one of {', '.join(p.choices)}, got {value!r}")
        return
    if kinds <= {"bool", "None"} and not isinstance(value, bool):
        raise SimuunError(f"{p.name} is True or False, got {value!r}")
    whole = bool(kinds & {"int", "tuple[int, ...]"})
    numeric = whole or any(kind == "float" or kind.startswith("tuple[float") for kind in kinds)
    for number in value if isinstance(value, tuple) else (value,):
        if numeric and (isinstance(number, bool) or not isinstance(number, (int, float))):
            raise SimuunError(f"{p.name} takes {'whole ' if whole else ''}numbers, got {value!r}")
        if whole and not isinstance(number, int):
            raise SimuunError(f"{p.name} must be a whole number, got {number!r}")
        if not numeric:
            continue
        if not math.isfinite(number):
            raise SimuunError(f"{p.name} must be a finite number, got {number}")
        if p.low is not None and (number <= p.low if p.strict else number < p.low):
            which = (
                "positive"
                if p.low == 0 and p.strict
                else "non-negative"
                if p.low == 0
                else f"{'above' if p.strict else 'at least'} {p.low:g}"
            )
            raise SimuunError(
                f"{p.name} must be {which}, got {number:g}" + (f" {p.unit}" if p.unit not in ("", "1") else "")
            )
        if p.bound is not None and abs(number) > p.bound + 1e-12:
            raise SimuunError(
                f"{p.name} is in radians: {number:g} rad is {math.degrees(number):.0f} degrees, more "
                f"than {math.degrees(p.bound):g}; for {number:g} degrees give math.radians({number:g})"
            )
