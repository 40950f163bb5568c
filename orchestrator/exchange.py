"""The compiled data flow of a system: FMI batches over one vector of signals.

Every output the master reads has a slot in ``signals``. A "get" batch reads one
component's outputs into their slots with one ``fmi2GetReal``; a "set" batch writes one
component's inputs from the slots of their sources with one ``fmi2SetReal``. Values of
other types take a slower per-call path. Algebraic loops are solved in place by
fixed-point iteration with IQN-ILS acceleration.
"""

from __future__ import annotations

import re
from collections.abc import Callable

import numpy as np

from .coupling import IQNILS, scaled_norm
from .errors import SimulationError, SystemDescriptionError
from .graph import Batch, Loop, propagation_schedule
from .instance import Instance, RealBatch
from .system import System


def pattern_regex(patterns: str) -> re.Pattern[str]:
    """Space-separated ``component.variable`` patterns: ``[*]`` any index, ``*`` anything,
    ``?`` any one character."""
    parts = []
    for p in patterns.split():
        escaped = re.escape(p).replace(r"\[\*\]", r"\[\d+\]").replace(r"\*", ".*").replace(r"\?", ".")
        parts.append(escaped)
    return re.compile("^(?:" + "|".join(parts) + ")$") if parts else re.compile("(?!)")


def _check_patterns(system: System, predict: str) -> None:
    """Refuse a pattern that matches no connected input: a misspelt one would silently
    leave the coupling unpredicted. ``*`` alone means all there are, even none."""
    inputs = [f"{c.target}.{c.target_var}" for c in system.connections]
    for pattern in predict.split():
        if pattern != "*" and not any(map(pattern_regex(pattern).match, inputs)):
            example = f" (connected inputs are named like '{inputs[0]}')" if inputs else ""
            raise SystemDescriptionError(f"predict pattern '{pattern}' matches no connected input{example}")


class _Op:
    """One compiled batch, bound to the exchange's ``signals``.

    A batch whose values have consecutive slots reads them straight into ``signals`` (a
    get) or sends them straight from there (a set): no copy. A set batch lists its
    inputs in the order of their sources' slots, so that one fed by a bus of another
    component's outputs is such a batch; any other set gathers its sources into a
    buffer of its own."""

    def __init__(
        self,
        batch: Batch,
        instance: Instance,
        slots: dict[tuple[str, str], int],
        source_of: dict[tuple[str, str], tuple[str, str]],
        signals: np.ndarray,
    ):
        self.batch, self.instance, self.signals = batch, instance, signals
        self.component, self.kind = batch.component, batch.kind
        variables = instance.component.model.variables
        key = (lambda v: (batch.component, v)) if batch.kind == "get" else (lambda v: source_of[(batch.component, v)])
        real = [v for v in batch.variables if variables[v].type == "Real"]
        if batch.kind == "set":
            real.sort(key=lambda v: slots[key(v)])  # the FMI call takes its references in any order
        self.real_names = real
        self.other = [(v, variables[v]) for v in batch.variables if variables[v].type != "Real"]
        self.index = np.array([slots[key(v)] for v in real], dtype=np.intp)
        self.other_index = [slots[key(v)] for v, _ in self.other]
        start = int(self.index[0]) if len(real) else 0
        self.direct = np.array_equal(self.index, np.arange(start, start + len(real)))
        vrs = [variables[v].value_reference for v in real]
        in_signals = signals[start : start + len(real)] if self.direct else None
        # a set's own buffer takes the values from another source than the signals
        self.real = RealBatch(instance, vrs, in_signals if batch.kind == "get" else None)
        self._zeros = np.zeros(len(real))  # values . 0 is NaN exactly when a value is not finite
        # the calls Exchange.propagate makes: bound straight to the FMI call when that is all
        if batch.kind == "get":
            self.read = self.real.get if self.direct and not self.other else self._read
        else:
            self._from_signals = RealBatch(instance, vrs, in_signals) if self.direct else None
            # (in_signals and _from_signals are there exactly when the batch is direct)
            direct = self._from_signals
            self.send = direct.send if direct is not None and not self.other else self.run
            self._sources = in_signals if in_signals is not None else self.real.values
            self._sent = np.full(len(real), np.nan)
        # after Gauss-Seidel steps most batches are current (Instance.version): the pass then
        # makes no call for them
        self._seen = -1  # the instance's version when last read here
        self._stamp = -1  # its inputs' version right after this batch last wrote them here

    def read_if_changed(self) -> None:
        """The outputs, unless the instance is as when they were last read here."""
        if self.instance.version != self._seen:
            self._read()
            self._seen = self.instance.version

    def send_if_changed(self) -> None:
        """The inputs, unless they hold these values since they were last written here."""
        inst = self.instance
        if not self.direct:
            self.signals.take(self.index, out=self.real.values, mode="clip")
        # bitwise equal: the very values the FMU holds (cheaper than numpy's comparison)
        if inst.inputs_version == self._stamp and not self.other and self._sources.tobytes() == self._sent.tobytes():
            return
        if self.direct:
            assert self._from_signals is not None  # a direct set's own batch
            self._from_signals.send()
        else:
            self.real.send()
        if self.other:
            self._send_other(self.signals)
        self._sent[:] = self._sources
        self._stamp = inst.inputs_version

    def run(self, source: np.ndarray | None = None) -> None:
        """A get reads into the signals and checks the values; a set sends ``source`` (the
        signals by default)."""
        if self.kind == "get":
            self._read()
            self._seen = self.instance.version
            self.check()
            return
        if source is None and self.direct:
            assert self._from_signals is not None  # a direct set's own batch
            self._from_signals.send()
        else:
            source = self.signals if source is None else source
            # the slots are valid: a mode other than "raise" spares numpy buffering ``out``
            source.take(self.index, out=self.real.values, mode="clip")
            self.real.send()
        if self.other:
            self._send_other(self.signals if source is None else source)

    def _send_other(self, source: np.ndarray) -> None:
        self.instance.set_values(
            {name: _typed(var.type, source[slot]) for (name, var), slot in zip(self.other, self.other_index)}
        )

    def _read(self) -> None:
        inst, signals = self.instance, self.signals
        values = self.real.get()
        if not self.direct:
            signals[self.index] = values
        for (_, var), slot in zip(self.other, self.other_index):
            signals[slot] = float(inst.get_values(var.type, [var.value_reference])[0])

    def check(self) -> None:
        """Stop on a Real output that is not finite (the others are numbers by type)."""
        values = self.signals[self.index] if not self.direct else self.real.values
        if np.dot(values, self._zeros) != 0.0:
            k = int(np.flatnonzero(~np.isfinite(values))[0])
            raise SimulationError(
                f"component '{self.component}' output '{self.real_names[k]}' is {values[k]} at t={self.instance.time:g}"
            )


