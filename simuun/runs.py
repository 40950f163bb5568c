"""A finished run of a model: its results, the system and settings that made them, its
figures (:class:`Metrics`) and the files a user wants of it (CSV, plots, animation, SSP).
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from orchestrator.errors import SimuunError
from orchestrator.exchange import pattern_regex
from orchestrator.results import select_columns, write_metadata, write_results
from orchestrator.settings import MasterSettings
from orchestrator.ssp import write_ssp
from orchestrator.system import System

from .metrics import MetricsUnavailable, summary
from .roles import Roles

if TYPE_CHECKING:
    import pandas

    from .model import Model


class Metrics(Mapping[str, Any]):
    """The figures of a run, as ``simuun ... --json`` prints them, read as attributes
    (``metrics.U``, ``metrics.efficiency``) or as a mapping; which figures a run has
    follows its system (:func:`simuun.metrics.summary`): U, V, efficiency, heading rate,
    frequency and wavelength of a travelling body, the power of its joint actuators
    (``power``, ``positive_power``, ``energy_per_cycle``, ``cost_of_transport``), the CPG's rhythm, the passage through
    walls, and per body of a group under ``bodies``.

    ``note`` says why figures are missing (a run too short for U, a body that does not
    undulate): the results stand, only the figures could not be computed.
    """

    def __init__(self, figures: Mapping[str, Any], note: str | None = None):
        self._figures = {k: _plain(v) for k, v in figures.items()}
        self.note = note

    def __getattr__(self, name: str) -> Any:
        figures = self.__dict__.get("_figures", {})
        if name in figures:
            return figures[name]
        why = f" ({self.__dict__['note']})" if self.__dict__.get("note") else ""
        raise AttributeError(f"this run has no figure '{name}'{why}; it has: {', '.join(figures) or 'none'}")

    def __getitem__(self, name: str) -> Any:
        return self._figures[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._figures)

    def __len__(self) -> int:
        return len(self._figures)

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v!r}" for k, v in self._figures.items())
        return f"Metrics({shown})"

    def as_dict(self) -> dict[str, Any]:
        return dict(self._figures)

    def lines(self) -> list[str]:
        """The figures as a person reads them, one line per kind (what ``simuun swim``
        prints); those of several bodies under each one's name."""
        f, lines = self._figures, []
        for member, own in f.get("bodies", {}).items():
            lines += [f"{member}:"] + ["  " + line for line in Metrics(own).lines()]
        if "U" in f:
            lines += [
                f"U     = {f['U']:+.5f} m/s   (mean swimming velocity; > 0: opposite to the wave)",
                f"V     = {f['V']:.5f} m/s    (wave speed f w, w = {f['wavelength']:.4g} m)",
                f"|U/V| = {f['efficiency']:.5f}",
            ]
        if "lateral_velocity" in f:
            lines += [
                f"lateral velocity = {f['lateral_velocity']:+.5f} m/s   (sideways; > 0: to the body's left)",
                f"axial velocity   = {f['axial_velocity']:+.5f} m/s   (along the body; > 0: towards the head)",
            ]
        if "heading_rate" in f:
            lines.append(f"heading rate = {f['heading_rate']:+.3e} rad/s")
        if "power" in f:
            lines += [
                f"power = {f['power']:.5f} W, positive part {f['positive_power']:.5f} W   (joint actuators)",
                f"energy per cycle = {f['energy_per_cycle']:.5f} J, cost of transport = {f['cost_of_transport']:.4g}",
            ]
        if "drift_speed" in f:
            lines.append(f"drift speed  = {f['drift_speed']:.3e} m/s   (of the middle of the body)")
        if "cpg_frequency" in f:
            lines.append(
                f"CPG frequency = {f['cpg_frequency']:.4f} Hz, joint amplitudes = "
                + ", ".join(f"{math.degrees(a):.1f}" for a in f["joint_amplitudes"])
                + " deg"
            )
        if "reached_exit" in f:
            reached = f"yes, at t = {f['exit_time']:.2f} s" if f["reached_exit"] else "no"
            lines.append(
                f"reached the exit: {reached};  least clearance {f['min_clearance']:.3f} m"
                f"{' (touched a wall)' if f['touched'] else ''};  mean offset from the midline "
                f"{f['mean_offset']:.3f} m"
            )
        return lines


def matching(names: Sequence[str], patterns: Sequence[str]) -> list[str]:
    """The ``names`` (of result columns) that ``patterns`` match (``[*]``: any index, ``*``:
    anything), in the patterns' order; a pattern that matches none is refused naming a few
    that exist."""
    chosen: list[str] = []
    for pattern in patterns:
        match = pattern_regex(pattern)
        found = [n for n in names if match.match(n)]
        if not found:
            shown = ", ".join(names[:6]) + (f", ... ({len(names)} columns)" if len(names) > 6 else "")
            raise SimuunError(f"no column matches '{pattern}'; the columns are {shown}")
        chosen += [n for n in found if n not in chosen]
    return chosen


