"""Reading systems from SSP 1.0: ``.ssp`` archives, loose ``.ssd`` files and ``.ssv`` sets.

How the files map onto a system is told in :mod:`orchestrator.ssp`. Archives and XML
are read through :mod:`orchestrator.archive` (bounded, no entities, nothing outside the
extraction folder), whose faults are reported here as :class:`SSPError` with the same
one-line message: the caller asked for an SSP file.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import ParamSpec, TypeVar
from urllib.parse import unquote, urlsplit

from lxml import etree

from ..archive import MAX_COMPRESSION_RATIO, MAX_MEMBERS, MAX_UNPACKED_BYTES, extract_archive, read_member, read_xml
from ..archive import parse_xml as _parse_xml
from ..errors import ArchiveError, SimuunError, SSPError
from ..system import Connection, System
from .common import (
    _SET_NAME,
    FMU_MIME,
    MASTER_ANNOTATION,
    NS,
    PARAMETER_SET_MIME,
    PARAMETER_SETS_ANNOTATION,
    RESERVED_ANNOTATIONS,
    SSD_NAME,
    _q,
    check_annotations,
    check_references,
)

_SSV_READABLE = ("Real", "Integer", "Boolean", "String", "Enumeration")

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _ssp_errors(function: Callable[_P, _R]) -> Callable[_P, _R]:
    """Report the faults of the archive and XML layer under an SSP reader as SSPErrors."""

    @functools.wraps(function)
    def reader(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return function(*args, **kwargs)
        except ArchiveError as exc:
            raise SSPError(str(exc)) from exc

    return reader


@_ssp_errors
def extract_ssp(
    archive: str | Path,
    workdir: str | Path,
    *,
    max_unpacked_bytes: int = MAX_UNPACKED_BYTES,
    max_members: int = MAX_MEMBERS,
    max_ratio: float = MAX_COMPRESSION_RATIO,
) -> Path:
    """Unpack an untrusted ``.ssp`` into ``workdir`` (empty or not yet existing).

    The unpacking is :func:`orchestrator.archive.extract_archive`'s: every member
    confined to ``workdir``, the unpacked size, the number of members and the
    compression ratio bounded by the limits given. Returns ``workdir``, resolved; a
    fault is an :class:`SSPError` naming the archive.
    """
    return extract_archive(
        archive, workdir, max_unpacked_bytes=max_unpacked_bytes, max_members=max_members, max_ratio=max_ratio
    )


@_ssp_errors
def parse_xml(data: bytes, where: str) -> etree._Element:
    """:func:`orchestrator.archive.parse_xml` (no DTD, no entities), its faults :class:`SSPError`."""
    return _parse_xml(data, where)


@_ssp_errors
def read_system(
    path: str | Path,
    workdir: str | Path,
    *,
    parameter_set: str | os.PathLike[str] | None = None,
    max_unpacked_bytes: int = MAX_UNPACKED_BYTES,
    max_members: int = MAX_MEMBERS,
    max_ratio: float = MAX_COMPRESSION_RATIO,
) -> tuple[System, dict[str, str]]:
    """Read a system from an ``.ssp`` archive or a loose ``.ssd`` file.

    Parameters
    ----------
    path
        An ``.ssp`` (zip) or ``.ssd`` (XML) file.
    workdir
        For an ``.ssp``: an empty (or not yet existing) folder the caller owns, into
        which the archive is unpacked; the FMUs are loaded from there, so keep it while
        the system is used. Unused for an ``.ssd``, whose FMU sources are resolved
        against the ``.ssd``'s own folder.
    parameter_set
        Values to apply after all bindings, so that they win: the name of a set the
        file lists (see :func:`list_parameter_sets`), or the path of an ``.ssv`` file.
        A ``Path``, or text with a dot or a slash, is a path (set names have neither);
        other text is a name.
    max_unpacked_bytes, max_members, max_ratio
        Limits on the archive, see :func:`extract_ssp`.

    Returns
    -------
    system : System
        Components, connections, parameter values, and the application's annotations
        (``System.annotations``, see :mod:`orchestrator.ssp`). Values bound at the system
        level take precedence over those bound at a component, later bindings over
        earlier ones, as SSP prescribes. A parameter name that matches no variable is
        an error, where SSP would ignore it: a misspelt name should not go unnoticed.
    settings : dict[str, str]
        The master algorithm options from our annotation, as text; for an SSD written
        by another tool, ``start_time``/``stop_time`` from its ``DefaultExperiment``.

    Raises
    ------
    SSPError
        For any fault of the file, including an unsafe archive or XML, a missing FMU,
        or a connection to an unknown variable; the message names the file. For the
        parameter set: ``"<file>: no parameter set 'x'; the file has: a, b"`` (or
        ``has none``), and values for unknown variables, naming them all (a fault of
        an external ``.ssv`` names that file).
    """
    path = Path(path)
    try:
        origin, ssd = _open_origin(path, Path(workdir), max_unpacked_bytes, max_members, max_ratio)
        root = read_xml(ssd, path.name)
        system, settings = _system_from_ssd(root, origin)
        if parameter_set is not None:
            values, where = _chosen_parameter_set(parameter_set, root, origin)
            _apply_parameter_set(system, values, where)
        return system, settings
    except (SSPError, ArchiveError):  # these name the file already
        raise
    except SimuunError as exc:  # a bad name or value inside the file: say which file
        raise SSPError(f"{path.name}: {exc}") from exc


@_ssp_errors
def list_parameter_sets(path: str | Path) -> list[str]:
    """Names of the parameter sets an ``.ssp`` or ``.ssd`` lists, in file order.

    Cheap: only the SSD is read (from an archive, just that member, bounded in size and
    without unpacking anything else). The files the names refer to are not checked.
    """
    path = Path(path)
    if not path.is_file():
        raise SSPError(f"{path.name}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".ssp":
        root = _parse_xml(read_member(path, SSD_NAME), path.name)
    elif suffix == ".ssd":
        root = read_xml(path, path.name)
    else:
        raise SSPError(f"{path.name}: expected an .ssp archive or an .ssd file")
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise SSPError(f"{path.name}: not an SSP 1.0 system structure description (root element {root.tag!s})")
    return list(_listed_parameter_sets(root, path.name))


@_ssp_errors
def read_ssv(path: str | Path) -> dict[str, str]:
    """The values of a stand-alone ``.ssv`` file: ``{name: value text}``, in file order.

    Read as defensively as an SSD (bounded size, no DTD or entities). The text is
    converted only when applied, to the type of the variable it is applied to.

    Raises
    ------
    SSPError
        An unreadable or unsafe file, a root other than ``ssv:ParameterSet``, a parameter
        without a name or typed value, an unsupported type, or a name given twice.
    """
    path = Path(path)
    if not path.is_file():
        raise SSPError(f"{path.name}: no such file")
    return _ssv_values(path, path.name)


def _ssv_values(path: Path, where: str) -> dict[str, str]:
    root = read_xml(path, where)
    if root.tag != _q("ssv", "ParameterSet"):
        raise SSPError(f"{where}: not an SSP parameter set (root element {root.tag!s})")
    values: dict[str, str] = {}
    for name, value in _parameters(root, where):
        if name in values:
            raise SSPError(f"{where}: parameter '{name}' is given twice")
        values[name] = value
    return values


def _listed_parameter_sets(root: etree._Element, where: str) -> dict[str, str]:
    """``{name: source URI}`` of the sets in our ``org.simuun.parameter-sets`` annotation."""
    listed: dict[str, str] = {}
    for annotation in _annotations(root.find("ssd:System", NS), root):
        if annotation.get("type") != PARAMETER_SETS_ANNOTATION:
            continue
        for entry in annotation.iterfind("simuun:ParameterSets/simuun:ParameterSet", NS):
            name, source = entry.get("name"), entry.get("source")
            if not name or not source:
                raise SSPError(f"{where}: a listed parameter set needs a name and a source")
            if not _SET_NAME.fullmatch(name):  # it goes into messages: keep them one line
                raise SSPError(f"{where}: listed parameter set name {name!r} is not valid")
            if name in listed:
                raise SSPError(f"{where}: parameter set {name!r} is listed twice")
            listed[name] = source
    return listed


def _chosen_parameter_set(
    choice: str | os.PathLike[str], root: etree._Element, origin: _Origin
) -> tuple[dict[str, str], str]:
    """The values of the set ``choice`` names, and the label for messages about them."""
    if isinstance(choice, os.PathLike) or any(c in str(choice) for c in "./\\"):
        file = Path(choice)
        if not file.is_file():
            raise SSPError(f"{file.name}: no such parameter set file")
        return _ssv_values(file, file.name), file.name
    listed = _listed_parameter_sets(root, origin.label)
    if choice not in listed:
        raise origin.error(
            f"no parameter set '{choice}'; the file has" + (f": {', '.join(listed)}" if listed else " none")
        )
    source = listed[choice]
    file = origin.resolve(source, f"parameter set '{choice}'")
    if not file.is_file():
        raise origin.error(f"parameter set '{choice}' refers to missing file '{source}'")
    where = f"{origin.label}: {source}"
    return _ssv_values(file, where), where


def _apply_parameter_set(system: System, values: Mapping[str, str], where: str) -> None:
    """Set every value (names ``component.variable``), after checking all the names."""
    check_references(system, values, where)
    for ref, value in values.items():
        try:
            system.set(ref, value)
        except SimuunError as exc:
            raise SSPError(f"{where}: {exc}") from exc


@dataclass(frozen=True)
class _Origin:
    """Where an SSD came from: the file name for messages and the base for its URIs."""

    label: str  # the name of the file the user gave: the first word of every message
    base: Path  # relative URIs in the SSD resolve against this folder
    confined: bool  # an unpacked archive: no URI may point outside ``base``

    def error(self, what: str) -> SSPError:
        return SSPError(f"{self.label}: {what}")

    def resolve(self, uri: str, who: str) -> Path:
        """The local file a ``source`` URI names: a relative path or a ``file:`` URI."""
        parts = urlsplit(uri)
        if parts.query or parts.fragment:
            raise self.error(f"{who}: source '{uri}' with a query or fragment is not supported")
        if parts.scheme == "file":
            if parts.netloc not in ("", "localhost"):
                raise self.error(f"{who}: source '{uri}' is on another host")
            from urllib.request import url2pathname  # here: urllib.request's import costs a command 30 ms

            path = Path(url2pathname(parts.path))
        elif len(parts.scheme) > 1:  # a one-letter "scheme" is a Windows drive
            raise self.error(f"{who}: source '{uri}' is not a relative path or file: URI")
        else:
            path = Path(unquote(uri))
        resolved = (self.base / path).resolve()  # an absolute path replaces the base
        if self.confined and not resolved.is_relative_to(self.base):
            raise self.error(f"{who}: source '{uri}' points outside the archive")
        return resolved


def _open_origin(
    path: Path, workdir: Path, max_unpacked_bytes: int, max_members: int, max_ratio: float
) -> tuple[_Origin, Path]:
    """Unpack an ``.ssp`` into ``workdir``, or locate a loose ``.ssd``; return the SSD too."""
    if not path.is_file():
        raise SSPError(f"{path.name}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".ssp":
        base = extract_ssp(
            path, workdir, max_unpacked_bytes=max_unpacked_bytes, max_members=max_members, max_ratio=max_ratio
        )
        # workdir was empty, so what is there now came from the archive
        if not (base / SSD_NAME).is_file():
            raise SSPError(f"{path.name}: no {SSD_NAME} in the archive")
        return _Origin(path.name, base, confined=True), base / SSD_NAME
    if suffix == ".ssd":
        return _Origin(path.name, path.parent.resolve(), confined=False), path
    raise SSPError(f"{path.name}: expected an .ssp archive or an .ssd file")


def _system_from_ssd(root: etree._Element, origin: _Origin) -> tuple[System, dict[str, str]]:
    """Build the System an SSD describes, and the settings it carries."""
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise origin.error(f"not an SSP 1.0 system structure description (root element {root.tag!s})")
    version = root.get("version", "")
    if not version.startswith("1."):
        raise origin.error(f"SSP version '{version}' is not supported (1.x is)")
    system_el = root.find("ssd:System", NS)
    if system_el is None:
        raise origin.error("no ssd:System element")
    system = System(system_el.get("name") or root.get("name") or "system")
    components = list(_component_elements(system_el, origin))
    for el in components:
        _add_component(system, el, origin)
    for el in system_el.iterfind("ssd:Connections/ssd:Connection", NS):
        _add_connection(system, el, origin)
    # bindings at the system level win over those at a component: apply them last
    for el in components:
        name = el.get("name")
        _apply_values(system, _bindings(el, origin, f"component '{name}'"), f"{name}.")
    _apply_values(system, _bindings(system_el, origin, "system"), "")
    system.annotations = _application_annotations(system_el, origin.label)
    return system, _settings(root, system_el)


def _component_elements(system_el: etree._Element, origin: _Origin) -> Iterator[etree._Element]:
    """The ``ssd:Component`` elements; other kinds of element are refused."""
    elements = system_el.find("ssd:Elements", NS)
    for el in () if elements is None else elements.iterchildren(tag=etree.Element):
        kind, name = etree.QName(el).localname, el.get("name")
        if kind == "Component":
            yield el
        elif kind == "System":
            raise origin.error(f"nested system '{name}' is not supported; flatten it into the top-level system")
        elif kind == "SignalDictionaryReference":
            raise origin.error(f"signal dictionary reference '{name}' is not supported")
        else:
            raise origin.error(f"unknown element <{kind}> in ssd:Elements")


def _add_component(system: System, el: etree._Element, origin: _Origin) -> None:
    name = el.get("name", "")
    kind = el.get("type", FMU_MIME)
    if kind != FMU_MIME:
        raise origin.error(f"component '{name}' has type '{kind}'; only FMUs ({FMU_MIME}) are supported")
    if el.get("implementation", "any") == "ModelExchange":
        raise origin.error(f"component '{name}' asks for Model Exchange; simuun co-simulates FMUs")
    source = el.get("source")
    if not source:
        raise origin.error(f"component '{name}' has no source")
    fmu = origin.resolve(source, f"component '{name}'")
    if not fmu.is_file():
        raise origin.error(f"component '{name}' refers to missing FMU '{source}'")
    try:
        component = system.add_component(name, fmu)
    except ArchiveError as exc:  # the FMU is an untrusted archive too: say whose it is
        raise origin.error(f"component '{name}': {exc}") from None
    # SSP: the connectors of a component name variables of its FMU
    for connector in el.iterfind("ssd:Connectors/ssd:Connector", NS):
        component.model.variable(connector.get("name", ""), name)


def _add_connection(system: System, el: etree._Element, origin: _Origin) -> None:
    start = (el.get("startElement", ""), el.get("startConnector", ""))
    end = (el.get("endElement", ""), el.get("endConnector", ""))
    text = " -> ".join(".".join(filter(None, e)) for e in (start, end))
    if not start[0] or not end[0]:
        raise origin.error(f"connection '{text}': connections to the system boundary are not supported")
    for child in el.iterchildren(tag=etree.Element):
        if etree.QName(child).localname.endswith("Transformation"):
            raise origin.error(f"connection '{text}': {etree.QName(child).localname} is not supported")
    source, target = _orient(system, start, end)
    system.add_connection(Connection(*source, *target))


def _orient(system: System, start: tuple[str, str], end: tuple[str, str]) -> tuple[tuple[str, str], tuple[str, str]]:
    """(source, target) of a connection.

    SSP says that start and end do not give the direction of the data flow; the
    causalities do, so a connection written from an input to an output is turned round.
    """
    start_var = system.component(start[0]).model.variable(start[1], start[0])
    system.component(end[0]).model.variable(end[1], end[0])  # fails early, naming the variable
    return (end, start) if start_var.causality == "input" else (start, end)


def _bindings(el: etree._Element, origin: _Origin, who: str) -> Iterator[tuple[str, str]]:
    """(name, value text) of every parameter bound to ``el``, in document order."""
    for binding in el.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        kind = binding.get("type", PARAMETER_SET_MIME)
        if kind != PARAMETER_SET_MIME:
            raise origin.error(f"{who}: parameter binding of type '{kind}' is not supported")
        if binding.find("ssd:ParameterMapping", NS) is not None:
            raise origin.error(f"{who}: parameter mappings are not supported")
        if binding.get("sourceBase", "SSD") != "SSD":
            raise origin.error(f"{who}: parameter sources relative to the component are not supported")
        prefix, source = binding.get("prefix", ""), binding.get("source")
        if source:
            sets, where = [_read_parameter_file(source, origin, who)], f"{origin.label}: {source}"
        else:
            sets, where = binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS), origin.label
        for parameter_set in sets:
            for name, value in _parameters(parameter_set, where):
                yield prefix + name, value  # SSP: the prefix is prepended to every name


def _read_parameter_file(source: str, origin: _Origin, who: str) -> etree._Element:
    path = origin.resolve(source, who)
    if not path.is_file():
        raise origin.error(f"{who}: parameter binding refers to missing file '{source}'")
    root = read_xml(path, f"{origin.label}: {source}")
    if root.tag != _q("ssv", "ParameterSet"):
        raise origin.error(f"{source}: not an SSP parameter set (root element {root.tag!s})")
    return root


def _parameters(parameter_set: etree._Element, where: str) -> Iterator[tuple[str, str]]:
    for parameter in parameter_set.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = parameter.get("name")
        typed = next(parameter.iterchildren(tag=etree.Element), None)
        if not name or typed is None or typed.get("value") is None:
            raise SSPError(f"{where}: parameter '{name or ''}' needs a name and a typed value")
        kind = etree.QName(typed).localname
        if kind not in _SSV_READABLE:
            raise SSPError(f"{where}: parameter '{name}' is of type {kind}, which is not supported")
        yield name, typed.get("value", "")  # the FMU variable's type decides how to read it


def _apply_values(system: System, values: Iterator[tuple[str, str]], prefix: str) -> None:
    """Set each value on the variable its (prefixed) name gives: ``component.variable``.

    A name that matches no variable is an error (:meth:`System.set` names it, with a
    hint): SSP would ignore it, but a misspelt name silently running the default is worse.
    """
    for name, value in values:
        system.set(prefix + name, value)


def _annotations(*holders: etree._Element | None) -> Iterator[etree._Element]:
    """The ``ssc:Annotation`` elements of each holder there is, in order."""
    for holder in holders:
        if holder is not None:
            # ssd:Annotations per the schema; some tools write ssc:Annotations
            yield from holder.xpath("(ssd:Annotations|ssc:Annotations)/ssc:Annotation", namespaces=NS)


def _attributes(element: etree._Element) -> dict[str, str]:
    """An element's attributes without namespaced ones (``xml:lang`` and the like)."""
    return {k: v for k, v in element.attrib.items() if not k.startswith("{")}


