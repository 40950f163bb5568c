"""FMU copies whose start values are a system's values, for tools that apply no bindings.

An SSP file binds each component's values in its SSD, but some tools (fmpy's
``simulate_ssp`` among them) ignore the bindings and run every FMU from its own start
values. A copy of an FMU whose ``modelDescription.xml`` carries the system's values as
the start values runs the same system in such a tool.

FMI 2.0 warns against editing start values in a model description: an FMU's C code holds
its own copies of them, and a tool need not set them before initialization, so an edited
file would disagree with the binary. The copy is therefore made only for an FMU that
declares that it reads its start values from its own model description at instantiation,
with the vendor annotation::

    <VendorAnnotations><Tool name="simuun"><StartValues source="modelDescription"/></Tool></VendorAnnotations>

(simuun's FMUs do; :data:`TOOL`, :data:`ELEMENT` and :data:`SOURCE` spell it). Only variables that FMI
lets one give a start value to are changed: causality ``parameter`` or ``input``,
variability other than ``constant``, initial other than ``calculated``. Everything else,
the GUID and every other member of the FMU, is kept as it was; the interface is
unchanged.
"""

from __future__ import annotations

import shutil
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path

from lxml import etree

from .archive import MAX_UNPACKED_BYTES, parse_xml, read_member
from .errors import ArchiveError

# <VendorAnnotations><Tool name=TOOL><ELEMENT source=SOURCE/></Tool></VendorAnnotations>
TOOL = "simuun"
ELEMENT = "StartValues"
SOURCE = "modelDescription"
MODEL_DESCRIPTION = "modelDescription.xml"
_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")


def reads_own_start_values(root: etree._Element) -> bool:
    """Whether the model description ``root`` declares that the FMU reads its start values from it."""
    return any(
        element.get("source") == SOURCE
        for tool in root.iterfind("VendorAnnotations/Tool")
        if tool.get("name") == TOOL
        for element in tool.iterfind(ELEMENT)
    )


def set_start_values(root: etree._Element, starts: Mapping[str, str]) -> list[str]:
    """Write ``starts`` (variable name -> the start attribute's text) into ``root``.

    Returns the names that were changed: those of variables FMI allows a start value
    for (see the module docstring); the others are left out.
    """
    changed = []
    for variable in root.iterfind("ModelVariables/ScalarVariable"):
        name = variable.get("name")
        if name is None or name not in starts:
            continue
        if (
            variable.get("causality") not in ("parameter", "input")
            or variable.get("variability") == "constant"
            or variable.get("initial") == "calculated"
        ):
            continue
        typed = [child for child in variable if child.tag in _TYPES]
        if len(typed) == 1:
            typed[0].set("start", starts[name])
            changed.append(name)
    return changed


def model_description(fmu: str | Path) -> etree._Element:
    """The ``modelDescription.xml`` of the FMU ``fmu``, read with the limits of
    :mod:`orchestrator.archive` (the FMU may come from an untrusted file)."""
    fmu = Path(fmu)
    return parse_xml(read_member(fmu, MODEL_DESCRIPTION), f"{fmu.name}: {MODEL_DESCRIPTION}")


def copy_with_start_values(fmu: str | Path, starts: Mapping[str, str], target: str | Path) -> bool:
    """Write to ``target`` a copy of ``fmu`` starting from ``starts``; False (and nothing
    written) when the FMU does not read its own start values or nothing would change.

    The FMU may come from an untrusted file: see :func:`model_description`; and the
    members it claims to hold may add up to at most
    :data:`~orchestrator.archive.MAX_UNPACKED_BYTES` (zipfile stops reading a member at its
    claimed size), or :class:`~orchestrator.errors.ArchiveError` is raised.
    """
    fmu = Path(fmu)
    root = model_description(fmu)
    if not reads_own_start_values(root) or not set_start_values(root, starts):
        return False
    try:
        with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
            members = src.infolist()
            if sum(info.file_size for info in members) > MAX_UNPACKED_BYTES:
                raise ArchiveError(f"{fmu.name}: its members hold more than {MAX_UNPACKED_BYTES} bytes")
            for info in members:
                entry = zipfile.ZipInfo(info.filename, info.date_time)  # the source's own stays as read
                entry.compress_type, entry.external_attr = info.compress_type, info.external_attr
                if info.filename == MODEL_DESCRIPTION:
                    out.writestr(entry, etree.tostring(root, xml_declaration=True, encoding="UTF-8"))
                elif info.is_dir():
                    out.writestr(entry, b"")
                else:
                    with src.open(info) as data, out.open(entry, "w") as copy:
                        shutil.copyfileobj(data, copy)
    except (zipfile.BadZipFile, zlib.error, NotImplementedError, OSError, EOFError) as exc:
        raise ArchiveError(f"{fmu.name}: cannot be copied ({exc})") from exc
    return True
