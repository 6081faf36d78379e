"""Simulation: the engine's state for a Snapshot and a run configuration;
runs it, writes snapshots, checkpoints and diagnostics into its run
directory (``protodisk.run_directory.RunDirectory``, the one owner of those
files and of their lock), resumes it.

The engine advances whole base steps; snapshots and checkpoints are taken
between base steps, where every particle is synchronised, so a resumed run
continues with the same bits as one never stopped. SIGINT, SIGTERM, SIGHUP
and SIGUSR1 abandon the base step under way (the engine puts it back) and
end the run with a checkpoint of its start.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import numbers
import os
import signal
import threading
import time as wallclock
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from protodisk import _engine, atomic, units
from protodisk.config import Output, Physics, SimulationConfig
from protodisk.errors import (
    ConfigError,
    FormatLimitError,
    NumericalError,
    RunDirectoryError,
    UsageError,
)
from protodisk.progress import RunProgress
from protodisk.run_directory import RunDirectory, truncate_table
from protodisk.snapshot import Snapshot

if TYPE_CHECKING:
    import h5py
    import pandas as pd

__all__ = ["NumericalError", "RunDirectoryError", "RunSummary", "Simulation"]

log = logging.getLogger(__name__)

#: Groups of a checkpoint: the engine's two families.
FAMILIES = ("gas", "bodies")
#: Version of the checkpoint layout (2: the configuration's digest, checkpoint.prev.h5).
CHECKPOINT_FORMAT = 2
#: Energy unit of the diagnostics: Msun AU² yr⁻² per code unit.
ENERGY_PER_CODE = units.CODE_TIME_PER_YEAR**2
#: Momentum per code unit in Msun AU yr⁻¹ (angular momentum: Msun AU² yr⁻¹).
MOMENTUM_PER_CODE = units.CODE_TIME_PER_YEAR


#: Engine particle slots are u32.
MAX_PARTICLES = 2**32 - 1


@dataclass(frozen=True)
class RunSummary:
    """What a call of ``Simulation.run`` did.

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


def _thermal_setup(
    physics: Physics, metadata: dict
) -> tuple[float, np.ndarray | None, np.ndarray | None]:
    """kelvin_per_c2 and the profile table (R in AU, T in K) for the physics."""
    disk, star = metadata.get("disk"), metadata.get("star")
    mu = physics.mu if physics.mu is not None else (disk or {}).get("mu", 2.0)
    kelvin = units.kelvin_per_code_specific_energy(mu)
    if physics.temperature_table is not None:
        table = np.array(physics.temperature_table, dtype=float)
        return kelvin, table[:, 0].copy(), table[:, 1].copy()
    if not (physics.eos == "isothermal-profile" or physics.cooling_floor):
        return kelvin, None, None
    if disk is None or star is None:
        raise ValueError(
            "physics.temperature_table: required for the profile temperature when the snapshot "
            "does not come from the disk builder (expected a list of (R in AU, T in K) pairs)"
        )
    from protodisk.ic.disk import temperature
    from protodisk.ic.models import Disk, Star

    radius = np.geomspace(0.01, 1000.0, 400)
    return kelvin, radius, temperature(radius, Star(**star), Disk(**disk))


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity, where the OS says)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_threads(threads: object) -> int | None:
    """``threads`` as given if a whole number from 1 to the cores available, else a UsageError."""
    if threads is None:
        return None
    cores = available_cores()
    whole = isinstance(threads, numbers.Integral) and not isinstance(threads, bool)
    if not (whole and 1 <= int(threads) <= cores):
        raise UsageError(
            f"threads = {threads!r}: expected a whole number from 1 to {cores} "
            "(the cores available here), or none for all of them"
        )
    return int(threads)


def check_end_time(t_end_years: object) -> float:
    """``t_end_years`` as a float if a finite, non-negative real number, else a UsageError."""
    real = isinstance(t_end_years, numbers.Real) and not isinstance(t_end_years, bool)
    if not (real and math.isfinite(float(t_end_years)) and float(t_end_years) >= 0):
        raise UsageError(f"t_end_years = {t_end_years!r}: expected a finite number of years >= 0")
    return float(t_end_years)


#: Output fields that only steer the job: a rerun may change them (not in the digest).
JOB_STEERING_OUTPUT = ("checkpoint_every_minutes", "walltime", "progress_every_seconds")