def _application_annotations(system_el: etree._Element, where: str) -> dict[str, dict[str, str]]:
    """``System.annotations``: each annotation of the system holding a ``simuun:Properties``.

    Other tools' annotations, and our master and parameter-set annotations, are not the
    application's: they are left out.
    """
    found: dict[str, dict[str, str]] = {}
    for annotation in _annotations(system_el):
        kind, properties = annotation.get("type", ""), annotation.find("simuun:Properties", NS)
        if properties is None or kind in RESERVED_ANNOTATIONS:
            continue
        if kind in found:
            raise SSPError(f"{where}: annotation {kind!r} appears twice")
        found[kind] = _attributes(properties)
    check_annotations(found, where)  # bounds, and a type fit for messages
    return found


def _settings(root: etree._Element, system_el: etree._Element) -> dict[str, str]:
    """Our master annotation's attributes, else the times of the default experiment."""
    for annotation in _annotations(system_el, root):
        if annotation.get("type") == MASTER_ANNOTATION:
            master = annotation.find("simuun:Master", NS)
            return {} if master is None else _attributes(master)
    # an SSD from another tool: its default experiment is the best guess there is
    settings: dict[str, str] = {}
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is not None:
        for attribute, key in (("startTime", "start_time"), ("stopTime", "stop_time")):
            value = experiment.get(attribute)
            if value is not None:
                settings[key] = value
    return settings
