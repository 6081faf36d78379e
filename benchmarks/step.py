"""Throughput of the whole block-step integration on the standard disk.

Run by hand: ``.venv/bin/python benchmarks/step.py [--sizes 100000 1000000]``.
On the standard disk (SPEC §10: 0.01 Msun from 1 to 25 AU, one 1 M_Jup
planet at 5.2 AU, isothermal profile, self-gravity, θ = 0.7), seed 1, 2
threads, advances whole base steps and prints particle-updates
(active-particle force evaluations) per second, simulated years per wall
hour (over the base steps: the disk build and the first full force
evaluation excluded), the particles per rung and the time in gravity,
neighbours, hydro, tree maintenance and bookkeeping. The global-step
baseline, measured in the same run: the same particles evaluated all at once
(one full force evaluation, as a global-step code would do every sub-step),
from which the speed-up the block steps give over a global step at the
deepest occupied rung follows. For scale, the issue quotes Phantom (2
threads, sinks) at 5e4 updates/s and 107 yr per wall hour on the 1e5 disk;
those figures are quoted, not measured here. ``--eta`` sets the acceleration
criterion's η_accel (the build's default otherwise, SPEC §6's 0.1; Phantom's
C_force is 0.25), to show what that choice costs.

``--baseline-venv DIR`` measures an earlier build side by side (build it with
``benchmarks/build_baseline.sh COMMIT DIR``): the same workload runs in
subprocesses (benchmarks/step_worker.py) under the baseline's Python and
under this one's, alternated ``--repeats`` times, each build at its own
default η_accel unless ``--eta`` is given, each building the initial disk
with its own code; it prints both builds' figures and the ratio this/baseline
of simulated years per wall hour. ``--threads 1 2`` also measures this build
at each thread count (alternated the same way) and prints its speed-up from
the fewest to the most threads; the baseline runs at the most.

``--from-run RUN_DIR`` measures base steps from a copy of a run's newest
checkpoint instead of the initial disk: late in the standard run the
planet's envelope makes most of the updates, and the split of the time
differs from the initial disk's (docs/performance.md).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from step_worker import PHASES, advance, advance_from_run

PHANTOM_UPDATES_PER_S = 5e4
PHANTOM_YEARS_PER_HOUR = 107.0
WORKER = Path(__file__).with_name("step_worker.py")
REPOSITORY = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Build:
    """A protodisk build the worker runs under: its label, Python and environment."""

    label: str
    python: str
    environment: dict[str, str]


def years_per_hour(result: dict) -> float:
    """Simulated years per wall hour over the base steps advanced."""
    return result["simulated_years"] / result["step_wall_s"] * 3600.0


def spread(values: list[float], unit: str, digits: int = 1) -> str:
    """The median of the values in ``unit``, with their range when there are several."""
    median = f"{statistics.median(values):.{digits}f}{unit}"
    if len(values) == 1:
        return median
    low, high = f"{min(values):.{digits}f}", f"{max(values):.{digits}f}"
    return f"{median} (median of {len(values)}: {low}-{high})"


def describe(results: list[dict], label: str | None = None) -> None:
    """Prints one build's figures for one workload: medians over the repeats."""
    first = results[0]
    steps, wall = first["steps"], [r["step_wall_s"] for r in results]
    rates = [r["updates"] / r["step_wall_s"] for r in results]
    yph = [years_per_hour(r) for r in results]
    heading = f"N = {first['n']}, η_accel = {first['eta_accel']}"
    if label is not None:
        heading = (
            f"{label}, {first['threads']} thread(s): η_accel = {first['eta_accel']} "
            f"(numerics.{first['eta_key']})"
        )
    print(
        f"{heading}: {steps} base steps in {spread(wall, ' s', 2)} "
        f"({first['sub_steps']} sub-steps, {first['updates'] / steps:.4g} updates per base step)"
    )
    print(f"  particles per rung at the end: {first['rungs']}")
    print(
        f"  {statistics.median(rates):.3e} particle-updates/s "
        f"({statistics.median(rates) / PHANTOM_UPDATES_PER_S:.2f}× Phantom's quoted 5e4)"
    )
    print(
        f"  {spread(yph, '')} simulated yr per wall hour "
        f"({statistics.median(yph) / PHANTOM_YEARS_PER_HOUR:.2f}× Phantom's quoted 107)"
    )
    if first["start_s"] is not None:
        deepest = max(int(rung) for rung in first["rungs"])
        full_evaluation = statistics.median(r["start_s"] for r in results)
        global_step_wall = full_evaluation * 2**deepest * steps
        print(
            f"  global-step baseline, same run: the start (one full force evaluation and the "
            f"initial output) {full_evaluation:.2f} s; "
            f"a global step at rung {deepest} would take {global_step_wall:.0f} s: "
            f"block steps are {global_step_wall / statistics.median(wall):.1f}× faster"
        )
    phases = {p: statistics.median(r["phases_s"][p] for r in results) for p in PHASES}
    total = statistics.median(wall)
    print(
        "  time: " + ", ".join(f"{p} {s:.2f} s ({100 * s / total:.0f}%)" for p, s in phases.items())
    )
    built = "disk build" if first["start_s"] is not None else "copy and resume"
    print(
        f"  not in the above: {built} {statistics.median(r['disk_s'] for r in results):.2f} s; "
        f"whole run() call {spread([r['run_s'] for r in results], ' s', 2)} (output included)"
    )


def measure(n: int, args: argparse.Namespace) -> None:
    """This build alone, in this process: the figures of one run."""
    threads = args.threads[0]
    if args.from_run is not None:
        describe([advance_from_run(str(args.from_run), args.steps, threads)])
    else:
        describe([advance(n, args.steps, threads, args.eta)])


