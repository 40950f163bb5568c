"""Which component of a system plays which part of the report's locomotor.

The metrics (U, V, ``|U/V|``, heading rate), the CPG's rhythm, the passage through walls and
the figures all need to know which component is the body and how many links it has,
which one is the CPG, the sensors, the controller. The builders that wire a system know
it and record it with the system, as an annotation of type ``org.simuun.roles`` that an
SSP file keeps (``ssd:Annotations``), so ``simuun run`` judges a system read back from a
file exactly as the command that built it did. Nothing is guessed from component,
variable or column names.

A system of several bodies (:mod:`simuun.groups`) records each body's roles under the
body's name, as an annotation of type ``org.simuun.roles.NAME``, and none of the plain type.
"""

from __future__ import annotations

import numbers
import re
from dataclasses import dataclass, fields, replace
from typing import Any

from orchestrator.errors import SimuunError
from orchestrator.system import System

ROLES = "org.simuun.roles"
# a body's name in a system of several (simuun.groups): it starts its components' names,
# and its roles' annotation type, so it must be safe in both and in SSP names
MEMBER_NAME = re.compile(r"[A-Za-z][A-Za-z0-9-]{0,63}")
# bounds on what an annotation from someone else's file may claim
_MAX_LINKS = 10_000
_MAX_COUNT = 10_000
_LINKS = "tuple[int, ...]"  # the type (as annotated) of a role that lists links


@dataclass(frozen=True)
class Roles:
    """The parts of a locomotor system (report Figs. 4, 6 and 14).

    Attributes
    ----------
    body, links:
        The body chain component (section 2.1) and its number of links N.
    gait:
        The explicit gait component (eq. 3), if the body is driven by one.
    cpg, segments:
        The neural CPG component (section 3.2.2) and its number of segmental oscillators.
    sensors, pairs:
        The distance-sensors component (section 2.4) and its number of sensor pairs.
    controller:
        The centering controller component (eq. 4-5).
    parapodia:
        The links whose body segments carry twin parapodia (section 2.1, Fig. 3-f),
        increasing: the body's ``parapodium[2m-1]`` and ``[2m]`` are the left and right
        appendages of the m-th of them.
    actuators:
        The component whose ``actuation.work`` and ``actuation.positive_work`` are the
        time integrals of the joint actuators' power (the body chain, which integrates
        them within its steps): the power figures (:func:`simuun.metrics.actuation_metrics`).
    """

    body: str
    links: int
    gait: str | None = None
    cpg: str | None = None
    segments: int = 0
    sensors: str | None = None
    pairs: int = 0
    controller: str | None = None
    parapodia: tuple[int, ...] = ()
    actuators: str | None = None

    def body_mass(self, system: System) -> float:
        """The body's mass (kg): its links' and its appendages', the system's values, else
        the FMU's starts."""
        parts = [f"link[{i}]" for i in range(1, self.links + 1)]
        parts += [f"parapodium[{k}]" for k in range(1, 2 * len(self.parapodia) + 1)]
        return sum((_real(system, f"{self.body}.{part}.mass") for part in parts), 0.0)

    def link_lengths(self, system: System) -> list[float]:
        """The link lengths the body will run with: the system's values, else the FMU's starts."""
        return [_real(system, f"{self.body}.link[{i}].length") for i in range(1, self.links + 1)]

    def record(self, system: System, member: str | None = None) -> System:
        """Store these roles in ``system``'s annotations (kept by SSP files); ``member``: as
        those of one of its several bodies, by that body's name."""
        kind = ROLES if member is None else f"{ROLES}.{check_member_name(member)}"
        system.annotations[kind] = {
            f.name: _text(getattr(self, f.name)) for f in fields(self) if getattr(self, f.name) not in (None, ())
        }
        return system

    def renamed(self, rename) -> Roles:
        """These roles with every component name passed through ``rename``."""
        return replace(
            self,
            **{
                f.name: rename(getattr(self, f.name))
                for f in fields(self)
                if f.type not in ("int", _LINKS) and getattr(self, f.name) is not None
            },
        )

    def appendages(self) -> list[tuple[int, str]]:
        """``(link, "left" or "right")`` of each of the body's ``parapodium[k]``, k = 1, 2, ..."""
        return [(link, side) for link in self.parapodia for side in ("left", "right")]

    @classmethod
    def of(cls, system: System) -> Roles | None:
        """The roles recorded in ``system``, checked against its components; None if none are.

        Raises :class:`SimuunError` when the annotation is malformed or names a component
        the system does not have (the system may come from anyone's file).
        """
        found = system.annotations.get(ROLES)
        return None if found is None else cls._parse(found, system, "roles annotation")

    @classmethod
    def members(cls, system: System) -> dict[str, Roles]:
        """The roles of each of the system's several bodies, by body name (in the order
        recorded), checked as :meth:`of` checks; empty for a system of one body."""
        prefix = ROLES + "."
        return {
            kind[len(prefix) :]: cls._parse(found, system, f"roles annotation of '{kind[len(prefix) :]}'")
            for kind, found in system.annotations.items()
            if kind.startswith(prefix)
        }

    @classmethod
    def _parse(cls, found: dict[str, str], system: System, where: str) -> Roles:
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(found) - set(known))
        if unknown:
            raise SimuunError(f"{where}: unknown role '{unknown[0]}'")
        if "body" not in found or "links" not in found:
            raise SimuunError(f"{where}: needs a body and its number of links")
        values: dict[str, Any] = {}
        for name, text in found.items():
            if known[name].type == "int":
                values[name] = _count(
                    name, text, 2 if name == "links" else 0, _MAX_LINKS if name == "links" else _MAX_COUNT, where
                )
            elif known[name].type == _LINKS:
                values[name] = tuple(_count(name, word, 1, _MAX_LINKS, where) for word in text.split()[:_MAX_LINKS])
            else:
                if text not in system.components:
                    raise SimuunError(f"{where}: {name} '{text}' is not a component of the system")
                values[name] = text
        return cls(**values)


def check_member_name(name: object) -> str:
    """``name`` if it can name one of several bodies (:data:`MEMBER_NAME`), else an error."""
    if not isinstance(name, str) or not MEMBER_NAME.fullmatch(name):
        raise SimuunError(
            f"body name {name!r} is not valid: it must start with a letter and hold only letters, "
            "digits and '-', at most 64 characters"
        )
    return name


def _text(value: object) -> str:
    """A role's value as the annotation holds it: links as ``"1 2 3"``."""
    return " ".join(map(str, value)) if isinstance(value, tuple) else str(value)


def _count(name: str, text: str, low: int, high: int, where: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise SimuunError(f"{where}: {name} must be a whole number, got {text!r}") from None
    if not low <= value <= high:
        raise SimuunError(f"{where}: {name} must be between {low} and {high}, got {value}")
    return value


def _real(system: System, name: str) -> float:
    """The number ``system`` gives ``name`` (its value, else the FMU's start)."""
    value = system.get(name)
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        raise SimuunError(f"system '{system.name}': {name} is not a number ({value!r})")
    return float(value)