class _Checks:
    """The finiteness check of a run of get batches that follow one another in the
    schedule, made once after all of them, before any of their values is sent: one
    product over their slots when these are consecutive, which they are when the gets
    are direct (slots are handed out in schedule order)."""

    def __init__(self, gets: list[_Op], signals: np.ndarray):
        self.gets = gets
        index = np.concatenate([op.index for op in gets])
        start = int(index[0]) if len(index) else 0
        consecutive = all(op.direct for op in gets) and np.array_equal(index, np.arange(start, start + len(index)))
        self.values = signals[start : start + len(index)] if consecutive else None
        self._zeros = np.zeros(len(index))

    def run(self) -> None:
        if self.values is None or np.dot(self.values, self._zeros) != 0.0:
            for op in self.gets:  # the first one that is not finite names the output
                op.check()


def _typed(kind: str, value: float) -> bool | int:
    return bool(value) if kind == "Boolean" else int(value)


class _LoopOp:
    """An algebraic loop: iterate set-inputs / get-outputs until the inputs stop changing."""

    def __init__(
        self,
        loop: Loop,
        instances: dict[str, Instance],
        slots: dict[tuple[str, str], int],
        source_of: dict[tuple[str, str], tuple[str, str]],
        signals: np.ndarray,
        tolerance: float,
        iterations: int,
    ):
        self.loop, self.signals = loop, signals
        self.instances = [instances[c] for c in loop.components]
        for inst in self.instances:
            if not inst.component.model.can_get_set_state:
                raise SystemDescriptionError(
                    f"algebraic loop through {loop.describe()} cannot be solved: component '{inst.name}' "
                    "cannot save and restore its state (canGetAndSetFMUstate)"
                )
        self.sets = [_Op(b, instances[b.component], slots, source_of, signals) for b in loop.inputs]
        self.gets = [_Op(b, instances[b.component], slots, source_of, signals) for b in loop.outputs]
        # the loop's unknowns: the slots its inputs read
        self.unknowns = np.unique(
            np.concatenate(
                [op.index for op in self.sets] + [np.array(op.other_index, dtype=np.intp) for op in self.sets]
            )
        )
        self.tolerance, self.iterations = tolerance, iterations
        self.accelerator = IQNILS(omega=1.0)

    def run(self) -> None:
        signals = self.signals
        states = [(inst, inst.get_state()) for inst in self.instances]
        try:
            self.accelerator.reset()
            x = signals[self.unknowns].copy()
            for k in range(self.iterations):
                if k:
                    for inst, state in states:
                        inst.set_state(state)
                    signals[self.unknowns] = x
                for op in self.sets:
                    op.run()
                for op in self.gets:
                    op.run()
                hx = signals[self.unknowns].copy()
                scale = max(float(np.max(np.abs(hx), initial=0.0)), 1e-300)
                if scaled_norm(hx - x, hx, self.tolerance, self.tolerance * scale) <= 1.0:
                    return
                x = self.accelerator.update(x, hx)
            t = self.instances[0].time
            raise SimulationError(
                f"algebraic loop through {self.loop.describe()} did not converge "
                f"in {self.iterations} iterations at t={t:g}"
            )
        finally:
            for inst, state in states:
                inst.free_state(state)