def baseline_build(venv: Path) -> Build:
    """The build in a baseline environment (``DIR/venv`` or ``DIR`` of build_baseline.sh)."""
    for root in (venv, venv / "venv"):
        python = root / "bin" / "python"
        if python.is_file():
            break
    else:
        raise SystemExit(f"--baseline-venv {venv}: no bin/python there nor in venv/")
    commit_file = python.parent.parent.parent / "COMMIT"
    commit = commit_file.read_text().strip()[:7] if commit_file.is_file() else python.parent.parent
    # Nothing of this checkout may leak into the baseline's imports.
    environment = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return Build(f"baseline {commit}", str(python), environment)


def this_build() -> Build:
    """This checkout's build, under the Python running this script."""
    head = subprocess.run(
        ["git", "-C", str(REPOSITORY), "describe", "--always", "--dirty"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return Build(f"this build {head or '?'}", sys.executable, dict(os.environ))


def run_worker(build: Build, n: int, threads: int, args: argparse.Namespace) -> dict:
    """One measurement in a subprocess under the build's Python."""
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "result.json"
        command = [build.python, str(WORKER), str(n), str(args.steps), str(threads), str(out)]
        if args.eta is not None:
            command += ["--eta", str(args.eta)]
        if args.from_run is not None:
            command += ["--from-run", str(args.from_run)]
        subprocess.run(command, env=build.environment, check=True)
        return json.loads(out.read_text())


def compare(n: int, args: argparse.Namespace) -> None:
    """Builds and thread counts alternated over the repeats, then their figures and ratios."""
    current = this_build()
    builds = [current] if args.baseline_venv is None else [baseline_build(args.baseline_venv)]
    if args.baseline_venv is not None:
        builds.append(current)
    most, fewest = max(args.threads), min(args.threads)
    results: dict[tuple[str, int], list[dict]] = {}
    for repeat in range(args.repeats):
        # Each repeat reverses the order of the last, so drifts in load hit every build alike.
        plan = [(b, most) for b in builds] + [(current, t) for t in args.threads if t != most]
        for build, threads in plan if repeat % 2 == 0 else plan[::-1]:
            result = run_worker(build, n, threads, args)
            results.setdefault((build.label, threads), []).append(result)
            print(
                f"[{repeat + 1}/{args.repeats}] {build.label}, {threads} thread(s): "
                f"{years_per_hour(result):.1f} yr/h ({result['protodisk']})",
                flush=True,
            )
    workload = "seed 1" if args.from_run is None else f"resumed from {args.from_run}"
    print(
        f"\nN = {results[(current.label, most)][0]['n']}, {workload}, {args.steps} base steps, "
        f"{args.repeats} repeats (builds alternated); years per hour over the base steps alone"
    )
    for (label, _), runs in results.items():
        describe(runs, label)
    if args.baseline_venv is not None:
        old, new = (results[(b.label, most)] for b in builds)
        if old[0]["protodisk"] == new[0]["protodisk"]:
            raise SystemExit(f"both builds imported {new[0]['protodisk']}: nothing compared")
        same_start = {r["initial_hash"] for r in old} == {r["initial_hash"] for r in new}
        print(
            f"initial {'disks' if args.from_run is None else 'states'}: "
            f"{'identical' if same_start else 'DIFFERENT'} "
            f"(sha256 of ids, masses, positions, velocities, softenings: baseline "
            f"{old[0]['initial_hash']}, this build {new[0]['initial_hash']})"
        )
        same_end = {r["final_hash"] for r in old} == {r["final_hash"] for r in new}
        print(
            "states after the base steps: "
            + ("identical (same bits)" if same_end else "different (expected if η_accel differs)")
        )
        ratios = [years_per_hour(b) / years_per_hour(a) for a, b in zip(old, new, strict=True)]
        print(
            f"RATIO this/baseline of simulated yr per wall hour ({most} threads): "
            f"min {min(ratios):.3f}, median {statistics.median(ratios):.3f} "
            f"(pairs: {', '.join(f'{r:.3f}' for r in ratios)})"
        )
    if fewest != most:
        slow, fast = results[(current.label, fewest)], results[(current.label, most)]
        scaling = [years_per_hour(b) / years_per_hour(a) for a, b in zip(slow, fast, strict=True)]
        print(
            f"thread scaling of this build, {fewest} → {most} threads: "
            f"min {min(scaling):.2f}×, median {statistics.median(scaling):.2f}× "
            f"(repeats: {', '.join(f'{s:.2f}' for s in scaling)})"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000])
    parser.add_argument("--steps", type=int, default=1, help="base steps per size")
    parser.add_argument(
        "--threads",
        type=int,
        nargs="+",
        default=[2],
        help="thread counts; several: this build's speed-up from the fewest to the most",
    )
    parser.add_argument(
        "--eta",
        type=float,
        default=None,
        help="η_accel for every build (default: each build's own; Phantom's C_force is 0.25)",
    )
    parser.add_argument(
        "--baseline-venv",
        type=Path,
        default=None,
        help="environment of an earlier build (benchmarks/build_baseline.sh) to compare with",
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=2,
        help="alternations of the builds and thread counts (with a baseline or several threads)",
    )
    parser.add_argument(
        "--from-run",
        type=Path,
        default=None,
        help="resume a copy of this run directory's newest checkpoint instead of building a "
        "disk (a late state: a planet's envelope, a gap); --sizes and --eta do not apply",
    )
    args = parser.parse_args()
    if args.from_run is not None and args.eta is not None:
        parser.error("--eta does not apply to --from-run (the run's own numerics are resumed)")
    for n in args.sizes if args.from_run is None else [0]:
        if args.baseline_venv is None and len(args.threads) == 1:
            measure(n, args)
        else:
            compare(n, args)


if __name__ == "__main__":
    main()