def _plain(value: Any) -> Any:
    """A figure as plain Python: numpy's floats as floats, in lists and per body too."""
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def judge(result: np.ndarray, system: System) -> Metrics:
    """The figures of a run of ``system``: those of its body, or of each of its bodies
    (``bodies``), or none for a system that records no roles."""
    roles, members = Roles.of(system), Roles.members(system)
    if roles is not None:
        try:
            return Metrics(summary(result, system))
        except MetricsUnavailable as exc:
            return Metrics({}, str(exc))
    bodies: dict[str, Any] = {}
    notes = []
    for member, own in members.items():
        try:
            bodies[member] = summary(result, system, own)
        except MetricsUnavailable as exc:
            bodies[member] = {}
            notes.append(f"{member}: {exc}")
    return Metrics({"bodies": bodies} if bodies else {}, "; ".join(notes) or None)


@dataclass
class Run:
    """One co-simulation of a model.

    Attributes
    ----------
    model : ~simuun.model.Model or None
        The model that ran, its defaults resolved (and set-up steps measured).
    system, settings:
        The system it was built into and the master settings it ran under.
    result:
        The recorded outputs, a numpy structured array (``time`` first, then
        ``component.variable`` columns), as :func:`orchestrator.simulate` returns it.
    wall_time:
        Seconds the co-simulation took.
    outputs:
        The patterns the run was asked to record (None: every output); the CSV holds
        those (the run also recorded what its figures read).
    unpacked:
        The temporary folder the system's FMUs were read into, when the run owns one (a
        :class:`~simuun.systems.SystemFile`'s): removed with the run.
    """

    model: Model | None
    system: System
    settings: MasterSettings
    result: np.ndarray
    wall_time: float = 0.0
    outputs: Sequence[str] | None = None
    complete: bool = field(default=True)
    unpacked: tempfile.TemporaryDirectory[str] | None = field(default=None, repr=False, compare=False)

    @cached_property
    def metrics(self) -> Metrics:
        """The run's figures (:class:`Metrics`)."""
        return judge(self.result, self.system)

    @property
    def roles(self) -> Roles | None:
        return Roles.of(self.system)

    @property
    def simulated(self) -> float:
        """Simulated seconds (up to the exit, when the run stopped there)."""
        return float(self.result["time"][-1]) if len(self.result) else 0.0

    def columns(self, *patterns: str) -> list[str]:
        """The result's columns that ``patterns`` match (:func:`matching`)."""
        return matching([n for n in (self.result.dtype.names or ()) if n != "time"], patterns)

    def recorded(self) -> np.ndarray:
        """The result as the CSV holds it: the asked-for outputs and the master's own columns."""
        if self.outputs is None:
            return self.result
        match = pattern_regex(" ".join(self.outputs))
        return select_columns(
            self.result, [n for n in (self.result.dtype.names or ())[1:] if match.match(n) or n.startswith("master.")]
        )

    def to_csv(self, path: str | Path) -> Path:
        """Write the results as CSV (fmpy and spreadsheets read it), with their units and
        descriptions beside it (``PATH-metadata.json``, CSVW), atomically."""
        recorded = self.recorded()
        written = write_results(recorded, path)
        write_metadata(recorded, self.system, path)
        return written

    def to_dataframe(self) -> pandas.DataFrame:
        """The results as a pandas DataFrame indexed by time."""
        import pandas

        recorded = self.recorded()
        return pandas.DataFrame({n: recorded[n] for n in recorded.dtype.names or ()}).set_index("time")

    def to_ssp(self, path: str | Path) -> Path:
        """Write the system and its master settings as an SSP file (``simuun run`` reruns it)."""
        write_ssp(self.system, path, self.settings)
        return Path(path)

    def _roles(self) -> Roles:
        roles = self.roles
        if roles is None:
            raise SimuunError(f"system '{self.system.name}' records no body to draw")
        return roles

    def plot(self, path: str | Path) -> Path:
        """Draw the standard picture of the run: the link trajectories with body outlines
        and, for a run between walls, the head's path through them (Fig. 15), the sensor
        readings (Fig. 16) and the control (Fig. 17) as ``PATH_path``, ``_sensors``,
        ``_control`` beside ``path``."""
        from .figures import draw_passage, plot_trajectories

        roles = self._roles()
        if roles.sensors is not None:
            drawn = draw_passage(self.result, self.system, roles, Path(path).with_suffix(""))
            return drawn["path"]
        return plot_trajectories(self.result, roles, path)

    def plot_columns(self, *patterns: str, path: str | Path) -> Path:
        """Draw the columns ``patterns`` match against time, one panel per unit."""
        from .figures import plot_columns

        names = self.columns(*patterns)
        described: dict[str, dict[str, str]] = {}
        for name in names:
            component, _, variable = name.partition(".")
            var = (
                self.system.components[component].model.variables.get(variable)
                if component in self.system.components
                else None
            )
            if var is not None:
                described[name] = {"unit": var.unit or "", "description": var.description or ""}
        return plot_columns(self.result, names, path, described)

    def animate(self, path: str | Path) -> Path:
        """Write an animated GIF of the body moving."""
        from .figures import animate_body

        return animate_body(self.result, self._roles(), path)
