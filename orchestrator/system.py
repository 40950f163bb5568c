"""A co-simulation system: components (FMUs), connections and parameter values.

Like a Simulink diagram: components are blocks, connections wires from one output to
one or more inputs, and bus-style wildcards connect whole arrays of signals at once::

    system = System("swimmer")
    system.add_component("body", "BodyChain7Prescribed.fmu")
    system.add_component("drag", "DragModel7.fmu")
    system.connect("body.link[*].vx", "drag.link[*].vx")
    system.set("drag.lambda_n", 10.0)

Every name is checked when it is given, so a typo fails at once with the name in the
message; :meth:`System.validate` checks the wiring as a whole. ``System.annotations``
carries what an application wants to keep with a system (stored with it in SSP files,
never read by the engine).
"""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import SystemDescriptionError
from .model import Model, Variable, fill_wildcards

Value = float | int | bool | str
Match = tuple[Variable, tuple[str, ...]]  # a variable and the indices its [*] took


@dataclass(frozen=True)
class Connection:
    """One scalar wire from ``source.source_var`` to ``target.target_var``."""

    source: str
    source_var: str
    target: str
    target_var: str

    def __str__(self) -> str:
        return f"{self.source}.{self.source_var} -> {self.target}.{self.target_var}"


@dataclass
class Component:
    name: str
    model: Model
    values: dict[str, Value] = field(default_factory=dict)  # start values set before init

    @property
    def fmu(self) -> Path:
        return self.model.path


MAX_NAME_LENGTH = 255
# Unicode categories that have no place in a name: control and format characters (a
# newline, an escape sequence, a right-to-left override) and line separators.
_HIDDEN = ("Cc", "Cf", "Cs", "Zl", "Zp")


def check_component_name(name: object) -> None:
    """Refuse what cannot be a component's name, in one line.

    SSP names are free text and come from files anyone writes, so a name is only a
    label: it is never used to build a path (FMUs are unpacked into folders numbered by
    the master). Still, a name must read as one: not empty nor blank, at most
    :data:`MAX_NAME_LENGTH` characters, no ``.`` (it separates component and variable in
    ``component.variable``), no path separator, no control or invisible format character.
    """
    if not isinstance(name, str) or not name.strip():
        fault = "is empty"
    elif len(name) > MAX_NAME_LENGTH:
        fault = f"is longer than {MAX_NAME_LENGTH} characters"
    elif "." in name:
        fault = "contains '.', which separates component and variable"
    elif "/" in name or "\\" in name:
        fault = "contains a path separator"
    elif any(unicodedata.category(c) in _HIDDEN for c in name):
        fault = "contains a control character"
    else:
        return
    # repr: the name may hold anything; the message must stay one readable line
    shown = repr(name[:100] + "...") if isinstance(name, str) and len(name) > 120 else repr(name)
    raise SystemDescriptionError(f"component name {shown} is not valid: it {fault}")


def split_reference(ref: str) -> tuple[str, str]:
    """``'body.link[1].x'`` -> ``('body', 'link[1].x')``."""
    # the keys of a caller's mapping may be anything: refuse them here, in one line
    component, dot, variable = ref.partition(".") if isinstance(ref, str) else ("", "", "")
    if not dot or not component or not variable:
        raise SystemDescriptionError(f"'{ref}' is not of the form component.variable")
    return component, variable


def parse_boolean(value: Any) -> bool:
    """``value`` as a bool: text must be ``true``, ``false``, ``1`` or ``0`` (any case),
    the forms of XML Schema, which SSP and FMI use; anything else goes by its truth.

    Raises ``ValueError`` for other text, so that callers can name what was wrong.
    """
    if isinstance(value, str):
        if value.lower() not in ("true", "false", "1", "0"):
            raise ValueError(f"{value!r} is not a Boolean")
        return value.lower() in ("true", "1")
    return bool(value)


def coerce(var: Variable, value: Any, where: str) -> Value:
    """Convert a value (possibly text from a file or the command line) to the FMI type."""
    out: Value
    try:
        if var.type == "Real":
            out = float(value)
        elif var.type in ("Integer", "Enumeration"):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            out = int(value)
        elif var.type == "Boolean":
            out = parse_boolean(value)
        else:
            out = str(value)
    except (TypeError, ValueError):
        raise SystemDescriptionError(f"{where}: {value!r} is not a valid {var.type}") from None
    return out


