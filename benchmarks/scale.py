"""Cost and peak memory against N, from the disk builder to a rendered image.

Run by hand: ``.venv/bin/python benchmarks/scale.py [--sizes 10000 100000
1000000 10000000] [--base-step-up-to 1000000]``. For each N, in a fresh
process (so that its peak resident memory is its own), on the standard disk
(SPEC §10: ``ic.disk(Star(), Disk(), [Planet()], n_particles=N, seed=1)``):

1. builds the disk;
2. makes its Simulation, which evaluates every particle's forces once
   (tree, neighbours, density, forces, all active; the snapshot is then
   dropped, the engine holding the state);
3. saves a checkpoint (``Simulation.save``, what a run's checkpoint writes);
4. renders it (``render.splatter`` of ``Simulation.snapshot()`` through the
   default face-on View, 60 AU over 500², saved as a PNG);
5. up to ``--base-step-up-to`` particles, advances one base step.

Prints and saves (``--results``, JSON, keyed by N: a new run replaces the
sizes it measures and keeps the others) each stage's wall time, the updates
per second of the full evaluation (N / its time) and of the base step (the
engine's count of active-particle updates / its wall time), the process's
resident memory after each stage and its peak (VmHWM), and the peak of
stages 1–4 (the base step's own, which holds two sets of neighbour lists,
apart) over N.
The engine's allocator (mimalloc) keeps freed pages resident, so the peak
is what the machine must hold. The load average at the start and end of
each size is recorded with it: on a shared machine the times are only as
good as it. ``--figure`` draws the costs, the rates and the bytes per
particle against N from the saved results (``--plot-only``: without
measuring).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from protodisk.atomic import write_text

REPOSITORY = Path(__file__).resolve().parent.parent
RESULTS = REPOSITORY / "benchmarks" / "results" / "scale.json"
FIGURE = REPOSITORY / "docs" / "figures" / "cost_vs_n.png"
#: The issue's bound on the 1e7 run's peak resident memory, bytes.
PEAK_BOUND = 12 * 2**30
STAGES = ("build", "full_evaluation", "checkpoint", "render", "base_step")


def memory_status() -> dict[str, int]:
    """This process's resident memory now and its peak so far (VmRSS, VmHWM), bytes."""
    status = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        name, _, value = line.partition(":")
        if name in ("VmRSS", "VmHWM"):
            status[name] = int(value.split()[0]) * 1024
    return {"resident": status["VmRSS"], "peak": status["VmHWM"]}


def measure(n: int, threads: int, base_step: bool, scratch: Path) -> dict:
    """Every stage for N particles in this process: times (s) and memory (bytes)."""
    import h5py  # noqa: F401 - imported before the start, as the interpreter's part
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401

    from protodisk import Simulation, ic, render

    record: dict = {"n": n, "threads": threads, "load_before": os.getloadavg()}
    memory = {"start": memory_status()}
    seconds = {}

    def stage(name: str, began: float) -> None:
        seconds[name] = time.perf_counter() - began
        memory[name] = memory_status()
        resident, peak = (memory[name][k] / 2**20 for k in ("resident", "peak"))
        print(
            f"  N = {n}: {name} {seconds[name]:.2f} s, resident {resident:.0f} MiB, "
            f"peak {peak:.0f} MiB",
            file=sys.stderr,
            flush=True,
        )

    began = time.perf_counter()
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=n, seed=1)
    stage("build", began)
    began = time.perf_counter()
    sim = Simulation(snap, threads=threads)
    del snap
    stage("full_evaluation", began)
    checkpoint = scratch / f"checkpoint_{n}.h5"
    began = time.perf_counter()
    sim.save(checkpoint)
    stage("checkpoint", began)
    record["checkpoint_bytes"] = checkpoint.stat().st_size
    checkpoint.unlink()
    began = time.perf_counter()
    image = render.splatter(sim.snapshot(), render.View.face_on(), threads=threads)
    image.save_png(scratch / f"disk_{n}.png")
    stage("render", began)
    if base_step:
        diagnostics = sim.step()
        seconds["base_step"] = diagnostics.profile["wall_s"]
        memory["base_step"] = memory_status()
        record["base_step_updates"] = int(diagnostics.profile["updates"])
        record["base_step_sub_steps"] = int(diagnostics.profile["sub_steps"])
        print(f"  N = {n}: base step {seconds['base_step']:.1f} s", file=sys.stderr, flush=True)
    record |= {"seconds": seconds, "memory": memory, "load_after": os.getloadavg()}
    return record


