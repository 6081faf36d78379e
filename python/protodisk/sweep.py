"""Parameter suites on Dask: the runs of a suite file (``protodisk.suite``).

Runs go to a Dask cluster: a LocalCluster sized to the machine by default, or
any scheduler by address (dask-jobqueue for Slurm, PBS or HTCondor:
docs/suites.md). Runs are started or resumed through ``run.start_or_resume``
(never discarding a run already there); a run already complete is skipped; a
run with no directory yet that a suite named by ``reuse = [...]`` has already
finished from the same run file is copied from there (status "reused"), or
continued from a copy of one that ended earlier (``protodisk.reuse``); a run
whose worker dies is retried by Dask and resumes from its newest readable
checkpoint. A run that fails is recorded (status "failed", the error, the
last time reached) in DIRECTORY/status/NAME.json and the others go on. The
table of every run, with its status, is written to DIRECTORY/table.parquet
and table.csv, with figures of each rate against each axis and a map of the
classification (of the runs that completed); every file whole or not at all.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import re
import sys
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from protodisk.config import RunFile
from protodisk.errors import StoppedError
from protodisk.reuse import copied_from, copy_run, remove_abandoned_copies, twins_of
from protodisk.suite import Suite, SuiteRun, already_done, load_suite, run_is_complete

log = logging.getLogger(__name__)


#: What happened to a run, in the table's ``status`` column and its status record.
STARTED = "started"  # computed from t = 0 to its end time (then analysed) in this pass
RESUMED = "resumed"  # continued from its newest readable checkpoint to its end time
SKIPPED = "skipped"  # already finished and analysed: nothing computed in this pass
REUSED = "reused"  # copied from a finished run of a reused suite made from the same run file
FAILED = "failed"  # raised: see error_type, error and time_reached_years
STOPPED = "stopped"  # by a signal or its wall-time budget, checkpoint written: run again
NOT_RUN = "not run"  # no record yet (only in tables read back before a run was tried)
STATUSES = (STARTED, RESUMED, SKIPPED, REUSED, FAILED, STOPPED, NOT_RUN)
#: Statuses of a run that reached its end time and was analysed.
COMPLETE = (STARTED, RESUMED, SKIPPED, REUSED)


def execute_run(run_json: str, threads: int, stop_name: str | None = None) -> dict:
    """Runs (or resumes, or skips) one suite run and returns its analysis row;
    never raises for a failure of the run: the row says ``status = "failed"``
    with the error's type and text and the last simulated time reached. A
    run stopped by a signal (to its worker process, or to the sweep, which
    sets the Dask Event ``stop_name``) or by its wall-time budget writes its
    checkpoint and says ``status = "stopped"``; one stopped before it began
    computes nothing.

    Called on a Dask worker; everything it needs is in its arguments and its
    run directory (started or resumed through ``run.start_or_resume``,
    which holds its lock and never discards a run), so a retry on another
    worker resumes from the newest readable checkpoint.
    """
    from protodisk.analysis.report import analyze_run
    from protodisk.run import start_or_resume
    from protodisk.run_directory import RunDirectory
    from protodisk.stopping import Stop, stop_signals
    from protodisk.suite_stop import heed_suite_stop

    run = RunFile.model_validate_json(run_json)
    run_dir = Path(run.output.run_dir)
    started = time.monotonic()
    job = None
    stop = Stop(None, goes_on_with="the suite's protodisk sweep command, which resumes it")
    stopped_at = None  # where a stopped run's checkpoint is, simulated years
    try:
        with stop_signals(stop), heed_suite_stop(stop_name, stop):
            if already_done(run, run_dir):
                status = SKIPPED
            elif stop.is_set():
                status = STOPPED
            else:
                job, how = start_or_resume(run, threads=threads)
                with job:
                    status = SKIPPED if how == "finished" else how
                    if how != "finished":
                        summary = job.run(run.t_end_years, progress=False, stop=stop)
                        if summary.walltime_reached and summary.simulated_years == 0:
                            # "stopped" would have the suite rerun forever without progress.
                            raise RuntimeError(
                                f"output.walltime = {run.output.walltime} is shorter than one "
                                "base step and a checkpoint: give a longer budget (nothing "
                                "was lost)"
                            )
                        if summary.interrupted:
                            status, stopped_at = STOPPED, summary.time_years
        if status == STOPPED:
            row = {"status": STOPPED, "error_type": None, "error": _stopped_how(stop, stopped_at)}
        else:
            if job is not None:  # computed, or finished but not analysed in the last pass
                analyze_run(run_dir)
            row = {**analysis_row(run_dir), "status": status, "error_type": None, "error": None}
        reached = RunDirectory(run_dir).newest_checkpoint_time()
    except Exception as error:  # recorded in the table; the suite goes on
        log.warning("%s failed: %s: %s", run_dir, type(error).__name__, error)
        row = {"status": FAILED, "error_type": type(error).__name__, "error": str(error)}
        try:
            reached = job.time_years if job is not None else None
            if reached is None:
                reached = RunDirectory(run_dir).newest_checkpoint_time()
        except Exception:  # noqa: BLE001 - the error above is the one to report
            reached = None
    row["time_reached_years"] = reached
    row["wall_s"] = time.monotonic() - started
    return row


def _stopped_how(stop: Any, time_years: float | None) -> str:
    """What stopped a run at ``time_years`` (None: before it began): a stopped row's "error"."""
    why = _signal_name(stop.signal)
    if time_years is None:
        return f"stopped by {why} before it began (nothing computed in this pass)"
    return f"stopped by {why} at t = {time_years:.6g} yr (checkpoint written)"


