"""A suite stopped by a signal: every run under way on a Dask worker leaves its
base step and writes its checkpoint; a run not yet begun is left as it was.

A signal reaches a suite's runs in two ways. A batch system signals every
process of the job (Slurm's SIGTERM, a `kill` of the process group, Ctrl-C in
the terminal): in each worker process ``RelayStopSignals`` passes it to the
runs there. A signal to the sweep alone (a `kill` of its pid, or a worker of
dask-jobqueue on another node) is passed on by the sweep through a Dask
Event that each run watches, the signal's number in a Variable beside it
(``request_stop`` and ``heed_suite_stop``)."""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from distributed import Event, Variable, WorkerPlugin, get_client, get_worker

from protodisk.stopping import Stop, relay_stop_signals

log = logging.getLogger(__name__)

#: Seconds of each long poll of the suite's stop Event by a run's watcher: a
#: stop reaches the run at once; the watcher ends within this after its run.
_WATCH_S = 1.0


class RelayStopSignals(WorkerPlugin):
    """Installed on every worker of a suite's cluster, those that join later too:
    the stop signals stop the worker process's runs, each with a checkpoint."""

    name = "protodisk-relay-stop-signals"

    def setup(self, worker: object) -> None:
        # A worker process runs its event loop (and this) in its main thread; a
        # worker in a thread of another process leaves that process's signals alone.
        if threading.current_thread() is threading.main_thread():
            relay_stop_signals()


def request_stop(name: str, signum: int, client: object) -> None:
    """Asks the runs that watch the stop ``name`` to stop for signal ``signum``."""
    Variable(f"{name}-signal", client=client).set(signum)
    Event(name, client=client).set()


def forget_stop(name: str, client: object) -> None:
    """Removes the stop ``name`` from the scheduler (at the end of a sweep)."""
    try:
        Event(name, client=client).clear()
        Variable(f"{name}-signal", client=client).delete()
    except Exception as error:  # noqa: BLE001 - the cluster is going away: nothing to keep
        log.debug("stop %s not removed: %s", name, error)


@contextmanager
def heed_suite_stop(name: str | None, stop: Stop) -> Iterator[None]:
    """While the block runs, sets ``stop`` when the sweep asks for it through the
    stop ``name``. Outside a Dask worker, or without a name, does nothing."""
    try:
        get_worker()
    except ValueError:
        name = None
    if name is None:
        yield
        return
    # The worker's client, taken here: the watcher's thread has none of its own.
    client = get_client()
    requested = Event(name, client=client)
    finished = threading.Event()

    def heed() -> None:
        signum = Variable(f"{name}-signal", client=client).get(timeout=10)
        stop.request(int(signum))

    def watch() -> None:
        try:
            while not finished.is_set():
                if requested.wait(timeout=_WATCH_S):
                    heed()
                    return
        except Exception as error:  # noqa: BLE001 - no scheduler: no stop can come from it
            log.debug("stop %s unreadable: %s", name, error)

    if requested.is_set():  # asked before this run began: it begins nothing
        heed()
        yield
        return

    watcher = threading.Thread(target=watch, name=f"watch {name}", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        finished.set()
        watcher.join(timeout=2 * _WATCH_S)
