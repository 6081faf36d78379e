"""Suite files: a base run file and the axes that vary it, expanded into runs.

A suite file (TOML) names a base run file, the axes and how they combine::

    name = "planet_mass"
    base = "standard_migration.toml"     # relative to the suite file
    combine = "grid"                     # or "zip"
    directory = "suite_planet_mass"      # relative to the suite file
    reuse = ["seeds.toml"]               # suites whose finished runs are copied

    [axes]
    "planets[0].mass_mjup" = [0.25, 0.5, 1.0, 2.0]
    "initial_conditions.seed" = { start = 1, stop = 3, num = 3 }

Every run gets its own run directory, DIRECTORY/runs/NAME, the name derived
from its parameters. ``load_suite`` validates every run before any is made;
``protodisk.sweep`` runs them.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from protodisk.config import ConfigError, RunFile, closest_hint, describe, fields_at, load_toml


class Range(BaseModel):
    """Evenly spaced values from ``start`` to ``stop`` inclusive."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    start: int | float
    stop: int | float
    num: int = Field(ge=1, description="number of values")
    log: bool = Field(False, description="logarithmic spacing")

    def values(self) -> list[float] | list[int]:
        """The values; whole numbers (ints) when start and stop are integers and the
        linear spacing is whole (a range of seeds or particle counts)."""
        if self.log:
            if self.start <= 0 or self.stop <= 0:
                raise ValueError("a logarithmic range needs start and stop > 0")
            return [float(v) for v in np.geomspace(self.start, self.stop, self.num)]
        values = np.linspace(self.start, self.stop, self.num)
        integral = isinstance(self.start, int) and isinstance(self.stop, int)
        if integral and np.all(values == np.round(values)):
            return [int(v) for v in np.round(values)]
        return [float(v) for v in values]