def _config_digest(config: SimulationConfig) -> str:
    """A hash of the configuration as run.json keeps it, the job-steering fields aside."""
    dumped = config.model_dump(mode="json")
    for name in JOB_STEERING_OUTPUT:
        del dumped["output"][name]
    text = json.dumps(dumped, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _fingerprint(snapshot: Snapshot, config: SimulationConfig) -> str:
    """A hash naming a run: its configuration and initial particles."""
    digest = hashlib.sha256(json.dumps(config.model_dump(mode="json"), sort_keys=True).encode())
    for family in ("gas", "star", "planets"):
        for name in ("id", "mass", "pos", "vel", "softening"):
            digest.update(np.ascontiguousarray(getattr(snapshot, family)[name]).tobytes())
    digest.update(np.float64(snapshot.time).tobytes())
    return digest.hexdigest()[:16]


def _family_arrays(family: dict) -> dict:
    return {
        "id": np.ascontiguousarray(family["id"], dtype=np.int64),
        "mass": np.ascontiguousarray(family["mass"], dtype=np.float64),
        "softening": np.ascontiguousarray(family["softening"], dtype=np.float64),
        "pos": np.ascontiguousarray(family["pos"], dtype=np.float64).reshape(-1, 3),
        "vel": np.ascontiguousarray(family["vel"], dtype=np.float64).reshape(-1, 3),
    }


def _fixed_orbit_flags(snapshot: Snapshot, metadata: dict) -> np.ndarray:
    """Which planets keep a fixed orbit (SPEC §8.11): ``fixed_orbit`` of the
    disk builder's planet models in the metadata, one per planet particle
    (none without them)."""
    count = snapshot.count("planets")
    models = metadata.get("planets")
    if not isinstance(models, list):
        return np.zeros(count, dtype=bool)
    flags = [isinstance(m, dict) and m.get("fixed_orbit", False) is True for m in models]
    if len(models) != count:
        if any(flags):
            raise ConfigError(
                f"planets[{flags.index(True)}].fixed_orbit: the snapshot's metadata describes "
                f"{len(models)} planet(s) but it holds {count} planet particle(s) (expected one "
                "model per planet to know which orbits are fixed)"
            )
        return np.zeros(count, dtype=bool)
    if any(flags) and count and snapshot.count("star") == 0:
        raise ConfigError(
            f"planets[{flags.index(True)}].fixed_orbit: the snapshot has no star "
            "(expected a star to hold the orbit about)"
        )
    return np.array(flags, dtype=bool)


def _engine_particles(
    snapshot: Snapshot, physics: Physics, kelvin: float, fixed_orbit: np.ndarray
) -> tuple[dict, dict]:
    """Gas (with its thermal variable) and bodies (star first, with their
    ``fixed_orbit`` flags) as the engine takes them."""
    gas = _family_arrays(snapshot.gas)
    temperature = np.asarray(snapshot.gas["temperature"], dtype=np.float64)
    if physics.eos.startswith("adiabatic"):
        gas["thermal"] = temperature / ((physics.gamma - 1.0) * kelvin)
    else:
        gas["thermal"] = np.ascontiguousarray(temperature)
    star, planets = _family_arrays(snapshot.star), _family_arrays(snapshot.planets)
    bodies = {name: np.concatenate([star[name], planets[name]]) for name in star}
    flags = np.concatenate([np.zeros(len(star["id"]), dtype=bool), fixed_orbit])
    bodies["fixed_orbit"] = flags.astype(np.uint8)
    return gas, bodies


def _snapshot_of(state: dict, time: float, n_star: int, metadata: dict) -> Snapshot:
    """A Snapshot of the engine's state: gas by id, the star and the planets."""
    gas_state = state["gas"]
    order = np.argsort(gas_state["id"], kind="stable")
    gas = {name: gas_state[name][order] for name in SNAPSHOT_GAS_FIELDS}
    bodies = state["bodies"]
    star = {name: bodies[name][:n_star] for name in SNAPSHOT_BODY_FIELDS}
    planets = {name: bodies[name][n_star:] for name in SNAPSHOT_BODY_FIELDS}
    return Snapshot(gas=gas, star=star, planets=planets, time=time, metadata=metadata)


#: Arrays of each family written to snapshots.
SNAPSHOT_BODY_FIELDS = ("id", "mass", "pos", "vel", "softening", "acc", "potential", "rung")
SNAPSHOT_GAS_FIELDS = (
    *SNAPSHOT_BODY_FIELDS,
    "temperature",
    "h",
    "rho",
    "pressure",
    "sound_speed",
    "du_dt",
    "div_v",
    "curl_v",
)


#: The signals that stop a run with a checkpoint: Ctrl-C, a batch system's
#: warning (SIGTERM; Slurm's --signal, HTCondor and PBS also send SIGUSR1),
#: a closed terminal.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGUSR1)


class _Stop:
    """What ends a run early: a stop signal, or the wall-time budget.

    The engine asks ``is_set()`` before every sub-step (and every 50 ms), so
    either abandons the base step under way at once."""

    def __init__(self, deadline: float | None) -> None:
        self.signal: int | None = None
        self.deadline = deadline
        self.flag = threading.Event()

    def is_set(self) -> bool:
        if not self.flag.is_set() and self.deadline is not None:
            if wallclock.monotonic() >= self.deadline:
                self.flag.set()
        return self.flag.is_set()

    @property
    def walltime_reached(self) -> bool:
        return self.flag.is_set() and self.signal is None


@contextmanager
def _stop_signals(stop: _Stop) -> Iterator[None]:
    """Turns the stop signals into ``stop`` while the block runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        if stop.signal is None:
            log.warning(
                "%s: leaving the base step under way and writing a checkpoint of its start",
                signal.Signals(signum).name,
            )
            stop.signal = signum
        stop.flag.set()

    # A signal the user ignores (nohup's SIGHUP) stays ignored.
    previous = {
        number: signal.signal(number, handler)
        for number in STOP_SIGNALS
        if signal.getsignal(number) is not signal.SIG_IGN
    }
    try:
        yield
    finally:
        for number, old in previous.items():
            signal.signal(number, old)


def parse_walltime(text: str) -> float:
    """Seconds of an ``HH:MM:SS`` wall-time budget."""
    hours, minutes, seconds = (float(part) for part in text.split(":"))
    return 3600.0 * hours + 60.0 * minutes + seconds


class Simulation:
    """A simulation of a Snapshot under a configuration, in its run directory.

    ``Simulation(snapshot, config)`` starts a new run (refusing a run
    directory that already holds one unless ``overwrite=True``, the only way
    a run is discarded); ``Simulation.resume(run_dir)`` continues one from
    its newest readable checkpoint; ``t_end_years`` holds the end time of
    the latest ``run`` call (kept in run.json, so that a resumed run knows
    where it was going). ``threads`` sets the engine's thread count (default:
    all cores, or RAYON_NUM_THREADS); results do not depend on it.

    The run directory's lock is held while the Simulation writes (and from
    ``hold_lock()`` until ``close()``, as ``start_or_resume`` does).
    """

    def __init__(
        self,
        snapshot: Snapshot,
        config: SimulationConfig | dict | None = None,
        run_dir: str | Path | RunDirectory | None = None,
        threads: int | None = None,
        overwrite: bool = False,
        origin: dict | None = None,
    ) -> None:
        config = SimulationConfig.model_validate(config if config is not None else {})
        self.config = config
        if not isinstance(run_dir, RunDirectory):
            run_dir = RunDirectory(run_dir if run_dir is not None else config.output.run_dir)
        self.directory = run_dir
        self.threads = check_threads(threads)
        self._held = False
        total = sum(snapshot.count(family) for family in ("gas", "star", "planets"))
        if total > MAX_PARTICLES:
            raise FormatLimitError(
                f"{total} particles: the engine holds at most {MAX_PARTICLES} (u32 slots)"
            )
        metadata = snapshot.metadata if isinstance(snapshot.metadata, dict) else {}
        self._kelvin, self._table_r, self._table_t = _thermal_setup(config.physics, metadata)
        self._has_star = snapshot.count("star") > 0
        self._star_mass = float(snapshot.star["mass"][0]) if self._has_star else 1.0
        fixed_orbit = _fixed_orbit_flags(snapshot, metadata)
        self._check_torque_output(snapshot)
        self._initial_metadata = metadata
        self._origin = origin
        self._fingerprint = _fingerprint(snapshot, config)
        self._next_snapshot = 0
        self._next_snapshot_time = float(snapshot.time)
        self._diagnostics_rows = 0
        self._torque_rows = 0
        self._next_torque_time = self._first_torque_time(float(snapshot.time))
        self.t_end_years: float | None = None
        if self.directory.holds_run() and not overwrite:
            raise RunDirectoryError(self._already_holds_a_run())
        gas, bodies = _engine_particles(snapshot, config.physics, self._kelvin, fixed_orbit)
        try:
            engine = _engine.Engine.create(
                gas,
                bodies,
                self._has_star,
                self._physics_dict(),
                self._numerics_dict(),
                float(snapshot.time),
                threads=self.threads,
            )
        except _engine.NumericalError as error:
            raise NumericalError(f"the initial forces: {error}") from None
        self._engine = engine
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

    def _already_holds_a_run(self) -> str:
        return (
            f"{self.run_dir}: already holds a run; resume it "
            f"(Simulation.resume or `protodisk resume {self.run_dir}`) "
            "or start afresh with overwrite=True (--overwrite)"
        )

    @classmethod
    def resume(
        cls,
        run_dir: str | Path | RunDirectory,
        threads: int | None = None,
        allow_version_change: bool = False,
    ) -> Simulation:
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
        self.threads = check_threads(threads)
        self._held = False
        record = directory.read_record()
        try:
            self.config = SimulationConfig.model_validate(record["config"])
            self._kelvin = record["kelvin_per_c2"]
            table = record["temperature_table"]
            self._has_star = record["has_star"]
            self._star_mass = record["star_mass"]
            self._initial_metadata = record["metadata"]
            self._fingerprint = record["fingerprint"]
        except (KeyError, TypeError, ValueError) as error:
            raise RunDirectoryError(
                f"{directory.record_path}: not a run record ({error})"
            ) from None
        self._table_r = None if table is None else np.array([r for r, _ in table])
        self._table_t = None if table is None else np.array([t for _, t in table])
        self._origin = record.get("origin")
        self.t_end_years = record.get("t_end_years")
        began = wallclock.monotonic()
        with directory.lock():
            self._load_checkpoint(allow_version_change)
            # Reading a checkpoint takes about as long as writing one.
            self._checkpoint_s = wallclock.monotonic() - began
            self._truncate_diagnostics()
            self._truncate_torques()
            self._log_event(
                f"resumed at t = {self.time_years:.6g} yr (base step {self.base_steps})"
            )
        log.info(
            "resumed %s at %.3f yr (base step %d)", self.run_dir, self.time_years, self.base_steps
        )
        return self

    def _load_checkpoint(self, allow_version_change: bool) -> None:
        """Restores the engine from the newest readable checkpoint."""
        import h5py

        from protodisk import __version__

        expected = {
            "format": CHECKPOINT_FORMAT,
            "code_version": __version__,
            "fingerprint": self._fingerprint,
            "config_digest": _config_digest(self.config),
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
            if differ and not (allow_version_change and found["fingerprint"] == self._fingerprint):
                raise RunDirectoryError(
                    f"{path}: cannot be continued exactly: its {', '.join(differ)}"
                    + (
                        "; --allow-version-change (allow_version_change=True) continues anyway"
                        if found["fingerprint"] == self._fingerprint
                        else ""
                    )
                )
            try:
                with h5py.File(path, "r") as f:
                    attributes = {name: f.attrs[name] for name in CHECKPOINT_ATTRIBUTES}
                    for name, default in OPTIONAL_CHECKPOINT_ATTRIBUTES.items():
                        attributes[name] = f.attrs.get(name, default)
                    state = {
                        family: {name: data[()] for name, data in f[family].items()}
                        for family in FAMILIES
                    }
            except Exception as error:  # noqa: BLE001 - h5py reports damage as many types
                self.directory.set_aside(path, f"{type(error).__name__}: {error}")
                continue
            if differ:
                self._log_event(
                    f"resumed across a change ({', '.join(differ)}): bits may differ "
                    "from an uninterrupted run"
                )
            self._restore(state, attributes)
            return
        raise RunDirectoryError(
            f"{self.directory.path}: no readable checkpoint (the unreadable ones were renamed "
            "aside in checkpoints/); the run cannot be resumed"
        )

    def _restore(self, state: dict, attributes: dict) -> None:
        time, base_steps = float(attributes["time"]), int(attributes["base_steps"])
        self._next_snapshot = int(attributes["next_snapshot"])
        self._next_snapshot_time = float(attributes["next_snapshot_time"])
        self._diagnostics_rows = int(attributes["diagnostics_rows"])
        self._torque_rows = int(attributes["torque_rows"])
        next_torque = float(attributes["next_torque_time"])
        self._next_torque_time = (
            next_torque if math.isfinite(next_torque) else self._first_torque_time(time)
        )
        bodies = state["bodies"]
        if "fixed_orbit" not in bodies:
            # A checkpoint from before fixed orbits: every body free.
            n = len(bodies["id"])
            bodies = {**bodies, "fixed_orbit": np.zeros(n, dtype=np.uint8)}
            bodies |= {name: np.zeros(n) for name in ORBIT_ARRAYS}
        self._engine = _engine.Engine.restore(
            state["gas"],
            bodies,
            self._has_star,
            self._physics_dict(),
            self._numerics_dict(),
            time,
            base_steps,
            threads=self.threads,
        )

    def rewind(self) -> None:
        """Puts this Simulation back at its run's newest checkpoint (after a
        NumericalError, say, to inspect or change course from there)."""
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
        self.config = self.config.model_copy(update={"output": steered})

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

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- engine parameters ------------------------------------------------------------------

    def _physics_dict(self) -> dict:
        p = self.config.physics
        table_r = [1.0] if self._table_r is None else [float(r) for r in self._table_r]
        table_t = [1.0] if self._table_t is None else [float(t) for t in self._table_t]
        return {
            "self_gravity": p.self_gravity,
            "two_d": p.two_d,
            "eos": p.eos,
            "profile_radius": table_r,
            "profile_temperature": table_t,
            "gamma": p.gamma,
            "temperature_max": p.temperature_max_k,
            "cooling": p.cooling,
            "cooling_time": units.years_to_code(p.cooling_time_years or 1.0),
            "cooling_beta": p.cooling_beta or 1.0,
            "star_mass": self._star_mass,
            "cooling_floor": p.cooling_floor,
            "kelvin_per_c2": self._kelvin,
            "n_neighbours": p.n_neighbours,
            "alpha": p.alpha,
            "beta": p.beta,
            "viscosity_eta": p.viscosity_eta,
            "balsara": p.balsara,
        }

    def _numerics_dict(self) -> dict:
        n = self.config.numerics
        return {
            "theta": n.theta,
            "eta": n.eta,
            "eta_courant": n.eta_courant,
            "base_step": units.years_to_code(n.base_step_years),
            "max_rung": n.max_rung,
            "rebuild_fraction": n.rebuild_fraction,
        }

    # -- the run directory ------------------------------------------------------------------

    @property
    def run_dir(self) -> Path:
        """The run directory's path."""
        return self.directory.path

    def _write_run_file(self) -> None:
        from protodisk import __version__

        table = None
        if self._table_r is not None:
            pairs = zip(self._table_r, self._table_t, strict=True)
            table = [[float(r), float(t)] for r, t in pairs]
        record = {
            "code_version": __version__,
            "fingerprint": self._fingerprint,
            "config": self.config.model_dump(mode="json"),
            "kelvin_per_c2": self._kelvin,
            "temperature_table": table,
            "has_star": self._has_star,
            "star_mass": self._star_mass,
            "metadata": self._initial_metadata,
            "t_end_years": self.t_end_years,
            "origin": self._origin,
        }
        self.directory.write_record(record)

    def _log_event(self, text: str) -> None:
        """Appends a dated line to the run's log.txt."""
        self.directory.log_event(text)

    # -- state ------------------------------------------------------------------------------

    @property
    def time_years(self) -> float:
        """Simulated time in years."""
        return units.code_to_years(self._engine.time)

    @property
    def base_steps(self) -> int:
        """Base steps done since the run began."""
        return self._engine.base_steps

    def snapshot(self) -> Snapshot:
        """The current state as a Snapshot (gas ordered by id, code units)."""
        metadata = {
            "run_fingerprint": self._fingerprint,
            "config": self.config.model_dump(mode="json"),
            "base_steps": self.base_steps,
            "initial": self._initial_metadata,
        }
        for model in ("star", "disk"):
            if model in self._initial_metadata:
                metadata[model] = self._initial_metadata[model]
        return _snapshot_of(self._engine.state(), self._engine.time, int(self._has_star), metadata)

    def state(self) -> dict:
        """Every array of the engine's state (gas in storage order), for inspection."""
        return self._engine.state()

    # -- output -----------------------------------------------------------------------------

    def _write_due_snapshot(self) -> int:
        """Writes a snapshot if one is due: at the end of the base step nearest
        to each multiple of ``snapshot_every_years``. Returns 0 or 1."""
        half_step = 0.5 * units.years_to_code(self.config.numerics.base_step_years)
        reach = self._engine.time + half_step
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
        as checkpoint.prev.h5): every bit the run needs to continue. The
        arrays are fetched from the engine and written one at a time, so the
        write needs little memory beyond the engine's own."""
        from protodisk import __version__

        def write(f: h5py.File) -> None:
            f.attrs["format"] = CHECKPOINT_FORMAT
            f.attrs["code_version"] = __version__
            f.attrs["fingerprint"] = self._fingerprint
            f.attrs["config_digest"] = _config_digest(self.config)
            f.attrs["time"] = self._engine.time
            f.attrs["time_years"] = self.time_years
            f.attrs["base_steps"] = self.base_steps
            f.attrs["next_snapshot"] = self._next_snapshot
            f.attrs["next_snapshot_time"] = self._next_snapshot_time
            f.attrs["diagnostics_rows"] = self._diagnostics_rows
            f.attrs["torque_rows"] = self._torque_rows
            f.attrs["next_torque_time"] = self._next_torque_time
            for family, names in self._engine.array_names().items():
                group = f.create_group(family)
                for name in names:
                    # Fletcher-32 checksums: a damaged checkpoint fails to read
                    # (and the previous one is used) instead of loading wrong bits.
                    values = self._engine.array(family, name)
                    group.create_dataset(name, data=values, fletcher32=values.size > 0)

        began = wallclock.monotonic()
        with self.directory.lock():
            path = self.directory.write_checkpoint(write)
        self._checkpoint_s = wallclock.monotonic() - began
        return path

    def _diagnostics_columns(self) -> list[str]:
        rungs = [f"n_rung_{r}" for r in range(self.config.numerics.max_rung + 1)]
        return [*DIAGNOSTIC_COLUMNS, *rungs, *PROFILE_COLUMNS]

    def _append_diagnostics(self, d: dict) -> None:
        total = d["kinetic"] + d["potential"] + d["thermal"]
        row = [
            units.code_to_years(d["time"]),
            *(ENERGY_PER_CODE * d[k] for k in ("kinetic", "potential", "thermal")),
            ENERGY_PER_CODE * total,
            *(MOMENTUM_PER_CODE * p for p in d["momentum"]),
            *(MOMENTUM_PER_CODE * j for j in d["angular_momentum"]),
            *d["rung_counts"],
            *(d[k] for k in PROFILE_COLUMNS),
        ]
        self.directory.append_diagnostics(self._diagnostics_columns(), row)
        self._diagnostics_rows += 1

    def _truncate_diagnostics(self) -> None:
        """Drops diagnostics rows written after the checkpoint (they will be redone)."""
        self.directory.truncate_diagnostics(self._diagnostics_rows)

    # -- torques during the run (SPEC §8.10) ------------------------------------------------

    def _check_torque_output(self, snapshot: Snapshot) -> None:
        """Refuses torque output for a snapshot without a star or planets."""
        every = self.config.output.torque_every_years
        if every is None:
            return
        missing = [f for f in ("star", "planets") if snapshot.count(f) == 0]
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
        reach = self._engine.time + 0.5 * units.years_to_code(self.config.numerics.base_step_years)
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
        from protodisk.analysis.torque import gas_torques, split_torques
        from protodisk.ic.disk import hill_radius

        order = np.argsort(self._engine.array("gas", "id"), kind="stable")
        gas = {
            name: self._engine.array("gas", name)[order] for name in ("pos", "mass", "softening")
        }
        bodies = {
            name: self._engine.array("bodies", name) for name in ("pos", "vel", "mass", "softening")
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
            row = [
                self.time_years,
                torques.total,
                torques.total_excl_hill,
                torques.inner,
                torques.outer,
                orbit.a_au,
                units.msun_to_mjup(mass),
            ]
            path = self.torque_path(planet)
            if not path.exists() or path.stat().st_size == 0:
                atomic.append_line(path, ",".join(TORQUE_COLUMNS))
            atomic.append_line(path, ",".join(repr(float(v)) for v in row))
        self._torque_rows += 1

    def _truncate_torques(self) -> None:
        """Drops torque rows written after the checkpoint (they will be redone)."""
        for path in sorted(self.directory.analysis.glob("torque_planet*.csv")):
            truncate_table(path, self._torque_rows)

    def diagnostics(self) -> pd.DataFrame:
        """The diagnostics table of the run so far (one row per base step)."""
        import io

        import pandas as pd

        lines = self.directory.diagnostics_lines()
        if not lines:
            return pd.DataFrame(columns=self._diagnostics_columns())
        return pd.read_csv(io.StringIO("\n".join(lines)))

    # -- running ----------------------------------------------------------------------------

    def end_time_reached(self, t_end_years: float) -> float:
        """The time (yr) at which ``run(t_end_years)`` stops: whole base steps,
        so the first base-step boundary at or after ``t_end_years``."""
        base = self.config.numerics.base_step_years
        steps = max(0, math.ceil((t_end_years - self.time_years) / base - 1e-9))
        return self.time_years + steps * base

    def run(
        self,
        t_end_years: float,
        progress: bool = True,
        walltime_s: float | None = None,
        progress_every_s: float | None = None,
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
        NumericalError, keeps the last good checkpoint and leaves this
        Simulation at the start of the failing base step.

        ``progress``: a live line on a terminal, else (a batch job's log) a
        plain line to stderr and log.txt every ``progress_every_s`` seconds
        (default ``output.progress_every_seconds``).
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
        stop = _Stop(None)
        with self.directory.lock():
            if t_end_years != self.t_end_years:
                self.t_end_years = t_end_years
                self._write_run_file()
            base = units.years_to_code(self.config.numerics.base_step_years)
            remaining = units.years_to_code(t_end_years) - self._engine.time
            total_steps = max(0, math.ceil(remaining / base - 1e-9))
            start_years = self.time_years
            every = 60.0 * output.checkpoint_every_minutes
            written = 0
            with (
                _stop_signals(stop),
                RunProgress(
                    progress, self, t_end_years, total_steps, every_progress, self.directory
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
                        diagnostics = self._engine.advance(
                            stop, bar.within_step if bar.enabled else None
                        )
                    except _engine.NumericalError as error:
                        message = (
                            f"at t = {self.time_years:.6g} yr, in base step "
                            f"{self.base_steps + 1}: {error}. This Simulation is back at "
                            f"t = {self.time_years:.6g} yr; the last good checkpoint is kept "
                            f"in {self.run_dir / 'checkpoints'}"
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
            stop.flag.is_set()
            and self._engine.time < units.years_to_code(t_end_years) - 1e-9 * base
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
                "stopped by %s at %.3f yr; checkpoint written; resume with: protodisk resume %s",
                why,
                self.time_years,
                self.run_dir,
            )
        else:
            self._log_event(
                f"reached t = {self.time_years:.6g} yr after {summary.wall_s:.1f} s "
                f"({summary.simulated_years:.6g} yr simulated)"
            )
        return summary


#: Attributes of a checkpoint.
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
#: The bodies' fixed orbits in a checkpoint, after their ``fixed_orbit`` flags.
ORBIT_ARRAYS = ("orbit_radius", "orbit_angular_speed", "orbit_phase", "orbit_epoch")
#: Columns of RUN/analysis/torque_planet{N}.csv: torques in Msun AU² yr⁻².
TORQUE_COLUMNS = (
    "time_years",
    "torque_total",
    "torque_total_excl_hill",
    "torque_inner",
    "torque_outer",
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
PROFILE_COLUMNS = (
    "updates",
    "sub_steps",
    "rebuilds",
    "clamped",
    "gravity_s",
    "neighbours_s",
    "hydro_s",
    "tree_s",
    "bookkeeping_s",
    "wall_s",
)
