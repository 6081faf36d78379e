"""The named errors every entry point raises (run files, CLI options, API
arguments, files read, run directories, the integration).

Each kind has one class; the CLI turns a ``ProtodiskError`` into a
one-paragraph message and the exit status of its kind (``exit_status``):
2 for input that cannot be used (usage, run files, input files, run
directories), 1 for a failure during a run, 128 + N for a stop by signal N.
"""

from __future__ import annotations


class ProtodiskError(Exception):
    """Base of protodisk's named errors."""

    #: Exit status of the ``protodisk`` command for this kind of error.
    exit_status = 2


class UsageError(ProtodiskError, ValueError):
    """Command-line options or API arguments that cannot be used together or at all."""


class ConfigError(ProtodiskError, ValueError):
    """A run file or suite file (or its fields) that cannot be used; names the file and field."""


class InputFileError(ProtodiskError, ValueError):
    """A snapshot, tipsy or grid file that cannot be read as given; names the file and array."""


class FormatLimitError(ProtodiskError, ValueError):
    """Data that a file format or image cannot hold (too many particles, ids, pixels)."""


class RunDirectoryError(ProtodiskError, RuntimeError):
    """A run directory that cannot be used for what was asked."""


class RunLockedError(RunDirectoryError):
    """Another process holds the run directory's lock; names the holder."""


class NumericalError(ProtodiskError, RuntimeError):
    """The integration broke down; names the time, the particles and the kept checkpoint."""

    exit_status = 1


class RunFailedError(ProtodiskError, RuntimeError):
    """Some runs of a suite failed; names them (the others finished)."""

    exit_status = 1


class StoppedError(ProtodiskError, RuntimeError):
    """A stop signal ended the work early, every checkpoint written; says how to go on."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum
        #: 128 + the signal's number, as a shell reports a process the signal ended.
        self.exit_status = 128 + signum
