"""Run: a Simulation attached to a run directory and an output schedule.

The run directory (``protodisk.run_directory.RunDirectory``, the one owner
of those files and of their lock) receives snapshots every
``output.snapshot_every_years``, checkpoints every
``output.checkpoint_every_minutes`` of wall time and at the end, one row of
diagnostics per base step, and the torques on each planet every
``output.torque_every_years``. Snapshots and checkpoints are taken between
base steps, where every particle is synchronised, so a resumed run continues
with the same bits as one never stopped. SIGINT, SIGTERM, SIGHUP and SIGUSR1
abandon the base step under way (the engine puts it back) and end the run
with a checkpoint of its start.
"""

from __future__ import annotations

import logging
import math
import signal
import time as wallclock
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from protodisk import atomic, units
from protodisk.config import Output, SimulationConfig
from protodisk.errors import ConfigError, NumericalError, RunDirectoryError, UsageError
from protodisk.progress import RunProgress
from protodisk.run_directory import RunDirectory, changed_fields, truncate_table, with_defaults
from protodisk.simulation import (
    CHECKPOINT_FORMAT,
    JOB_STEERING_OUTPUT,
    PROFILE_KEYS,
    Simulation,
    StepDiagnostics,
    check_end_time,
    config_digest,
    read_state,
)
from protodisk.snapshot import Snapshot
from protodisk.stopping import Stop, stop_signals

if TYPE_CHECKING:
    import h5py
    import pandas as pd

    from protodisk.config import RunFile

__all__ = ["Run", "RunSummary", "start_or_resume"]

log = logging.getLogger(__name__)

#: Attributes of a checkpoint: the saved simulation's, then the schedule's.
CHECKPOINT_ATTRIBUTES = (
    "format",
    "code_version",
    "fingerprint",
    "time",
    "time_years",
    "base_steps",
    "next_snapshot",
    "next_snapshot_time",
    "diagnostics_rows",
)
#: Attributes a checkpoint may lack (written from before they existed), with
#: what they mean then: no torque rows, the next torque row one interval on.
OPTIONAL_CHECKPOINT_ATTRIBUTES = {"torque_rows": 0, "next_torque_time": math.nan}
#: Columns of RUN/analysis/torque_planet{N}.csv: torques in Msun AU² yr⁻². A file
#: begun by an older version keeps the columns its header names.
TORQUE_COLUMNS = (
    "time_years",
    "torque_total",
    "torque_total_excl_hill",
    "torque_inner",
    "torque_outer",
    "torque_indirect",
    "a_au",
    "mass_mjup",
)
#: Diagnostics columns before the rung counts (energies in Msun AU² yr⁻², momenta per yr).
DIAGNOSTIC_COLUMNS = (
    "time_years",
    "kinetic",
    "potential",
    "thermal",
    "total_energy",
    "momentum_x",
    "momentum_y",
    "momentum_z",
    "angular_momentum_x",
    "angular_momentum_y",
    "angular_momentum_z",
)
#: Work counts and wall times of the base step, after the rung counts.
PROFILE_COLUMNS = PROFILE_KEYS


def parse_walltime(text: str) -> float:
    """Seconds of an ``HH:MM:SS`` wall-time budget."""
    hours, minutes, seconds = (float(part) for part in text.split(":"))
    return 3600.0 * hours + 60.0 * minutes + seconds


@dataclass(frozen=True)
class RunSummary:
    """What a call of ``Run.run`` did.

    ``interrupted`` is True when the run stopped before its end time: on a
    signal (``stop_signal``, e.g. ``signal.SIGTERM``) or because the wall-time
    budget was reached (``walltime_reached``); a checkpoint of where it
    stopped was written either way.
    """

    time_years: float
    base_steps: int
    simulated_years: float
    wall_s: float
    snapshots_written: int
    interrupted: bool
    run_dir: Path
    stop_signal: int | None = None
    walltime_reached: bool = False

    @property
    def years_per_hour(self) -> float:
        """Simulated years per wall-clock hour of this call."""
        return 3600.0 * self.simulated_years / self.wall_s if self.wall_s > 0 else math.inf


