"""RunDirectory: the one owner of a run's files, and of the lock that keeps
two processes from writing into one run.

A run directory holds (docs/formats.md):

    run.json                      the configuration, code version, run fingerprint, origin
    run.toml                      a copy of the run file it was made from (CLI runs)
    checkpoints/checkpoint.h5     the newest checkpoint
    checkpoints/checkpoint.prev.h5  the one before it (kept until a new one is whole)
    snapshots/snapshot_NNNNN.h5   snapshots (NNNNN counts them; 00000 is t = 0)
    diagnostics.csv               one row per base step (appended line by line)
    log.txt                       when the run started, resumed, stopped, and where it was
    analysis/, images/            what `protodisk analyze` and the CLI draw
    .lock                         who holds the run (host, pid, since when)

Every file appears whole or not at all (``protodisk.atomic``); nothing is
deleted but by ``discard`` (``--overwrite``); a checkpoint that cannot be read
is renamed aside, never deleted.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import logging
import os
import shutil
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from protodisk import atomic
from protodisk.errors import RunDirectoryError, RunLockedError

if TYPE_CHECKING:
    import h5py


log = logging.getLogger(__name__)

#: Files and folders of the layout, the only ones ``discard`` removes.
LAYOUT_FILES = ("run.json", "run.toml", "diagnostics.csv", "log.txt")
LAYOUT_FOLDERS = ("snapshots", "checkpoints", "analysis", "images")


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _holder_ended(holder: dict) -> bool:
    """True when a lock's recorded holder is a process of this host that no
    longer runs (an orderly release leaves no holder: a crash left this one)."""
    pid = holder.get("pid")
    return bool(pid) and holder.get("host") == socket.gethostname() and not _process_alive(int(pid))


class RunDirectory:
    """The files of one run, and its lock.

    ``lock()`` (a context manager, re-entrant for this object) holds an
    exclusive OS lock (``fcntl.flock`` on ``.lock``) while this process writes
    there; another process, or another RunDirectory object of this one, is
    refused with a RunLockedError naming the holder's host and pid.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock_handle: int | None = None
        self._lock_depth = 0

    def __repr__(self) -> str:
        return f"RunDirectory({str(self.path)!r})"

    # -- layout -----------------------------------------------------------------------------

    @property
    def record_path(self) -> Path:
        return self.path / "run.json"

    @property
    def run_file_copy(self) -> Path:
        return self.path / "run.toml"

    @property
    def checkpoint_path(self) -> Path:
        return self.path / "checkpoints" / "checkpoint.h5"

    @property
    def previous_checkpoint_path(self) -> Path:
        return self.path / "checkpoints" / "checkpoint.prev.h5"

    @property
    def snapshots(self) -> Path:
        return self.path / "snapshots"

    @property
    def diagnostics_path(self) -> Path:
        return self.path / "diagnostics.csv"

    @property
    def log_path(self) -> Path:
        return self.path / "log.txt"

    @property
    def analysis(self) -> Path:
        return self.path / "analysis"

    @property
    def images(self) -> Path:
        return self.path / "images"

    @property
    def lock_path(self) -> Path:
        return self.path / ".lock"

    def snapshot_path(self, number: int) -> Path:
        """Path of snapshot ``number``."""
        return self.snapshots / f"snapshot_{number:05d}.h5"

    def holds_run(self) -> bool:
        """True when a run was started here (run.json is written last when a run starts)."""
        return self.record_path.is_file()

    # -- the lock ---------------------------------------------------------------------------

    def holder(self) -> dict:
        """Who holds (or last held) the lock: host, pid, since; {} if unknown."""
        try:
            return json.loads(self.lock_path.read_text() or "{}")
        except (OSError, ValueError):
            return {}

    def holder_ended(self) -> bool:
        """True when the lock was last held by a process of this host that no
        longer runs and did not give it back (it was killed)."""
        return _holder_ended(self.holder())

    @contextlib.contextmanager
    def lock(self) -> Iterator[RunDirectory]:
        """Holds the run's lock for the block (re-entrant for this object)."""
        self.acquire()
        try:
            yield self
        finally:
            self.release()

    def acquire(self) -> None:
        """Takes the lock, or raises RunLockedError naming who holds it."""
        if self._lock_depth:
            self._lock_depth += 1
            return
        handle = self._locked_handle()
        previous = self.holder()
        if _holder_ended(previous):
            log.warning(
                "%s: stale lock of pid %s (no longer running) taken over",
                self.path,
                previous["pid"],
            )
        record = {
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "since": time.strftime("%Y-%m-%d %H:%M:%S"),
        }
        os.ftruncate(handle, 0)
        os.pwrite(handle, json.dumps(record).encode(), 0)
        self._lock_handle, self._lock_depth = handle, 1

    def _locked_handle(self) -> int:
        """An open handle of .lock holding its flock, or RunLockedError."""
        for _ in range(10):
            self.path.mkdir(parents=True, exist_ok=True)
            handle = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                os.close(handle)
                if error.errno not in (errno.EWOULDBLOCK, errno.EACCES):
                    raise
                raise RunLockedError(self._locked_message()) from None
            try:
                current = os.stat(self.lock_path).st_ino
            except FileNotFoundError:
                current = None
            if current == os.fstat(handle).st_ino:
                return handle
            os.close(handle)  # the file was removed while we locked it: lock the new one
        raise RunLockedError(self._locked_message())

    def release(self) -> None:
        """Gives the lock back (when the outermost holder of this object ends)."""
        if self._lock_depth == 0:
            return
        self._lock_depth -= 1
        if self._lock_depth == 0 and self._lock_handle is not None:
            # An orderly release leaves no holder behind: only a crash leaves a stale record.
            os.ftruncate(self._lock_handle, 0)
            fcntl.flock(self._lock_handle, fcntl.LOCK_UN)
            os.close(self._lock_handle)
            self._lock_handle = None

    @property
    def locked(self) -> bool:
        """True while this object holds the lock."""
        return self._lock_depth > 0

    def _locked_message(self) -> str:
        holder = self.holder()
        if not holder:
            who = "another process"
        else:
            who = f"pid {holder.get('pid')} on {holder.get('host')} since {holder.get('since')}"
            same_host = holder.get("host") == socket.gethostname()
            if same_host and holder.get("pid") == os.getpid():
                who += " (this process: close the other Run of this run directory first)"
            elif _holder_ended(holder):
                who += " (not running: the lock is stale, left on a file system without locks?)"
        return (
            f"{self.path}: the run is in use by {who}; wait for it to end, or stop it "
            "(it checkpoints on SIGTERM) and run the same command again"
        )

    # -- records ----------------------------------------------------------------------------

    def read_record(self) -> dict:
        """run.json, or a RunDirectoryError naming what is wrong."""
        try:
            return json.loads(self.record_path.read_text())
        except FileNotFoundError:
            raise RunDirectoryError(f"{self.path}: no run here (expected run.json)") from None
        except (OSError, ValueError) as error:
            raise RunDirectoryError(f"{self.record_path}: unreadable ({error})") from None

    def write_record(self, record: dict) -> None:
        """Writes run.json atomically."""
        atomic.write_text(self.record_path, json.dumps(record, indent=2))

    def write_run_file_copy(self, text: str) -> None:
        """Keeps a copy of the run file the run was made from."""
        atomic.write_text(self.run_file_copy, text)

    def log_event(self, text: str) -> None:
        """Appends a dated line to log.txt."""
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        atomic.append_line(self.log_path, f"{stamp}  {text}")

    # -- diagnostics ------------------------------------------------------------------------

    def append_diagnostics(self, columns: list[str], row: list) -> None:
        """Appends one row (the header first when the table is new)."""
        if not self.diagnostics_path.exists() or self.diagnostics_path.stat().st_size == 0:
            atomic.append_line(self.diagnostics_path, ",".join(columns))
        atomic.append_line(self.diagnostics_path, ",".join(repr(float(v)) for v in row))

    def truncate_diagnostics(self, rows: int) -> None:
        """Keeps the header and the first ``rows`` rows (those the checkpoint knows)."""
        truncate_table(self.diagnostics_path, rows)

    def diagnostics_lines(self) -> list[str]:
        """The whole lines of diagnostics.csv (a torn last line is left out)."""
        if not self.diagnostics_path.exists():
            return []
        return atomic.read_lines(self.diagnostics_path)

    # -- checkpoints ------------------------------------------------------------------------

    def write_checkpoint(self, write: Callable[[h5py.File], None]) -> Path:
        """Writes a new checkpoint whole, then keeps the one it replaces as
        checkpoint.prev.h5 (SWIFT's .prev): at every moment at least one whole
        checkpoint is on disk."""
        from protodisk.snapshot import write_atomically

        path = self.checkpoint_path
        staged = path.with_name("checkpoint.new.h5")
        write_atomically(staged, write)
        if path.exists():
            os.replace(path, self.previous_checkpoint_path)
        os.replace(staged, path)
        return path

    def checkpoint_candidates(self) -> list[Path]:
        """The checkpoints to try, newest first (a staged one left by a kill
        between its renames counts as the newest)."""
        staged = self.checkpoint_path.with_name("checkpoint.new.h5")
        paths = [staged, self.checkpoint_path, self.previous_checkpoint_path]
        return [p for p in paths if p.is_file()]

    def set_aside(self, path: Path, why: str) -> Path:
        """Renames an unreadable file aside (never deletes it); returns the new name."""
        stamp = time.strftime("%Y%m%d-%H%M%S")
        target = path.with_name(f"{path.name}.unreadable-{stamp}")
        os.replace(path, target)
        log.warning("%s: unreadable (%s); renamed to %s", path, why, target.name)
        self.log_event(f"checkpoint {path.name} unreadable ({why}); renamed to {target.name}")
        return target

    def newest_checkpoint_attributes(self, *names: str) -> dict | None:
        """The attributes ``names`` of the newest readable checkpoint that holds
        them all, None without one."""
        import h5py

        for path in self.checkpoint_candidates():
            try:
                with h5py.File(path, "r") as f:
                    return {name: f.attrs[name] for name in names}
            except Exception:  # noqa: BLE001 - h5py reports damage as many types
                continue
        return None

    def newest_checkpoint_time(self) -> float | None:
        """Simulated time (years) of the newest readable checkpoint, None without one."""
        found = self.newest_checkpoint_attributes("time_years")
        return None if found is None else float(found["time_years"])

    def is_finished(self) -> bool:
        """True when the run reached the end time it was last given."""
        if not self.holds_run():
            return False
        try:
            end = self.read_record().get("t_end_years")
        except RunDirectoryError:
            return False
        reached = self.newest_checkpoint_time()
        return end is not None and reached is not None and reached >= end - 1e-9

    def remove_empty_start(self) -> None:
        """Removes what a start cut short made in a directory it created (it holds
        no run): the layout's files, the lock file, the directory if then empty.
        Needs the lock (a process refused by the lock never gets here)."""
        if not self.locked or self.holds_run():
            raise RunDirectoryError(f"{self.path}: not an empty start to remove")
        for name in LAYOUT_FILES:
            (self.path / name).unlink(missing_ok=True)
        for name in LAYOUT_FOLDERS:
            shutil.rmtree(self.path / name, ignore_errors=True)
        # Unlinked while locked: a process that opened it meanwhile finds on
        # locking that it holds a file no longer there, and tries again.
        self.lock_path.unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            self.path.rmdir()

    # -- overwrite --------------------------------------------------------------------------

    def discard(self) -> None:
        """Removes the run's files (the layout's own files and folders only):
        what ``--overwrite`` / ``overwrite=True`` asks. Needs the lock."""
        if not self.locked:
            raise RunDirectoryError(f"{self.path}: discarding a run needs its lock")
        log.warning("%s: discarding the run there (overwrite)", self.path)
        # run.json first: a discard cut short leaves no half run that looks whole.
        for name in LAYOUT_FILES:
            (self.path / name).unlink(missing_ok=True)
        for name in LAYOUT_FOLDERS:
            shutil.rmtree(self.path / name, ignore_errors=True)


