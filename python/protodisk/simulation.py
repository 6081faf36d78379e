"""Simulation: the engine's state for a Snapshot and a run configuration;
runs it, writes snapshots, checkpoints and diagnostics, resumes it.

A run directory holds (docs/formats.md):

    run.json                 the configuration, code version, run fingerprint
    snapshots/snapshot_NNNNN.h5   snapshots (NNNNN counts them; 00000 is t = 0)
    checkpoints/checkpoint.h5     the latest checkpoint (written atomically)
    diagnostics.csv          one row per base step: energies, momenta, rungs, wall time
    log.txt                  when the run started, resumed, stopped, and where it was

The engine advances whole base steps; snapshots and checkpoints are taken
between base steps, where every particle is synchronised, so a resumed run
continues with the same bits as one never stopped.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import shutil
import signal
import threading
import time as wallclock
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from protodisk import _engine, units
from protodisk.config import Physics, SimulationConfig
from protodisk.progress import RunProgress
from protodisk.snapshot import Snapshot, write_atomically

if TYPE_CHECKING:
    import pandas as pd

log = logging.getLogger(__name__)

#: Groups of a checkpoint: the engine's two families.
FAMILIES = ("gas", "bodies")
#: Version of the checkpoint layout.
CHECKPOINT_FORMAT = 1
#: Energy unit of the diagnostics: Msun AU² yr⁻² per code unit.
ENERGY_PER_CODE = units.CODE_TIME_PER_YEAR**2
#: Momentum per code unit in Msun AU yr⁻¹ (angular momentum: Msun AU² yr⁻¹).
MOMENTUM_PER_CODE = units.CODE_TIME_PER_YEAR


class RunDirectoryError(RuntimeError):
    """A run directory that cannot be used for what was asked."""


class NumericalError(RuntimeError):
    """The integration broke down; the message names the particles and the kept checkpoint."""


@dataclass(frozen=True)
class RunSummary:
    """What a call of ``Simulation.run`` did."""

    time_years: float
    base_steps: int
    simulated_years: float
    wall_s: float
    snapshots_written: int
    interrupted: bool
    run_dir: Path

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


def _check_threads(threads: int | None) -> int | None:
    whole = isinstance(threads, int) and not isinstance(threads, bool)
    if threads is not None and not (whole and threads >= 1):
        raise ValueError(f"threads = {threads!r}: expected a whole number >= 1 (or None)")
    return threads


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


def _engine_particles(snapshot: Snapshot, physics: Physics, kelvin: float) -> tuple[dict, dict]:
    """Gas (with its thermal variable) and bodies (star first) as the engine takes them."""
    gas = _family_arrays(snapshot.gas)
    temperature = np.asarray(snapshot.gas["temperature"], dtype=np.float64)
    if physics.eos.startswith("adiabatic"):
        gas["thermal"] = temperature / ((physics.gamma - 1.0) * kelvin)
    else:
        gas["thermal"] = np.ascontiguousarray(temperature)
    star, planets = _family_arrays(snapshot.star), _family_arrays(snapshot.planets)
    bodies = {name: np.concatenate([star[name], planets[name]]) for name in star}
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


@contextmanager
def _sigint_flag() -> Iterator[threading.Event]:
    """Turns Ctrl-C into a flag while the block runs (main thread only)."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: object) -> None:
        if not stop.is_set():
            log.warning(
                "Ctrl-C: leaving the base step under way and writing a checkpoint of its start"
            )
        stop.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