class Run:
    """A Simulation in its run directory, with its output schedule.

    ``Run(simulation)`` starts a new run in ``simulation.config.output.run_dir``
    (or ``run_dir``), refusing a directory that already holds one unless
    ``overwrite=True`` (the only way a run is discarded); ``Run.start(snapshot,
    config, ...)`` builds the Simulation too; ``Run.resume(run_dir)``
    continues a run from its newest readable checkpoint. ``t_end_years``
    holds the end time of the latest ``run`` call (kept in run.json, so that
    a resumed run knows where it was going).

    The run directory's lock is held while the Run writes (and from
    ``hold_lock()`` until ``close()``, as ``start_or_resume`` does).
    """

    def __init__(
        self,
        simulation: Simulation,
        run_dir: str | Path | RunDirectory | None = None,
        overwrite: bool = False,
        origin: dict | None = None,
    ) -> None:
        if not isinstance(simulation, Simulation):
            raise UsageError(
                f"Run: expected a protodisk.Simulation, not {type(simulation).__name__} "
                "(Run.start builds one from a Snapshot)"
            )
        self.simulation = simulation
        if not isinstance(run_dir, RunDirectory):
            output = simulation.config.output
            run_dir = RunDirectory(run_dir if run_dir is not None else output.run_dir)
        self.directory = run_dir
        self._held = False
        self._origin = origin
        self._check_torque_output()
        self._next_snapshot = 0
        self._next_snapshot_time = simulation._engine.time
        self._diagnostics_rows = 0
        self._torque_rows = 0
        self._next_torque_time = self._first_torque_time(simulation._engine.time)
        self._checkpoint_s = 0.0
        self.t_end_years: float | None = None
        with self.directory.lock():
            if self.directory.holds_run():
                if not overwrite:
                    raise RunDirectoryError(self._already_holds_a_run())
                self.directory.discard()
            # Tables left by a start or a discard cut short belong to no run: start them anew.
            self._truncate_diagnostics()
            self._truncate_torques()
            self._write_due_snapshot()
            self.checkpoint()
            # run.json last: a directory without it holds no run (a start cut short).
            self._write_run_file()
            self._log_event(f"started at t = {self.time_years:.6g} yr")

    @classmethod
    def start(
        cls,
        snapshot: Snapshot,
        config: SimulationConfig | dict | None = None,
        run_dir: str | Path | RunDirectory | None = None,
        threads: int | None = None,
        overwrite: bool = False,
        origin: dict | None = None,
    ) -> Run:
        """A new run of ``snapshot`` under ``config`` (a Simulation built first);
        a directory already holding a run is refused before any work."""
        config = SimulationConfig.model_validate(config if config is not None else {})
        directory = run_dir if isinstance(run_dir, RunDirectory) else None
        if directory is None:
            directory = RunDirectory(run_dir if run_dir is not None else config.output.run_dir)
        if directory.holds_run() and not overwrite:
            raise RunDirectoryError(_already_holds_a_run(directory.path))
        return cls(Simulation(snapshot, config, threads=threads), directory, overwrite, origin)

    def _already_holds_a_run(self) -> str:
        return _already_holds_a_run(self.run_dir)

    @classmethod
    def resume(
        cls,
        run_dir: str | Path | RunDirectory,
        threads: int | None = None,
        allow_version_change: bool = False,
    ) -> Run:
        """The run in ``run_dir`` as its newest readable checkpoint left it.

        A checkpoint that cannot be read is renamed aside (never deleted) and
        the previous one is used. A checkpoint of another checkpoint format or
        code version, or of a configuration other than run.json's, is refused
        with a RunDirectoryError naming which, unless ``allow_version_change``
        (then the log notes that the bits may differ from an uninterrupted run).
        """
        directory = run_dir if isinstance(run_dir, RunDirectory) else RunDirectory(run_dir)
        if not directory.holds_run() or not directory.checkpoint_candidates():
            raise RunDirectoryError(
                f"{directory.path}: no run to resume "
                "(expected run.json and checkpoints/checkpoint.h5)"
            )
        self = cls.__new__(cls)
        self.directory = directory
        self._held = False
        record = directory.read_record()
        try:
            self.simulation = Simulation._from_record(record, threads)
        except (KeyError, TypeError, ValueError) as error:
            raise RunDirectoryError(
                f"{directory.record_path}: not a run record ({error})"
            ) from None
        self._origin = record.get("origin")
        self.t_end_years = record.get("t_end_years")
        began = wallclock.monotonic()
        with directory.lock():
            self._load_checkpoint(allow_version_change)
            # Reading a checkpoint takes about as long as writing one.
            self._checkpoint_s = wallclock.monotonic() - began
            self._truncate_torques()  # first: it may refuse the run, before any file changes
            self._truncate_diagnostics()
            self._log_event(
                f"resumed at t = {self.time_years:.6g} yr (base step {self.base_steps})"
            )
        log.info(
            "resumed %s at %.3f yr (base step %d)", self.run_dir, self.time_years, self.base_steps
        )
        return self

    def _load_checkpoint(self, allow_version_change: bool) -> None:
        """Restores the simulation from the newest readable checkpoint."""
        import h5py

        from protodisk import __version__

        fingerprint = self.simulation.fingerprint
        expected = {
            "format": CHECKPOINT_FORMAT,
            "code_version": __version__,
            "fingerprint": fingerprint,
            "config_digest": config_digest(self.config),
        }
        for path in self.directory.checkpoint_candidates():
            try:
                with h5py.File(path, "r") as f:
                    found = {name: f.attrs.get(name) for name in expected}
            except Exception as error:  # noqa: BLE001 - h5py reports damage as many types
                self.directory.set_aside(path, f"{type(error).__name__}: {error}")
                continue
            found = {
                name: None if value is None else type(expected[name])(value)
                for name, value in found.items()
            }
            differ = [
                f"{name} {found[name]!r} (this run expects {expected[name]!r})"
                for name in expected
                if found[name] != expected[name]
            ]
            same_run = found["fingerprint"] == fingerprint
            if differ and not (allow_version_change and same_run):
                raise RunDirectoryError(
                    f"{path}: cannot be continued exactly: its {', '.join(differ)}"
                    + (
                        "; --allow-version-change (allow_version_change=True) continues anyway"
                        if same_run
                        else ""
                    )
                )
            try:
                with h5py.File(path, "r") as f:
                    attributes = {name: f.attrs[name] for name in CHECKPOINT_ATTRIBUTES}
                    for name, default in OPTIONAL_CHECKPOINT_ATTRIBUTES.items():
                        attributes[name] = f.attrs.get(name, default)
                    state = read_state(f)
            except Exception as error:  # noqa: BLE001 - h5py reports damage as many types
                self.directory.set_aside(path, f"{type(error).__name__}: {error}")
                continue
            if differ:
                self._log_event(
                    f"resumed across a change ({', '.join(differ)}): bits may differ "
                    "from an uninterrupted run"
                )
            self._restore_schedule(attributes)
            self.simulation._restore(
                state, float(attributes["time"]), int(attributes["base_steps"])
            )
            return
        raise RunDirectoryError(
            f"{self.directory.path}: no readable checkpoint (the unreadable ones were renamed "
            "aside in checkpoints/); the run cannot be resumed"
        )

    def _restore_schedule(self, attributes: dict) -> None:
        self._next_snapshot = int(attributes["next_snapshot"])
        self._next_snapshot_time = float(attributes["next_snapshot_time"])
        self._diagnostics_rows = int(attributes["diagnostics_rows"])
        self._torque_rows = int(attributes["torque_rows"])
        next_torque = float(attributes["next_torque_time"])
        self._next_torque_time = (
            next_torque
            if math.isfinite(next_torque)
            else self._first_torque_time(float(attributes["time"]))
        )

    def rewind(self) -> None:
        """Puts this Run back at its newest checkpoint (after a NumericalError,
        say, to inspect or change course from there)."""
        with self.directory.lock():
            self._load_checkpoint(allow_version_change=False)
            self._truncate_diagnostics()
            self._truncate_torques()
            self._log_event(f"rewound to t = {self.time_years:.6g} yr")

    def steer(self, output: Output) -> None:
        """Takes the job-steering fields of ``output`` (checkpoint interval, wall
        time, progress interval): a rerun's run file may change them."""
        update = {name: getattr(output, name) for name in JOB_STEERING_OUTPUT}
        steered = self.config.output.model_copy(update=update)
        self.simulation.config = self.config.model_copy(update={"output": steered})

    # -- the lock ---------------------------------------------------------------------------

    def hold_lock(self) -> None:
        """Holds the run directory's lock until ``close()``."""
        if not self._held:
            self.directory.acquire()
            self._held = True

    def close(self) -> None:
        """Gives back the run directory's lock (the Simulation stays usable in memory)."""
        if self._held:
            self._held = False
            self.directory.release()

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- what the Simulation knows ----------------------------------------------------------

    @property
    def config(self) -> SimulationConfig:
        """The simulation's configuration (``output`` is this run's schedule)."""
        return self.simulation.config

    @property
    def threads(self) -> int | None:
        return self.simulation.threads

    @property
    def time_years(self) -> float:
        """Simulated time in years."""
        return self.simulation.time_years

    @property
    def base_steps(self) -> int:
        """Base steps done since the run began."""
        return self.simulation.base_steps

    def snapshot(self) -> Snapshot:
        """The current state as a Snapshot (gas ordered by id, code units)."""
        return self.simulation.snapshot()

    def state(self) -> dict:
        """Every array of the engine's state (gas in storage order), for inspection."""
        return self.simulation.state()

    def end_time_reached(self, t_end_years: float) -> float:
        """The time (yr) at which ``run(t_end_years)`` stops (see Simulation.end_time_reached)."""
        return self.simulation.end_time_reached(t_end_years)

    # -- the run directory ------------------------------------------------------------------

    @property
    def run_dir(self) -> Path:
        """The run directory's path."""
        return self.directory.path

    def _write_run_file(self) -> None:
        from protodisk import __version__

        record = self.simulation.record()
        record |= {"code_version": __version__, "t_end_years": self.t_end_years}
        record["origin"] = self._origin
        self.directory.write_record(record)

    def _log_event(self, text: str) -> None:
        """Appends a dated line to the run's log.txt."""
        self.directory.log_event(text)

    # -- output -----------------------------------------------------------------------------

    def _half_base_step(self) -> float:
        return 0.5 * units.years_to_code(self.config.numerics.base_step_years)

    def _write_due_snapshot(self) -> int:
        """Writes a snapshot if one is due: at the end of the base step nearest
        to each multiple of ``snapshot_every_years``. Returns 0 or 1."""
        reach = self.simulation._engine.time + self._half_base_step()
        if reach < self._next_snapshot_time:
            return 0
        self.snapshot().save(self.directory.snapshot_path(self._next_snapshot))
        self._next_snapshot += 1
        interval = units.years_to_code(self.config.output.snapshot_every_years)
        while self._next_snapshot_time <= reach:
            self._next_snapshot_time += interval
        return 1

    def checkpoint(self) -> Path:
        """Writes a checkpoint (whole or not at all; the previous one is kept
        as checkpoint.prev.h5): the simulation's saved state (which
        ``Simulation.load`` also reads) and where the schedule stands."""

        def write(f: h5py.File) -> None:
            self.simulation.write_state(f)
            f.attrs["next_snapshot"] = self._next_snapshot
            f.attrs["next_snapshot_time"] = self._next_snapshot_time
            f.attrs["diagnostics_rows"] = self._diagnostics_rows
            f.attrs["torque_rows"] = self._torque_rows
            f.attrs["next_torque_time"] = self._next_torque_time

        began = wallclock.monotonic()
        with self.directory.lock():
            path = self.directory.write_checkpoint(write)
        self._checkpoint_s = wallclock.monotonic() - began
        return path

    def _diagnostics_columns(self) -> list[str]:
        rungs = [f"n_rung_{r}" for r in range(self.config.numerics.max_rung + 1)]
        return [*DIAGNOSTIC_COLUMNS, *rungs, *PROFILE_COLUMNS]

    def _append_diagnostics(self, d: StepDiagnostics) -> None:
        row = [
            d.time_years,
            d.kinetic,
            d.potential,
            d.thermal_energy,
            d.total_energy,
            *d.momentum,
            *d.angular_momentum,
            *d.rung_counts,
            *(d.profile[k] for k in PROFILE_COLUMNS),
        ]
        self.directory.append_diagnostics(self._diagnostics_columns(), row)
        self._diagnostics_rows += 1

    def _truncate_diagnostics(self) -> None:
        """Drops diagnostics rows written after the checkpoint (they will be redone)."""
        self.directory.truncate_diagnostics(self._diagnostics_rows)

    def diagnostics(self) -> pd.DataFrame:
        """The diagnostics table of the run so far (one row per base step)."""
        import io

        import pandas as pd

        lines = self.directory.diagnostics_lines()
        if not lines:
            return pd.DataFrame(columns=self._diagnostics_columns())
        return pd.read_csv(io.StringIO("\n".join(lines)))

    # -- torques during the run (SPEC §8.10) ------------------------------------------------

    def _check_torque_output(self) -> None:
        """Refuses torque output for a simulation without a star or planets."""
        every = self.config.output.torque_every_years
        if every is None:
            return
        missing = [
            family
            for family, count in (
                ("star", int(self.simulation._has_star)),
                ("planets", len(self.simulation.planets["id"])),
            )
            if count == 0
        ]
        if missing:
            raise ConfigError(
                f"output.torque_every_years = {every!r}: the snapshot has no "
                f"{' and no '.join(missing)} (expected a star and at least one planet, whose "
                "torques about the star are written)"
            )

    def _first_torque_time(self, time: float) -> float:
        """Code time of the first torque row after ``time`` (infinite when off)."""
        every = self.config.output.torque_every_years
        return math.inf if every is None else time + units.years_to_code(every)

    def torque_path(self, planet: int) -> Path:
        """RUN/analysis/torque_planet{N}.csv: the torques on planet N during the run."""
        return self.directory.analysis / f"torque_planet{planet}.csv"

    def _write_due_torques(self) -> int:
        """Appends a row to every planet's torque table if one is due: at the
        end of the base step nearest to each multiple of ``torque_every_years``
        (as snapshots are). Returns 0 or 1."""
        every = self.config.output.torque_every_years
        if every is None:
            return 0
        reach = self.simulation._engine.time + self._half_base_step()
        if reach < self._next_torque_time:
            return 0
        self._append_torques()
        while self._next_torque_time <= reach:
            self._next_torque_time += units.years_to_code(every)
        return 1

    def _append_torques(self) -> None:
        """One row per planet: the gas's torques on it now (analysis.torque,
        as ``planet_torques`` gives them for a snapshot of this moment), from
        the engine's arrays (no Snapshot built), gas in id order as in a
        snapshot so that the sums are the same."""
        from protodisk.analysis.orbit import orbital_elements
        from protodisk.analysis.torque import gas_torques, indirect_torque, split_torques
        from protodisk.ic.disk import hill_radius

        engine = self.simulation._engine
        order = np.argsort(engine.array("gas", "id"), kind="stable")
        gas = {name: engine.array("gas", name)[order] for name in ("pos", "mass", "softening")}
        bodies = {
            name: engine.array("bodies", name) for name in ("pos", "vel", "mass", "softening")
        }
        star_pos, star_vel, star_mass = bodies["pos"][0], bodies["vel"][0], bodies["mass"][0]
        self.directory.analysis.mkdir(parents=True, exist_ok=True)
        for planet in range(len(bodies["mass"]) - 1):
            k = planet + 1
            pos, mass = bodies["pos"][k], float(bodies["mass"][k])
            distance = float(np.linalg.norm(pos - star_pos))
            per_particle = gas_torques(
                gas["pos"],
                gas["mass"],
                gas["softening"],
                pos,
                mass,
                bodies["softening"][k],
                star_pos,
            )
            torques = split_torques(
                per_particle,
                gas["pos"],
                pos,
                star_pos,
                distance,
                hill_radius(distance, mass, star_mass),
            )
            orbit = orbital_elements(
                pos - star_pos, bodies["vel"][k] - star_vel, units.G * (star_mass + mass)
            )
            outside = torques.outside_hill
            values = {
                "time_years": self.time_years,
                "torque_total": torques.total,
                "torque_total_excl_hill": torques.total_excl_hill,
                "torque_inner": torques.inner,
                "torque_outer": torques.outer,
                "torque_indirect": indirect_torque(
                    pos,
                    mass,
                    star_pos,
                    float(bodies["softening"][0]),
                    gas["pos"][outside],
                    gas["mass"][outside],
                ),
                "a_au": orbit.a_au,
                "mass_mjup": units.msun_to_mjup(mass),
            }
            path = self.torque_path(planet)
            columns = _table_header(path)
            if columns is None:
                columns = TORQUE_COLUMNS
                atomic.append_line(path, ",".join(columns))
            atomic.append_line(path, ",".join(repr(float(values[c])) for c in columns))
        self._torque_rows += 1

    def _truncate_torques(self) -> None:
        """Drops torque rows written after the checkpoint (they will be redone);
        refuses a table with columns this version does not write, before any step."""
        tables = sorted(self.directory.analysis.glob("torque_planet*.csv"))
        for path in tables:
            _table_header(path)
        for path in tables:
            truncate_table(path, self._torque_rows)

    # -- running ----------------------------------------------------------------------------

    def run(
        self,
        t_end_years: float,
        progress: bool = True,
        walltime_s: float | None = None,
        progress_every_s: float | None = None,
        stop: Stop | None = None,
    ) -> RunSummary:
        """Advances whole base steps until the time reaches ``t_end_years``
        (the run ends on the first base-step boundary at or past it: see
        ``end_time_reached``), writing snapshots every ``snapshot_every_years``,
        checkpoints every ``checkpoint_every_minutes`` of wall time and at the end.

        SIGINT (Ctrl-C), SIGTERM, SIGHUP and SIGUSR1 leave the base step under
        way at once (its work is redone on resuming, with the same bits),
        write a checkpoint of its start and return with ``interrupted=True``
        and ``stop_signal`` set. With ``walltime_s`` (seconds from this call),
        the run stops the same way before that budget is spent
        (``walltime_reached``). A particle going NaN or infinite raises
        NumericalError, keeps the last good checkpoint and leaves the
        Simulation at the start of the failing base step.

        ``progress``: a live line on a terminal, else (a batch job's log) a
        plain line to stderr and log.txt every ``progress_every_s`` seconds
        (default ``output.progress_every_seconds``).

        ``stop``: a Stop that the caller may also set (a suite's run on a Dask
        worker, stopped when its sweep is); the signals set it as well.
        """
        t_end_years = check_end_time(t_end_years)
        stops_at = self.end_time_reached(t_end_years)
        if stops_at > t_end_years + 1e-9:
            log.info(
                "t_end %.6g yr is not a whole number of base steps: the run stops at %.6g yr",
                t_end_years,
                stops_at,
            )
        if walltime_s is not None and not (math.isfinite(walltime_s) and walltime_s > 0):
            raise UsageError(f"walltime_s = {walltime_s!r}: expected a finite number > 0")
        output = self.config.output
        if walltime_s is None and output.walltime is not None:
            walltime_s = parse_walltime(output.walltime)
        every_progress = progress_every_s or output.progress_every_seconds
        start = last_checkpoint = wallclock.monotonic()
        stop = stop if stop is not None else Stop(None)
        engine_time = lambda: self.simulation._engine.time  # noqa: E731
        with self.directory.lock():
            if t_end_years != self.t_end_years:
                self.t_end_years = t_end_years
                self._write_run_file()
            base = units.years_to_code(self.config.numerics.base_step_years)
            remaining = units.years_to_code(t_end_years) - engine_time()
            total_steps = max(0, math.ceil(remaining / base - 1e-9))
            start_years = self.time_years
            every = 60.0 * output.checkpoint_every_minutes
            written = 0
            with (
                stop_signals(stop),
                RunProgress(
                    progress,
                    self.simulation,
                    t_end_years,
                    total_steps,
                    every_progress,
                    self.directory.log_event,
                ) as bar,
            ):
                for _ in range(total_steps):
                    if walltime_s is not None:
                        # Leave room to write the checkpoint before the budget is spent.
                        margin = min(60.0, 0.1 * walltime_s) + 2.0 * self._checkpoint_s
                        margin = min(margin, 0.5 * walltime_s)  # half the budget at least for work
                        stop.deadline = start + walltime_s - margin
                    if stop.is_set():
                        break
                    try:
                        diagnostics = self.simulation.step(
                            stop, bar.within_step if bar.enabled else None
                        )
                    except NumericalError as error:
                        message = (
                            f"{error}; the last good checkpoint is kept in "
                            f"{self.run_dir / 'checkpoints'}"
                        )
                        self._log_event(f"stopped by a numerical error: {message}")
                        raise NumericalError(message) from None
                    if diagnostics is None:
                        # Stopped during the base step: the engine is back at its start.
                        break
                    self._append_diagnostics(diagnostics)
                    self._write_due_torques()
                    written += self._write_due_snapshot()
                    bar.update(diagnostics)
                    if stop.is_set():
                        break
                    if wallclock.monotonic() - last_checkpoint >= every:
                        self.checkpoint()
                        last_checkpoint = wallclock.monotonic()
                self.checkpoint()
        interrupted = (
            stop.flag.is_set() and engine_time() < units.years_to_code(t_end_years) - 1e-9 * base
        )
        summary = RunSummary(
            time_years=self.time_years,
            base_steps=self.base_steps,
            simulated_years=self.time_years - start_years,
            wall_s=wallclock.monotonic() - start,
            snapshots_written=written,
            interrupted=interrupted,
            run_dir=self.run_dir,
            stop_signal=stop.signal if interrupted else None,
            walltime_reached=interrupted and stop.walltime_reached,
        )
        if interrupted:
            why = (
                signal.Signals(stop.signal).name
                if stop.signal is not None
                else "the wall-time budget"
            )
            self._log_event(
                f"stopped by {why} at t = {self.time_years:.6g} yr after {summary.wall_s:.1f} s "
                f"({summary.simulated_years:.6g} yr simulated); checkpoint written"
            )
            log.warning(
                "stopped by %s at %.3f yr; checkpoint written; resume with: %s",
                why,
                self.time_years,
                stop.goes_on_with or f"protodisk resume {self.run_dir}",
            )
        else:
            self._log_event(
                f"reached t = {self.time_years:.6g} yr after {summary.wall_s:.1f} s "
                f"({summary.simulated_years:.6g} yr simulated)"
            )
        return summary


