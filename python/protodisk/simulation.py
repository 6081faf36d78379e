"""Simulation: a simulation in memory — the engine's state of a disk, its
star and planets under a configuration. Build it from a Snapshot or a run
file, ``step()`` or ``evolve()`` it, read its particles and planets as
numpy arrays, add or remove a planet, ``save(path)`` it and
``Simulation.load(path)`` it back with the same bits. It writes nothing
unless told; a ``protodisk.run.Run`` attaches a run directory and an output
schedule (snapshots, checkpoints, diagnostics) to one.

The engine advances whole base steps, between which every particle is
synchronised: that is where the state can be read, saved or changed.
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from protodisk import atomic, units
from protodisk.config import Physics, RunFile, SimulationConfig
from protodisk.errors import (
    ConfigError,
    FormatLimitError,
    InputFileError,
    NumericalError,
    UsageError,
)
from protodisk.ic.models import Planet
from protodisk.native import engine as native
from protodisk.parameters import engine_section
from protodisk.snapshot import Snapshot
from protodisk.stopping import Stop, stop_signals

if TYPE_CHECKING:
    import h5py

__all__ = ["NumericalError", "Simulation", "StepDiagnostics"]

#: Groups of a saved state: the engine's two families.
FAMILIES = ("gas", "bodies")
#: Version of the saved-state layout (2: the configuration's digest).
CHECKPOINT_FORMAT = 2
#: Energy unit of the diagnostics: Msun AU² yr⁻² per code unit.
ENERGY_PER_CODE = units.CODE_TIME_PER_YEAR**2
#: Momentum per code unit in Msun AU yr⁻¹ (angular momentum: Msun AU² yr⁻¹).
MOMENTUM_PER_CODE = units.CODE_TIME_PER_YEAR
#: Engine particle slots are u32.
MAX_PARTICLES = 2**32 - 1
#: The bodies' fixed orbits in a saved state, after their ``fixed_orbit`` flags.
ORBIT_ARRAYS = ("orbit_radius", "orbit_angular_speed", "orbit_phase", "orbit_epoch")
#: Output fields that only steer the job: a rerun may change them (not in the digest).
JOB_STEERING_OUTPUT = ("checkpoint_every_minutes", "walltime", "progress_every_seconds")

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


@dataclass(frozen=True)
class StepDiagnostics:
    """What one base step did: conserved quantities after it (energies in
    Msun AU² yr⁻², momentum in Msun AU yr⁻¹, angular momentum in
    Msun AU² yr⁻¹), the particles on each rung, and the work it took.
    ``rung_criteria[name][r]``, r from 0 to max_rung: the rung assignments of
    the step (one per update) that put a particle on rung r, by the
    criterion of SPEC §6 that set it (``TIMESTEP_CRITERIA``)."""

    time_years: float
    kinetic: float
    potential: float
    thermal_energy: float
    momentum: tuple[float, float, float]
    angular_momentum: tuple[float, float, float]
    rung_counts: tuple[int, ...]
    profile: dict[str, float]
    rung_criteria: dict[str, tuple[int, ...]]

    @property
    def total_energy(self) -> float:
        """Kinetic + potential + thermal energy, Msun AU² yr⁻²."""
        return self.kinetic + self.potential + self.thermal_energy

    @classmethod
    def from_engine(cls, d: dict) -> StepDiagnostics:
        """From the engine's record of a base step (code units)."""
        return cls(
            time_years=units.code_to_years(d["time"]),
            kinetic=ENERGY_PER_CODE * d["kinetic"],
            potential=ENERGY_PER_CODE * d["potential"],
            thermal_energy=ENERGY_PER_CODE * d["thermal"],
            momentum=tuple(MOMENTUM_PER_CODE * p for p in d["momentum"]),
            angular_momentum=tuple(MOMENTUM_PER_CODE * j for j in d["angular_momentum"]),
            rung_counts=tuple(d["rung_counts"]),
            profile={k: d[k] for k in PROFILE_KEYS},
            rung_criteria={
                name: tuple(
                    int(d["rung_criteria"][r][c]) if r < len(d["rung_criteria"]) else 0
                    for r in range(len(d["rung_counts"]))
                )
                for c, name in enumerate(TIMESTEP_CRITERIA)
            },
        )


#: What can set a particle's rung (SPEC §6): acceleration, courant, energy,
#: base_step (none below it), neighbour_limiter, synchronisation, planets (the star).
TIMESTEP_CRITERIA: tuple[str, ...] = tuple(native.TIMESTEP_CRITERIA)

