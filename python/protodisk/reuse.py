"""Runs of other suites reused: a run made from the same run file as one
finished elsewhere is that run's copy (SPEC §9: same inputs and seed, same
bits, whatever the threads; a resumed run is the one never stopped).

``twins_of`` finds such finished runs among the suites a suite file names in
``reuse``, ``copy_run`` copies one whole or not at all, ``copied_from`` says
where a run came from, and ``remove_abandoned_copies`` clears what a copy
killed mid-way left behind.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import uuid
from pathlib import Path

from protodisk.atomic import fsync_directory
from protodisk.errors import RunDirectoryError
from protodisk.run_directory import RunDirectory, changed_fields
from protodisk.suite import Suite, SuiteRun, already_done

log = logging.getLogger(__name__)


def _same_code(run_dir: Path) -> bool:
    """True when the newest checkpoint of ``run_dir`` was written by this code
    version and checkpoint format (its bits are this code's)."""
    from protodisk import __version__
    from protodisk.simulation import CHECKPOINT_FORMAT

    found = RunDirectory(run_dir).newest_checkpoint_attributes("code_version", "format")
    return found is not None and (found["code_version"], found["format"]) == (
        __version__,
        CHECKPOINT_FORMAT,
    )


def _is_twin(run: SuiteRun, other: SuiteRun) -> bool:
    """True when ``other`` finished from ``run``'s run file (directory and
    end time aside), at most at ``run``'s end, not extended past it since, and
    by this code."""
    end = other.run.t_end_years
    if end > run.run.t_end_years:
        return False
    if changed_fields(other.run.model_dump(mode="json"), run.run.model_dump(mode="json")):
        return False
    if not (other.run_dir.is_dir() and already_done(other.run, other.run_dir)):
        return False
    reached = RunDirectory(other.run_dir).newest_checkpoint_time()
    # Not a twin once extended (protodisk resume --t-end-years) past its end's base step.
    if reached is None or reached >= end + other.run.numerics.base_step_years:
        return False
    return _same_code(other.run_dir)


def twins_of(run: SuiteRun, others: list[Suite]) -> list[SuiteRun]:
    """The finished runs of ``others`` made from the same run file as ``run``
    (its directory aside) by this code: those that ended at ``run``'s end time
    first, then the others by their end times, latest first. The engine gives
    the same bits for the same inputs and seed whatever the threads, and a run
    continued from its checkpoint the bits of one never stopped, so a copy of
    one is ``run``, or ``run`` up to that one's end."""
    found = [o for suite in others for o in suite.runs if _is_twin(run, o)]
    return sorted(found, key=lambda o: -o.run.t_end_years)


def copied_from(run_dir: Path) -> str | None:
    """The run directory that ``run_dir`` was copied from (``copy_run``), else None."""
    try:
        return (RunDirectory(run_dir).read_record().get("origin") or {}).get("copied_from")
    except RunDirectoryError:
        return None


def copy_run(twin: SuiteRun, run: SuiteRun) -> bool:
    """Copies the twin's run directory to ``run``'s (which must not exist) while
    holding the twin's lock, the twin checked again under it: whole or not at
    all (copied to a temporary beside it, ``.NAME.copying-XXXXXXXX``, that
    holds its own lock while it is made; fsynced, renamed), no lock file
    carried into the copy, the source named in the copy's run.json
    (``origin.copied_from``). Returns False, having changed nothing, when the
    twin is held by another process, is no longer a twin, or cannot be read
    or copied."""
    source, target = twin.run_dir, run.run_dir
    temporary = target.parent / f".{target.name}{_COPYING}{uuid.uuid4().hex[:8]}"
    try:
        # The temporary's lock names this process: remove_abandoned_copies leaves it alone.
        with RunDirectory(source).lock(), RunDirectory(temporary).lock() as copy:
            if not _is_twin(run, twin):
                return False
            shutil.copytree(
                source, temporary, ignore=shutil.ignore_patterns(".lock"), dirs_exist_ok=True
            )
            record = copy.read_record()
            record["origin"] = {**(record.get("origin") or {}), "copied_from": str(source)}
            copy.write_record(record)
            for folder, _, files in os.walk(temporary):
                for name in files:
                    with open(Path(folder) / name, "rb") as handle:
                        os.fsync(handle.fileno())
                fsync_directory(Path(folder))
            os.rename(temporary, target)  # fails, changing nothing, if target is there now
            fsync_directory(target.parent)
            try:
                (target / ".lock").unlink()  # still held: no process can take it meanwhile
            except OSError as error:
                log.warning("%s: copied, its lock file left in place: %s", run.name, error)
            return True
    except (OSError, RunDirectoryError) as error:  # a locked twin raises RunLockedError
        log.warning("%s: not copied from %s: %s", run.name, source, error)
        return False
    finally:
        shutil.rmtree(temporary, ignore_errors=True)


#: Between a run directory's name and the random tag of a copy into it under way.
_COPYING = ".copying-"
_TAG = re.compile(r"[0-9a-f]{8}")


def remove_abandoned_copies(run: SuiteRun) -> list[Path]:
    """Removes the unfinished copies into ``run``'s directory whose copier
    (``copy_run``) was a process of this host that was killed: hidden
    folders, never taken for a run, but as large as the run. Returns them.
    A copy whose copier still runs, or ran on another host (where file locks
    may not reach across hosts), or any folder not named as ``copy_run``
    names its copies, is left alone."""
    removed = []
    prefix = f".{run.run_dir.name}{_COPYING}"
    for temporary in sorted(run.run_dir.parent.glob(f"{prefix}*")):
        tagged = _TAG.fullmatch(temporary.name.removeprefix(prefix))
        if not (tagged and temporary.is_dir() and RunDirectory(temporary).holder_ended()):
            continue
        try:
            shutil.rmtree(temporary)
        except OSError as error:
            log.warning(
                "%s: could not remove %s, a copy left unfinished: %s", run.name, temporary, error
            )
            continue
        log.warning(
            "%s: removed %s, a copy left unfinished by a killed process", run.name, temporary
        )
        removed.append(temporary)
    return removed