def _table_header(path: Path) -> tuple[str, ...] | None:
    """The columns a torque table's header names (None: no file, or empty yet);
    a column this version does not write is refused with a RunDirectoryError."""
    try:
        with path.open() as f:
            header = f.readline().strip()
    except FileNotFoundError:
        return None
    if not header:
        return None
    columns = tuple(header.split(","))
    unknown = [c for c in columns if c not in TORQUE_COLUMNS]
    if unknown:
        raise RunDirectoryError(
            f"{path}: columns {unknown} are not ones this version writes "
            f"(expected some of {list(TORQUE_COLUMNS)}): made by a newer version?"
        )
    return columns


def _already_holds_a_run(path: Path) -> str:
    return (
        f"{path}: already holds a run; resume it "
        f"(Run.resume or `protodisk resume {path}`) "
        "or start afresh with overwrite=True (--overwrite)"
    )


def start_or_resume(
    run: RunFile,
    *,
    threads: int | None = None,
    overwrite: bool = False,
    allow_version_change: bool = False,
    initial: Snapshot | None = None,
    initial_digest: str | None = None,
    run_file_text: str | None = None,
) -> tuple[Run, str]:
    """The Run of a run file in its run directory: a new run, or the
    run already there continued, so that the same command run again (a
    requeued batch job) picks up where it stopped.

    Returns the Run (holding the run directory's lock until its
    ``close()``) and what was done: "started", "resumed" or "finished" (the
    run had reached ``run.t_end_years``: nothing to compute). A run there made
    from a run file that differs in anything but the job-steering fields
    (``STEERING_FIELDS``) is refused with a ConfigError naming the fields;
    ``overwrite=True`` discards it and starts afresh instead.

    ``initial`` is the snapshot to start from (default: the disk of the run
    file), ``initial_digest`` a hash of the file it came from (so a rerun
    with another initial file is refused).
    """
    directory = RunDirectory(run.output.run_dir)
    origin = {"run_file": run.model_dump(mode="json"), "initial_file_sha256": initial_digest}
    created = not directory.path.exists()
    with directory.lock():
        try:
            started, status = _start_or_resume(
                directory, run, origin, threads, overwrite, allow_version_change, initial
            )
        except BaseException:
            if created and not directory.holds_run():
                # Nothing of a run was made here: leave no directory behind (the lock
                # still held, so no other process can be writing into it).
                directory.remove_empty_start()
            raise
        if run_file_text is not None and not directory.run_file_copy.exists():
            directory.write_run_file_copy(run_file_text)
        started.hold_lock()
        return started, status


