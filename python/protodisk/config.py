"""Run files: TOML in, validated pydantic models out, errors that name the field.

Sections: ``[star]``, ``[disk]``, ``[[planets]]`` and ``[initial_conditions]``
build the disk; ``[physics]``, ``[numerics]`` and ``[output]`` configure the
simulation (the same models ``protodisk.Simulation`` takes from Python).
"""

from __future__ import annotations

import difflib
import math
import sys
from pathlib import Path
from typing import Annotated, Literal, TypeVar

from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator

from protodisk.errors import ConfigError
from protodisk.ic.models import Disk, Planet, Star
from protodisk.parameters import STRICT, parameter

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


class InitialConditions(BaseModel):
    """How the disk is sampled."""

    model_config = STRICT

    n_particles: int = parameter(20_000, "number of gas particles", ge=100)
    seed: int = parameter(1, "seed of the MT19937 generator", ge=0)
    toomre_q_min: float | None = parameter(
        None, "choose the disk mass so that Q(R_out) equals this; none: use disk.mass_msun", gt=0
    )


class _Section(BaseModel):
    model_config = STRICT


class Physics(_Section):
    """What is simulated: gravity, dimensionality, thermal physics, viscosity (SPEC §4–5)."""

    self_gravity: bool = parameter(True, "gas–gas gravity (star and planets always pull)")
    two_d: bool = parameter(False, "keep every particle in the plane z = 0")
    eos: Literal["isothermal-profile", "isothermal-fixed", "adiabatic", "adiabatic-capped"] = (
        parameter("isothermal-profile", "equation of state (SPEC §5)")
    )
    temperature_table: list[Annotated[tuple[float, float], Field(strict=False)]] | None = parameter(
        None,
        "(R in AU, T in K) pairs of the temperature profile; none: the disk model's T(R)",
        engine=False,
    )
    mu: float | None = parameter(
        None, "mean molecular weight; none: the disk's", engine=False, gt=0
    )
    gamma: float = parameter(5.0 / 3.0, "adiabatic index γ", gt=1)
    temperature_max_k: float | None = parameter(
        None, "temperature cap of adiabatic-capped", "K", gt=0
    )
    cooling: Literal["none", "constant", "beta"] = parameter("none", "cooling law (SPEC §5)")
    cooling_time_years: float | None = parameter(
        None, "cooling time of constant cooling", "yr", gt=0
    )
    cooling_beta: float | None = parameter(None, "β of β cooling: τ_cool = β/Ω", gt=0)
    cooling_floor: bool = parameter(False, "never cool below the profile temperature")
    alpha: float = parameter(1.0, "linear artificial viscosity α", ge=0)
    beta: float = parameter(2.0, "quadratic artificial viscosity β", ge=0)
    viscosity_eta: float = parameter(
        0.1, "η_visc of μ_ab = h v·r/(r² + η_visc² h²): keeps μ finite as r → 0", ge=0
    )
    balsara: bool = parameter(True, "Balsara switch on the viscosity")
    n_neighbours: int = parameter(32, "neighbours within 2h (itself not counted)", ge=2)

    @model_validator(mode="after")
    def _parameters_of_the_choice(self) -> Physics:
        if self.eos == "adiabatic-capped" and self.temperature_max_k is None:
            raise ValueError("eos = 'adiabatic-capped' needs temperature_max_k")
        if self.cooling == "constant" and self.cooling_time_years is None:
            raise ValueError("cooling = 'constant' needs cooling_time_years")
        if self.cooling == "beta" and self.cooling_beta is None:
            raise ValueError("cooling = 'beta' needs cooling_beta")
        if self.cooling != "none" and not self.eos.startswith("adiabatic"):
            raise ValueError(f"cooling = {self.cooling!r} needs an adiabatic eos, not {self.eos!r}")
        if self.temperature_table is not None:
            radii = [r for r, _ in self.temperature_table]
            if len(radii) < 1 or any(b <= a for a, b in zip(radii, radii[1:], strict=False)):
                raise ValueError("temperature_table: radii must increase strictly")
            if any(not (t > 0 and math.isfinite(t)) for _, t in self.temperature_table):
                raise ValueError("temperature_table: temperatures must be finite and > 0")
        return self


class Numerics(_Section):
    """How it is integrated (SPEC §3, §6)."""

    theta: float = parameter(0.7, "opening angle θ of the gravity tree", gt=0, le=1.5)
    eta_accel: float = parameter(
        0.1, "acceleration criterion η_accel: dt ≤ η_accel sqrt(ε/|a|)", gt=0
    )
    eta_courant: float = parameter(0.4, "Courant factor η_courant", gt=0)
    base_step_years: float = parameter(
        16.0 / (2.0 * math.pi), "base step Δ_0 (16 code units)", "yr", gt=0
    )
    max_rung: int = parameter(20, "deepest rung: steps of Δ_0/2^max_rung", ge=0, le=30)
    rebuild_fraction: float = parameter(
        0.25, "rebuild the tree when this fraction of the gas is active", ge=0, le=1
    )

    @model_validator(mode="before")
    @classmethod
    def _former_names(cls, data: object) -> object:
        # `eta` was the name of eta_accel (accepted as an alias, never both).
        if isinstance(data, dict) and "eta" in data and "eta_accel" not in data:
            data = {("eta_accel" if key == "eta" else key): value for key, value in data.items()}
        return data