class System:
    """Components and the connections between them.

    Attributes
    ----------
    annotations
        ``{annotation type: {key: value text}}``: what an application keeps with the
        system, e.g. which component is the body. The engine never interprets it; the
        SSP writers store each entry as an annotation of that type and
        :func:`~orchestrator.ssp.read_system` gives it back.
    """

    def __init__(self, name: str = "system"):
        self.name = name
        self.components: dict[str, Component] = {}
        self.connections: list[Connection] = []
        self.annotations: dict[str, dict[str, str]] = {}
        self._feeds: dict[tuple[str, str], Connection] = {}  # each connected input's connection

    # -- building ----------------------------------------------------------------
    def add_component(self, name: str, fmu: str | Path | Model) -> Component:
        """Add the FMU ``fmu`` as component ``name`` (see :func:`check_component_name`)."""
        check_component_name(name)
        if name in self.components:
            raise SystemDescriptionError(f"component name '{name}' is already used")
        model = fmu if isinstance(fmu, Model) else Model.load(fmu)
        component = Component(name, model)
        self.components[name] = component
        return component

    def component(self, name: str) -> Component:
        try:
            return self.components[name]
        except KeyError:
            known = ", ".join(self.components) or "none"
            raise SystemDescriptionError(f"no component named '{name}' (components: {known})") from None

    def resolve(self, ref: str) -> tuple[Component, list[Match]]:
        """The component ``ref`` names and the variables its pattern matches.

        ``ref`` is ``component.variable``, where ``[*]`` in the variable matches any
        index (``body.link[*].vx``); the matches come in index order.

        Raises
        ------
        SystemDescriptionError
            When ``ref`` is malformed, names no component, or matches no variable: the
            message names it and, for a misspelt variable, the closest one there is.
        """
        comp_name, pattern = split_reference(ref)
        comp = self.component(comp_name)
        matches = comp.model.match(pattern)
        if not matches:
            comp.model.variable(pattern.replace("[*]", "[1]"), comp_name)  # raises with a hint
            raise SystemDescriptionError(f"'{ref}' matches no variable")  # e.g. no index 1
        return comp, matches

    def connect(self, source: str, target: str) -> list[Connection]:
        """Wire ``source`` to ``target``; ``[*]`` in both expands like a bus."""
        src, matches = self.resolve(source)
        dst_name, dst_pattern = split_reference(target)
        self.component(dst_name)  # must exist
        if split_reference(source)[1].count("[*]") != dst_pattern.count("[*]"):
            raise SystemDescriptionError(f"'{source} -> {target}': both ends need the same number of [*]")
        return [
            self.add_connection(Connection(src.name, var.name, dst_name, fill_wildcards(dst_pattern, indices)))
            for var, indices in matches
        ]

    def add_connection(self, c: Connection) -> Connection:
        src = self.component(c.source).model.variable(c.source_var, c.source)
        dst = self.component(c.target).model.variable(c.target_var, c.target)
        if src.causality not in ("output", "parameter", "calculatedParameter"):
            raise SystemDescriptionError(
                f"connection {c}: '{c.source}.{c.source_var}' is an {src.causality}, not an output"
            )
        if dst.causality != "input":
            raise SystemDescriptionError(
                f"connection {c}: '{c.target}.{c.target_var}' is an {dst.causality}, not an input"
            )
        if src.type != dst.type:
            raise SystemDescriptionError(f"connection {c}: type mismatch, {src.type} -> {dst.type}")
        if src.type == "String":  # the master carries signals as numbers
            raise SystemDescriptionError(
                f"connection {c}: String signals cannot be connected; "
                "the master exchanges Real, Integer, Boolean and Enumeration values"
            )
        if len(self._feeds) != len(self.connections):  # the list was changed by hand
            self._feeds = {(o.target, o.target_var): o for o in self.connections}
        other = self._feeds.get((c.target, c.target_var))
        if other is not None:
            raise SystemDescriptionError(
                f"input '{c.target}.{c.target_var}' is fed twice: by {other.source}.{other.source_var} "
                f"and by {c.source}.{c.source_var}"
            )
        self.connections.append(c)
        self._feeds[(c.target, c.target_var)] = c
        return c

    def set(self, ref: str, value: Any) -> None:
        """Set a parameter or input start value; ``[*]`` sets every match."""
        comp, matches = self.resolve(ref)
        for var, _ in matches:
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                raise SystemDescriptionError(
                    f"'{comp.name}.{var.name}' is "
                    f"{'a constant' if var.variability == 'constant' else 'an ' + var.causality}"
                    "; only parameters and inputs can be set"
                )
            comp.values[var.name] = coerce(var, value, f"{comp.name}.{var.name}")

    def get(self, ref: str) -> Value | None:
        """The value a parameter will start with: the one set, else the FMU's start."""
        comp_name, name = split_reference(ref)
        comp = self.component(comp_name)
        var = comp.model.variable(name, comp_name)
        if name in comp.values:
            return comp.values[name]
        return None if var.start is None else coerce(var, var.start, ref)

    # -- queries -------------------------------------------------------------------
    def validate(self) -> None:
        """Check the whole wiring (each connection was checked when made)."""
        if not self.components:
            raise SystemDescriptionError(f"system '{self.name}' has no components")
        for c in self.connections:
            for comp, var in ((c.source, c.source_var), (c.target, c.target_var)):
                self.component(comp).model.variable(var, comp)
