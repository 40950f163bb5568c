"""A system from an SSP or SSD file as a model: ``simuun run``'s, and what a sweep of a
system file varies (its ``component.variable`` values).

The file is someone else's: :func:`orchestrator.ssp.read_system` reads it within its
limits, and its roles (:mod:`simuun.roles`) are checked before anything runs.
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestrator.errors import SimulationError, SimuunError
from orchestrator.master import SimulationInterrupted
from orchestrator.settings import MasterSettings
from orchestrator.ssp import read_system
from orchestrator.system import System

from .model import Model, check_master_options, execute, figure_names
from .parameters import parameter
from .roles import Roles
from .runs import Run


@dataclass(frozen=True)
class SystemFile(Model):
    """The system of an ``.ssp`` archive or a loose ``.ssd`` file, with ``parameter_set``
    (a set the file lists, or an ``.ssv`` file) and then ``values``
    (``{"drag.lambda_n": 5}``, ``[*]`` allowed) applied over its own values; it runs under
    the master settings the file stores."""

    path: str | Path = parameter("", "", "the .ssp or .ssd file", cli=False)
    values: Mapping[str, Any] = field(default_factory=dict)
    parameter_set: str | None = parameter(None, "", "a parameter set the file lists, or an .ssv file", cli=False)

    def validate(self) -> None:
        path = Path(self.path)
        if path.suffix.lower() not in (".ssp", ".ssd"):
            raise SimuunError(f"{path}: a system is an .ssp or .ssd file")
        if not path.is_file():
            raise SimuunError(f"{path}: no such system file")

    def replace(self, **changes: Any) -> SystemFile:
        """This system with ``component.variable`` values changed (and ``path``,
        ``parameter_set``)."""
        values = {k: v for k, v in changes.items() if "." in k}
        own = {k: v for k, v in changes.items() if "." not in k}
        merged = {**self.values, **own.pop("values", {}), **values}
        return dataclasses.replace(super().replace(**own), values=merged)  # values: no parameter of its own

    def read(
        self, workdir: str | Path, stop_time: float | None = None, **options: Any
    ) -> tuple[System, MasterSettings]:
        """The system read into ``workdir`` (keep it while the system runs), its values set,
        and the master settings it stores with ``stop_time`` and ``options`` over them; a
        fault of the file (of its own settings too) names it."""
        path = Path(self.path)
        system, stored = self._read(workdir)
        try:
            return system, MasterSettings.from_dict(stored, stop_time=stop_time, **options)
        except SimuunError as exc:
            try:
                MasterSettings.from_dict(stored)
            except SimuunError:
                raise SimuunError(f"{path.name}: {exc}") from None
            raise  # the options' fault: the file's own settings stand (a step too small, replaced)

    def _read(self, workdir: str | Path) -> tuple[System, dict[str, str]]:
        path = Path(self.path)
        system, stored = read_system(path, workdir, parameter_set=self.parameter_set)
        for ref, value in self.values.items():
            system.set(ref, str(value))
        try:
            Roles.of(system)
            Roles.members(system)
        except SimuunError as exc:
            raise SimuunError(f"{path.name}: {exc}") from None
        return system, stored

    def configuration(self) -> dict[str, str]:
        """The fields, and the hash of the file's content (a file changed under the same name is another study)."""
        import hashlib

        digest = hashlib.sha256(Path(self.path).read_bytes()).hexdigest()
        return {**super().configuration(), "sha256 of the file": digest}

    def check_options(self, stop_time: float | None = None, **options: Any) -> None:
        check_master_options(options)

    def figure_names(self, fmu_dir: str | Path | None = None) -> list[str]:
        with tempfile.TemporaryDirectory(prefix="simuun_ssp_") as scratch:
            return figure_names(self._read(scratch)[0])

    def system(self, fmu_dir: str | Path | None = None) -> System:
        """The system, its FMUs unpacked into ``fmu_dir`` (required: keep it while the
        system runs)."""
        if fmu_dir is None:
            raise SimuunError("a system file's FMUs are unpacked into a folder: give fmu_dir")
        return self._read(fmu_dir)[0]

    def run(
        self,
        stop_time: float | None = None,
        *,
        fmu_dir: str | Path | None = None,
        outputs: Sequence[str] | None = None,
        progress: bool = False,
        workdir: str | Path | None = None,
        on_hang: Any = None,
        time_limit: float | None = None,
        **options: Any,
    ) -> Run:
        """Read the system into a temporary folder of the run's own, which lives as long as
        the :class:`~simuun.runs.Run` does (its system's FMUs are there:
        :meth:`~simuun.runs.Run.to_ssp` copies them), and run it under its own master
        settings, ``stop_time`` and ``options`` over them (see :meth:`Model.run`).
        ``fmu_dir`` is not used: the file carries its FMUs, unpacked afresh for each run (a
        sweep's workers each unpack their own)."""
        self.check_options(stop_time, **options)
        unpacked = tempfile.TemporaryDirectory(prefix="simuun_ssp_")
        system, settings = self.read(unpacked.name, stop_time, **options)
        try:
            run = execute(
                self,
                system,
                settings,
                outputs=outputs,
                progress=progress,
                workdir=workdir if workdir is not None else unpacked.name,
                on_hang=on_hang,
                time_limit=time_limit,
            )
        except (SimulationError, SimulationInterrupted) as exc:
            if isinstance(getattr(exc, "run", None), Run):
                exc.run.unpacked = unpacked  # type: ignore[union-attr]
            raise
        run.unpacked = unpacked
        return run
