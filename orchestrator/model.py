"""What the orchestrator knows of an FMU: its variables, capabilities and dependencies.

Read once from ``modelDescription.xml`` through fmpy; any FMI 2.0 Co-Simulation FMU
from any tool will do.
"""

from __future__ import annotations

import re
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description

from .archive import check_archive, parse_xml, read_member
from .errors import SystemDescriptionError

_INDEX = re.compile(r"\[(\d+)\]")
MODEL_DESCRIPTION = "modelDescription.xml"


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str  # Real, Integer, Boolean, String or Enumeration
    causality: str  # parameter, calculatedParameter, input, output, local, independent
    variability: str
    start: object = None
    description: str = ""
    unit: str | None = None


@dataclass
class Model:
    """An FMU's interface, independent of any instance of it."""

    path: Path
    model_identifier: str
    guid: str
    variables: dict[str, Variable]
    # direct feedthrough: output name -> input names it depends on
    dependencies: dict[str, tuple[str, ...]]
    can_get_set_state: bool = False
    can_variable_step: bool = False
    generation_tool: str = ""
    description: object = field(default=None, repr=False)  # fmpy ModelDescription

    @classmethod
    def load(cls, path: str | Path) -> Model:
        path = Path(path)
        if not path.exists():
            raise SystemDescriptionError(f"{path}: no such FMU")
        # An FMU is an untrusted zip like any other: its members are checked before
        # fmpy reads one, and the model description is bounded and free of entities.
        check_archive(path)
        parse_xml(read_member(path, MODEL_DESCRIPTION), f"{path.name}: {MODEL_DESCRIPTION}")
        try:
            md = read_model_description(str(path), validate=False)
        except (OSError, zipfile.BadZipFile, KeyError) as exc:
            raise SystemDescriptionError(f"{path}: not a readable FMU ({exc})") from exc
        except Exception as exc:  # lxml and fmpy raise their own kinds for bad XML
            raise SystemDescriptionError(f"{path}: malformed modelDescription.xml ({exc})") from exc
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise SystemDescriptionError(
                f"{path}: simuun runs FMI 2.0 Co-Simulation FMUs; this one is FMI {md.fmiVersion}"
                f"{'' if md.coSimulation else ' without Co-Simulation'}"
            )
        variables = {
            v.name: Variable(
                v.name,
                v.valueReference,
                v.type,
                v.causality or "local",
                v.variability or "continuous",
                v.start,
                v.description or "",
                v.unit,
            )
            for v in md.modelVariables
        }
        inputs = tuple(n for n, v in variables.items() if v.causality == "input")
        dependencies = {}
        for unknown in md.outputs:
            if unknown.dependencies is None:  # undeclared: depends on every input
                deps = inputs
            else:
                deps = tuple(d.name for d in unknown.dependencies if d.causality == "input")
            dependencies[unknown.variable.name] = deps
        for name, v in variables.items():
            if v.causality == "output" and name not in dependencies:
                dependencies[name] = inputs
        cs = md.coSimulation
        return cls(
            path,
            cs.modelIdentifier,
            md.guid,
            variables,
            dependencies,
            bool(cs.canGetAndSetFMUstate),
            bool(cs.canHandleVariableCommunicationStepSize),
            md.generationTool or "",
            md,
        )

    def variable(self, name: str, component: str = "") -> Variable:
        try:
            return self.variables[name]
        except KeyError:
            where = f"component '{component}'" if component else str(self.path)
            hint = _closest(name, self.variables)
            raise SystemDescriptionError(
                f"{where} ({self.path.name}) has no variable '{name}'" + (f"; did you mean '{hint}'?" if hint else "")
            ) from None

    def match(self, pattern: str) -> list[tuple[Variable, tuple[str, ...]]]:
        """Variables matching a name with ``[*]`` wildcards, with the indices they took."""
        if "[*]" not in pattern:
            return [(self.variables[pattern], ())] if pattern in self.variables else []
        regex = re.compile("^" + re.escape(pattern).replace(r"\[\*\]", r"\[(\d+)\]") + "$")
        found = []
        for name, var in self.variables.items():
            m = regex.match(name)
            if m:
                found.append((var, m.groups()))
        found.sort(key=lambda item: tuple(int(i) for i in item[1]))
        return found


def _closest(name: str, names: Iterable[str]) -> str | None:
    import difflib

    close = difflib.get_close_matches(name, list(names), n=1)
    return close[0] if close else None


def fill_wildcards(pattern: str, indices: tuple[str, ...]) -> str:
    """Put the indices a source wildcard matched into a target pattern, in order."""
    parts = pattern.split("[*]")
    if len(parts) - 1 != len(indices):
        raise SystemDescriptionError(f"'{pattern}' has {len(parts) - 1} wildcards but its source has {len(indices)}")
    out = parts[0]
    for idx, rest in zip(indices, parts[1:]):
        out += f"[{idx}]" + rest
    return out
