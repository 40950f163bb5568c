"""The master algorithm: Jacobi or Gauss-Seidel stepping, extrapolated or iterated coupling,
fixed or adaptive communication steps.

At every communication point the master makes all inputs consistent with the outputs
by one pass over the feedthrough graph (algebraic loops solved by iteration), so a
stateless component such as the drag model always sees current inputs. Then it
advances the components over the step:

- ``jacobi``: every component steps from the inputs at t (they could run in parallel);
- ``gauss-seidel``: components step one after another
  (:func:`~orchestrator.graph.gauss_seidel_order`), each taking the outputs its
  predecessors reached at t + h.

Predicted inputs (``MasterSettings.predict``) are held over the step at the mean of an
extrapolation from past points; with ``iterations > 0`` the step is repeated from saved
FMU states until their values converge (strong coupling, IQN-ILS accelerated); with
``adaptive`` the difference between the extrapolated and the reached values sets the
next step and rejects steps that miss the tolerance, rolling the FMUs back.

Results are recorded into a structured array. A component that fails, a non-finite
output or an interrupt stop the run with a :class:`~orchestrator.errors.SimulationError`
carrying the results so far.
"""

from __future__ import annotations

import shutil
import signal
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from .archive import MAX_UNPACKED_BYTES
from .coupling import ACCELERATIONS, Extrapolator
from .errors import SimulationError, SystemDescriptionError
from .exchange import Exchange, pattern_regex
from .graph import gauss_seidel_order
from .instance import ComponentError, Instance, LogBook
from .interrupt import Interrupted, StepGuard
from .progress import Progress
from .results import FEWER_ROWS, MAX_RESULT_BYTES, Recorder, max_rows
from .settings import ALGORITHMS, MasterSettings
from .system import System

__all__ = ["ALGORITHMS", "MasterSettings", "SimulationInterrupted", "SimulationTimeout", "simulate"]


class SimulationInterrupted(Interrupted):
    """A signal (Ctrl-C, SIGTERM, SIGHUP: ``signum``) stopped the run; ``result`` holds
    what was computed. Not an :class:`Exception`: the caller's ``except Exception`` lets
    it through, as it does Ctrl-C."""

    def __init__(self, message: str, result: object = None, signum: int = signal.SIGINT):
        super().__init__(signum, message)
        self.result = result


class SimulationTimeout(SimulationError):
    """The run took longer than its time limit (wall-clock seconds); ``result`` holds what
    was computed."""


class StepRejected(Exception):
    """A step to retry with a smaller size."""


def _recorded(system: System, output: list[str] | None) -> list[tuple[str, str]]:
    """(component, variable) pairs to record; ``None`` records every numeric output.

    A name may hold ``[*]`` (any index) and ``*`` (anything, ``body.link[4].*``); one with
    ``*`` outside ``[*]`` picks the numeric outputs it matches and must match one.
    """
    every = [
        (name, v.name)
        for name, comp in system.components.items()
        for v in comp.model.variables.values()
        if v.causality == "output" and v.type != "String"
    ]
    if output is None:
        return every
    chosen: list[tuple[str, str]] = []
    for pattern in output:
        if "*" in pattern.replace("[*]", ""):
            match = pattern_regex(pattern)
            found = [pair for pair in every if match.match(f"{pair[0]}.{pair[1]}")]
            if not found:
                raise SystemDescriptionError(f"'{pattern}' matches no numeric output of the system")
            chosen += [pair for pair in found if pair not in chosen]
            continue
        comp, matches = system.resolve(pattern)
        for var, _ in matches:
            if var.causality != "output" or var.type == "String":
                raise SystemDescriptionError(f"'{comp.name}.{var.name}' is not a numeric output and cannot be recorded")
            if (comp.name, var.name) not in chosen:
                chosen.append((comp.name, var.name))
    return chosen


def _stop_signal(system: System, settings: MasterSettings) -> tuple[str, str]:
    """The (component, variable) that ``settings.stop_when`` names: one numeric output."""
    assert settings.stop_when is not None  # asked for only when there is one
    try:
        found = _recorded(system, [settings.stop_when])
    except SystemDescriptionError as exc:
        raise SystemDescriptionError(f"stop_when: {exc}") from None
    if len(found) != 1:
        raise SystemDescriptionError(f"stop_when must name one output, '{settings.stop_when}' names {len(found)}")
    return found[0]


