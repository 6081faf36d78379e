"""What ends a long computation early: the stop signals (Ctrl-C, a batch
system's warning, a closed terminal) or a wall-time budget.

A run's ``Stop`` hears the signals in the main thread. A run on a Dask
worker goes on in a worker thread, where no handler can be installed: there
``relay_stop_signals`` (installed in the worker process's main thread) passes a
signal to every run under way in the process, so that each leaves its base
step and writes its checkpoint before the process exits."""

from __future__ import annotations

import logging
import os
import signal
import threading
import time as wallclock
from collections.abc import Iterator
from contextlib import contextmanager

log = logging.getLogger(__name__)

#: The signals that stop a run with a checkpoint: Ctrl-C, a batch system's
#: warning (SIGTERM; Slurm's --signal, HTCondor and PBS also send SIGUSR1),
#: a closed terminal.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGUSR1)


class Stop:
    """A stop signal received, or the wall-time budget reached.

    The engine asks ``is_set()`` before every sub-step (and every 50 ms), so
    either abandons the base step under way at once."""

    def __init__(
        self,
        deadline: float | None,
        announcement: str | None = "leaving the base step under way (its state is put back)",
        goes_on_with: str | None = None,
    ) -> None:
        self.signal: int | None = None
        #: What is logged at the first signal (None: nothing).
        self.announcement = announcement
        #: The command that goes on from a stopped run's checkpoint, when not
        #: ``protodisk resume RUN_DIR`` (a suite's run: its sweep).
        self.goes_on_with = goes_on_with
        #: time.monotonic() at which to stop (None: no budget).
        self.deadline = deadline
        self.flag = threading.Event()
        #: Stop signals received so far (a second one may mean "now").
        self.requests = 0

    def request(self, signum: int) -> None:
        """Stops for signal ``signum`` (the first signal is the one reported)."""
        self.requests += 1
        if self.signal is None:
            if self.announcement is not None:
                log.warning("%s: %s", signal.Signals(signum).name, self.announcement)
            self.signal = signum
        self.flag.set()

    def is_set(self) -> bool:
        if not self.flag.is_set() and self.deadline is not None:
            if wallclock.monotonic() >= self.deadline:
                self.flag.set()
        return self.flag.is_set()

    @property
    def walltime_reached(self) -> bool:
        return self.flag.is_set() and self.signal is None


#: The Stops of the runs under way in this process, in any thread (a Stop
#: appears once per ``stop_signals`` block it is in).
_under_way: list[Stop] = []
_under_way_lock = threading.Lock()


def stop_runs_under_way(signum: int) -> int:
    """Stops every run under way in this process for signal ``signum``; returns how many."""
    with _under_way_lock:
        stops = set(_under_way)
    for stop in stops:
        stop.request(signum)
    return len(stops)


@contextmanager
def stop_signals(stop: Stop) -> Iterator[None]:
    """Turns the stop signals into ``stop`` while the block runs: through handlers
    of its own in the main thread, through ``relay_stop_signals`` in any other."""
    with _under_way_lock:
        _under_way.append(stop)
    try:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        # A signal the user ignores (nohup's SIGHUP) stays ignored.
        previous = {
            number: signal.signal(number, lambda signum, frame: stop.request(signum))
            for number in STOP_SIGNALS
            if signal.getsignal(number) is not signal.SIG_IGN
        }
        try:
            yield
        finally:
            for number, old in previous.items():
                signal.signal(number, old)
    finally:
        with _under_way_lock:
            _under_way.remove(stop)


_relaying = False


def relay_stop_signals() -> None:
    """Makes the stop signals stop the runs under way in this process's other
    threads (a Dask worker's), each with a checkpoint. With none under way a
    signal does what it did before (by default, ends the process). Call from
    the main thread (once is enough; again changes nothing); a signal the
    process ignores stays ignored."""
    global _relaying
    if _relaying:
        return
    _relaying = True

    def relay(signum: int, frame: object) -> None:
        if stop_runs_under_way(signum):
            return
        before = previous[signum]
        if callable(before):
            before(signum, frame)
        elif before == signal.SIG_DFL:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)

    previous = {
        number: signal.signal(number, relay)
        for number in STOP_SIGNALS
        if signal.getsignal(number) is not signal.SIG_IGN
    }
