"""Parameter suites on Dask: many runs of one base run file over axes of its fields.

A suite file (TOML) names a base run file, the axes and how they combine::

    name = "planet_mass"
    base = "standard_migration.toml"     # relative to the suite file
    combine = "grid"                     # or "zip"
    directory = "suite_planet_mass"      # relative to the suite file

    [axes]
    "planets[0].mass_mjup" = [0.25, 0.5, 1.0, 2.0]
    "initial_conditions.seed" = { start = 1, stop = 3, num = 3 }

Every run gets its own run directory (DIRECTORY/runs/NAME, the name derived
from its parameters) with checkpoints. Runs go to a Dask cluster: a
LocalCluster sized to the machine by default, or any scheduler by address
(dask-jobqueue for Slurm, PBS or HTCondor: docs/suites.md). A run already
complete is skipped; a run whose worker dies is retried by Dask and resumes
from its last checkpoint. When runs finish, their analysis is gathered into
DIRECTORY/table.parquet and table.csv, with figures of each rate against each
axis and a map of the classification.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from protodisk.config import ConfigError, RunFile, closest_hint, describe, fields_at, load_toml

log = logging.getLogger(__name__)


class Range(BaseModel):
    """Evenly spaced values from ``start`` to ``stop`` inclusive."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    start: float
    stop: float
    num: int = Field(ge=1, description="number of values")
    log: bool = Field(False, description="logarithmic spacing")

    def values(self) -> list[float]:
        if self.log:
            if self.start <= 0 or self.stop <= 0:
                raise ValueError("a logarithmic range needs start and stop > 0")
            return [float(v) for v in np.geomspace(self.start, self.stop, self.num)]
        return [float(v) for v in np.linspace(self.start, self.stop, self.num)]


class SuiteFile(BaseModel):
    """A suite: a base run file and the axes that vary it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    base: str = Field(min_length=1, description="base run file, relative to the suite file")
    combine: Literal["grid", "zip"] = "grid"
    directory: str | None = Field(None, description="suite directory; default the suite's name")
    axes: dict[str, list[Any] | Range] = Field(min_length=1)
    threads_per_run: int = Field(1, ge=1)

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

    @property
    def axes(self) -> list[str]:
        return list(self.spec.axes)


def load_suite(path: str | Path) -> Suite:
    """Reads a suite file and expands and validates every run; errors name the problem."""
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
    return Suite(spec, path, directory, runs)


def run_is_complete(run_dir: Path) -> bool:
    """True when the run reached its end time and was analysed."""
    record_path, summary = run_dir / "run.json", run_dir / "analysis" / "summary.json"
    if not (record_path.is_file() and summary.is_file()):
        return False
    import h5py

    record = json.loads(record_path.read_text())
    with h5py.File(run_dir / "checkpoints" / "checkpoint.h5", "r") as f:
        reached = float(f.attrs["time_years"])
    end = record.get("t_end_years")
    return end is not None and reached >= end - 1e-9


def execute_run(run_json: str, threads: int) -> dict:
    """Runs (or resumes, or skips) one suite run and returns its analysis row.

    Called on a Dask worker; everything it needs is in its arguments and its
    run directory, so a retry on another worker resumes from the checkpoint.
    """
    from protodisk import Simulation, ic
    from protodisk.analysis.report import analyze_run

    run = RunFile.model_validate_json(run_json)
    run_dir = Path(run.output.run_dir)
    started = time.monotonic()
    if run_is_complete(run_dir):
        status = "skipped"
    else:
        if (run_dir / "checkpoints" / "checkpoint.h5").is_file():
            simulation = Simulation.resume(run_dir, threads=threads)
            status = "resumed"
        else:
            simulation = Simulation(
                ic.from_run_file(run), run.simulation_config(), threads=threads, overwrite=True
            )
            status = "started"
        simulation.run(run.t_end_years, progress=False)
        analyze_run(run_dir)
    return {**analysis_row(run_dir), "status": status, "wall_s": time.monotonic() - started}


def analysis_row(run_dir: Path) -> dict:
    """A finished run's summary (analysis/summary.json) with Toomre Q at its planet."""
    summary = json.loads((run_dir / "analysis" / "summary.json").read_text())
    record = json.loads((run_dir / "run.json").read_text())
    q_planets = record["metadata"].get("toomre_q_planets") or [math.nan]
    return {**summary, "toomre_q_planet": q_planets[0]}


