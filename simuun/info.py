"""What an FMU or a system holds, for ``simuun info`` (as ``fmpy info`` does for one FMU).

For an FMU: its model, capabilities and every variable with its causality, type, unit,
start value and description. For a system (``.ssp`` or ``.ssd``): its components, each
with the same table (the start value being the one the system gives it, where it binds
one), the connections (as buses, the way ``simuun graph`` draws them), the parameter sets
it lists, the master settings and the annotations it stores. Everything comes from the
files' own declarations; as plain data (:func:`fmu_info`, :func:`system_info`) for
``--json``, and as text (:func:`describe`).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from orchestrator.diagram import collapse_buses
from orchestrator.errors import SimuunError
from orchestrator.model import Model
from orchestrator.ssp import list_parameter_sets, read_system
from orchestrator.system import Component, System


def _variables(model: Model, component: Component | None = None) -> list[dict[str, object]]:
    rows = []
    for v in model.variables.values():
        row: dict[str, object] = {
            "name": v.name,
            "causality": v.causality,
            "variability": v.variability,
            "type": v.type,
            "unit": v.unit or "",
            "start": v.start,
            "description": v.description,
        }
        if component is not None and v.name in component.values:
            row["value"] = component.values[v.name]  # bound by the system
        rows.append(row)
    return rows


def fmu_info(path: str | Path) -> dict[str, object]:
    """The model and the variables of the FMU at ``path``."""
    model = Model.load(path)
    md: Any = model.description  # fmpy's ModelDescription (fmpy has no types)
    return {
        "fmu": str(path),
        "model_name": md.modelName,
        "model_identifier": model.model_identifier,
        "fmi_version": md.fmiVersion,
        "guid": model.guid,
        "generation_tool": model.generation_tool,
        "description": md.description or "",
        "can_get_and_set_fmu_state": model.can_get_set_state,
        "can_handle_variable_step": model.can_variable_step,
        "variables": _variables(model),
    }


def _set_changes(path: Path, name: str, base: System) -> dict[str, object]:
    """The values the parameter set ``name`` gives that differ from the system's own."""
    with tempfile.TemporaryDirectory(prefix="simuun_info_") as workdir:
        changed, _ = read_system(path, workdir, parameter_set=name)
        return {
            f"{c}.{v}": value
            for c, component in changed.components.items()
            for v, value in component.values.items()
            if base.components[c].values.get(v) != value
        }


def system_info(path: str | Path) -> dict[str, object]:
    """The components, connections, parameter sets, settings and annotations of a system."""
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="simuun_info_") as workdir:
        system, settings = read_system(path, workdir)
        return {
            "system": str(path),
            "name": system.name,
            "components": [
                {
                    "name": name,
                    "fmu": c.fmu.name,
                    "model_identifier": c.model.model_identifier,
                    "variables": _variables(c.model, c),
                }
                for name, c in system.components.items()
            ],
            "connections": [str(c) for c in system.connections],
            "buses": [str(bus) for bus in collapse_buses(system)],
            "parameter_sets": {name: _set_changes(path, name, system) for name in list_parameter_sets(path)},
            "settings": settings,
            "annotations": system.annotations,
        }


def info(path: str | Path) -> dict[str, object]:
    """:func:`fmu_info` for an ``.fmu``, :func:`system_info` for an ``.ssp`` or ``.ssd``."""
    suffix = Path(path).suffix.lower()
    if suffix == ".fmu":
        return fmu_info(path)
    if suffix in (".ssp", ".ssd"):
        return system_info(path)
    raise SimuunError(f"{path}: expected an .fmu, .ssp or .ssd file")


def _text(value: object) -> str:
    text = "" if value is None else str(value)
    return text if len(text) <= 40 else text[:37] + "..."  # inline layouts, long paths


def _table(variables: list[dict[str, object]]) -> list[str]:
    head = ("name", "causality", "type", "unit", "start", "description")
    rows = [
        (
            str(v["name"]),
            str(v["causality"]),
            str(v["type"]),
            str(v["unit"]),
            _text(v["value"]) + " *" if "value" in v else _text(v["start"]),
            str(v["description"]),
        )
        for v in variables
    ]
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head) - 1)]
    return ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)) + "  " + row[-1] for row in [head, *rows]]


def describe(found: dict[str, Any]) -> str:
    """:func:`info`'s answer as text for a terminal."""
    if "fmu" in found:
        lines = [
            f"{found['fmu']}: {found['model_name']} (model identifier {found['model_identifier']}, "
            f"FMI {found['fmi_version']} Co-Simulation, by {found['generation_tool'] or 'an unnamed tool'})",
            f"  {found['description']}" if found["description"] else "",
            f"  saves and restores its state: {'yes' if found['can_get_and_set_fmu_state'] else 'no'};  "
            f"variable steps: {'yes' if found['can_handle_variable_step'] else 'no'}",
            f"{len(found['variables'])} variables:",
            *("  " + line for line in _table(found["variables"])),
        ]
        return "\n".join(line for line in lines if line)
    lines = [
        f"{found['system']}: system '{found['name']}', {len(found['components'])} components, "
        f"{len(found['connections'])} connections"
    ]
    for component in found["components"]:
        lines += [
            "",
            f"component {component['name']}: {component['fmu']} ({component['model_identifier']}), "
            f"{len(component['variables'])} variables (*: value bound by the system)",
            *("  " + line for line in _table(component["variables"])),
        ]
    lines += ["", "connections:", *(f"  {bus}" for bus in found["buses"])]
    sets = found["parameter_sets"]
    lines += ["", "parameter sets: " + ("none" if not sets else "")]
    for name, values in sets.items():
        lines.append(f"  {name}: " + (", ".join(f"{k} = {_text(v)}" for k, v in values.items()) or "no changes"))
    if found["settings"]:
        lines += ["", "master settings: " + " ".join(f"{k}={v}" for k, v in found["settings"].items())]
    for kind, properties in found["annotations"].items():
        lines.append(f"annotation {kind}: " + " ".join(f"{k}={_text(v)}" for k, v in properties.items()))
    return "\n".join(lines)