class SuiteFile(BaseModel):
    """A suite: a base run file and the axes that vary it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    base: str = Field(min_length=1, description="base run file, relative to the suite file")
    combine: Literal["grid", "zip"] = "grid"
    directory: str | None = Field(None, description="suite directory; default the suite's name")
    axes: dict[str, list[Any] | Range] = Field(min_length=1)
    threads_per_run: int = Field(1, ge=1)
    reuse: list[str] = Field(
        [],
        description=(
            "suite files (relative to this one) whose finished runs are copied, not run "
            "again, where one was made from the same run file"
        ),
    )

    @field_validator("axes")
    @classmethod
    def _axes_have_values(cls, axes: dict[str, list[Any] | Range]) -> dict[str, list[Any] | Range]:
        for path, values in axes.items():
            if isinstance(values, list) and not values:
                raise ValueError(f"axis {path!r} is empty (expected at least one value)")
        return axes


_STEP = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


def parse_path(path: str) -> list[str | int]:
    """``planets[0].mass_mjup`` → ``["planets", 0, "mass_mjup"]``."""
    steps: list[str | int] = []
    for part in path.split("."):
        match = _STEP.match(part)
        if match is None:
            raise ValueError(f"axis {path!r}: {part!r} is not a field name (or name[index])")
        steps.append(match.group(1))
        if match.group(2) is not None:
            steps.append(int(match.group(2)))
    return steps


def _check_path(path: str) -> None:
    """Fails unless the path names a field of a run file."""
    steps = parse_path(path)
    for position, step in enumerate(steps):
        if isinstance(step, int):
            continue
        valid = fields_at(RunFile, tuple(steps[: position + 1]))
        if step not in valid:
            raise ValueError(f"axis {path!r}: unknown field {step!r}{closest_hint(step, valid)}")


def _set(data: dict, steps: list[str | int], value: Any, path: str) -> None:
    node: Any = data
    for position, step in enumerate(steps[:-1]):
        following = steps[position + 1]
        if isinstance(step, int):
            if step >= len(node):
                raise ValueError(f"axis {path!r}: index {step} beyond the {len(node)} entries")
            node = node[step]
        else:
            node = node.setdefault(step, [] if isinstance(following, int) else {})
    last = steps[-1]
    if isinstance(last, int):
        if last >= len(node):
            raise ValueError(f"axis {path!r}: index {last} beyond the {len(node)} entries")
    node[last] = value


def _label(value: Any) -> str:
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "_", text)


@dataclass(frozen=True)
class SuiteRun:
    """One run of a suite: its name, parameters, run file and directory."""

    name: str
    parameters: dict[str, Any]
    run: RunFile
    run_dir: Path


@dataclass(frozen=True)
class Suite:
    """A loaded, validated suite."""

    spec: SuiteFile
    path: Path
    directory: Path
    runs: list[SuiteRun]
    #: The suites (``spec.reuse``) whose finished runs this one copies (``reuse_twins``).
    reused_suites: list[Suite]

    @property
    def axes(self) -> list[str]:
        return list(self.spec.axes)


def load_suite(path: str | Path, load_reused: bool = True) -> Suite:
    """Reads a suite file and expands and validates every run, and those of the
    suites it reuses (``load_reused``; their own ``reuse`` not read); errors
    name the problem."""
    path = Path(path)
    spec = load_toml(path, SuiteFile, "suite file")
    base_path = (path.parent / spec.base).resolve()
    base = RunFile.load(base_path)
    columns = {}
    for axis, values in spec.axes.items():
        try:
            _check_path(axis)
            columns[axis] = values.values() if isinstance(values, Range) else list(values)
        except ValueError as error:
            raise ConfigError(f"{path}: {error}") from None
    if spec.combine == "zip":
        lengths = {axis: len(v) for axis, v in columns.items()}
        if len(set(lengths.values())) > 1:
            raise ConfigError(f"{path}: combine = 'zip' needs axes of equal lengths, got {lengths}")
        combos = list(zip(*columns.values(), strict=True))
    else:
        combos = list(itertools.product(*columns.values()))
    directory = (path.parent / (spec.directory or spec.name)).resolve()
    leaves = [parse_path(a)[-1] for a in columns]
    short = len(set(leaves)) == len(leaves)
    runs = []
    for combo in combos:
        parameters = dict(zip(columns, combo, strict=True))
        name = "_".join(
            f"{leaf if short else re.sub(r'[^A-Za-z0-9]', '', axis)}-{_label(v)}"
            for leaf, axis, v in zip(leaves, columns, combo, strict=True)
        )
        data = base.model_dump(mode="json")
        for axis, value in parameters.items():
            try:
                _set(data, parse_path(axis), value, axis)
            except ValueError as error:
                raise ConfigError(f"{path}: {error}") from None
        run_dir = directory / "runs" / name
        data["output"]["run_dir"] = str(run_dir)
        try:
            run = RunFile.model_validate(data)
        except ValidationError as error:
            raise ConfigError(f"{path}: run {name}: {describe(error, RunFile)}") from None
        runs.append(SuiteRun(name, parameters, run, run_dir))
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        raise ConfigError(f"{path}: axes give repeated runs: {sorted(names)}")
    reused = []
    for other in (path.parent / name for name in spec.reuse if load_reused):
        if not other.is_file():
            raise ConfigError(f"{path}: reuse: {other.resolve()}: no such suite file")
        if other.resolve() == path.resolve():
            raise ConfigError(f"{path}: reuse: {other} is this suite itself")
        reused.append(load_suite(other, load_reused=False))
    return Suite(spec, path, directory, runs, reused)


def run_is_complete(run_dir: Path, t_end_years: float | None = None) -> bool:
    """True when the run reached its end time (``t_end_years``, or the one it
    was last given) and was analysed (analysis/summary.json)."""
    from protodisk.run_directory import RunDirectory

    directory = RunDirectory(run_dir)
    if not (directory.is_finished() and (Path(run_dir) / "analysis" / "summary.json").is_file()):
        return False
    if t_end_years is None:
        return True
    reached = directory.newest_checkpoint_time()
    return reached is not None and reached >= t_end_years - 1e-9


def already_done(run: RunFile, run_dir: Path) -> bool:
    """Finished to this run file's end time, analysed, and made from this run file
    (physics, numerics, initial conditions): nothing to compute or to lock."""
    from protodisk.errors import RunDirectoryError
    from protodisk.run_directory import RunDirectory, changed_fields

    if not run_is_complete(run_dir, run.t_end_years):
        return False
    try:
        origin = RunDirectory(run_dir).read_record().get("origin") or {}
    except RunDirectoryError:
        return False
    before = origin.get("run_file")
    return before is not None and not changed_fields(before, run.model_dump(mode="json"))
