"""One measurement of benchmarks/step.py, under whichever protodisk this Python imports.

``python benchmarks/step_worker.py N STEPS THREADS OUT.json [--eta ETA]`` builds
the standard disk (SPEC §10) of N particles with seed 1 using that build's own
disk builder, starts a run (the first full force evaluation), advances STEPS
whole base steps and writes what it measured to OUT.json. step.py runs it
under this build's Python and under a baseline's (``--baseline-venv``), so it
works on both APIs: today's ``protodisk.Run`` with ``numerics.eta_accel`` and
the former ``protodisk.Simulation`` (5fe4c86 and earlier) with
``numerics.eta``. Without ``--eta`` each build runs at its own default η.

``--from-run RUN_DIR`` (N ignored) resumes a copy of that run's newest
checkpoint instead, for the state a run reaches late (a planet's envelope,
a gap) that no initial disk has; it needs a build with ``Run.resume`` and
that reads the run's checkpoint. ``disk_s`` is then the copy and the resume.

Wall times: ``disk_s`` builds the initial disk; ``start_s`` starts the run
(the first full force evaluation, with the initial snapshot and checkpoint);
``step_wall_s`` is the sum of the diagnostics' ``wall_s`` over the base steps
(the engine's own time for them, what the years per hour are taken over);
``run_s`` is the whole ``run()`` call, the diagnostics and the final
checkpoint written included.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import tempfile
import time

import numpy as np

import protodisk
from protodisk import ic
from protodisk.config import SimulationConfig

#: Phases of a base step with their own diagnostics column ``{phase}_s``.
PHASES = ("gravity", "neighbours", "hydro", "tree", "bookkeeping")
#: Particle arrays hashed to tell whether two builds start from (or reach) the same state.
HASHED_FIELDS = ("id", "mass", "pos", "vel", "softening")


def state_hash(snapshot: protodisk.Snapshot) -> str:
    """sha256 (16 hex digits) of the ids, masses, positions, velocities and softenings
    of every family, gas ordered by id, and of the time."""
    digest = hashlib.sha256()
    for family in ("gas", "star", "planets"):
        arrays = getattr(snapshot, family)
        order = np.argsort(arrays["id"], kind="stable")
        for name in HASHED_FIELDS:
            values = np.ascontiguousarray(np.asarray(arrays[name], dtype=np.float64)[order])
            digest.update(values.tobytes())
    digest.update(np.float64(snapshot.time).tobytes())
    return digest.hexdigest()[:16]


def eta_key(config: SimulationConfig) -> str:
    """The name the build gives the acceleration criterion's η in ``[numerics]``."""
    return "eta_accel" if hasattr(config.numerics, "eta_accel") else "eta"


def start_run(
    snapshot: protodisk.Snapshot, config: SimulationConfig, threads: int
) -> protodisk.Run | protodisk.Simulation:
    """A new run: ``Run.start`` where the build has it, else the former ``Simulation``."""
    run_class = getattr(protodisk, "Run", None)
    if run_class is not None:
        return run_class.start(snapshot, config, threads=threads)
    return protodisk.Simulation(snapshot, config, threads=threads)


def advance(n: int, steps: int, threads: int, eta: float | None) -> dict:
    """Builds the disk, starts the run, advances ``steps`` base steps: the measurement."""
    begin = time.perf_counter()
    snapshot = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=n, seed=1)
    disk_s = time.perf_counter() - begin
    with tempfile.TemporaryDirectory() as run_dir:
        config = SimulationConfig.model_validate({"output": {"run_dir": run_dir}})
        key = eta_key(config)
        if eta is not None:
            config = SimulationConfig.model_validate(
                {"output": {"run_dir": run_dir}, "numerics": {key: eta}}
            )
        begin = time.perf_counter()
        run = start_run(snapshot, config, threads)
        start_s = time.perf_counter() - begin
        begin = time.perf_counter()
        summary = run.run(t_end_years=steps * config.numerics.base_step_years, progress=False)
        run_s = time.perf_counter() - begin
        table = run.diagnostics()
        final_hash = state_hash(run.snapshot())
        if hasattr(run, "close"):
            run.close()
    if len(table) != steps:
        raise RuntimeError(f"{len(table)} diagnostics rows for {steps} base steps")
    timings = {"disk_s": disk_s, "start_s": start_s, "run_s": run_s}
    return measurement(snapshot, config, table, summary, final_hash, threads, timings)