class Simulation:
    """A simulation of a Snapshot under a configuration, in its run directory.

    ``Simulation(snapshot, config)`` starts a new run (refusing a run
    directory that already holds one unless ``overwrite=True``);
    ``Simulation.resume(run_dir)`` continues one from its checkpoint;
    ``t_end_years`` holds the end time of the latest ``run`` call (kept in
    run.json, so that a resumed run knows where it was going).
    ``threads`` sets the engine's thread count (default: all cores, or
    RAYON_NUM_THREADS); results do not depend on it.
    """

    def __init__(
        self,
        snapshot: Snapshot,
        config: SimulationConfig | dict | None = None,
        run_dir: str | Path | None = None,
        threads: int | None = None,
        overwrite: bool = False,
    ) -> None:
        config = SimulationConfig.model_validate(config if config is not None else {})
        self.config = config
        self.run_dir = Path(run_dir if run_dir is not None else config.output.run_dir)
        self.threads = _check_threads(threads)
        metadata = snapshot.metadata if isinstance(snapshot.metadata, dict) else {}
        self._kelvin, self._table_r, self._table_t = _thermal_setup(config.physics, metadata)
        self._has_star = snapshot.count("star") > 0
        self._star_mass = float(snapshot.star["mass"][0]) if self._has_star else 1.0
        self._initial_metadata = metadata
        self._fingerprint = _fingerprint(snapshot, config)
        self._next_snapshot = 0
        self._next_snapshot_time = float(snapshot.time)
        self._diagnostics_rows = 0
        self.t_end_years: float | None = None
        gas, bodies = _engine_particles(snapshot, config.physics, self._kelvin)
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
        self._prepare_directory(overwrite)
        self._engine = engine
        self._write_run_file()
        self._write_due_snapshot()
        self.checkpoint()
        self._log_event(f"started at t = {self.time_years:.6g} yr")

    @classmethod
    def resume(cls, run_dir: str | Path, threads: int | None = None) -> Simulation:
        """The run in ``run_dir`` as its latest checkpoint left it."""
        run_dir = Path(run_dir)
        run_file, checkpoint = run_dir / "run.json", run_dir / "checkpoints" / "checkpoint.h5"
        if not run_file.is_file() or not checkpoint.is_file():
            raise RunDirectoryError(
                f"{run_dir}: no run to resume (expected run.json and checkpoints/checkpoint.h5)"
            )
        record = json.loads(run_file.read_text())
        self = cls.__new__(cls)
        self.config = SimulationConfig.model_validate(record["config"])
        self.run_dir = run_dir
        self.threads = _check_threads(threads)
        self._kelvin = record["kelvin_per_c2"]
        table = record["temperature_table"]
        self._table_r = None if table is None else np.array([r for r, _ in table])
        self._table_t = None if table is None else np.array([t for _, t in table])
        self._has_star = record["has_star"]
        self._star_mass = record["star_mass"]
        self._initial_metadata = record["metadata"]
        self._fingerprint = record["fingerprint"]
        self.t_end_years = record.get("t_end_years")
        with h5py.File(checkpoint, "r") as f:
            if f.attrs["fingerprint"] != self._fingerprint:
                raise RunDirectoryError(f"{checkpoint}: belongs to another run than {run_file}")
            state = {family: {k: v[()] for k, v in f[family].items()} for family in FAMILIES}
            time, base_steps = float(f.attrs["time"]), int(f.attrs["base_steps"])
            self._next_snapshot = int(f.attrs["next_snapshot"])
            self._next_snapshot_time = float(f.attrs["next_snapshot_time"])
            self._diagnostics_rows = int(f.attrs["diagnostics_rows"])
        self._engine = _engine.Engine.restore(
            state["gas"],
            state["bodies"],
            self._has_star,
            self._physics_dict(),
            self._numerics_dict(),
            time,
            base_steps,
            threads=self.threads,
        )
        self._truncate_diagnostics()
        self._log_event(f"resumed at t = {self.time_years:.6g} yr (base step {base_steps})")
        log.info("resumed %s at %.3f yr (base step %d)", run_dir, self.time_years, base_steps)
        return self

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

    def _prepare_directory(self, overwrite: bool) -> None:
        if (self.run_dir / "run.json").exists():
            if not overwrite:
                raise RunDirectoryError(
                    f"{self.run_dir}: already holds a run; resume it "
                    f"(Simulation.resume or `protodisk resume {self.run_dir}`) "
                    "or start afresh with overwrite=True (--overwrite)"
                )
            for name in ("snapshots", "checkpoints", "analysis", "images"):
                shutil.rmtree(self.run_dir / name, ignore_errors=True)
            for name in ("run.json", "run.toml", "diagnostics.csv", "log.txt"):
                (self.run_dir / name).unlink(missing_ok=True)
        self.run_dir.mkdir(parents=True, exist_ok=True)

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
        }
        path = self.run_dir / "run.json"
        temporary = path.with_name(".run.json.tmp")
        temporary.write_text(json.dumps(record, indent=2))
        os.replace(temporary, path)

    def _log_event(self, text: str) -> None:
        """Appends a dated line to the run's log.txt."""
        stamp = wallclock.strftime("%Y-%m-%d %H:%M:%S")
        with open(self.run_dir / "log.txt", "a") as f:
            f.write(f"{stamp}  {text}\n")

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
        path = self.run_dir / "snapshots" / f"snapshot_{self._next_snapshot:05d}.h5"
        self.snapshot().save(path)
        self._next_snapshot += 1
        interval = units.years_to_code(self.config.output.snapshot_every_years)
        while self._next_snapshot_time <= reach:
            self._next_snapshot_time += interval
        return 1

    def checkpoint(self) -> Path:
        """Writes the checkpoint (atomically): every bit the run needs to continue."""
        state = self._engine.state()

        def write(f: h5py.File) -> None:
            from protodisk import __version__

            f.attrs["format"] = CHECKPOINT_FORMAT
            f.attrs["code_version"] = __version__
            f.attrs["fingerprint"] = self._fingerprint
            f.attrs["time"] = self._engine.time
            f.attrs["time_years"] = self.time_years
            f.attrs["base_steps"] = self.base_steps
            f.attrs["next_snapshot"] = self._next_snapshot
            f.attrs["next_snapshot_time"] = self._next_snapshot_time
            f.attrs["diagnostics_rows"] = self._diagnostics_rows
            for family, arrays in state.items():
                group = f.create_group(family)
                for name, values in arrays.items():
                    group.create_dataset(name, data=values)

        path = self.run_dir / "checkpoints" / "checkpoint.h5"
        write_atomically(path, write)
        return path

    def _diagnostics_columns(self) -> list[str]:
        rungs = [f"n_rung_{r}" for r in range(self.config.numerics.max_rung + 1)]
        return [*DIAGNOSTIC_COLUMNS, *rungs, *PROFILE_COLUMNS]

    def _append_diagnostics(self, d: dict) -> None:
        path = self.run_dir / "diagnostics.csv"
        new = not path.exists() or path.stat().st_size == 0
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
        with open(path, "a", newline="") as f:
            writer = csv.writer(f)
            if new:
                writer.writerow(self._diagnostics_columns())
            writer.writerow(row)
        self._diagnostics_rows += 1

    def _truncate_diagnostics(self) -> None:
        """Drops diagnostics rows written after the checkpoint (they will be redone)."""
        path = self.run_dir / "diagnostics.csv"
        if not path.exists():
            return
        lines = path.read_text().splitlines(keepends=True)
        keep = lines[: 1 + self._diagnostics_rows] if self._diagnostics_rows else []
        path.write_text("".join(keep))

    def diagnostics(self) -> pd.DataFrame:
        """The diagnostics table of the run so far (one row per base step)."""
        import pandas as pd

        path = self.run_dir / "diagnostics.csv"
        if not path.exists() or path.stat().st_size == 0:
            return pd.DataFrame(columns=self._diagnostics_columns())
        return pd.read_csv(path)

    # -- running ----------------------------------------------------------------------------

    def run(self, t_end_years: float, progress: bool = True) -> RunSummary:
        """Advances whole base steps until the time reaches ``t_end_years``,
        writing snapshots every ``snapshot_every_years``, checkpoints every
        ``checkpoint_every_minutes`` of wall time and at the end. Ctrl-C
        leaves the base step under way at once (its work is redone on
        resuming, with the same bits), writes a checkpoint of its start and
        returns with ``interrupted=True``. A particle going NaN or infinite raises
        NumericalError and keeps the last good checkpoint.
        """
        if not (isinstance(t_end_years, (int, float)) and math.isfinite(t_end_years)):
            raise ValueError(f"t_end_years = {t_end_years!r}: expected a finite number of years")
        if t_end_years < 0:
            raise ValueError(f"t_end_years = {t_end_years!r}: expected >= 0")
        if t_end_years != self.t_end_years:
            self.t_end_years = float(t_end_years)
            self._write_run_file()
        base = units.years_to_code(self.config.numerics.base_step_years)
        remaining = units.years_to_code(t_end_years) - self._engine.time
        total_steps = max(0, math.ceil(remaining / base - 1e-9))
        start_years = self.time_years
        start = last_checkpoint = wallclock.monotonic()
        every = 60.0 * self.config.output.checkpoint_every_minutes
        written = 0
        interrupted = False
        with _sigint_flag() as stop, RunProgress(progress, self, t_end_years, total_steps) as bar:
            for _ in range(total_steps):
                try:
                    diagnostics = self._engine.advance(
                        stop, bar.within_step if bar.enabled else None
                    )
                except _engine.NumericalError as error:
                    self._log_event(f"stopped: {error}")
                    raise NumericalError(
                        f"{error}. The run is stopped in the base step after "
                        f"t = {self.time_years:.6g} yr; its last good checkpoint is kept in "
                        f"{self.run_dir / 'checkpoints'}"
                    ) from None
                if diagnostics is None:
                    # Ctrl-C during the base step: the engine is back at its start.
                    interrupted = True
                    break
                self._append_diagnostics(diagnostics)
                written += self._write_due_snapshot()
                bar.update(diagnostics)
                if stop.is_set():
                    interrupted = True
                    break
                if wallclock.monotonic() - last_checkpoint >= every:
                    self.checkpoint()
                    last_checkpoint = wallclock.monotonic()
            self.checkpoint()
        summary = RunSummary(
            time_years=self.time_years,
            base_steps=self.base_steps,
            simulated_years=self.time_years - start_years,
            wall_s=wallclock.monotonic() - start,
            snapshots_written=written,
            interrupted=interrupted,
            run_dir=self.run_dir,
        )
        self._log_event(
            f"{'interrupted' if interrupted else 'reached'} t = {self.time_years:.6g} yr after "
            f"{summary.wall_s:.1f} s ({summary.simulated_years:.6g} yr simulated)"
        )
        if interrupted:
            log.warning(
                "interrupted at %.3f yr; checkpoint written; resume with: protodisk resume %s",
                self.time_years,
                self.run_dir,
            )
        return summary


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
