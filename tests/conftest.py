"""Shared fixtures: the standard disk of the gravity tests; Ctrl-C heard by child processes."""

import signal

import pytest

from protodisk.gravity import standard_disk_point_masses


@pytest.fixture(scope="session")
def disk_10k():
    return standard_disk_point_masses(10_000, seed=3)


@pytest.fixture(autouse=True, scope="session")
def ctrl_c_reaches_child_processes():
    """The tests press Ctrl-C on child processes as on a terminal. A shell
    without job control starts its background jobs (`make test &`) with SIGINT
    ignored, children inherit an ignored signal, and protodisk keeps it ignored
    (as nohup wants for SIGHUP): restored here, the children hear SIGINT."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
