"""What reading and writing SSP files share: names, bounds, and a check on both sides.

Namespaces, file and MIME names, our annotation types and their bounds, the rules for
the names of parameter sets and annotations, and the check that parameter names refer
to variables of a system.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any

from ..errors import SSPError, SystemDescriptionError
from ..system import System

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SIMUUN_NS = "urn:simuun:ssp:master:1"
NS = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "simuun": SIMUUN_NS}

SSD_NAME = "SystemStructure.ssd"
FMU_MIME = "application/x-fmu-sharedlibrary"
PARAMETER_SET_MIME = "application/x-ssp-parameter-set"
MASTER_ANNOTATION = "org.simuun.master"
PARAMETER_SETS_ANNOTATION = "org.simuun.parameter-sets"
# The types of the annotations of ours that System.annotations cannot hold.
RESERVED_ANNOTATIONS = (MASTER_ANNOTATION, PARAMETER_SETS_ANNOTATION)
# Application annotations, <ssc:Annotation type="..."><simuun:Properties key="text"/> each:
# bounded in number and in keys (the texts are bounded by the limit on the size of XML).
MAX_ANNOTATIONS = 64
MAX_PROPERTIES = 256

# The rules below are applied with fullmatch: "$" alone would let a final newline through.
# An annotation type goes into messages and is compared as written: no white space.
_ANNOTATION_TYPE = re.compile(r"[A-Za-z][A-Za-z0-9_.:/-]{0,255}")
# A parameter set's name is a file name on every system: no dots (so "x.ssv" is always a
# path, never a name), no separators, no leading "-" (an option on a command line).
_SET_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")


def _q(prefix: str, local: str) -> str:
    """Clark notation ``{namespace}local`` for an element of the SSP namespaces."""
    return f"{{{NS[prefix]}}}{local}"


def check_references(system: System, refs: Iterable[str], where: str) -> None:
    """Refuse parameter names that match no variable of ``system``, all of them at once.

    One unknown name gets :meth:`System.resolve`'s message (with its hint); several are
    listed: ``"<where>: parameters 'a.x', 'b.y' match no variable"``.
    """
    unknown: dict[str, SystemDescriptionError] = {}
    for ref in refs:
        try:
            system.resolve(ref)
        except SystemDescriptionError as exc:
            unknown[ref] = exc
    if len(unknown) == 1:
        raise SSPError(f"{where}: {next(iter(unknown.values()))}")
    if unknown:
        raise SSPError(f"{where}: parameters {', '.join(repr(str(r)) for r in unknown)} match no variable")


def check_annotations(annotations: Mapping[Any, object], where: str) -> None:
    """Refuse application annotations (``System.annotations``) SSP files cannot carry.

    At most :data:`MAX_ANNOTATIONS` of them, each of a valid type that is not one of
    ours (``RESERVED_ANNOTATIONS``) and with at most :data:`MAX_PROPERTIES` properties.
    """
    if len(annotations) > MAX_ANNOTATIONS:
        raise SSPError(f"{where}: {len(annotations)} annotations is more than the limit of {MAX_ANNOTATIONS}")
    for kind, properties in annotations.items():
        if not isinstance(kind, str) or not _ANNOTATION_TYPE.fullmatch(kind):
            raise SSPError(
                f"{where}: annotation type {kind!r} is not valid (a letter, then up to 255 letters, digits and '_.:/-')"
            )
        if kind in RESERVED_ANNOTATIONS:
            raise SSPError(f"{where}: annotation type '{kind}' is simuun's own; choose another")
        if not isinstance(properties, Mapping):
            raise SSPError(f"{where}: annotation '{kind}' is not a mapping of keys to text")
        if len(properties) > MAX_PROPERTIES:
            raise SSPError(
                f"{where}: annotation '{kind}' has {len(properties)} properties, "
                f"more than the limit of {MAX_PROPERTIES}"
            )