class Exchange:
    """Signals, the propagation schedule and the batches of each component."""

    def __init__(
        self,
        system: System,
        instances: dict[str, Instance],
        recorded: list[tuple[str, str]],
        predict: str = "*",
        loop_tolerance: float = 1e-10,
        loop_iterations: int = 100,
    ):
        read: dict[str, set[str]] = {}
        for comp, var in recorded:
            read.setdefault(comp, set()).add(var)
        schedule = propagation_schedule(system, read)
        slots: dict[tuple[str, str], int] = {}
        for item in schedule:
            for b in item.outputs if isinstance(item, Loop) else [item]:
                if b.kind == "get":
                    for v in b.variables:
                        slots.setdefault((b.component, v), len(slots))
        self.signals = np.zeros(len(slots))
        self.slots = slots
        self.record_index = np.array([slots[r] for r in recorded], dtype=np.intp)
        source_of = {(c.target, c.target_var): (c.source, c.source_var) for c in system.connections}
        self.ops: list[_Op | _LoopOp] = []
        for item in schedule:
            if isinstance(item, Loop):
                self.ops.append(
                    _LoopOp(item, instances, slots, source_of, self.signals, loop_tolerance, loop_iterations)
                )
            else:
                self.ops.append(_Op(item, instances[item.component], slots, source_of, self.signals))
        plain = [op for op in self.ops if isinstance(op, _Op)]
        loop_parts = [o for op in self.ops if isinstance(op, _LoopOp) for o in op.sets + op.gets]
        every = plain + loop_parts
        self._calls, self._calls_if_changed = self._compile(), self._compile(if_changed=True)
        self.sets_of = {n: [op for op in every if op.component == n and op.kind == "set"] for n in system.components}
        self.gets_of = {n: [op for op in every if op.component == n and op.kind == "get"] for n in system.components}
        # inputs the master may predict: their source slots, and the set batches holding them
        _check_patterns(system, predict)
        match = pattern_regex(predict)
        predicted = [
            c
            for c in system.connections
            if match.match(f"{c.target}.{c.target_var}")
            and system.components[c.target].model.variables[c.target_var].type == "Real"
        ]
        self.predicted_slots = np.array(sorted({slots[(c.source, c.source_var)] for c in predicted}), dtype=np.intp)
        targets = {(c.target, c.target_var) for c in predicted}
        # per set batch holding predicted inputs: a batch of just those, and where each
        # one's value is in a vector over predicted_slots
        self._predicted_sets: list[tuple[RealBatch, np.ndarray]] = []
        for op in every:
            chosen = [k for k, v in enumerate(op.real_names) if op.kind == "set" and (op.component, v) in targets]
            if chosen:
                variables = op.instance.component.model.variables
                batch = RealBatch(op.instance, [variables[op.real_names[k]].value_reference for k in chosen])
                self._predicted_sets.append((batch, np.searchsorted(self.predicted_slots, op.index[chosen])))

    def propagate(self, if_changed: bool = False) -> None:
        """One pass over the schedule; ``if_changed``: no FMI call for a batch already current
        (after Gauss-Seidel steps; the checks cost more than they save where every value
        changes, as after Jacobi steps)."""
        for call in self._calls_if_changed if if_changed else self._calls:
            call()

    def set_predicted(self, values: np.ndarray) -> None:
        """Set the predicted inputs (only those) to ``values``, one per ``predicted_slots``."""
        for batch, rows in self._predicted_sets:
            values.take(rows, out=batch.values, mode="clip")  # valid rows: no buffered copy
            batch.send()

    def _compile(self, if_changed: bool = False) -> list[Callable[[], object]]:
        """The calls of one propagation pass: each run of gets checked once after it."""
        calls: list[Callable[[], object]] = []
        gets: list[_Op] = []
        for op in self.ops + [None]:
            if isinstance(op, _Op) and op.kind == "get":
                gets.append(op)
                calls.append(op.read_if_changed if if_changed else op.read)
                continue
            if gets:
                calls.append(_Checks(gets, self.signals).run)
                gets = []
            if isinstance(op, _LoopOp):
                calls.append(op.run)
            elif op is not None:
                calls.append(op.send_if_changed if if_changed else op.send)
        return calls