#: The work counts and wall times (s) the engine reports per base step.
PROFILE_KEYS = (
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


def config_digest(config: SimulationConfig) -> str:
    """A hash of the configuration, the job-steering fields aside."""
    dumped = config.model_dump(mode="json")
    for name in JOB_STEERING_OUTPUT:
        del dumped["output"][name]
    text = json.dumps(dumped, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _fingerprint(snapshot: Snapshot, config: SimulationConfig) -> str:
    """A hash naming a simulation: its configuration and initial particles."""
    digest = hashlib.sha256(json.dumps(config.model_dump(mode="json"), sort_keys=True).encode())
    for family in ("gas", "star", "planets"):
        for name in ("id", "mass", "pos", "vel", "softening"):
            digest.update(np.ascontiguousarray(getattr(snapshot, family)[name]).tobytes())
    digest.update(np.float64(snapshot.time).tobytes())
    return digest.hexdigest()[:16]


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
        raise ConfigError(
            "physics.temperature_table: required for the profile temperature when the snapshot "
            "does not come from the disk builder (expected a list of (R in AU, T in K) pairs)"
        )
    from protodisk.ic.disk import temperature
    from protodisk.ic.models import Disk, Star

    radius = np.geomspace(0.01, 1000.0, 400)
    return kelvin, radius, temperature(radius, Star(**star), Disk(**disk))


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


def _thermal_variable(temperature: np.ndarray, physics: Physics, kelvin: float) -> np.ndarray:
    """The engine's thermal variable: u (code units) for an adiabatic eos, else T (K)."""
    temperature = np.asarray(temperature, dtype=np.float64)
    if physics.eos.startswith("adiabatic"):
        return temperature / ((physics.gamma - 1.0) * kelvin)
    return np.ascontiguousarray(temperature)


def _engine_particles(
    snapshot: Snapshot, physics: Physics, kelvin: float, fixed_orbit: np.ndarray
) -> tuple[dict, dict]:
    """Gas (with its thermal variable) and bodies (star first, with their
    ``fixed_orbit`` flags) as the engine takes them."""
    gas = _family_arrays(snapshot.gas)
    gas["thermal"] = _thermal_variable(snapshot.gas["temperature"], physics, kelvin)
    star, planets = _family_arrays(snapshot.star), _family_arrays(snapshot.planets)
    bodies = {name: np.concatenate([star[name], planets[name]]) for name in star}
    flags = np.concatenate([np.zeros(len(star["id"]), dtype=bool), fixed_orbit])
    bodies["fixed_orbit"] = flags.astype(np.uint8)
    return gas, bodies


def engine_context(
    kelvin_per_c2: float,
    star_mass_msun: float,
    profile_radius_au: np.ndarray | None,
    profile_temperature_k: np.ndarray | None,
) -> dict:
    """What the engine takes besides the physics and numerics sections: what
    Python resolves from them and the initial snapshot, and the unit of time."""
    table = profile_radius_au is not None and profile_temperature_k is not None
    return {
        "kelvin_per_c2": kelvin_per_c2,
        "star_mass": star_mass_msun,
        "profile_radius": [float(r) for r in profile_radius_au] if table else None,
        "profile_temperature": [float(t) for t in profile_temperature_k] if table else None,
        "code_time_per_year": units.CODE_TIME_PER_YEAR,
    }


def _read_only(values: np.ndarray) -> np.ndarray:
    values.setflags(write=False)
    return values


class Simulation:
    """A disk, its star and planets under a configuration, in memory.

    ``Simulation(snapshot, config)`` evaluates the initial forces and rungs;
    ``Simulation.from_run_file(run)`` builds the run file's disk first.
    ``threads`` sets the engine's thread count (default: all cores, or
    RAYON_NUM_THREADS); results do not depend on it. Positions are in AU,
    masses in Msun, velocities in code units (AU per yr/2π), times in years
    unless a name says otherwise.
    """

    def __init__(
        self,
        snapshot: Snapshot,
        config: SimulationConfig | dict | None = None,
        threads: int | None = None,
    ) -> None:
        config = SimulationConfig.model_validate(config if config is not None else {})
        self.config = config
        self.threads = check_threads(threads)
        total = sum(snapshot.count(family) for family in ("gas", "star", "planets"))
        if total > MAX_PARTICLES:
            raise FormatLimitError(
                f"{total} particles: the engine holds at most {MAX_PARTICLES} (u32 slots)"
            )
        metadata = snapshot.metadata if isinstance(snapshot.metadata, dict) else {}
        self._kelvin, self._table_r, self._table_t = _thermal_setup(config.physics, metadata)
        self._has_star = snapshot.count("star") > 0
        self._star_mass = float(snapshot.star["mass"][0]) if self._has_star else 1.0
        self._initial_metadata = metadata
        self.fingerprint = _fingerprint(snapshot, config)
        fixed_orbit = _fixed_orbit_flags(snapshot, metadata)
        gas, bodies = _engine_particles(snapshot, config.physics, self._kelvin, fixed_orbit)
        self._engine = self._create(gas, bodies, float(snapshot.time))

    @classmethod
    def from_run_file(cls, run: RunFile | str | Path, threads: int | None = None) -> Simulation:
        """The disk, star and planets a run file (a RunFile or a TOML path) describes."""
        from protodisk import ic

        if not isinstance(run, RunFile):
            run = RunFile.load(run)
        return cls(ic.from_run_file(run), run.simulation_config(), threads=threads)

    # -- the engine -------------------------------------------------------------------------

    def _engine_parameters(self) -> tuple[dict, dict, dict]:
        """The physics and numerics sections as the engine's structs take them,
        and what Python resolves for it (the declaration is in protodisk.config)."""
        context = engine_context(self._kelvin, self._star_mass, self._table_r, self._table_t)
        physics = engine_section(self.config.physics)
        return physics, engine_section(self.config.numerics), context

    def _create(self, gas: dict, bodies: dict, time: float) -> Any:
        try:
            return native.Engine.create(
                gas, bodies, self._has_star, *self._engine_parameters(), time, threads=self.threads
            )
        except native.NumericalError as error:
            raise NumericalError(f"the initial forces: {error}") from None

    def _restore(self, state: dict, time: float, base_steps: int) -> None:
        """The engine as a saved state left it (every bit)."""
        bodies = state["bodies"]
        if "fixed_orbit" not in bodies:
            # A state from before fixed orbits: every body free.
            n = len(bodies["id"])
            bodies = {**bodies, "fixed_orbit": np.zeros(n, dtype=np.uint8)}
            bodies |= {name: np.zeros(n) for name in ORBIT_ARRAYS}
        self._engine = native.Engine.restore(
            state["gas"],
            bodies,
            self._has_star,
            *self._engine_parameters(),
            time,
            base_steps,
            threads=self.threads,
        )

    # -- state ------------------------------------------------------------------------------

    @property
    def time_years(self) -> float:
        """Simulated time in years."""
        return units.code_to_years(self._engine.time)

    @property
    def base_steps(self) -> int:
        """Base steps done since the simulation began."""
        return self._engine.base_steps

    @property
    def gas(self) -> dict[str, np.ndarray]:
        """The gas arrays (read-only, in id order): id, mass, pos, vel, softening,
        acc, potential, rung, temperature (K), h (AU), rho (Msun AU⁻³),
        pressure, sound_speed, du_dt, div_v, curl_v (code units)."""
        return {name: _read_only(values) for name, values in self._gas().items()}

    @property
    def star(self) -> dict[str, np.ndarray]:
        """The star's arrays (read-only; empty without a star)."""
        return {name: _read_only(values) for name, values in self._bodies()[0].items()}

    @property
    def planets(self) -> dict[str, np.ndarray]:
        """The planets' arrays (read-only): id, mass (Msun), pos (AU), vel, softening, …"""
        return {name: _read_only(values) for name, values in self._bodies()[1].items()}

    def _gas(self) -> dict[str, np.ndarray]:
        order = np.argsort(self._engine.array("gas", "id"), kind="stable")
        return {name: self._engine.array("gas", name)[order] for name in SNAPSHOT_GAS_FIELDS}

    def _bodies(self) -> tuple[dict, dict]:
        n_star = int(self._has_star)
        bodies = {name: self._engine.array("bodies", name) for name in SNAPSHOT_BODY_FIELDS}
        star = {name: values[:n_star] for name, values in bodies.items()}
        planets = {name: values[n_star:] for name, values in bodies.items()}
        return star, planets

    def snapshot(self) -> Snapshot:
        """The current state as a Snapshot (gas ordered by id, code units)."""
        metadata = {
            "run_fingerprint": self.fingerprint,
            "config": self.config.model_dump(mode="json"),
            "base_steps": self.base_steps,
            "initial": self._initial_metadata,
        }
        for model in ("star", "disk"):
            if model in self._initial_metadata:
                metadata[model] = self._initial_metadata[model]
        star, planets = self._bodies()
        return Snapshot(
            gas=self._gas(), star=star, planets=planets, time=self._engine.time, metadata=metadata
        )

    def state(self) -> dict:
        """Every array of the engine's state (gas in storage order), for inspection."""
        return self._engine.state()

    # -- advancing --------------------------------------------------------------------------

    def step(self, stop: Any = None, progress: Any = None) -> StepDiagnostics | None:
        """Advances one base step; returns what it did. ``stop`` (anything with
        ``is_set()``) abandons the base step when set: the state is then as
        before it, and None is returned. A particle going NaN or infinite raises
        NumericalError and leaves the Simulation at the start of that base step."""
        try:
            diagnostics = self._engine.advance(stop, progress)
        except native.NumericalError as error:
            raise NumericalError(
                f"at t = {self.time_years:.6g} yr, in base step {self.base_steps + 1}: {error}. "
                f"The Simulation is back at t = {self.time_years:.6g} yr"
            ) from None
        return None if diagnostics is None else StepDiagnostics.from_engine(diagnostics)

    def end_time_reached(self, t_end_years: float) -> float:
        """The time (yr) at which ``evolve(t_end_years)`` stops: whole base steps,
        so the first base-step boundary at or after ``t_end_years``."""
        base = self.config.numerics.base_step_years
        steps = max(0, math.ceil((t_end_years - self.time_years) / base - 1e-9))
        return self.time_years + steps * base

    def evolve(self, t_end_years: float) -> list[StepDiagnostics]:
        """Advances whole base steps until the time reaches ``t_end_years`` (the
        first base-step boundary at or past it). Ctrl-C (or SIGTERM) leaves the
        base step under way, with the state as it was before it, and returns
        the steps done so far. Returns the diagnostics of each base step."""
        t_end_years = check_end_time(t_end_years)
        base = self.config.numerics.base_step_years
        count = max(0, math.ceil((t_end_years - self.time_years) / base - 1e-9))
        done: list[StepDiagnostics] = []
        stop = Stop(None)
        with stop_signals(stop):
            for _ in range(count):
                diagnostics = self.step(stop)
                if diagnostics is None:
                    break
                done.append(diagnostics)
        return done

    # -- changing the planets ---------------------------------------------------------------

    def _recreate(self, bodies: dict) -> None:
        """A new start from the current gas with other bodies: forces and rungs anew."""
        gas = {name: self._engine.array("gas", name) for name in ("id", "mass", "softening")}
        gas |= {name: self._engine.array("gas", name) for name in ("pos", "vel", "thermal")}
        self._engine = self._create(gas, bodies, self._engine.time)

    def _current_bodies(self) -> dict:
        names = ("id", "mass", "softening", "pos", "vel", "fixed_orbit")
        return {name: self._engine.array("bodies", name) for name in names}

    def add_planet(self, planet: Planet | dict) -> int:
        """Adds a planet now, placed by its model (``protodisk.ic.Planet``:
        semi-major axis, eccentricity, inclination, phase about the star, with
        the disk model's pull when the disk came from the builder). The forces
        and rungs of every particle are evaluated anew. Returns its index."""
        from protodisk.ic.disk import disk_gravity, planet_state
        from protodisk.ic.models import Disk, Star

        planet = Planet.model_validate(planet)
        if not self._has_star:
            raise UsageError("add_planet: the simulation has no star to place the planet about")
        disk = self._initial_metadata.get("disk")
        pull = (lambda a: float(disk_gravity(np.array([a]), Disk(**disk))[0])) if disk else None
        star = Star(mass_msun=self._star_mass)
        mass, pos, vel, softening = planet_state(planet, star, pull or (lambda a: 0.0))
        bodies = self._current_bodies()
        gas_ids = self._engine.array("gas", "id")
        new_id = int(max(gas_ids.max(initial=-1), bodies["id"].max(initial=-1))) + 1
        added = {
            "id": np.array([new_id], dtype=np.int64),
            "mass": np.array([mass]),
            "softening": np.array([softening]),
            "pos": (bodies["pos"][0] + pos)[None, :],
            "vel": (bodies["vel"][0] + vel)[None, :],
            "fixed_orbit": np.array([int(planet.fixed_orbit)], dtype=np.uint8),
        }
        self._recreate({name: np.concatenate([bodies[name], added[name]]) for name in bodies})
        models = self._initial_metadata.get("planets")
        if isinstance(models, list):
            self._initial_metadata = {
                **self._initial_metadata,
                "planets": [*models, planet.model_dump()],
            }
        return len(bodies["id"]) - int(self._has_star)

    def remove_planet(self, index: int) -> None:
        """Removes planet ``index`` (0 = the first); the forces and rungs of every
        particle are evaluated anew."""
        bodies = self._current_bodies()
        count = len(bodies["id"]) - int(self._has_star)
        if not (isinstance(index, numbers.Integral) and 0 <= int(index) < count):
            raise UsageError(f"remove_planet: index {index!r} (expected 0 to {count - 1})")
        keep = np.ones(len(bodies["id"]), dtype=bool)
        keep[int(index) + int(self._has_star)] = False
        self._recreate({name: values[keep] for name, values in bodies.items()})
        models = self._initial_metadata.get("planets")
        if isinstance(models, list) and len(models) == count:
            kept = [m for k, m in enumerate(models) if k != int(index)]
            self._initial_metadata = {**self._initial_metadata, "planets": kept}

    # -- saving -----------------------------------------------------------------------------

    def record(self) -> dict:
        """What, besides the arrays, a saved state needs to be a Simulation again."""
        table = None
        if self._table_r is not None:
            pairs = zip(self._table_r, self._table_t, strict=True)
            table = [[float(r), float(t)] for r, t in pairs]
        return {
            "config": self.config.model_dump(mode="json"),
            "kelvin_per_c2": self._kelvin,
            "temperature_table": table,
            "has_star": self._has_star,
            "star_mass": self._star_mass,
            "metadata": self._initial_metadata,
            "fingerprint": self.fingerprint,
        }

    @classmethod
    def _from_record(cls, record: dict, threads: int | None) -> Simulation:
        """A Simulation without an engine yet, as ``record()`` describes it."""
        self = cls.__new__(cls)
        self.threads = check_threads(threads)
        self.config = SimulationConfig.model_validate(record["config"])
        self._kelvin = record["kelvin_per_c2"]
        table = record["temperature_table"]
        self._table_r = None if table is None else np.array([r for r, _ in table])
        self._table_t = None if table is None else np.array([t for _, t in table])
        self._has_star = record["has_star"]
        self._star_mass = record["star_mass"]
        self._initial_metadata = record["metadata"]
        self.fingerprint = record["fingerprint"]
        return self

    def write_state(self, f: h5py.File) -> None:
        """Writes every bit needed to continue into an open HDF5 file. The
        arrays are fetched from the engine and written one at a time, so the
        write needs little memory beyond the engine's own."""
        from protodisk import __version__

        f.attrs["format"] = CHECKPOINT_FORMAT
        f.attrs["code_version"] = __version__
        f.attrs["fingerprint"] = self.fingerprint
        f.attrs["config_digest"] = config_digest(self.config)
        f.attrs["simulation"] = json.dumps(self.record())
        f.attrs["time"] = self._engine.time
        f.attrs["time_years"] = self.time_years
        f.attrs["base_steps"] = self.base_steps
        for family, names in self._engine.array_names().items():
            group = f.create_group(family)
            for name in names:
                # Fletcher-32 checksums: a damaged file fails to read instead of
                # loading wrong bits.
                values = self._engine.array(family, name)
                group.create_dataset(name, data=values, fletcher32=values.size > 0)

    def save(self, path: str | Path) -> Path:
        """Saves the whole state to an HDF5 file (whole or not at all), from
        which ``Simulation.load`` continues with the same bits."""
        import h5py

        path = Path(path)
        with atomic.atomic_path(path) as temporary, h5py.File(temporary, "w") as f:
            self.write_state(f)
        return path

    @classmethod
    def load(cls, path: str | Path, threads: int | None = None) -> Simulation:
        """A Simulation as ``save`` (or a run's checkpoint) left it, every bit."""
        import h5py

        path = Path(path)
        try:
            with h5py.File(path, "r") as f:
                record = f.attrs.get("simulation")
                if record is None:
                    raise InputFileError(
                        f"{path}: holds no saved simulation (a checkpoint of an older run: "
                        "continue it with `protodisk resume` or protodisk.run.Run.resume)"
                    )
                self = cls._from_record(json.loads(record), threads)
                state = read_state(f)
                time, base_steps = float(f.attrs["time"]), int(f.attrs["base_steps"])
        except FileNotFoundError:
            raise InputFileError(f"{path}: no such file") from None
        except OSError as error:
            raise InputFileError(f"{path}: not a readable HDF5 file ({error})") from None
        self._restore(state, time, base_steps)
        return self


def read_state(f: h5py.File) -> dict:
    """The engine's arrays of a saved state, by family."""
    return {family: {name: data[()] for name, data in f[family].items()} for family in FAMILIES}