def run_size(n: int, threads: int, base_step: bool, scratch: Path) -> dict:
    """``measure`` in a fresh Python process; its record, with the peak and bytes per particle."""
    command = [sys.executable, __file__, "--child", str(n), "--threads", str(threads)]
    command += ["--scratch", str(scratch), "--base-step-up-to", str(n if base_step else 0)]
    out = subprocess.run(command, check=True, stdout=subprocess.PIPE, text=True).stdout
    record = json.loads(out)
    memory = record["memory"]
    peak = max(m["peak"] for stage, m in memory.items() if stage != "base_step")
    start = memory["start"]["resident"]
    record["peak_bytes"] = peak
    record["bytes_per_particle"] = peak / n
    record["bytes_per_particle_above_start"] = (peak - start) / n
    if base_step:
        record["peak_bytes_with_base_step"] = memory["base_step"]["peak"]
    record["full_evaluation_updates_per_s"] = n / record["seconds"]["full_evaluation"]
    if base_step:
        record["base_step_updates_per_s"] = (
            record["base_step_updates"] / record["seconds"]["base_step"]
        )
    return record


def machine() -> dict:
    """What the numbers were measured on and when."""
    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        ),
        platform.processor(),
    )
    memory_kb = int(Path("/proc/meminfo").read_text().split()[1])
    commit = subprocess.run(
        ["git", "-C", str(REPOSITORY), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_bytes": memory_kb * 1024,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="minutes"),
        "commit": commit,
    }


def print_table(records: list[dict]) -> None:
    """One line per N: stage times, rates, peak and bytes per particle."""
    print(
        "N | build s | full eval s | checkpoint s | render s | base step s | full eval "
        "updates/s | base step updates/s | peak GiB (with base step) | bytes/particle | load"
    )
    for r in records:
        s = r["seconds"]
        step = f"{s['base_step']:.1f}" if "base_step" in s else "—"
        step_rate = f"{r['base_step_updates_per_s']:.3g}" if "base_step" in s else "—"
        with_step = f" ({r['peak_bytes_with_base_step'] / 2**30:.2f})" if "base_step" in s else ""
        print(
            f"{r['n']:.0e} | {s['build']:.2f} | {s['full_evaluation']:.2f} | "
            f"{s['checkpoint']:.2f} | {s['render']:.2f} | {step} | "
            f"{r['full_evaluation_updates_per_s']:.3g} | {step_rate} | "
            f"{r['peak_bytes'] / 2**30:.2f}{with_step} | {r['bytes_per_particle']:.0f} | "
            f"{r['load_before'][0]:.1f}–{r['load_after'][0]:.1f}"
        )


def plot(records: list[dict], path: Path) -> None:
    """Seconds per stage, updates per second and bytes per particle against N."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["n"] for r in records]
    fig, (cost, rate, memory) = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    for name, style in (
        ("full_evaluation", "o-"),
        ("base_step", "s-"),
        ("build", ".--"),
        ("checkpoint", ".--"),
        ("render", ".--"),
    ):
        points = [(r["n"], r["seconds"][name]) for r in records if name in r["seconds"]]
        if points:
            cost.loglog(*zip(*points, strict=True), style, label=name.replace("_", " "))
    cost.set(xlabel="N", ylabel="wall time, s", title="cost per stage (2 threads)")
    cost.legend(fontsize=8)
    rate.semilogx(n, [r["full_evaluation_updates_per_s"] for r in records], "o-")
    steps = [(r["n"], r["base_step_updates_per_s"]) for r in records if "base_step" in r["seconds"]]
    if steps:
        rate.semilogx(*zip(*steps, strict=True), "s-")
    rate.legend(["full evaluation", "base step"][: 1 + bool(steps)], fontsize=8)
    rate.set(xlabel="N", ylabel="particle-updates / s", title="throughput", ylim=(0, None))
    memory.loglog(n, [r["bytes_per_particle"] for r in records], "o-", label="peak / N")
    memory.loglog(
        n,
        [r["bytes_per_particle_above_start"] for r in records],
        "^--",
        label="(peak − resident before the build) / N",
    )
    memory.plot([1e7], [PEAK_BOUND / 1e7], "rv", label="bound: 12 GiB at 1e7")
    memory.set(xlabel="N", ylabel="bytes per particle", title="peak resident memory")
    memory.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def load_results(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {"machine": {}, "sizes": {}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument(
        "--base-step-up-to", type=int, default=1_000_000, help="advance a base step up to this N"
    )
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--results", type=Path, default=RESULTS)
    parser.add_argument("--figure", type=Path, default=FIGURE)
    parser.add_argument("--plot-only", action="store_true", help="redraw from --results")
    parser.add_argument("--scratch", type=Path, default=None, help="where checkpoints go")
    parser.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        record = measure(args.child, args.threads, args.child <= args.base_step_up_to, args.scratch)
        print(json.dumps(record))
        return
    results = load_results(args.results)
    if not args.plot_only:
        results["machine"] = machine()
        with tempfile.TemporaryDirectory(dir=args.scratch) as scratch:
            for n in args.sizes:
                record = run_size(n, args.threads, n <= args.base_step_up_to, Path(scratch))
                record["machine"] = results["machine"]
                results["sizes"][str(n)] = record
                args.results.parent.mkdir(parents=True, exist_ok=True)
                write_text(args.results, json.dumps(results, indent=1))
    records = sorted(results["sizes"].values(), key=lambda r: r["n"])
    print_table(records)
    plot(records, args.figure)
    print(f"results: {args.results}; figure: {args.figure}")


if __name__ == "__main__":
    main()