def _check_capabilities(system: System, settings: MasterSettings) -> None:
    needs_rollback = settings.iterations > 0 or settings.adaptive
    for name, comp in system.components.items():
        if needs_rollback and not comp.model.can_get_set_state:
            what = "strong coupling" if settings.iterations else "adaptive steps"
            raise SystemDescriptionError(
                f"{what} need rollback, but component '{name}' cannot save and restore its state (canGetAndSetFMUstate)"
            )
        if settings.adaptive and not comp.model.can_variable_step:
            raise SystemDescriptionError(
                f"adaptive steps need variable step sizes, but component '{name}' "
                "cannot handle them (canHandleVariableCommunicationStepSize)"
            )


class _Master:
    def __init__(
        self,
        system: System,
        settings: MasterSettings,
        exchange: Exchange,
        instances: dict[str, Instance],
        recorder: Recorder,
        interrupt: StepGuard,
        time_limit: float | None = None,
        deadline: float | None = None,
    ):
        self.system, self.settings, self.exchange = system, settings, exchange
        self.instances, self.recorder = instances, recorder
        self.order = gauss_seidel_order(system) if settings.algorithm == "gauss-seidel" else list(instances)
        self.gauss_seidel = settings.algorithm == "gauss-seidel"
        self.extrapolator = Extrapolator(settings.order)
        self.accelerator = ACCELERATIONS[settings.acceleration](settings.relaxation)
        self.predicted = exchange.predicted_slots
        self.predicting = bool(len(self.predicted) and settings.order)  # held at an extrapolation's mean
        first = int(self.predicted[0]) if len(self.predicted) else 0
        consecutive = np.array_equal(self.predicted, np.arange(first, first + len(self.predicted)))
        # the predicted signals as a view when their slots are consecutive (no gather per step)
        self._predicted_view = exchange.signals[first : first + len(self.predicted)] if consecutive else None
        self.size = np.zeros(len(self.predicted))  # running magnitude of each predicted signal
        self.last_step = np.nan
        self.last_iterations = 0
        self.interrupt = interrupt
        self.time_limit, self.deadline = time_limit, deadline  # seconds; time.monotonic()'s
        # the signal that ends the run when non-zero (settings.stop_when), or None
        self.stop_slot = None if settings.stop_when is None else exchange.slots[_stop_signal(system, settings)]

    def done(self) -> bool:
        """Whether the run's stop signal (``settings.stop_when``) says to end it here."""
        return self.stop_slot is not None and self.exchange.signals[self.stop_slot] != 0

    # -- recording ---------------------------------------------------------------
    def record(self, t: float) -> None:
        values = self.exchange.signals[self.exchange.record_index]
        extra = []
        if self.settings.adaptive:
            extra.append(self.last_step)
        if self.settings.iterations:
            extra.append(self.last_iterations)
        self.recorder.record(t, np.concatenate((values, extra)) if extra else values)

    def accept(self, t: float) -> None:
        """Keep what the next steps predict from: the extrapolation's points and, for the
        convergence and error tests of strong coupling and step control, each predicted
        signal's magnitude."""
        s = self.settings
        checked = s.iterations or s.adaptive
        if not checked and not (s.order and len(self.predicted)):
            return  # nothing reads them
        values = self.exchange.signals[self.predicted] if self._predicted_view is None else self._predicted_view
        if checked:
            np.maximum(self.size, np.abs(values), out=self.size)
        self.extrapolator.push(t, values)

    # -- initialization ----------------------------------------------------------
    def initialize(self) -> None:
        s = self.settings
        for name, inst in self.instances.items():
            inst.instantiate()
            inst.set_values(self.system.components[name].values)
            inst.setup(s.start_time, s.stop_time)
        for inst in self.instances.values():
            inst.enter_initialization()
        self._settle("initialization")
        for inst in self.instances.values():
            inst.exit_initialization()
        self._settle("exit from initialization")
        self.accept(s.start_time)
        self.record(s.start_time)

    def _settle(self, when: str, passes: int = 20) -> None:
        """Propagate until the signals stop changing (outputs may change with inputs set)."""
        ex = self.exchange
        for _ in range(passes):
            before = ex.signals.copy()
            ex.propagate()
            if np.array_equal(before, ex.signals):
                return
        raise SimulationError(f"outputs did not settle during {when} after {passes} propagation passes")

    # -- one step -------------------------------------------------------------------
    def _prediction(self, h: float, end: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The predicted signals to drive the step with: extrapolated, or with ``end``
        (the iterate at t + h) interpolated by the implicitness."""
        if end is None:
            return self.extrapolator.mean(h)
        theta = self.settings.implicitness
        return (1 - theta) * self.extrapolator.latest + theta * end

    def _advance(self, t: float, h: float, prediction: np.ndarray | None) -> None:
        ex = self.exchange
        if not self.gauss_seidel:
            if prediction is not None:
                ex.set_predicted(prediction)
            for name in self.order:
                self.instances[name].do_step(t, h)
            ex.propagate()
            return
        held = None
        if prediction is not None:
            held = ex.signals.copy()
            held[self.predicted] = prediction
        for name in self.order:
            for op in ex.sets_of[name]:
                if held is None:
                    op.send_if_changed()
                else:
                    op.run(held)
            self.instances[name].do_step(t, h)
            for op in ex.gets_of[name]:
                op.run()
                if held is not None:
                    held[op.index] = ex.signals[op.index]
        ex.propagate(if_changed=True)  # each component's outputs were read after its step

    def step(self, t: float, h: float) -> None:
        """Advance every component from t to t + h; signals end consistent at t + h."""
        if self.settings.iterations:
            self._iterate(t, h)
        else:
            self._advance(t, h, self._prediction(h) if self.predicting else None)

    def _iterate(self, t: float, h: float) -> None:
        """Strong coupling: repeat the step from the saved states until the predicted
        inputs at t + h agree with what the step reaches."""
        s, ex = self.settings, self.exchange
        start = ex.signals.copy()
        states = {name: inst.get_state() for name, inst in self.instances.items()}
        try:
            self.accelerator.reset()
            x = self.extrapolator.at(h)
            for k in range(1, s.iterations + 1):
                if k > 1:
                    self._restore(states, start)
                self._advance(t, h, self._prediction(h, end=x))
                hx = ex.signals[self.predicted].copy()
                change = np.abs(hx - x) / (np.maximum(self.size, np.abs(hx)) + 1e-300)
                if np.all(change <= s.coupling_tolerance):
                    self.last_iterations = k
                    return
                x = self.accelerator.update(x, hx)
            if s.on_divergence == "reduce":
                self._restore(states, start)
                raise StepRejected(f"coupling did not converge at t={t:g} with step {h:g}")
            raise SimulationError(
                f"coupling did not converge in {s.iterations} iterations at t={t:g} "
                f"(step {h:g}); largest changes on {self._worst(change)}"
            )
        finally:
            for name, inst in self.instances.items():
                inst.free_state(states[name])

    def _restore(self, states: dict[str, Any], signals: np.ndarray) -> None:
        for name, inst in self.instances.items():
            inst.set_state(states[name])
        self.exchange.signals[:] = signals

    def _worst(self, change: np.ndarray) -> str:
        """The connections whose values changed most in the last iteration."""
        source = {slot: f"{c}.{v}" for (c, v), slot in self.exchange.slots.items()}
        feeds: dict[str, list[str]] = {}
        for c in self.system.connections:
            feeds.setdefault(f"{c.source}.{c.source_var}", []).append(f"{c.target}.{c.target_var}")
        worst = np.argsort(change)[::-1][:3]
        return ", ".join(
            f"{source[self.predicted[i]]} -> {', '.join(feeds[source[self.predicted[i]]])} "
            f"(relative change {change[i]:.2g})"
            for i in worst
        )

    # -- the runs -------------------------------------------------------------------
    def run_fixed(self, progress: Progress | None) -> None:
        s = self.settings
        n, every = s.steps, s.record_every
        for k in range(n):
            t = s.start_time + k * s.step
            h = min(s.step, s.stop_time - t)
            self._step_or_halve(t, h)
            done = self.done()
            if (k + 1) % every == 0 or k == n - 1 or done:
                self.record(t + h)
            if progress:
                progress.update(n if done else k + 1)
            if done:
                return
            self.between_steps(t + h)

    def between_steps(self, t: float) -> None:
        """Stop if a signal came or the run is past its time limit."""
        self.interrupt.check()
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise SimulationTimeout(
                f"the run passed its time limit of {self.time_limit:g} s of wall time at "
                f"t = {t:g} s of {self.settings.stop_time:g} s"
            )

    def _step_or_halve(self, t: float, h: float) -> None:
        """A fixed step; when strong coupling asks for it, two half steps instead."""
        try:
            self.step(t, h)
        except StepRejected as reason:
            if h / 2 < self.settings.min_step:
                raise SimulationError(
                    f"{reason}, and half of it is below the minimum step {self.settings.min_step:g}"
                ) from None
            warnings.warn(f"{reason}; halving it", stacklevel=2)
            self._step_or_halve(t, h / 2)
            self._step_or_halve(t + h / 2, h / 2)
        self.accept(t + h)

    def run_adaptive(self, progress: Progress | None) -> None:
        s, ex = self.settings, self.exchange
        t, h = s.start_time, s.step
        next_output = s.start_time + (s.output_interval or 0.0)
        end = s.stop_time - 1e-12 * max(1.0, abs(s.stop_time))
        while t < end:
            # land on the next output time, unless that would leave a last step below
            # min_step before the stop time; then on the stop time
            landing = s.stop_time
            if s.output_interval and s.stop_time - next_output >= s.min_step:
                landing = next_output
            h = _fit_step(min(h, s.max_step or np.inf), landing - t, s.min_step)
            unsplittable = h <= s.min_step * (1 + 1e-9) or landing - t < 2 * s.min_step
            states = {name: inst.get_state() for name, inst in self.instances.items()}
            start = ex.signals.copy()
            order = self.extrapolator.reached_order
            prediction = self.extrapolator.at(h)
            try:
                self.step(t, h)
                reached = ex.signals[self.predicted]
                error = float(
                    np.max(
                        np.abs(reached - prediction)
                        / (s.tolerance * (np.maximum(self.size, np.abs(reached)) + 1e-300)),
                        initial=0.0,
                    )
                )
            except StepRejected:
                error = np.inf
            except ComponentError as exc:
                if "(discard)" not in str(exc):
                    raise
                error = np.inf  # the FMU asked for a shorter step
            factor = 2.0 if error == 0 else min(2.0, max(0.2, 0.9 * error ** (-1.0 / (order + 1))))
            done = False
            if error <= 1.0 or unsplittable:
                t += h
                self.last_step = h
                self.accept(t)
                done = self.done()
                if not s.output_interval or t >= next_output - 1e-12 * max(1.0, abs(t)) or t >= end or done:
                    self.record(t)
                    next_output += s.output_interval or 0.0
                h *= factor
            else:
                self._restore(states, start)
                h = max(h * min(factor, 0.9), s.min_step)
            for name, inst in self.instances.items():
                inst.free_state(states[name])
            if progress:
                progress.update(1000 if done else int(1000 * (t - s.start_time) / (s.stop_time - s.start_time)))
            if done:
                return
            self.between_steps(t)


def _fit_step(h: float, remaining: float, min_step: float) -> float:
    """The step to take towards a landing time ``remaining`` away, when the step control
    asks for ``h``: all of it when ``h`` reaches it or when it cannot be split in two
    steps of ``min_step``; else ``h`` (at least ``min_step``), shortened where needed to
    leave at least ``min_step`` for the next step. No step is shorter than ``min_step``."""
    h = max(h, min_step)
    if h >= remaining or remaining < 2 * min_step:
        return remaining
    return min(h, remaining - min_step)


def simulate(
    system: System,
    settings: MasterSettings | None = None,
    output: list[str] | None = None,
    progress: bool = False,
    workdir: str | Path | None = None,
    on_hang: Callable[[np.ndarray, int], None] | None = None,
    time_limit: float | None = None,
) -> np.ndarray:
    """Co-simulate ``system`` and return the recorded outputs as a structured array.

    Parameters
    ----------
    system:
        The components, connections and start values.
    settings:
        Stop time, communication step, algorithm, coupling and step control.
    output:
        ``component.variable`` names to record, ``[*]`` (any index) and ``*`` (anything)
        allowed; default every numeric output.
        With adaptive steps a column ``master.step_size`` is added, with strong coupling
        ``master.iterations``.
    progress:
        Draw a progress bar on standard error.
    workdir:
        Where the FMUs are unpacked (a new temporary folder inside it, removed at the
        end); the system's temporary folder by default.
    on_hang:
        For a program that would rather exit than wait for an FMU stuck in native code
        after Ctrl-C, SIGTERM or SIGHUP (see :mod:`orchestrator.interrupt`): called with
        the results so far and the signal's number from a watchdog thread, after which
        the process exits with 128 + that number. Without it the run waits for the call.
    time_limit:
        Seconds of wall time the run may take, checked between communication steps
        (a step stuck in an FMU's native code is not cut short).

    Raises
    ------
    SimulationInterrupted
        A signal stopped the run (between steps, or an FMU's Python code within
        :data:`~orchestrator.interrupt.GRACE` seconds); its ``result`` holds the rows so far.
    SimulationTimeout
        The run passed ``time_limit``; ``result`` as above.
    SimulationError
        A component failed, an output is not finite, or the results outgrew
        :data:`~orchestrator.results.MAX_RESULT_BYTES`; ``result`` as above.
    SystemDescriptionError
        Before anything runs, when the system or the settings cannot be run, or the
        planned rows would not fit in :data:`~orchestrator.results.MAX_RESULT_BYTES`.
    """
    deadline = None if time_limit is None else time.monotonic() + time_limit
    if time_limit is not None and not time_limit > 0:
        raise SystemDescriptionError(f"time limit must be a positive number of seconds, got {time_limit!r}")
    settings = settings or MasterSettings()
    system.validate()
    _check_capabilities(system, settings)
    recorded = _recorded(system, output)
    if settings.stop_when is not None and _stop_signal(system, settings) not in recorded:
        recorded.append(_stop_signal(system, settings))  # read at every step, so recorded
    names = [f"{c}.{v}" for c, v in recorded]
    names += ["master.step_size"] if settings.adaptive else []
    names += ["master.iterations"] if settings.iterations else []
    recorder = _recorder(names, settings)
    log = LogBook()
    # FMUs that run in this process (pythonfmu ones) share its BLAS: their small matrix
    # products gain nothing from threads, whose spinning on a busy machine made a
    # 100-link body cost 27 times a 7-link one (benchmarks/links_cost.py) instead of 1.6
    with (
        threadpool_limits(limits=1, user_api="blas"),
        tempfile.TemporaryDirectory(prefix="simuun_run_", dir=workdir) as unpack,
    ):
        instances: dict[str, Instance] = {}

        def abandon(signum: int) -> None:
            assert on_hang is not None  # abandon is the guard's only when there is on_hang
            shutil.rmtree(unpack, ignore_errors=True)  # the process exits without cleaning up
            on_hang(recorder.result(), signum)

        interrupt = StepGuard(abandon if on_hang else None)
        bar = Progress(1000 if settings.adaptive else settings.steps, "setting up") if progress else None
        try:
            with interrupt.deferred():
                budget = MAX_UNPACKED_BYTES  # for all the FMUs of the run together
                for index, (name, comp) in enumerate(system.components.items()):
                    # numbered folders: a component's name is text from a file, no path
                    instances[name] = Instance(comp, Path(unpack) / str(index), log, max_unpacked_bytes=budget)
                    budget -= instances[name].unpacked_bytes
                    interrupt.check()
                exchange = Exchange(
                    system,
                    instances,
                    recorded,
                    settings.predict,
                    loop_tolerance=settings.coupling_tolerance,
                    loop_iterations=settings.loop_iterations,
                )
                master = _Master(system, settings, exchange, instances, recorder, interrupt, time_limit, deadline)
                master.initialize()
                interrupt.check()
                if bar:
                    bar.label = "simulating"
                (master.run_adaptive if settings.adaptive else master.run_fixed)(bar)
        except KeyboardInterrupt as exc:  # Ctrl-C outside a step, or a signal StepGuard raised
            signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
            raise _interrupted(signum, recorder) from None
        except SimulationError as exc:
            if interrupt.signum is not None:  # the signal broke an FMU's call
                raise _interrupted(interrupt.signum, recorder) from None
            exc.result = recorder.result()
            raise
        finally:
            if bar:
                bar.close()
            for inst in instances.values():
                try:
                    inst.terminate()
                finally:
                    inst.free()
    return recorder.result()


def _recorder(names: list[str], settings: MasterSettings) -> Recorder:
    """A recorder for the rows ``settings`` plan, refused before anything is allocated
    when they would not fit in :data:`~orchestrator.results.MAX_RESULT_BYTES`."""
    columns = len(names) + 1
    planned = settings.steps // settings.record_every + 2
    if planned > max_rows(columns) and not settings.adaptive:  # adaptive runs find out as they go
        raise SystemDescriptionError(
            f"recording {planned} rows of {columns} columns to stop time {settings.stop_time:g} at step "
            f"{settings.step:g} takes {8 * columns * planned / 1e9:.3g} GB, more than the limit of "
            f"{MAX_RESULT_BYTES / 1e9:.3g} GB: " + FEWER_ROWS
        )
    # an adaptive run's rows are unknown: start small, the recorder doubles as needed
    return Recorder(names, min(planned, 1024) if settings.adaptive else planned)


def _interrupted(signum: int, recorder: Recorder) -> SimulationInterrupted:
    name = signal.Signals(signum).name
    return SimulationInterrupted(
        f"interrupted by {name}; results up to the interrupt are kept", recorder.result(), signum
    )
