"""Writing systems as SSP 1.0: ``.ssp`` archives, loose ``.ssd`` files and ``.ssv`` sets.

How a system maps onto the files is told in :mod:`orchestrator.ssp`. Every file is
written atomically (:func:`~orchestrator.files.write_atomically`), so a reader never sees
half of one, and every value is written as its FMU variable's type.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from pathlib import Path
from urllib.parse import quote

from lxml import etree

from ..errors import ArchiveError, SimuunError, SSPError
from ..files import OutputError, write_atomically
from ..model import Variable
from ..settings import MasterSettings
from ..starts import copy_with_start_values, model_description, reads_own_start_values
from ..system import Component, System, Value, coerce
from .common import (
    _SET_NAME,
    FMU_MIME,
    MASTER_ANNOTATION,
    PARAMETER_SETS_ANNOTATION,
    SIMUUN_NS,
    SSC_NS,
    SSD_NAME,
    SSD_NS,
    SSV_NS,
    _q,
    check_annotations,
    check_references,
)

# FMI types that have an SSP counterpart of the same name; an Enumeration value is
# written as its integer, the only form that needs no ssc:Enumerations table.
_SSV_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
_CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String")
_ATTRIBUTE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")  # (fullmatch) an XML attribute name
_RESERVED_NAMES = {
    "con",
    "prn",
    "aux",
    "nul",
    *(f"com{i}" for i in range(10)),
    *(f"lpt{i}" for i in range(10)),
}  # Windows refuses these as file stems

Settings = Mapping[str, "str | float | int | bool"]


def write_ssp(
    system: System,
    path: str | Path,
    settings: Settings | MasterSettings | None = None,
    parameter_sets: Mapping[str, Mapping[str, Value]] | None = None,
) -> Path:
    """Write ``system`` as an SSP 1.0 archive.

    Parameters
    ----------
    system
        The components, connections and parameter values to store.
    path
        The ``.ssp`` file to write; replaced atomically if it exists.
    settings
        Master algorithm options (``stop_time``, ``step``, ``algorithm``...), stored in
        an ``org.simuun.master`` annotation; ``stop_time`` (and ``start_time``) also set
        the ``ssd:DefaultExperiment``. A ``MasterSettings`` is taken as its ``as_dict()``.
    parameter_sets
        Named alternative sets of values, ``{"rough": {"drag.lambda_t": 10.0}}``: keys
        ``component.variable`` (``[*]`` expands to every match), values converted to the
        type of the FMU variable. Each is stored as ``resources/<name>.ssv`` and listed
        in an ``org.simuun.parameter-sets`` annotation, but not bound: the system's own
        values stay the default and :func:`read_system` applies a set only when asked.
        Names are file names: letters, digits, ``_`` and ``-``, unique ignoring case.

    Returns
    -------
    Path
        ``path``. Each component's FMU is copied to ``resources/<component>.fmu``; the
        copy of an FMU that reads its start values from its own model description
        (:mod:`orchestrator.starts`) gets the component's values as its start values,
        so that a tool which ignores the parameter bindings (fmpy's ``simulate_ssp``)
        runs the same system. The bindings say the same.

    Raises
    ------
    SSPError
        A bad set name, a value for a variable the system does not have (all such
        names are given) or that cannot be set, or a file that cannot be written.
    """
    path = Path(path)
    members = _resource_members(system)
    sets = _typed_parameter_sets(system, parameter_sets, path.name)
    set_members = {name: f"resources/{name}.ssv" for name in sets}
    document = _ssd_document(
        system,
        {name: quote(m) for name, m in members.items()},
        settings,
        path.name,
        {name: quote(m) for name, m in set_members.items()},
        _carrying_values(system),
    )

    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "x") as zf, tempfile.TemporaryDirectory(prefix="simuun_ssp_") as copies:
            zf.writestr(SSD_NAME, document, compress_type=zipfile.ZIP_DEFLATED)
            for name, member in set_members.items():
                zf.writestr(member, _ssv_document(sets[name], name), compress_type=zipfile.ZIP_DEFLATED)
            for k, (name, member) in enumerate(members.items()):  # names may be anything: numbered copies
                fmu = _fmu_with_values(system.components[name], Path(copies) / f"{k}.fmu")
                # an FMU is a zip already: deflating it again costs time and saves nothing
                zf.write(fmu, member, compress_type=zipfile.ZIP_STORED)

    _write(path, write)
    return path


def _carrying_values(system: System) -> set[str]:
    """The components whose FMU copies will start from their values (see :func:`_fmu_with_values`)."""
    try:
        return {
            name
            for name, c in system.components.items()
            if c.values and reads_own_start_values(model_description(c.fmu))
        }
    except ArchiveError as exc:
        raise SSPError(str(exc)) from None


def _fmu_with_values(component: Component, copy: Path) -> Path:
    """``copy``, written with the component's values as start values where its FMU allows
    (:func:`orchestrator.starts.copy_with_start_values`), else the FMU itself."""
    if not component.values:
        return component.fmu
    starts = {
        name: _format_value(component.model.variables[name].type, value) for name, value in component.values.items()
    }
    try:
        written = copy_with_start_values(component.fmu, starts, copy)
    except ArchiveError as exc:
        raise SSPError(f"component '{component.name}': {exc}") from None
    return copy if written else component.fmu


def write_ssd(
    system: System,
    path: str | Path,
    settings: Settings | MasterSettings | None = None,
    parameter_sets: Mapping[str, Mapping[str, Value]] | None = None,
) -> Path:
    """Write ``system`` as a loose ``.ssd`` that refers to the FMUs where they are.

    Component sources are the FMU paths relative to the folder of ``path`` (or absolute
    ``file:`` URIs where no relative path exists, e.g. on another Windows drive).
    ``settings`` are stored as by :func:`write_ssp`; each of the ``parameter_sets`` is
    written beside the SSD as ``<stem>.<name>.ssv`` (``swimmer.rough.ssv`` for
    ``swimmer.ssd``) and listed in the SSD. Returns ``path``.
    """
    path = Path(path)
    sets = _typed_parameter_sets(system, parameter_sets, path.name)
    set_files = {name: path.with_name(f"{path.stem}.{name}.ssv") for name in sets}
    sources = {name: _relative_uri(c.fmu, path.parent) for name, c in system.components.items()}
    document = _ssd_document(
        system, sources, settings, path.name, {name: quote(f.name) for name, f in set_files.items()}
    )
    for name, file in set_files.items():  # the sets first: the SSD must not list missing files
        data = _ssv_document(sets[name], name)
        _write(file, lambda tmp, data=data: tmp.write_bytes(data))  # type: ignore[misc]
    _write(path, lambda tmp: tmp.write_bytes(document))
    return path


def write_ssv(
    values: Mapping[str, Value], path: str | Path, types: Mapping[str, str] | None = None, name: str | None = None
) -> Path:
    """Write a stand-alone SSP parameter set (``.ssv``).

    Parameters
    ----------
    values
        ``{"component.variable": value}``.
    path
        The file to write; replaced atomically if it exists.
    types
        The FMI type (``Real``, ``Integer``, ``Boolean``, ``String``, ``Enumeration``)
        of each name; every name needs one. Without it, the type follows the Python
        value: ``bool`` Boolean, ``int`` Integer, ``float`` Real, else String. To type
        the values as a system's FMUs declare them, use :func:`write_ssv_for`.
    name
        The ``name`` of the ``ssv:ParameterSet``; the file's stem by default.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    typed: dict[str, tuple[str, Value]] = {}
    for ref, value in values.items():
        if not isinstance(ref, str) or not ref:
            raise SSPError(f"{path.name}: parameter name {ref!r} is not a non-empty string")
        if types is None:
            kind = _python_type(value)
        elif ref not in types:
            raise SSPError(f"{path.name}: no type given for parameter '{ref}'")
        else:
            kind = types[ref]
        if kind not in _SSV_TYPES:
            raise SSPError(f"{path.name}: parameter '{ref}' has type {kind!r}; expected one of {', '.join(_SSV_TYPES)}")
        try:
            typed[ref] = (kind, coerce(Variable(ref, 0, kind, "parameter", "fixed"), value, ref))
        except SimuunError as exc:
            raise SSPError(f"{path.name}: {exc}") from None
    return _write_ssv(typed, path, name)


def write_ssv_for(system: System, values: Mapping[str, Value], path: str | Path, name: str | None = None) -> Path:
    """Write ``values`` for ``system`` as an ``.ssv``, typed as its FMUs declare.

    Keys are ``component.variable`` with ``[*]`` wildcards, expanded in the file to
    every variable they match (other tools know no wildcards); values are converted to
    the variable's type (``"10"`` for a Real becomes ``10.0``). Values for variables
    the system does not have are refused, naming all of them, as are values for
    variables that cannot be set (outputs, constants). Returns ``path``.
    """
    path = Path(path)
    return _write_ssv(_typed_values(system, values, path.name), path, name)


def _write_ssv(typed: Mapping[str, tuple[str, Value]], path: Path, name: str | None) -> Path:
    document = _ssv_document(typed, path.stem if name is None else name, path.name)
    _write(path, lambda tmp: tmp.write_bytes(document))
    return path


def _write(path: Path, write: Callable[[Path], object]) -> None:
    """:func:`~orchestrator.files.write_atomically`, its failure the SSPError promised."""
    try:
        write_atomically(path, write)
    except OutputError as exc:
        raise SSPError(str(exc)) from exc


def _python_type(value: Value) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Real"
    return "String"


def _typed_parameter_sets(
    system: System, parameter_sets: Mapping[str, Mapping[str, Value]] | None, where: str
) -> dict[str, dict[str, tuple[str, Value]]]:
    """Each set's values typed per the FMU variables, after checking the set names."""
    sets: dict[str, dict[str, tuple[str, Value]]] = {}
    seen: dict[str, str] = {}
    for name, values in (parameter_sets or {}).items():
        _check_set_name(name, where)
        if name.lower() in seen:  # one file each, also on case-insensitive file systems
            raise SSPError(f"{where}: parameter set names '{seen[name.lower()]}' and '{name}' differ only in case")
        seen[name.lower()] = name
        sets[name] = _typed_values(system, values, f"{where}: parameter set '{name}'")
    return sets


def _check_set_name(name: object, where: str) -> None:
    if not isinstance(name, str) or not _SET_NAME.fullmatch(name) or name.lower() in _RESERVED_NAMES:
        raise SSPError(
            f"{where}: parameter set name {name!r} is not a safe file name "
            "(up to 64 letters, digits, '_' and '-', not starting with '-')"
        )


def _typed_values(system: System, values: Mapping[str, Value], where: str) -> dict[str, tuple[str, Value]]:
    """``{"component.variable": (FMI type, value)}``, wildcards expanded, values coerced.

    The rules are :meth:`System.set`'s, applied to a scratch copy that shares the
    models, so the system itself is left as it is.
    """
    check_references(system, values, where)
    typed: dict[str, tuple[str, Value]] = {}
    for ref, value in values.items():
        component, _ = system.resolve(ref)
        scratch = System(system.name)
        scratch.components[component.name] = Component(component.name, component.model)
        try:
            scratch.set(ref, value)
        except SimuunError as exc:
            raise SSPError(f"{where}: {exc}") from None
        for variable, v in scratch.components[component.name].values.items():
            typed[f"{component.name}.{variable}"] = (component.model.variables[variable].type, v)
    return typed


def _resource_members(system: System) -> dict[str, str]:
    """Archive member for each component's FMU: ``resources/<component>.fmu``.

    Characters that are unsafe in file names become ``_``; names that then collide
    (also ignoring case, for case-insensitive file systems) get a number.
    """
    members: dict[str, str] = {}
    taken: set[str] = set()
    for name in system.components:
        stem = re.sub(r"[^A-Za-z0-9_-]", "_", name)
        candidate, n = stem, 1
        while candidate.lower() in taken:
            n += 1
            candidate = f"{stem}_{n}"
        taken.add(candidate.lower())
        members[name] = f"resources/{candidate}.fmu"
    return members


def _relative_uri(target: Path, folder: Path) -> str:
    """URI of ``target`` relative to ``folder``; an absolute ``file:`` URI if none exists."""
    target = Path(target).resolve()
    try:
        relative = os.path.relpath(target, Path(folder).resolve())
    except ValueError:  # different drives on Windows
        return target.as_uri()
    return quote(Path(relative).as_posix())


def _ssd_document(
    system: System,
    sources: Mapping[str, str],
    settings: Settings | MasterSettings | None,
    where: str,
    parameter_sets: Mapping[str, str] | None = None,
    carrying: AbstractSet[str] = frozenset(),
) -> bytes:
    """The ``SystemStructure.ssd`` of ``system`` as UTF-8 bytes.

    ``parameter_sets`` maps each set's name to the URI of its ``.ssv``, relative to the
    SSD; ``carrying`` names the components whose FMUs start from their values.
    """
    settings = _settings_dict(settings)
    root = etree.Element(
        _q("ssd", "SystemStructureDescription"),
        nsmap={"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS},
        version="1.0",
        name=system.name,
        generationTool="simuun",
    )
    system_el = etree.SubElement(root, _q("ssd", "System"), name=system.name)
    used = _connectors_used(system, carrying)
    if system.components:
        elements = etree.SubElement(system_el, _q("ssd", "Elements"))
        for name, component in system.components.items():
            elements.append(_component_element(component, sources[name], used[name]))
    if system.connections:
        connections = etree.SubElement(system_el, _q("ssd", "Connections"))
        for c in system.connections:
            etree.SubElement(
                connections,
                _q("ssd", "Connection"),
                startElement=c.source,
                startConnector=c.source_var,
                endElement=c.target,
                endConnector=c.target_var,
            )
    annotations = _system_annotations(system, settings, parameter_sets, where)
    if annotations:
        etree.SubElement(system_el, _q("ssd", "Annotations")).extend(annotations)
    if "stop_time" in settings:
        root.append(_default_experiment(settings, where))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _settings_dict(settings: Settings | MasterSettings | None) -> dict[str, str | float | int | bool]:
    """The settings as a dict; a ``MasterSettings`` (anything with ``as_dict``) included."""
    if settings is None:
        return {}
    if hasattr(settings, "as_dict"):
        settings = settings.as_dict()
    return dict(settings)


def _connectors_used(system: System, carrying: AbstractSet[str] = frozenset()) -> dict[str, set[str]]:
    """Per component, the variables to declare as connectors.

    Whatever the connections and parameter values refer to, and every numeric output,
    connected or not: other masters record only the signals an SSD declares (fmpy's
    ``simulate_ssp`` does), and a body's positions are worth recording. Inputs that are
    neither connected nor given a value stay out: fmpy's runner fails on an input
    connector without a connection. So do the unconnected inputs given a value of the
    components in ``carrying``, whose FMU copies start from those values: the binding
    still says the value, and fmpy's runner, which would fail there, leaves them at it.
    String outputs stay out too: fmpy's runner cannot read strings.
    """
    used: dict[str, set[str]] = {
        name: {v for v in c.values if name not in carrying or c.model.variables[v].causality != "input"}
        | {v.name for v in c.model.variables.values() if v.causality == "output" and v.type != "String"}
        for name, c in system.components.items()
    }
    for c in system.connections:
        used[c.source].add(c.source_var)
        used[c.target].add(c.target_var)
    return used


def _component_element(component: Component, source: str, used: set[str]) -> etree._Element:
    el = etree.Element(
        _q("ssd", "Component"), name=component.name, type=FMU_MIME, source=source, implementation="CoSimulation"
    )
    variables = [v for v in component.model.variables.values() if v.name in used]  # FMU order
    if variables:
        connectors = etree.SubElement(el, _q("ssd", "Connectors"))
        for var in variables:
            connector = etree.SubElement(connectors, _q("ssd", "Connector"), name=var.name, kind=var.causality)
            if var.type in _CONNECTOR_TYPES:
                etree.SubElement(connector, _q("ssc", var.type))
    if component.values:
        bindings = etree.SubElement(el, _q("ssd", "ParameterBindings"))
        binding = etree.SubElement(bindings, _q("ssd", "ParameterBinding"))
        holder = etree.SubElement(binding, _q("ssd", "ParameterValues"))
        holder.append(_parameter_set(component))
    return el


def _parameter_set(component: Component) -> etree._Element:
    """An ``ssv:ParameterSet`` with the component's values, typed as its FMU declares."""
    parameter_set = etree.Element(_q("ssv", "ParameterSet"), version="1.0", name=component.name)
    parameters = etree.SubElement(parameter_set, _q("ssv", "Parameters"))
    for name, value in component.values.items():
        fmi_type = component.model.variables[name].type
        parameter = etree.SubElement(parameters, _q("ssv", "Parameter"), name=name)
        etree.SubElement(parameter, _q("ssv", _SSV_TYPES[fmi_type]), value=_format_value(fmi_type, value))
    return parameter_set


def _format_value(fmi_type: str, value: Value) -> str:
    """``value`` in the lexical form of its XML Schema type, floats at full precision."""
    if fmi_type == "Real":
        return _xs_double(float(value))
    if fmi_type in ("Integer", "Enumeration"):
        return str(int(value))
    if fmi_type == "Boolean":
        return "true" if value else "false"
    return str(value)


def _xs_double(x: float) -> str:
    """``repr`` (which round-trips exactly), but with the xs:double names of inf and nan."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(x)


def _format_setting(value: str | float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return _xs_double(value)
    return str(value)


def _system_annotations(
    system: System, settings: Settings, parameter_sets: Mapping[str, str] | None, where: str
) -> list[etree._Element]:
    """The ``ssc:Annotation`` elements of the system: our master settings and parameter
    sets, then one ``simuun:Properties`` per entry of ``system.annotations``."""
    annotations = []
    if settings:
        texts = {key: _format_setting(value) for key, value in settings.items()}
        annotations.append(_attribute_annotation(MASTER_ANNOTATION, "Master", texts, where, "setting"))
    if parameter_sets:
        annotations.append(_parameter_sets_annotation(parameter_sets))
    check_annotations(system.annotations, where)
    for kind, properties in system.annotations.items():
        what = f"annotation '{kind}' property"
        for key, value in properties.items():
            if not isinstance(value, str):  # read back as text: anything else would not round-trip
                raise SSPError(f"{where}: {what} {key}={value!r} is not text")
        annotations.append(_attribute_annotation(kind, "Properties", properties, where, what))
    return annotations


def _attribute_annotation(kind: str, tag: str, attributes: Mapping[str, str], where: str, what: str) -> etree._Element:
    """``<ssc:Annotation type="kind"><simuun:tag key="text" .../></ssc:Annotation>``.

    Each text is kept exactly: lxml escapes tabs, newlines, quotes and ``<&`` in
    attribute values, so XML's attribute-value normalisation cannot alter them. Keys
    that are not XML attribute names and texts XML cannot hold are refused; ``what``
    names a key in those messages (``"setting"``).
    """
    for key in attributes:
        if not isinstance(key, str) or not _ATTRIBUTE_NAME.fullmatch(key):
            raise SSPError(f"{where}: {what} name {key!r} is not a valid XML attribute name")
    annotation = etree.Element(_q("ssc", "Annotation"), type=kind)
    try:
        etree.SubElement(annotation, _q("simuun", tag), nsmap={"simuun": SIMUUN_NS}, attrib=dict(attributes))
    except ValueError:  # a control character XML cannot hold
        bad = next(k for k, v in attributes.items() if not _xml_text_ok(v))
        raise SSPError(f"{where}: {what} {bad}={attributes[bad]!r} holds characters XML cannot store") from None
    return annotation


def _parameter_sets_annotation(parameter_sets: Mapping[str, str]) -> etree._Element:
    """``<ssc:Annotation type="org.simuun.parameter-sets">`` listing each set's ``.ssv``."""
    annotation = etree.Element(_q("ssc", "Annotation"), type=PARAMETER_SETS_ANNOTATION)
    holder = etree.SubElement(annotation, _q("simuun", "ParameterSets"), nsmap={"simuun": SIMUUN_NS})
    for name, source in parameter_sets.items():
        etree.SubElement(holder, _q("simuun", "ParameterSet"), name=name, source=source)
    return annotation


def _xml_text_ok(text: str) -> bool:
    try:
        etree.Element("x", v=text)
    except ValueError:
        return False
    return True


def _ssv_document(typed: Mapping[str, tuple[str, Value]], name: str, where: str | None = None) -> bytes:
    """An ``ssv:ParameterSet`` document (UTF-8) of ``{name: (FMI type, value)}``."""
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": SSV_NS}, version="1.0")
    parameters = etree.SubElement(root, _q("ssv", "Parameters"))
    try:
        root.set("name", name)
        for ref, (fmi_type, value) in typed.items():
            parameter = etree.SubElement(parameters, _q("ssv", "Parameter"), name=ref)
            etree.SubElement(parameter, _q("ssv", _SSV_TYPES[fmi_type]), value=_format_value(fmi_type, value))
    except ValueError:
        raise SSPError(f"{where or name}: a parameter name or value holds characters XML cannot store") from None
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _default_experiment(settings: Mapping[str, str | float | int | bool], where: str) -> etree._Element:
    times = {}
    for key, attribute in (("start_time", "startTime"), ("stop_time", "stopTime")):
        value = settings.get(key, 0.0)
        try:
            times[attribute] = _xs_double(float(value))
        except (TypeError, ValueError):
            raise SSPError(f"{where}: setting {key}={value!r} is not a number") from None
    return etree.Element(_q("ssd", "DefaultExperiment"), times)