SUMMARY_COLUMNS = (
    "migration_rate_au_per_yr",
    "migration_rate_error_au_per_yr",
    "accretion_rate_msun_per_yr",
    "accretion_rate_error_msun_per_yr",
    "classification",
    "gap_opened",
    "gap_time_years",
    "final_a_au",
    "final_mass_mjup",
    "toomre_q_planet",
)


def run_suite(
    suite: Suite | str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    threads_per_run: int | None = None,
    client: Any = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Runs every run of a suite on Dask and returns (and writes) the table.

    Args:
        suite: a Suite or the path of a suite file.
        scheduler: address of a running Dask scheduler; None starts a
            LocalCluster of ``workers`` processes (default: cores / threads per run).
        threads_per_run: engine threads of each run (default: the suite's).
        client: an existing ``distributed.Client`` (e.g. on a dask-jobqueue cluster).
    """
    from distributed import Client, LocalCluster, as_completed

    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    threads = threads_per_run or suite.spec.threads_per_run
    suite.directory.mkdir(parents=True, exist_ok=True)
    cluster = None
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
    try:
        futures = {
            client.submit(
                execute_run, r.run.model_dump_json(), threads, key=f"protodisk-{r.name}", pure=False
            ): r
            for r in suite.runs
        }
        rows = []
        tracker = _SuiteProgress(len(futures), progress)
        for future in as_completed(futures):
            r = futures[future]
            result = future.result()
            rows.append({"name": r.name, **r.parameters, **result})
            # One run per worker thread: the rest wait in the scheduler's queue.
            running = sum(client.nthreads().values()) if progress else 0
            tracker.done(r.name, result["status"], running)
    finally:
        if cluster is not None:
            client.close()
            cluster.close()
    table = pd.DataFrame(rows).sort_values("name", kind="stable").reset_index(drop=True)
    write_report(suite, table)
    return table


class _SuiteProgress:
    """Runs done, running and queued with an ETA, a line per finished run."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.finished = 0
        self.start = time.monotonic()

    def done(self, name: str, status: str, running: int) -> None:
        self.finished += 1
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        eta = elapsed / self.finished * (self.total - self.finished)
        from protodisk.progress import format_duration

        left = self.total - self.finished
        print(
            f"[{self.finished}/{self.total} done] {name} {status}; {min(running, left)} running, "
            f"{left - min(running, left)} queued, ETA {format_duration(eta)}",
            file=sys.stderr,
        )


def read_table(suite: Suite | str | Path) -> pd.DataFrame:
    """The table of a suite's finished runs, gathered from their run directories."""
    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    rows = []
    for r in suite.runs:
        if run_is_complete(r.run_dir):
            rows.append(
                {"name": r.name, **r.parameters, **analysis_row(r.run_dir), "status": "done"}
            )
    return pd.DataFrame(rows)


def write_report(suite: Suite, table: pd.DataFrame) -> list[Path]:
    """Writes the table (Parquet and CSV) and the figures; returns the figure paths."""
    from protodisk import plots

    columns = ["name", *suite.axes, *SUMMARY_COLUMNS]
    table = table[[c for c in columns if c in table.columns]]
    table.to_parquet(suite.directory / "table.parquet", index=False)
    table.to_csv(suite.directory / "table.csv", index=False)
    figures = []
    for axis in suite.axes:
        if not pd.api.types.is_numeric_dtype(table[axis]) or table[axis].nunique() < 2:
            continue
        for rate, label in (
            ("migration_rate_au_per_yr", "migration rate [AU/yr]"),
            ("accretion_rate_msun_per_yr", "accretion rate [Msun/yr]"),
        ):
            target = suite.directory / f"{rate.split('_rate')[0]}_vs_{_slug(axis)}.png"
            plots.rate_against_axis_figure(table, axis, rate, label, target)
            figures.append(target)
    x, y = _map_axes(suite, table)
    if x is not None:
        target = suite.directory / "classification.png"
        plots.classification_map_figure(table, x, y, target)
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
