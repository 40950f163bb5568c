"""Several bodies in one system: two or more mechanisms, each with its own body,
environment and control, co-simulated together and stored as one ``.ssp``.

The report builds one mechanism per Simulink model (section 2); nothing in its equations
ties a body to being alone. :class:`Group` wires each body's set-up (a
:class:`~simuun.swimmers.Swimmer`, :class:`~simuun.swimmers.CpgSwimmer`, or anything
with ``system(fmu_dir)`` and ``settings()``) into one system, its components named
``NAME_COMPONENT`` (``eel1_body``, ``eel1_drag``, ``eel1_gait``): a component name may not
hold a dot, which separates component and variable (``eel1_body.link[1].x``), and a body's
name holds no ``_`` (:data:`simuun.roles.MEMBER_NAME`), so no two bodies' names can meet.
Each body starts at its own pose and keeps its roles under its name
(:meth:`simuun.roles.Roles.members`), so its figures are computed per body
(:func:`simuun.metrics.member_summaries`). The bodies do not interact: with no
connection between them each runs exactly as it would alone.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

from orchestrator.errors import SimuunError
from orchestrator.settings import MasterSettings
from orchestrator.system import Connection, System

from .build import default_fmu_dir
from .model import Model
from .parameters import parameter
from .roles import Roles, check_member_name


class SetUp(Protocol):
    """What a group's body is made from: a model (:class:`~simuun.model.Model`) that
    prepares itself, builds its system and knows its master settings."""

    def prepared(self, fmu_dir: str | Path | None = None) -> SetUp: ...

    def system(self, fmu_dir: str | Path | None = None) -> System: ...

    def settings(self) -> MasterSettings: ...


@dataclass(frozen=True)
class Placed:
    """One body of a :class:`Group`: its set-up and where it starts, the centre of mass at
    ``(x, y)`` (m) and link 1 at ``heading`` (rad), the body FMU's ``x0``, ``y0`` and
    ``heading0``; None keeps the set-up's own."""

    setup: SetUp
    x: float | None = None
    y: float | None = None
    heading: float | None = None

    def pose(self) -> dict[str, float]:
        """The start values this placement gives the body: parameter name to value."""
        return {
            name: float(value)
            for name, value in (("x0", self.x), ("y0", self.y), ("heading0", self.heading))
            if value is not None
        }


def component_name(member: str, component: str) -> str:
    """The name the group gives ``member``'s ``component``: ``member_component``."""
    return f"{member}_{component}"


def _renamed_patterns(member: str, patterns: str) -> list[str]:
    """``component.variable`` patterns of a body's settings as the group names them; a
    pattern with no component part (``*``: every input) stays as it is."""
    return [component_name(member, p) if "." in p else p for p in patterns.split()]


@dataclass(frozen=True)
class Group(Model):
    """Bodies by name (letters, digits and ``-``, starting with a letter), in one system
    called ``name``; each runs as it would alone (no connection joins them).

    >>> Group({"a": Placed(Swimmer()), "b": Placed(Swimmer(law="rotation"), y=1.0)}).run(stop_time=6)
    """

    members: Mapping[str, Placed]
    name: str = parameter("group", "", "the system's name", cli=False)

    def validate(self) -> None:
        if len(self.members) < 1:
            raise SimuunError("a group needs at least one body")
        for member, placed in self.members.items():
            check_member_name(member)
            if not isinstance(placed, Placed):
                raise SimuunError(f"body '{member}' must be given as Placed(setup, x, y, heading)")

    def prepared(self, fmu_dir: str | Path | None = None) -> Group:
        """Every body prepared (resolved, and set-up steps measured)."""
        return replace(
            self,
            members={
                member: replace(placed, setup=placed.setup.prepared(fmu_dir)) for member, placed in self.members.items()
            },
        )

    def system(self, fmu_dir: str | Path | None = None) -> System:
        """Every body's system, its components renamed, poses set and roles recorded by name."""
        fmu_dir = default_fmu_dir() if fmu_dir is None else fmu_dir
        group = System(self.name)
        for member, placed in self.members.items():
            alone = placed.setup.system(fmu_dir)
            roles = Roles.of(alone)
            if roles is None:
                raise SimuunError(f"body '{member}': its system records no roles, so it has no body to place")
            for name, component in alone.components.items():
                group.add_component(component_name(member, name), component.model).values.update(component.values)
            for c in alone.connections:
                group.add_connection(
                    Connection(
                        component_name(member, c.source), c.source_var, component_name(member, c.target), c.target_var
                    )
                )
            for start, value in placed.pose().items():
                group.set(f"{component_name(member, roles.body)}.{start}", value)
            roles.renamed(lambda name, m=member: component_name(m, name)).record(group, member)
        return group

    def settings(self) -> MasterSettings:
        """One master settings for every body: the smallest of their steps, the longest stop
        time, and the predicted inputs of every body that predicts any, with the coupling
        options (extrapolation, iteration, step control) those bodies share; each body then
        runs as it would alone when their steps agree. A body that holds every input over a
        step (constant extrapolation, no iteration, fixed step: a crawler's settings) predicts
        nothing, which is how the others' inputs are held too.

        Raises :class:`SimuunError` when two bodies step under different master algorithms
        (Jacobi, Gauss-Seidel) or two predicting bodies need different coupling options.
        """
        each = {member: placed.setup.settings() for member, placed in self.members.items()}
        algorithms = {member: settings.algorithm for member, settings in each.items()}
        first = next(iter(each))
        for member, algorithm in algorithms.items():
            if algorithm != algorithms[first]:
                raise SimuunError(
                    f"bodies '{first}' ({algorithms[first]}) and '{member}' ({algorithm}) step under "
                    "different master algorithms; one system runs under one (a CPG swimmer with "
                    "coupling 'separate' steps under jacobi)"
                )
        predicting = {
            member: settings
            for member, settings in each.items()
            if settings.extrapolation != "constant" or settings.iterations or settings.adaptive
        }
        base = next(iter((predicting or each).values()))
        coupling = replace(base, step=1.0, stop_time=1.0, predict="")
        predicted: list[str] = []
        for member, settings in predicting.items():
            if replace(settings, step=1.0, stop_time=1.0, predict="") != coupling:
                first = next(iter(predicting))
                raise SimuunError(
                    f"bodies '{first}' and '{member}' need different master settings beyond the "
                    "step and the predicted inputs; one system runs under one"
                )
            predicted += [p for p in _renamed_patterns(member, settings.predict) if p not in predicted]
        return replace(
            base,
            step=min(s.step for s in each.values()),
            stop_time=max(s.stop_time for s in each.values()),
            predict=" ".join(predicted) if predicting else base.predict,
        )