def analysis_row(run_dir: Path) -> dict:
    """A finished run's summary (analysis/summary.json) with Toomre Q at its planet
    (None without a planet, like every planet column of a run without one)."""
    summary = json.loads((run_dir / "analysis" / "summary.json").read_text())
    record = json.loads((run_dir / "run.json").read_text())
    q_planets = record["metadata"].get("toomre_q_planets") or [None]
    return {**summary, "toomre_q_planet": q_planets[0]}


SUMMARY_COLUMNS = (
    "migration_rate_au_per_yr",
    "migration_rate_error_au_per_yr",
    "accretion_rate_msun_per_yr",
    "accretion_rate_error_msun_per_yr",
    "fit_window_kind",
    "linear_theory_migration_rate_au_per_yr",
    "classification",
    "gap_opened",
    "gap_time_years",
    "final_a_au",
    "final_mass_mjup",
    "toomre_q_planet",
    # The fit-window means of the torques and the rates they imply (SPEC §8.10),
    # as protodisk.analysis.report.TORQUE_SUMMARY names them.
    "torque_total_msun_au2_per_yr2",
    "torque_total_excl_hill_msun_au2_per_yr2",
    "torque_inner_msun_au2_per_yr2",
    "torque_outer_msun_au2_per_yr2",
    "torque_indirect_msun_au2_per_yr2",
    "torque_envelope_msun_au2_per_yr2",
    "jdot_accreted_msun_au2_per_yr2",
    "migration_rate_from_torque_au_per_yr",
    "migration_rate_from_budget_au_per_yr",
    # A run without planets (analysed as a disk: protodisk.analysis.report), whose
    # planet columns above are empty (None; NaN once read as numbers).
    "disk_mass_msun",
    "toomre_q_min_initial",
    "toomre_q_min_final",
    "clumps",
    "clumps_formed",
    "first_clump_time_years",
)
#: Columns on every row, failed or not, after the name and the axes.
STATUS_COLUMNS = ("status", "error_type", "error", "time_reached_years", "wall_s", "reused_from")


def task_key(suite: Suite, run: SuiteRun, token: str = "") -> str:
    """The Dask key of a run: unique per suite file (its resolved path) and run,
    plus a per-pass ``token``, so that suites, and passes of one suite, can share
    a cluster without their tasks taking each other's results."""
    digest = hashlib.sha256(f"{suite.path.resolve()}\0{run.name}".encode()).hexdigest()[:12]
    return f"protodisk-{digest}-{run.name}" + (f"-{token}" if token else "")


def _status_path(suite: Suite, run: SuiteRun) -> Path:
    return suite.directory / "status" / f"{run.name}.json"


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def write_status(suite: Suite, run: SuiteRun, row: dict) -> Path:
    """Writes a run's row (status, error, analysis) to DIRECTORY/status/NAME.json, atomically."""
    from protodisk.atomic import write_text

    path = _status_path(suite, run)
    write_text(path, json.dumps(_json_safe(row), indent=2) + "\n")
    return path


def read_status(suite: Suite, run: SuiteRun) -> dict | None:
    """A run's last recorded row, or None when it was never tried (or its record is unreadable)."""
    path = _status_path(suite, run)
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and row.get("status") in STATUSES else None