def advance_from_run(run_dir: str, steps: int, threads: int) -> dict:
    """Resumes a copy of ``run_dir`` (its newest checkpoint, without its snapshots
    and analysis) and advances ``steps`` base steps: the measurement of a run's
    later state, such as a planet's envelope, that no initial disk has."""
    with tempfile.TemporaryDirectory() as scratch:
        copy = os.path.join(scratch, "run")
        begin = time.perf_counter()
        shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("snapshots", "analysis"))
        run = protodisk.Run.resume(copy, threads=threads)
        disk_s = time.perf_counter() - begin
        initial, config, resumed_at = run.snapshot(), run.config, run.time_years
        begin = time.perf_counter()
        # Half a step short of the last: the run ends on the first base step past it.
        t_end = resumed_at + (steps - 0.5) * config.numerics.base_step_years
        summary = run.run(t_end_years=t_end, progress=False)
        run_s = time.perf_counter() - begin
        table = run.diagnostics()
        table = table[table["time_years"] > resumed_at]
        final_hash = state_hash(run.snapshot())
        run.close()
    if len(table) != steps:
        raise RuntimeError(f"{len(table)} diagnostics rows for {steps} base steps")
    timings = {"disk_s": disk_s, "start_s": None, "run_s": run_s}
    return measurement(initial, config, table, summary, final_hash, threads, timings)


def measurement(
    initial: protodisk.Snapshot,
    config: SimulationConfig,
    table,
    summary,
    final_hash: str,
    threads: int,
    timings: dict[str, float | None],
) -> dict:
    """What one measurement reports, from the run's diagnostics of its base steps;
    ``timings`` holds ``disk_s``, ``start_s`` (None for a resumed run) and ``run_s``."""
    key = eta_key(config)
    rungs = table[[c for c in table.columns if c.startswith("n_rung_")]].iloc[-1]
    return {
        "protodisk": protodisk.__file__,
        "n": len(initial.gas["id"]),
        "steps": len(table),
        "threads": threads,
        "eta_key": key,
        "eta_accel": getattr(config.numerics, key),
        "initial_hash": state_hash(initial),
        "final_hash": final_hash,
        **timings,
        "step_wall_s": float(table["wall_s"].sum()),
        "simulated_years": float(summary.simulated_years),
        "updates": int(table["updates"].sum()),
        "sub_steps": int(table["sub_steps"].sum()),
        "phases_s": {phase: float(table[f"{phase}_s"].sum()) for phase in PHASES},
        "rungs": {c.removeprefix("n_rung_"): int(v) for c, v in rungs.items() if v > 0},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", type=int, help="gas particles")
    parser.add_argument("steps", type=int, help="whole base steps")
    parser.add_argument("threads", type=int)
    parser.add_argument("out", help="JSON file written with the measurement")
    parser.add_argument("--eta", type=float, default=None, help="η_accel (default: the build's)")
    parser.add_argument("--from-run", default=None, help="a run directory to resume instead")
    args = parser.parse_args()
    if args.from_run is not None:
        result = advance_from_run(args.from_run, args.steps, args.threads)
    else:
        result = advance(args.n, args.steps, args.threads, args.eta)
    # Whole or not at all, without protodisk.atomic (older builds may lack it).
    partial = f"{args.out}.partial"
    with open(partial, "w") as f:
        json.dump(result, f)
    os.replace(partial, args.out)


if __name__ == "__main__":
    main()
