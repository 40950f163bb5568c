"""What every model of the report is: a frozen dataclass of parameters
(:func:`~simuun.parameters.parameter`) that builds its system, knows its master settings
and runs itself.

    >>> simuun.Swimmer(amplitude=math.radians(45), frequency=1.5).run(stop_time=15).metrics.U

A model's fields hold what the user gave; a default of None stands for a value derived
from the others (one wave on the body, the gains of the body's texture), which
:meth:`Model.resolved` fills in. Values are checked when the model is made, each against
what its field declares, then by the model's own :meth:`Model.validate`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from orchestrator.errors import SimulationError, SimuunError
from orchestrator.master import SimulationInterrupted, simulate
from orchestrator.settings import MasterSettings
from orchestrator.system import System

from .build import default_fmu_dir
from .metrics import columns_read, gait_law, summary_names
from .parameters import check_value, parameters, per_element
from .roles import Roles
from .runs import Run

M = TypeVar("M", bound="Model")
MASTER_OPTIONS = tuple(f.name for f in dataclasses.fields(MasterSettings))


def check_master_options(options: Mapping[str, Any]) -> None:
    """Refuse names that are no field of :class:`~orchestrator.settings.MasterSettings`."""
    unknown = sorted(set(options) - set(MASTER_OPTIONS))
    if unknown:
        raise SimuunError(f"'{unknown[0]}' is not a master option; the options are {', '.join(MASTER_OPTIONS)}")


class Model:
    """The base of the report's models (:class:`~simuun.swimmers.Swimmer`,
    :class:`~simuun.swimmers.CpgSwimmer`, :class:`~simuun.crawlers.Crawler`,
    :class:`~simuun.centering.Centering`, :class:`~simuun.groups.Group`)."""

    def __post_init__(self) -> None:
        declared = parameters(self)
        given = {p.name: plain(getattr(self, p.name)) for p in declared}
        for p in declared:
            if p.per is None:
                check_value(p, given[p.name])
        for p in declared:
            value = given[p.name]
            if p.per is not None:
                if value is not None:
                    value = per_element(p, value, given["n_links"] - (p.per == "joint"))
                check_value(p, value)
            if value is not getattr(self, p.name):
                # the one place a model's field is rewritten: the form of what was given
                # (a list or an array as a tuple, numpy's numbers as Python's, one value
                # per link as floats), never its meaning
                object.__setattr__(self, p.name, value)
        self.validate()

    def validate(self) -> None:
        """Refuse combinations of values the model cannot be built from."""

    def resolved(self: M) -> M:
        """This model with every default of None replaced by the value it stands for."""
        return self

    def prepared(self: M, fmu_dir: str | Path | None = None) -> M:
        """The model ready to build: resolved, and any set-up that must be simulated
        measured (the explicit gait's drift of :class:`~simuun.centering.Centering`)."""
        return self.resolved()

    def replace(self: M, **changes: Any) -> M:
        """This model with some fields changed (checked as a new one); ``"friction.mu_n"``
        changes a field of a field that is itself a dataclass (the crawler's friction law)."""
        flat: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        for name, value in changes.items():
            outer, dot, inner = name.partition(".")
            if dot:
                nested.setdefault(outer, {})[inner] = value
            else:
                flat[name] = value
        known = {p.name for p in parameters(self)}
        unknown = sorted(set(flat) - known) + sorted(set(nested) - known)
        if unknown:
            raise SimuunError(
                f"{type(self).__name__} has no parameter '{unknown[0]}'; its parameters are {', '.join(sorted(known))}"
            )
        for outer, inner_changes in nested.items():
            part = flat.get(outer, getattr(self, outer))
            if not dataclasses.is_dataclass(part) or isinstance(part, type):
                raise SimuunError(f"{type(self).__name__}.{outer} has no parts to set ({', '.join(inner_changes)})")
            parts = sorted(f.name for f in dataclasses.fields(part) if f.init)
            unknown = sorted(set(inner_changes) - set(parts))
            if unknown:
                raise SimuunError(
                    f"{type(self).__name__}.{outer} has no parameter '{unknown[0]}'; its parameters "
                    f"are {', '.join(parts)}"
                )
            try:
                flat[outer] = dataclasses.replace(part, **inner_changes)
            except (TypeError, ValueError) as exc:
                raise SimuunError(f"{outer}: {exc}") from None
        return dataclasses.replace(self, **flat)  # type: ignore[type-var]

    def system(self, fmu_dir: str | Path | None = None) -> System:
        """The system this model co-simulates, its FMUs built into (or reused from)
        ``fmu_dir`` (default: this machine's cache). It only wires: nothing is simulated."""
        raise NotImplementedError

    def settings(self) -> MasterSettings:
        """The master settings the model runs under by default."""
        raise NotImplementedError

    def check_settings(self, settings: MasterSettings) -> None:
        """Refuse master settings the model cannot run under."""

    def run_settings(self, stop_time: float | None = None, **options: Any) -> MasterSettings:
        """:meth:`settings` with ``stop_time`` and master ``options`` (fields of
        :class:`~orchestrator.settings.MasterSettings`) changed, checked for this model."""
        check_master_options(options)
        settings = MasterSettings.from_dict(self.settings().as_dict(), stop_time=stop_time, **options)
        self.check_settings(settings)
        return settings

    def configuration(self) -> dict[str, str]:
        """Every field's value as text (``repr``): what a sweep's table records of its model."""
        return {f.name: repr(getattr(self, f.name)) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    def check_options(self, stop_time: float | None = None, **options: Any) -> None:
        """Refuse a stop time or master options this model cannot run under."""
        self.run_settings(stop_time, **options)

    def figure_names(self, fmu_dir: str | Path | None = None) -> list[str]:
        """The figures a run of this model gives (:func:`~simuun.metrics.summary_names`:
        a sweep's columns, known before any case runs), building its FMUs into ``fmu_dir``."""
        system = self.prepared(fmu_dir).system(fmu_dir)
        return figure_names(system)

    def ready(
        self, stop_time: float | None = None, *, fmu_dir: str | Path | None = None, **options: Any
    ) -> tuple[Model, System, MasterSettings]:
        """What :meth:`run` co-simulates, before it runs: the model prepared (its FMUs built
        into ``fmu_dir``), its system, and its master settings with ``stop_time`` and
        ``options``. The command line takes these steps apart to check and write files first."""
        fmu_dir = default_fmu_dir() if fmu_dir is None else fmu_dir
        model = self.prepared(fmu_dir)
        settings = model.run_settings(stop_time, **options)
        return model, model.system(fmu_dir), settings

    def run(
        self,
        stop_time: float | None = None,
        *,
        fmu_dir: str | Path | None = None,
        outputs: Sequence[str] | None = None,
        progress: bool = False,
        workdir: str | Path | None = None,
        on_hang: Callable[[Run, int], None] | None = None,
        time_limit: float | None = None,
        **options: Any,
    ) -> Run:
        """Build the model's system and co-simulate it.

        Parameters
        ----------
        stop_time:
            Simulated seconds (default: the model's, 15 s for the report's swimmers).
        fmu_dir:
            Where the FMUs are built and reused (default :func:`~simuun.build.default_fmu_dir`).
        outputs:
            ``component.variable`` patterns to record (``[*]`` any index); the run also
            records what its figures read. Default: every output.
        progress:
            Draw a progress bar on standard error.
        workdir, on_hang:
            Where the FMUs are unpacked, and what to do with the run so far when an FMU
            hangs after a signal, before the process exits (see :func:`orchestrator.simulate`).
        time_limit:
            Seconds of wall time the run may take (checked between communication steps).
        options:
            Master options: ``step``, ``algorithm``, ``extrapolation``, ``iterations``,
            ``adaptive``, ``output_interval``, ... (:class:`~orchestrator.settings.MasterSettings`).

        Raises
        ------
        SimulationError, SimulationInterrupted
            The run stopped early (a component failed, the time limit passed, a signal
            came); its ``run`` attribute holds the :class:`~simuun.runs.Run` of what was
            computed up to then. ``SimulationInterrupted`` is a ``KeyboardInterrupt``.
        """
        return execute(
            *self.ready(stop_time, fmu_dir=fmu_dir, **options),
            outputs=outputs,
            progress=progress,
            workdir=workdir,
            on_hang=on_hang,
            time_limit=time_limit,
        )


def plain(value: Any) -> Any:
    """``value`` with numpy's numbers as Python's, and lists and arrays as tuples."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(plain(v) for v in value)
    return value


def figure_names(system: System) -> list[str]:
    """The figures :func:`simuun.runs.judge` gives of a run of ``system``, in order."""
    roles = Roles.of(system)
    return summary_names(roles, gait_law(system, roles)) if roles is not None else []


def execute(
    model: Model | None,
    system: System,
    settings: MasterSettings,
    *,
    outputs: Sequence[str] | None = None,
    progress: bool = False,
    workdir: str | Path | None = None,
    on_hang: Callable[[Run, int], None] | None = None,
    time_limit: float | None = None,
) -> Run:
    """Co-simulate ``system`` (built by ``model``) under ``settings`` into a :class:`~simuun.runs.Run`;
    the options are :meth:`Model.run`'s."""
    record = None
    if outputs is not None:
        judged = [r for r in (Roles.of(system), *Roles.members(system).values()) if r is not None]
        record = list(outputs) + [c for r in judged for c in columns_read(r)]
    start = time.perf_counter()

    def partial(rows: np.ndarray) -> Run:
        return Run(model, system, settings, rows, time.perf_counter() - start, outputs, complete=False)

    hang = None if on_hang is None else (lambda rows, signum: on_hang(partial(rows), signum))
    try:
        result = simulate(
            system, settings, output=record, progress=progress, workdir=workdir, on_hang=hang, time_limit=time_limit
        )
    except (SimulationError, SimulationInterrupted) as exc:
        if isinstance(exc.result, np.ndarray):
            exc.run = partial(exc.result)  # type: ignore[union-attr]  # the run so far, for the caller
        raise
    return Run(model, system, settings, result, time.perf_counter() - start, outputs)
