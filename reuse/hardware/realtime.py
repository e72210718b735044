"""Real-time pieces of the control loop: its slot clock and the signals that stop it.

`RealTimeSlots` is the one scheduler of the driver's loop; benchmarks/bench_hardware.py
measures the same generator with no bus work as its baseline. `StopSignals` turns SIGTERM
(what `timeout`, `scancel` and systemd send) and SIGHUP (a closed terminal) into `Terminated`,
a KeyboardInterrupt, so that they stop the arm exactly as Ctrl-C does, and holds every stop
signal, Ctrl-C included, back while the torque is being switched off or an interaction that
was played is being recorded.
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


class RealTimeSlots:
    """Slot k of n starts at t0 + k / rate_hz. Iterating sleeps until each slot and yields
    (k, start time); a slot that starts more than one period late jumps to the slot of the
    current time (the arm moves in real time, so late samples are stale). The last slot is
    always played. After iterating: t0, overruns (late starts), played and skipped slots."""

    def __init__(self, n: int, rate_hz: float, clock=time.perf_counter, sleep=time.sleep):
        self.n, self.period = int(n), 1.0 / rate_hz
        self.clock, self.sleep = clock, sleep
        self.t0 = None
        self.overruns = self.played = 0

    @property
    def skipped(self) -> int:
        return self.n - self.played

    def __iter__(self):
        clock, period, n = self.clock, self.period, self.n
        self.t0 = t0 = clock()
        k = 0
        while k < n:
            delay = t0 + k * period - clock()
            if delay > 0:
                self.sleep(delay)
            elif delay < -period:
                self.overruns += 1
                k = min(int((clock() - t0) / period), n - 1)
            self.played += 1
            yield k, clock()
            k += 1


class Terminated(KeyboardInterrupt):
    """A stop signal other than Ctrl-C; `signum` gives the shell's exit status 128 + signum."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"terminated by {signal.Signals(signum).name}")


class StopSignals:
    """While installed, SIGINT raises KeyboardInterrupt and the first SIGTERM or SIGHUP raises
    Terminated in the main thread (later ones are ignored: the arm is already stopping). Inside
    `shielded()` a signal is held back and raised when the outermost shield ends; inside
    `interruptible()` (within a shield) it is raised at once. Installs only over the default
    handlers, and only from the main thread, so an application's own are left alone."""

    def __init__(self):
        self._previous: dict[int, object] = {}
        self._blocks: list[bool] = []  # open blocks, innermost last: True shielded, False interruptible
        self._pending: int | None = None
        self.received: int | None = None  # the first stop signal other than SIGINT

    @property
    def pending(self) -> int | None:
        """The signal held back by a shield, if any."""
        return self._pending

    def _raise(self, signum: int):
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        if self.received is None:
            self.received = signum
            raise Terminated(signum)

    def _raise_pending(self):
        if self._pending is not None:
            signum, self._pending = self._pending, None
            self._raise(signum)

    def _handler(self, signum, frame):
        if self._blocks and self._blocks[-1]:
            if self._pending is None:
                self._pending = signum
            return
        self._raise(signum)

    def install(self) -> "StopSignals":
        if threading.current_thread() is threading.main_thread():
            defaults = {signal.SIGINT: signal.default_int_handler, **{s: signal.SIG_DFL for s in STOP_SIGNALS}}
            for sig, default in defaults.items():
                if signal.getsignal(sig) == default:
                    self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def restore(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # pragma: no cover - a finalizer on another thread; the process is ending
        for sig, previous in self._previous.items():
            if signal.getsignal(sig) == self._handler:
                signal.signal(sig, previous)
        self._previous.clear()

    @contextmanager
    def shielded(self):
        """Hold back SIGINT and the stop signals: switching the torque off, or recording what
        the arm did, must not itself be interrupted. A signal that came meanwhile is raised when
        the outermost shield ends (a shield inside `interruptible()` ends the motion, so its
        signal waits for the record too)."""
        self._blocks.append(True)
        try:
            yield
        finally:
            self._blocks.pop()
            if not any(self._blocks):
                self._raise_pending()

    @contextmanager
    def interruptible(self):
        """Inside a shield, the part a stop must cut at once: the arm moving. A signal held
        since the shield began is raised on entry."""
        self._blocks.append(False)
        try:
            self._raise_pending()
            yield
        finally:
            self._blocks.pop()
