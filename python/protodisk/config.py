"""Run files: TOML in, validated pydantic models out, errors that name the field.

Sections so far: ``[star]``, ``[disk]``, ``[[planets]]`` and
``[initial_conditions]``; physics, numerics and output join them with the
simulation.
"""

from __future__ import annotations

import difflib
import sys
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from protodisk.ic.models import Disk, Planet, Star

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


class ConfigError(ValueError):
    """A run file that cannot be used; the message names the file and the field."""


class InitialConditions(BaseModel):
    """How the disk is sampled."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    n_particles: int = Field(20_000, ge=100, description="number of gas particles")
    seed: int = Field(1, ge=0, description="seed of the MT19937 generator")
    toomre_q_min: float | None = Field(
        None, gt=0, description="choose the disk mass so that Q(R_out) equals this"
    )


class RunFile(BaseModel):
    """A whole run file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    star: Star = Star()
    disk: Disk = Disk()
    planets: list[Planet] = [Planet()]
    initial_conditions: InitialConditions = InitialConditions()

    @classmethod
    def load(cls, path: str | Path) -> RunFile:
        """Reads and validates a TOML run file."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such run file") from None
        except tomllib.TOMLDecodeError as error:
            raise ConfigError(f"{path}: not valid TOML ({error})") from None
        try:
            return cls.model_validate(data)
        except ValidationError as error:
            raise ConfigError(f"{path}: {describe(error, cls)}") from None


def _fields_at(model: type[BaseModel], location: tuple) -> list[str]:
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


def describe(error: ValidationError, model: type[BaseModel]) -> str:
    """One readable paragraph for a pydantic validation error."""
    parts = []
    for item in error.errors():
        location = tuple(item["loc"])
        name = ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in location)
        name = name.replace(".[", "[")
        if item["type"] == "extra_forbidden":
            close = difflib.get_close_matches(str(location[-1]), _fields_at(model, location), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            parts.append(f"unknown key {name!r}{hint}")
        else:
            value = item.get("input")
            parts.append(f"{name} = {value!r}: {item['msg']}")
    return "; ".join(parts)