def truncate_table(path: Path, rows: int) -> None:
    """Keeps the header and the first ``rows`` rows of an appended table
    (those a checkpoint knows); rewritten atomically, and only when it changes."""
    if not path.exists():
        return
    keep = atomic.read_lines(path)[: 1 + rows] if rows else []
    text = "".join(line + "\n" for line in keep)
    if path.read_text() != text:
        atomic.write_text(path, text)


#: Run-file fields that only steer the job: they may change between a run and its rerun.
STEERING_FIELDS = (
    "t_end_years",
    "output.checkpoint_every_minutes",
    "output.walltime",
    "output.progress_every_seconds",
)


#: Where the run is, not what it is: the same run file given its directory
#: another way (an absolute path, --run-dir) is the same run.
PLACE = ("output.run_dir",)


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out |= _flatten(value, f"{prefix}.{key}" if prefix else str(key))
        return out
    if isinstance(data, list) and data and all(isinstance(v, dict) for v in data):
        out = {}
        for k, value in enumerate(data):
            out |= _flatten(value, f"{prefix}[{k}]")
        return out
    return {prefix: data}


def with_defaults(run_file: dict) -> dict:
    """A run file kept in run.json, with the defaults of fields added since it was
    written (a field the code has since gained is no change of the run)."""
    from pydantic import ValidationError

    from protodisk.config import RunFile

    try:
        return RunFile.model_validate(run_file).model_dump(mode="json")
    except ValidationError:  # a field since removed or renamed: compare as written
        return run_file


def changed_fields(before: dict, after: dict) -> list[str]:
    """Fields of two run files (model dumps) that differ, steering fields aside."""
    old, new = _flatten(before), _flatten(after)
    names = sorted(set(old) | set(new))
    return [
        f"{name}: {old.get(name, '(absent)')!r} → {new.get(name, '(absent)')!r}"
        for name in names
        if old.get(name, "(absent)") != new.get(name, "(absent)")
        and not any(name == s or name.startswith(s + ".") for s in (*STEERING_FIELDS, *PLACE))
    ]
