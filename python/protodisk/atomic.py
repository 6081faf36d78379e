"""Files that appear whole or not at all: write a temporary file in the same
directory, fsync it, rename it over the target (and fsync the directory), so
a crash or a kill never leaves a truncated file in place of a good one.

Files get the permissions the process umask gives a new file (usually 0644),
not the 0600 of a bare ``tempfile.mkstemp``.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _umask_mode() -> int:
    """0o666 less the process umask (read without changing it: os.umask is process-wide)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return 0o666 & ~int(line.split()[1], 8)
    except OSError:  # pragma: no cover - not Linux
        pass
    mask = os.umask(0o022)  # pragma: no cover
    os.umask(mask)  # pragma: no cover
    return 0o666 & ~mask  # pragma: no cover


def fsync_directory(directory: Path) -> None:
    """Flushes a directory's entries (new and renamed files) to the disk."""
    try:
        handle = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory handles
        return
    try:
        os.fsync(handle)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(handle)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yields a temporary path beside ``path``; when the block ends without an
    error, the file written there is fsynced and renamed to ``path``. On an
    error (or a kill) ``path`` keeps its old content and the temporary file
    is removed (a kill may leave a hidden ``.NAME.*.tmp`` beside it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    temporary = Path(name)
    try:
        os.chmod(temporary, _umask_mode())
        yield temporary
        with open(temporary, "rb+") as raw:
            os.fsync(raw.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    fsync_directory(path.parent)


def write_bytes(path: str | Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` atomically."""
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)


def write_text(path: str | Path, text: str) -> None:
    """Writes ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes(path, text.encode())


def append_line(path: str | Path, line: str) -> None:
    """Appends one line with a single write (O_APPEND), so concurrent or
    interrupted appends never interleave within a line; a torn last line is
    what ``read_lines`` drops."""
    data = (line.rstrip("\n") + "\n").encode()
    handle = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(handle, data)
        os.fsync(handle)
    finally:
        os.close(handle)


def read_lines(path: str | Path) -> list[str]:
    """The whole lines of an appended file: a last line without its newline
    (a write torn by a kill) is ignored."""
    text = Path(path).read_text()
    lines = text.split("\n")
    return lines[:-1]