class Output(_Section):
    """What is written, and how often."""

    run_dir: str = parameter("run", "run directory", min_length=1)
    snapshot_every_years: float = parameter(
        2.55, "snapshot interval, at least numerics.base_step_years", "yr", gt=0
    )
    torque_every_years: float | None = parameter(
        None,
        "interval of the torques on each planet (SPEC §8.10) written during the run to "
        "analysis/torque_planet{N}.csv, at least numerics.base_step_years; none: not written",
        "yr",
        gt=0,
    )
    checkpoint_every_minutes: float = parameter(
        30.0, "checkpoint interval (wall clock)", "min", gt=0
    )
    walltime: str | None = parameter(
        None,
        "wall-time budget HH:MM:SS: checkpoint and exit 75 before it is spent; none: no budget",
        pattern=r"^[0-9]+:[0-5][0-9]:[0-5][0-9]$",
    )
    progress_every_seconds: float = parameter(
        60.0, "interval of the plain progress lines without a terminal", "s", gt=0
    )

    @field_validator("walltime")
    @classmethod
    def _a_budget(cls, walltime: str | None) -> str | None:
        if walltime is not None and all(int(part) == 0 for part in walltime.split(":")):
            raise ValueError("expected a budget > 0 (HH:MM:SS)")
        return walltime


def check_output_intervals(numerics: Numerics, output: Output) -> None:
    """Refuses an output interval shorter than the base step: snapshots and torque
    rows are written between base steps, where every particle is synchronised, so
    a shorter interval would silently give one per base step."""
    for name in ("snapshot_every_years", "torque_every_years"):
        every = getattr(output, name)
        if every is not None and every < numerics.base_step_years:
            raise ValueError(
                f"output.{name} = {every:g} yr is shorter than numerics.base_step_years = "
                f"{numerics.base_step_years:.6g} yr (expected at least the base step: it is "
                "written between base steps, where every particle is synchronised; shorten "
                "the base step for a finer cadence)"
            )


class SimulationConfig(_Section):
    """Everything a Simulation needs besides its particles."""

    physics: Physics = Physics()
    numerics: Numerics = Numerics()
    output: Output = Output()

    @model_validator(mode="after")
    def _intervals_of_whole_base_steps(self) -> SimulationConfig:
        check_output_intervals(self.numerics, self.output)
        return self


class RunFile(BaseModel):
    """A whole run file."""

    model_config = STRICT

    star: Star = Star()
    disk: Disk = Disk()
    planets: list[Planet] = [Planet()]
    initial_conditions: InitialConditions = InitialConditions()
    physics: Physics = Physics()
    numerics: Numerics = Numerics()
    output: Output = Output()
    t_end_years: float = parameter(326.0, "simulated time to reach", "yr", gt=0)

    @model_validator(mode="after")
    def _an_equilibrium_disk(self) -> RunFile:
        from protodisk.ic.disk import check_equilibrium

        check_equilibrium(self.star, self.disk, self.initial_conditions.toomre_q_min)
        check_output_intervals(self.numerics, self.output)
        return self

    def simulation_config(self) -> SimulationConfig:
        """The simulation's part of the run file."""
        return SimulationConfig(physics=self.physics, numerics=self.numerics, output=self.output)

    @classmethod
    def load(cls, path: str | Path) -> RunFile:
        """Reads and validates a TOML run file."""
        return load_toml(path, cls, "run file")


def fields_at(model: type[BaseModel], location: tuple) -> list[str]:
    """Valid field names of the model reached by a location (for suggestions)."""
    current: type[BaseModel] | None = model
    for part in location[:-1]:
        if current is None or isinstance(part, int):
            continue
        annotation = current.model_fields[part].annotation if part in current.model_fields else None
        args = getattr(annotation, "__args__", ())
        candidates = [annotation, *args]
        current = next(
            (c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None
        )
    return list(current.model_fields) if current else []


def closest_hint(name: str, valid: list[str]) -> str:
    """ "; did you mean 'x'?" for the valid name closest to ``name``, or ""."""
    close = difflib.get_close_matches(name, valid, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


Model = TypeVar("Model", bound=BaseModel)


def load_toml(path: str | Path, model: type[Model], kind: str) -> Model:
    """Reads a TOML file and validates it as ``model``; every failure is a
    ConfigError naming the file (``kind``: what it is, for the message)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {kind}") from None
    except UnicodeDecodeError as error:
        problem = f"{path}: not a text file (expected a {kind} in UTF-8: {error})"
        raise ConfigError(problem) from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot be read as a {kind} ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None
    try:
        return model.model_validate(data)
    except ValidationError as error:
        raise ConfigError(f"{path}: {describe(error, model)}") from None


def describe(error: ValidationError, model: type[BaseModel]) -> str:
    """One readable paragraph for a pydantic validation error."""
    parts = []
    for item in error.errors():
        location = tuple(item["loc"])
        name = ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in location)
        name = name.replace(".[", "[")
        if not location:
            parts.append(str(item.get("ctx", {}).get("error", item["msg"])))
        elif item["type"] == "extra_forbidden":
            hint = closest_hint(str(location[-1]), fields_at(model, location))
            parts.append(f"unknown key {name!r}{hint}")
        else:
            value = item.get("input")
            parts.append(f"{name} = {value!r}: {item['msg']}")
    return "; ".join(parts)
