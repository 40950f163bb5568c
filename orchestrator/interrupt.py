"""Signals that stop a program: Ctrl-C (SIGINT), SIGTERM and SIGHUP.

Outside a run, :func:`raising` turns each of them into :class:`Interrupted`, so that
``finally`` blocks run (temporary folders are removed) and the program can exit with
the shell's code for the signal, 128 + its number (130, 143, 129).

During a run, :class:`StepGuard` defers them to the end of the current communication
step: raised inside an FMU's own Python code (pythonfmu runs it in our interpreter) a
signal would be that FMU's fatal error, so the first one is only noted. A step that
does not end within :data:`GRACE` seconds is stopped the hard way, by a watchdog
thread:

1. it raises :class:`Interrupted` in the main thread, as a second signal would; an
   FMU running Python code fails at once, and the run stops with the results so far;
2. an FMU stuck in native code never returns to Python, so :data:`GRACE` seconds
   later the watchdog calls the caller's ``on_hang`` (which writes the results so far)
   and ends the process with 128 + the signal's number. Without ``on_hang`` it waits.

The watchdog learns of signals through :func:`signal.set_wakeup_fd`, which the
interpreter's C-level handler writes to even while the main thread is stuck.
"""

from __future__ import annotations

import _thread
import contextlib
import os
import signal
import socket
import sys
import threading
from collections.abc import Callable, Iterator
from types import FrameType

SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))
GRACE = 2.0  # seconds a step may go on after a signal before the watchdog steps in


class Interrupted(KeyboardInterrupt):
    """A signal asked the program to stop; ``signum`` says which. A KeyboardInterrupt,
    so that ``except Exception`` in the caller's code does not swallow it."""

    def __init__(self, signum: int = signal.SIGINT, message: str | None = None):
        super().__init__(message or f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum


@contextlib.contextmanager
def raising() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted`. The first
    one also sets the three to be ignored, for good: the program is on its way out, and
    a second signal must not cut its cleanup short (a sweep's workers being stopped, a
    partial table being written) nor turn the exit status into a traceback."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    interrupted = False

    def stop(signum: int, frame: FrameType | None) -> None:
        nonlocal interrupted
        interrupted = True
        for each in SIGNALS:
            signal.signal(each, signal.SIG_IGN)
        raise Interrupted(signum)

    previous = {signum: signal.signal(signum, stop) for signum in SIGNALS}
    try:
        yield
    finally:
        if not interrupted:
            for signum, handler in previous.items():
                signal.signal(signum, handler)


class StepGuard:
    """Signals noted during a run and acted on between steps (see the module).

    ``on_hang(signum)`` is called from the watchdog thread when an FMU call has not
    returned ``2 * grace`` seconds after a signal; the process then exits.
    """

    def __init__(self, on_hang: Callable[[int], None] | None = None, grace: float = GRACE):
        self.signum: int | None = None  # the first signal received
        self.on_hang, self.grace = on_hang, grace
        self._stopping = False  # Interrupted was raised: the run is on its way out
        self._ended = threading.Event()

    @contextlib.contextmanager
    def deferred(self) -> Iterator[StepGuard]:
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = {signum: signal.signal(signum, self._note) for signum in SIGNALS}
        reader, writer = socket.socketpair()
        writer.setblocking(False)
        previous_fd = signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
        watchdog = threading.Thread(target=self._watch, args=(reader,), name="simuun-watchdog", daemon=True)
        watchdog.start()
        try:
            yield self
        finally:
            self._ended.set()
            signal.set_wakeup_fd(previous_fd)
            with contextlib.suppress(BlockingIOError):  # full of signals: it is awake anyway
                writer.send(b"\0")  # wakes the watchdog, which then sees the run has ended
            watchdog.join()
            reader.close()
            writer.close()
            # only now: a stop the watchdog asked for must reach _note, not the old handler
            for signum, handler in previous.items():
                signal.signal(signum, handler)

    def check(self) -> None:
        """Between steps: stop if a signal came."""
        if self.signum is not None:
            self._stopping = True
            raise Interrupted(self.signum)

    def _note(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum
        elif not self._stopping and not self._ended.is_set():  # a second signal does not wait
            self._stopping = True
            raise Interrupted(self.signum)

    def _watch(self, reader: socket.socket) -> None:
        signum = self._first_signal(reader)
        if signum is None or self._ended.wait(self.grace):
            return
        if not self._stopping:  # as a second signal would: stops an FMU running Python code
            _thread.interrupt_main(signal.Signals(signum))
        if not self._ended.wait(self.grace) and self.on_hang is not None:
            # an FMU stuck in native code: the process cannot get it back
            self.on_hang(signum)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(128 + signum)

    def _first_signal(self, reader: socket.socket) -> int | None:
        """The first of :data:`SIGNALS` that arrives, or None when the run ends first."""
        while data := reader.recv(64):
            if self._ended.is_set():
                return None
            received = [b for b in data if b in SIGNALS]
            if received:
                return received[0]
        return None