def run_suite(
    suite: Suite | str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    threads_per_run: int | None = None,
    client: Any = None,
    progress: bool = True,
    retry_failed: bool = False,
) -> pd.DataFrame:
    """Runs the runs of a suite on Dask, writes the table and figures, and returns
    the table: one row per run of the suite, with its ``status`` (see STATUSES),
    ``error_type``, ``error`` and ``time_reached_years``. A run that fails is
    recorded and the others go on; nothing here raises for it (the CLI turns
    failed rows into a RunFailedError after the table is written).

    Args:
        suite: a Suite or the path of a suite file.
        scheduler: address of a running Dask scheduler; None starts a
            LocalCluster of ``workers`` processes (default: cores / threads per run).
        threads_per_run: engine threads of each run (default: the suite's).
        client: an existing ``distributed.Client`` (e.g. on a dask-jobqueue cluster).
        retry_failed: run only the runs whose last record is "failed" or
            "stopped" (or that have no record); the others keep their recorded
            rows, untouched.

    Raises StoppedError (after writing the table) when a stop signal ended the
    pass: each run under way wrote its checkpoint, and the same call goes on.
    """
    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    threads = threads_per_run or suite.spec.threads_per_run
    records = {r.name: read_status(suite, r) for r in suite.runs}
    if retry_failed:
        never_tried = {"status": NOT_RUN}
        unfinished = (FAILED, STOPPED, NOT_RUN)
        chosen = [r for r in suite.runs if (records[r.name] or never_tried)["status"] in unfinished]
    else:
        chosen = list(suite.runs)
    suite.directory.mkdir(parents=True, exist_ok=True)
    reused = reuse_twins(suite, chosen, progress)
    chosen = [r for r in chosen if r.name not in reused]
    results, stopped_by = _execute(suite, chosen, threads, scheduler, workers, client, progress)
    results |= reused
    rows = []
    for r in suite.runs:
        if r.name in results:
            row = results[r.name]
            # A copy stays one, however later passes find it (skipped, or continued).
            source = copied_from(r.run_dir)
            if source != row.get("reused_from"):
                row = {**row, "reused_from": source}
                write_status(suite, r, {**row, "name": r.name, **r.parameters})
        else:
            row = records[r.name] or {"status": NOT_RUN}
        rows.append({**row, "name": r.name, **r.parameters})
    table = _table(suite, rows)
    write_report(suite, table)
    if stopped_by is not None:
        raise _stopped_error(suite, table, stopped_by)
    return table


def reuse_twins(suite: Suite, chosen: list[SuiteRun], progress: bool) -> dict[str, dict]:
    """Copies each chosen run that has no directory yet from its first twin
    that can be copied (``twins_of``) among the runs of the suites the suite
    file reuses, and records it in its status file: "reused" when the twin
    ended at the run's end time, else "stopped" at the twin's end, for the
    pass to continue it. Returns the rows of the reused runs. A run with a
    directory of its own, or with no twin that can be copied, is left to be
    run. Copies into a chosen run that a killed pass left unfinished are
    removed first (``remove_abandoned_copies``)."""
    rows: dict[str, dict] = {}
    for r in chosen:
        remove_abandoned_copies(r)
        if r.run_dir.exists():
            continue
        started = time.monotonic()
        twin = next((t for t in twins_of(r, suite.reused_suites) if copy_run(t, r)), None)
        if twin is None:
            continue
        ended, reached = twin.run.t_end_years, _newest_checkpoint_time(r.run_dir)
        if ended < r.run.t_end_years:
            row = {
                "status": STOPPED,
                "error_type": None,
                "error": f"copied from {twin.run_dir} at t = {reached:.6g} yr, to go on from there",
            }
        else:
            row = {**analysis_row(r.run_dir), "status": REUSED, "error_type": None, "error": None}
        row |= {
            "reused_from": str(twin.run_dir),
            "time_reached_years": reached,
            "wall_s": time.monotonic() - started,
        }
        write_status(suite, r, {**row, "name": r.name, **r.parameters})
        if row["status"] == REUSED:
            rows[r.name] = row
        if progress:
            going_on = "" if row["status"] == REUSED else f", to go on from {reached:.6g} yr"
            print(f"{r.name}: copied from {twin.run_dir}{going_on}", file=sys.stderr)
    return rows


def _state_of(row: dict) -> str:
    """A run's status as a progress line says it: a stopped run's with where it
    stopped ("stopped at 165.5 yr", or "not begun")."""
    if row["status"] != STOPPED:
        return row["status"]
    reached = row.get("time_reached_years")
    return "not begun" if reached is None or pd.isna(reached) else f"stopped at {reached:.6g} yr"