def _start_or_resume(
    directory: RunDirectory,
    run: RunFile,
    origin: dict,
    threads: int | None,
    overwrite: bool,
    allow_version_change: bool,
    initial: Snapshot | None,
) -> tuple[Run, str]:
    if directory.holds_run() and not overwrite:
        record = directory.read_record()
        before = record.get("origin")
        if before is None:
            raise RunDirectoryError(
                f"{directory.path}: holds a run not made from a run file (it was started "
                "from Python); continue it with `protodisk resume` or start afresh with "
                "--overwrite"
            )
        changes = changed_fields(with_defaults(before["run_file"]), origin["run_file"])
        if before.get("initial_file_sha256") != origin["initial_file_sha256"]:
            changes.append("the initial conditions file (--initial) differs")
        if changes:
            raise ConfigError(
                f"{directory.path}: holds a run made from a different run file; changed: "
                + "; ".join(changes)
                + ". Use another output.run_dir (--run-dir), or --overwrite to discard it"
            )
        resumed = Run.resume(directory, threads=threads, allow_version_change=allow_version_change)
        resumed.steer(run.output)
        reached = resumed.time_years >= run.t_end_years - 1e-9
        return resumed, "finished" if reached else "resumed"
    if initial is None:
        from protodisk import ic

        initial = ic.from_run_file(run)
    started = Run.start(
        initial,
        run.simulation_config(),
        run_dir=directory,
        threads=threads,
        overwrite=overwrite,
        origin=origin,
    )
    return started, "started"
