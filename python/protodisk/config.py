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
from protodisk.ic.models import STRICT, Disk, Planet, Star

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


class InitialConditions(BaseModel):
    """How the disk is sampled."""

    model_config = STRICT

    n_particles: int = Field(20_000, ge=100, description="number of gas particles")
    seed: int = Field(1, ge=0, description="seed of the MT19937 generator")
    toomre_q_min: float | None = Field(
        None, gt=0, description="choose the disk mass so that Q(R_out) equals this"
    )


class _Section(BaseModel):
    model_config = STRICT


class Physics(_Section):
    """What is simulated: gravity, dimensionality, thermal physics, viscosity (SPEC §4–5)."""

    self_gravity: bool = Field(True, description="gas–gas gravity (star and planets always pull)")
    two_d: bool = Field(False, description="keep every particle in the plane z = 0")
    eos: Literal["isothermal-profile", "isothermal-fixed", "adiabatic", "adiabatic-capped"] = (
        "isothermal-profile"
    )
    temperature_table: list[Annotated[tuple[float, float], Field(strict=False)]] | None = Field(
        None,
        description="(R in AU, T in K) pairs of the profile; default: the disk model's T(R)",
    )
    mu: float | None = Field(None, gt=0, description="mean molecular weight; default the disk's")
    gamma: float = Field(5.0 / 3.0, gt=1, description="adiabatic index")
    temperature_max_k: float | None = Field(None, gt=0, description="cap of adiabatic-capped, K")
    cooling: Literal["none", "constant", "beta"] = "none"
    cooling_time_years: float | None = Field(None, gt=0, description="constant cooling time, yr")
    cooling_beta: float | None = Field(None, gt=0, description="τ_cool = β/Ω")
    cooling_floor: bool = Field(False, description="never cool below the profile temperature")
    alpha: float = Field(1.0, ge=0, description="linear artificial viscosity α")
    beta: float = Field(2.0, ge=0, description="quadratic artificial viscosity β")
    viscosity_eta: float = Field(0.1, ge=0, description="η of μ_ab (softens r → 0)")
    balsara: bool = Field(True, description="Balsara switch on the viscosity")
    n_neighbours: int = Field(32, ge=2, description="neighbours within 2h (itself not counted)")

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

    theta: float = Field(0.7, gt=0, le=1.5, description="opening angle of the gravity tree")
    eta: float = Field(0.1, gt=0, description="acceleration criterion dt ≤ η sqrt(ε/|a|)")
    eta_courant: float = Field(0.4, gt=0, description="Courant factor η_C")
    base_step_years: float = Field(
        16.0 / (2.0 * math.pi), gt=0, description="base step Δ_0, yr (16 code units)"
    )
    max_rung: int = Field(20, ge=0, le=30, description="deepest rung: steps Δ_0/2^max_rung")
    rebuild_fraction: float = Field(
        0.25, ge=0, le=1, description="rebuild the tree when this fraction of the gas is active"
    )


class Output(_Section):
    """What is written, and how often."""

    run_dir: str = Field("run", min_length=1, description="run directory")
    snapshot_every_years: float = Field(2.55, gt=0, description="snapshot interval, yr")
    torque_every_years: float | None = Field(
        None,
        gt=0,
        description="interval of the torques on each planet (SPEC §8.10) written during the "
        "run to analysis/torque_planet{N}.csv, yr; none: not written",
    )
    checkpoint_every_minutes: float = Field(30.0, gt=0, description="checkpoint interval, wall min")
    walltime: str | None = Field(
        None,
        pattern=r"^[0-9]+:[0-5][0-9]:[0-5][0-9]$",
        description="wall-time budget HH:MM:SS: checkpoint and exit 75 before it is spent",
    )

    @field_validator("walltime")
    @classmethod
    def _a_budget(cls, walltime: str | None) -> str | None:
        if walltime is not None and all(int(part) == 0 for part in walltime.split(":")):
            raise ValueError("expected a budget > 0 (HH:MM:SS)")
        return walltime

    progress_every_seconds: float = Field(
        60.0, gt=0, description="interval of the plain progress lines without a terminal, s"
    )


class SimulationConfig(_Section):
    """Everything a Simulation needs besides its particles."""

    physics: Physics = Physics()
    numerics: Numerics = Numerics()
    output: Output = Output()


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
    t_end_years: float = Field(326.0, gt=0, description="simulated time to reach, yr")

    @model_validator(mode="after")
    def _an_equilibrium_disk(self) -> RunFile:
        from protodisk.ic.disk import check_equilibrium

        check_equilibrium(self.star, self.disk, self.initial_conditions.toomre_q_min)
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