def _stopped_error(suite: Suite, table: pd.DataFrame, signum: int) -> StoppedError:
    """The error of a pass ended by signal ``signum``: where each stopped run is, how to go on."""
    stopped = table[table["status"] == STOPPED]
    where = "; ".join(f"{row['name']} {_state_of(row)}" for _, row in stopped.iterrows())
    return StoppedError(
        f"{suite.path}: stopped by {_signal_name(signum)}: {len(stopped)} of {len(table)} runs "
        f"stopped ({where}), their checkpoints written; the table lists every run; go on with: "
        f"protodisk sweep {suite.path}",
        signum,
    )


#: Seconds between the sweep's looks at its runs (and at its stop signals).
_POLL_S = 0.2


def _execute(
    suite: Suite,
    chosen: list[SuiteRun],
    threads: int,
    scheduler: str | None,
    workers: int | None,
    client: Any,
    progress: bool,
) -> tuple[dict[str, dict], int | None]:
    """Runs ``chosen`` on Dask; returns each run's row (recorded in its status
    file) and the stop signal that ended the pass early (None: none did).

    At a stop signal every run under way writes its checkpoint and stops, the
    runs not begun stay as they were, and the pass returns once each has said
    so; a second signal returns at once (a run still under way then keeps the
    checkpoint it last wrote)."""
    if not chosen:
        return {}, None
    from distributed import Client, LocalCluster

    from protodisk.stopping import Stop, stop_signals
    from protodisk.suite_stop import RelayStopSignals, forget_stop, request_stop

    cluster = None
    own_client = client is None
    if client is None:
        if scheduler is None:
            import os

            count = workers or max(1, (os.cpu_count() or 1) // threads)
            for name in ("distributed", "distributed.nanny", "distributed.scheduler"):
                logging.getLogger(name).setLevel(logging.WARNING)
            cluster = LocalCluster(
                n_workers=count, threads_per_worker=1, processes=True, dashboard_address=":0"
            )
            client = Client(cluster)
        else:
            client = Client(scheduler)
        if progress:
            print(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
    token = uuid.uuid4().hex[:8]
    stop_name = f"protodisk-stop-{token}"
    results: dict[str, dict] = {}
    stop = Stop(None, announcement=None)  # the sweep says what it does below
    try:
        client.register_plugin(RelayStopSignals())
        with stop_signals(stop):
            pending = {
                client.submit(
                    execute_run,
                    r.run.model_dump_json(),
                    threads,
                    stop_name,
                    key=task_key(suite, r, token),
                    pure=False,
                ): r
                for r in chosen
            }
            every_s = chosen[0].run.output.progress_every_seconds
            tracker = _SuiteProgress(len(pending), progress, every_s)
            asked = False
            while pending and stop.requests < 2:
                if stop.is_set() and not asked:
                    asked = True
                    request_stop(stop_name, stop.signal, client)
                    print(
                        f"protodisk sweep: {_signal_name(stop.signal)}: each run under way "
                        "writes its checkpoint and stops, the others stay as they are "
                        "(a second signal ends the sweep at once)",
                        file=sys.stderr,
                    )
                for future in [f for f in pending if f.done()]:
                    r = pending.pop(future)
                    results[r.name] = row = _row_of(future, r)
                    write_status(suite, r, {**row, "name": r.name, **r.parameters})
                    # One run per worker thread: the rest wait in the scheduler's queue.
                    running = sum(client.nthreads().values()) if progress else 0
                    tracker.done(r.name, _state_of(row), running, stopping=stop.is_set())
                if pending:
                    tracker.under_way(list(pending.values()))
                    time.sleep(_POLL_S)
    finally:
        forget_stop(stop_name, client)
        if own_client:
            client.close()
        if cluster is not None:
            cluster.close()
    for r in pending.values():  # left at a second signal, perhaps still under way
        results[r.name] = row = {
            "status": STOPPED,
            "error_type": None,
            "error": f"left under way at a second {_signal_name(stop.signal)}",
            "time_reached_years": _newest_checkpoint_time(r.run_dir),
        }
        write_status(suite, r, {**row, "name": r.name, **r.parameters})
    return results, stop.signal


def _signal_name(signum: int | None) -> str:
    import signal

    return signal.Signals(signum).name if signum is not None else "the wall-time budget"


def _newest_checkpoint_time(run_dir: Path) -> float | None:
    """The simulated time [yr] of a run's newest readable checkpoint (None: none)."""
    from protodisk.run_directory import RunDirectory

    try:
        return RunDirectory(run_dir).newest_checkpoint_time()
    except Exception:  # noqa: BLE001 - a row is written whatever the directory holds
        return None


def _row_of(future: Any, run: SuiteRun) -> dict:
    """A finished task's row; a "failed" row when the task itself was lost."""
    try:
        return future.result()
    except Exception as error:  # the worker died too often, or the task was lost
        return {
            "status": FAILED,
            "error_type": type(error).__name__,
            "error": str(error) or repr(error),
            "time_reached_years": _newest_checkpoint_time(run.run_dir),
        }


def _table(suite: Suite, rows: list[dict]) -> pd.DataFrame:
    """The rows as a table, sorted by name, with the name, axes and status columns
    first; a summary column that no row has (the planet's, in a suite of runs
    without planets) is there, empty (None)."""
    table = pd.DataFrame(rows)
    for column in (*STATUS_COLUMNS, *SUMMARY_COLUMNS):
        if column not in table.columns:
            table[column] = None
    first = ["name", *suite.axes, *STATUS_COLUMNS]
    table = table[first + [c for c in table.columns if c not in first]]
    return table.sort_values("name", kind="stable").reset_index(drop=True)


def failed_runs(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of a suite table whose status is "failed"."""
    return table[table["status"] == FAILED]


class _SuiteProgress:
    """Runs done, running and queued with an ETA, a line per finished run; and
    every ``every_s`` seconds a line on the runs under way (``under_way``)."""

    def __init__(self, total: int, enabled: bool, every_s: float = 60.0) -> None:
        self.total, self.enabled, self.every_s = total, enabled, every_s
        self.finished = 0
        self.computed = 0  # runs computed to their end (an ETA from the others means nothing)
        self.start = self.last_report = time.monotonic()
        #: Run name → (time.monotonic(), simulated years) when last looked at.
        self.seen: dict[str, tuple[float, float]] = {}

    def under_way(self, runs: list[SuiteRun]) -> None:
        """A line with each computing run's simulated time, rate and ETA, from the
        last rows of its diagnostics.csv (the rate from their own wall times, so
        it does not depend on when the sweep looks); a run whose time has not
        moved since the last look (queued, or building its disk) is left out."""
        now = time.monotonic()
        if not self.enabled or now - self.last_report < self.every_s:
            return
        self.last_report = now
        from protodisk.progress import format_duration

        parts = []
        for r in runs:
            tail = _diagnostics_tail(r.run_dir / "diagnostics.csv")
            if tail is None:
                continue
            reached, years_per_hour = tail
            before = self.seen.get(r.name)
            self.seen[r.name] = (now, reached)
            if before is None or reached <= before[1] or years_per_hour is None:
                continue
            eta = max(0.0, r.run.t_end_years - reached) / years_per_hour * 3600.0
            parts.append(
                f"{r.name} {reached:.1f}/{r.run.t_end_years:g} yr "
                f"({years_per_hour:.3g} yr/h, ETA {format_duration(eta)})"
            )
        if parts:
            print("[under way] " + "; ".join(parts), file=sys.stderr)

    def done(self, name: str, status: str, running: int, stopping: bool = False) -> None:
        """A line for a run that has finished its pass; while the sweep stops, the
        run's own state and no ETA (the runs left are stopping, not queued)."""
        self.finished += 1
        self.computed += status in (STARTED, RESUMED)
        if not self.enabled:
            return
        if stopping:
            print(f"[{self.finished}/{self.total}] {name} {status}", file=sys.stderr)
            return
        from protodisk.progress import format_duration

        left = self.total - self.finished
        eta = ""
        if left and self.computed:
            elapsed = time.monotonic() - self.start
            eta = f", ETA {format_duration(elapsed / self.computed * left)}"
        print(
            f"[{self.finished}/{self.total} done] {name} {status}; {min(running, left)} running, "
            f"{left - min(running, left)} queued{eta}",
            file=sys.stderr,
        )


#: Base steps of a diagnostics.csv's tail that a run's rate is taken over.
RATE_ROWS = 8


def _diagnostics_tail(diagnostics: Path) -> tuple[float, float | None] | None:
    """(simulated time [yr] of the last whole row of a diagnostics.csv, years per
    wall-clock hour over its last RATE_ROWS base steps from their ``wall_s``,
    None without it); None with no such file or row yet. Reads only the end."""
    try:
        with diagnostics.open("rb") as f:
            header = f.readline().decode("ascii", errors="replace").strip().split(",")
            rows_start = f.tell()
            start = max(rows_start, f.seek(0, 2) - 8192)
            f.seek(start)
            tail = f.read().decode("ascii", errors="replace")
    except OSError:
        return None
    # The first line of a tail may be cut; a row being appended has no newline yet.
    rows = []
    for line in tail.split("\n")[1 if start > rows_start else 0 : -1]:
        values = line.split(",")
        if len(values) == len(header):
            try:
                rows.append([float(v) for v in values])
            except ValueError:
                continue
    if not rows:
        return None
    reached = rows[-1][0]
    if "wall_s" not in header or len(rows) < 2:
        return reached, None
    wall = header.index("wall_s")
    window = rows[-(RATE_ROWS + 1) :]
    seconds = sum(row[wall] for row in window[1:])
    years = window[-1][0] - window[0][0]
    return reached, (years / seconds * 3600.0 if seconds > 0 and years > 0 else None)


def read_table(suite: Suite | str | Path) -> pd.DataFrame:
    """The table of every run of a suite, from their status records (a run without
    one but finished and analysed is "skipped", else "not run"), a complete
    run's figures from its analysis as it now is (``protodisk analyze`` may
    have redone it); computes nothing."""
    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    rows = []
    for r in suite.runs:
        row = read_status(suite, r)
        if row is None:
            if run_is_complete(r.run_dir, r.run.t_end_years):
                row = {**analysis_row(r.run_dir), "status": SKIPPED}
            else:
                row = {"status": NOT_RUN}
        elif row["status"] in COMPLETE and (r.run_dir / "analysis" / "summary.json").is_file():
            row = {**row, **analysis_row(r.run_dir)}
        rows.append({**row, "reused_from": copied_from(r.run_dir), "name": r.name, **r.parameters})
    return _table(suite, rows)


def write_report(suite: Suite, table: pd.DataFrame) -> list[Path]:
    """Writes the table (Parquet and CSV, every run with its status; atomically)
    and the figures of the complete runs; returns the figure paths."""
    from protodisk import plots
    from protodisk.atomic import atomic_path

    columns = ["name", *suite.axes, *STATUS_COLUMNS, *SUMMARY_COLUMNS]
    table = table.copy()
    for column in columns:
        if column not in table.columns:
            table[column] = None
    table = table[columns]
    for column in ("status", "error_type", "error", "reused_from"):
        table[column] = table[column].astype(object).where(table[column].notna(), None)
    with atomic_path(suite.directory / "table.parquet") as temporary:
        table.to_parquet(temporary, index=False)
    with atomic_path(suite.directory / "table.csv") as temporary:
        table.to_csv(temporary, index=False)
    complete = table[table["status"].isin(COMPLETE)]
    complete = complete.astype(
        {c: float for c in SUMMARY_COLUMNS if c not in ("fit_window_kind", "classification")}
    )
    figures: list[Path] = []
    if complete.empty:
        return figures
    for axis in suite.axes:
        if not pd.api.types.is_numeric_dtype(complete[axis]) or complete[axis].nunique() < 2:
            continue
        for rate, label in (
            ("migration_rate_au_per_yr", "migration rate [AU/yr]"),
            ("accretion_rate_msun_per_yr", "accretion rate [Msun/yr]"),
        ):
            if not np.isfinite(complete[rate]).any():  # no planets: no rates
                continue
            target = suite.directory / f"{rate.split('_rate')[0]}_vs_{_slug(axis)}.png"
            plots.rate_against_axis_figure(complete, axis, rate, label, target)
            figures.append(target)
    x, y = _map_axes(suite, complete)
    if x is not None:
        target = suite.directory / "classification.png"
        plots.classification_map_figure(complete, x, y, target)
        figures.append(target)
    return figures


def _slug(axis: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", axis).strip("_")


def _map_axes(suite: Suite, table: pd.DataFrame) -> tuple[str | None, str | None]:
    """Toomre Q at the planet against planet mass where both vary, else the first two axes."""
    mass_axes = [a for a in suite.axes if a.endswith("mass_mjup")]
    if mass_axes and table["toomre_q_planet"].nunique() > 1:
        return mass_axes[0], "toomre_q_planet"
    numeric = [a for a in suite.axes if pd.api.types.is_numeric_dtype(table[a])]
    if len(numeric) >= 2:
        return numeric[0], numeric[1]
    if len(numeric) == 1 and table["toomre_q_planet"].nunique() > 1:
        return numeric[0], "toomre_q_planet"
    return None, None
