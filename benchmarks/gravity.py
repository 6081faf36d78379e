"""Tree gravity against direct summation and pytreegrav on the standard disk.

Run by hand (``.venv/bin/python benchmarks/gravity.py``; pytreegrav from
``pip install pytreegrav``). For N = 1e4, 1e5, 1e6 on the disk of SPEC §10
(disk self-gravity only, no star), with every code warmed up first and
each tree timed as the best of ``--repeats`` calls, prints the time and
the relative acceleration errors of protodisk's tree, of direct
summation, of the thesis code's tree that SPEC §3 asks to match (its
model in ``tests/reference_tree.py``, accuracy only, on the particles of a
sample of its buckets, up to 1e5), and of pytreegrav's quadrupole tree at
the same θ, and the ratios of times measured in the same run. pytreegrav also runs at the
smaller θ of ``--pytreegrav-thetas``, for a comparison at equal accuracy
(the two codes define θ differently). The reference is direct summation up
to 1e5 and protodisk's tree at θ = 0.2 (errors ~1e-7) at 1e6. Last, the
tree's time per particle on a uniform ball of each N (a shape that does not
change with resolution, unlike the thin disk), against N log N.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from protodisk import gravity
from protodisk.gravity import relative_errors
from protodisk.gravity import standard_disk_point_masses as standard_disk

# The model of SPEC §3's reference tree lives beside the tests that use it.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import reference_tree  # noqa: E402


def timed(function, *args, repeats: int = 1, **kwargs):
    """The result of the last call and the shortest wall time of `repeats` calls."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        result = function(*args, **kwargs)
        best = min(best, time.perf_counter() - start)
    return result, best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--theta", type=float, default=0.7)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--pytreegrav-thetas", type=float, nargs="*", default=[0.5, 0.4])
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="tree timings are the best of this many calls (the machine's speed drifts)",
    )
    parser.add_argument(
        "--reference-buckets",
        type=int,
        default=200,
        help="buckets of the thesis code's tree (tests/reference_tree.py) whose particles'"
        " errors are measured, up to N = 1e5 (0: none)",
    )
    args = parser.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", str(args.threads))
    try:
        import pytreegrav
    except ImportError:
        pytreegrav = None
        print("pytreegrav not installed: its column is left out")

    warm = standard_disk(2000)
    gravity.accelerations(*warm, threads=args.threads)
    if pytreegrav is not None:
        pytreegrav.Accel(
            warm[0],
            warm[1],
            2 * warm[2],
            theta=args.theta,
            quadrupole=True,
            parallel=True,
            method="tree",
        )

    header = f"{'N':>9} {'code':<22} {'time [s]':>9} {'median err':>11} {'p99 err':>9}"
    print(f"threads = {args.threads}, theta = {args.theta}")
    print(header)
    for n in args.sizes:
        pos, mass, softening = standard_disk(n)
        if n <= 100_000:
            (reference, _), direct_s = timed(
                gravity.accelerations, pos, mass, softening, method="direct", threads=args.threads
            )
            label = "direct"
        else:
            (reference, _), direct_s = timed(
                gravity.accelerations, pos, mass, softening, theta=0.2, threads=args.threads
            )
            label = "tree θ=0.2 (reference)"
        print(f"{n:>9} {label:<22} {direct_s:>9.3f} {'-':>11} {'-':>9}")
        (acc, _), tree_s = timed(
            gravity.accelerations,
            pos,
            mass,
            softening,
            theta=args.theta,
            threads=args.threads,
            repeats=args.repeats,
        )
        errors = relative_errors(acc, reference)
        print(
            f"{n:>9} {'protodisk tree':<22} {tree_s:>9.3f} {np.median(errors):>11.2e} "
            f"{np.percentile(errors, 99):>9.2e}"
        )
        if n <= 100_000 and args.reference_buckets > 0:
            theirs, targets = reference_tree.accelerations(
                pos, mass, softening, args.theta, reference, args.reference_buckets
            )
            their_errors = relative_errors(theirs, reference[targets])
            print(
                f"{n:>9} {'thesis tree (SPEC §3)':<22} {'-':>9} "
                f"{np.median(their_errors):>11.2e} {np.percentile(their_errors, 99):>9.2e}"
                f"  (on {len(targets)} particles; protodisk there: "
                f"{np.median(errors[targets]):.2e}, {np.percentile(errors[targets], 99):.2e})"
            )
        if pytreegrav is not None:
            # pytreegrav's softening is the kernel's support radius, 2ε.
            ptg, ptg_s = timed(
                pytreegrav.Accel,
                pos,
                mass,
                2 * softening,
                theta=args.theta,
                quadrupole=True,
                parallel=True,
                method="tree",
                repeats=args.repeats,
            )
            ptg_errors = relative_errors(ptg, reference)
            print(
                f"{n:>9} {'pytreegrav quadrupole':<22} {ptg_s:>9.3f} "
                f"{np.median(ptg_errors):>11.2e} {np.percentile(ptg_errors, 99):>9.2e}"
            )
            print(f"{n:>9} ratio pytreegrav / protodisk time: {ptg_s / tree_s:.2f}")
            for theta in args.pytreegrav_thetas:
                ptg, ptg_s = timed(
                    pytreegrav.Accel,
                    pos,
                    mass,
                    2 * softening,
                    theta=theta,
                    quadrupole=True,
                    parallel=True,
                    method="tree",
                    repeats=args.repeats,
                )
                ptg_errors = relative_errors(ptg, reference)
                label = f"pytreegrav θ={theta}"
                print(
                    f"{n:>9} {label:<22} {ptg_s:>9.3f} "
                    f"{np.median(ptg_errors):>11.2e} {np.percentile(ptg_errors, 99):>9.2e}"
                    f"  (time ratio to protodisk {ptg_s / tree_s:.2f})"
                )
        if n <= 100_000:
            print(f"{n:>9} ratio direct / protodisk time: {direct_s / tree_s:.1f}")
    print("uniform ball (radius 10 AU, softening half the mean spacing): tree time per particle")
    first = None
    for n in args.sizes:
        pos, mass, softening = uniform_ball(n)
        _, ball_s = timed(
            gravity.accelerations, pos, mass, softening, threads=args.threads, repeats=args.repeats
        )
        per_particle = ball_s / n
        first = first or (n, per_particle)
        log_growth = np.log(n) / np.log(first[0])
        print(
            f"{n:>9} {ball_s:>9.3f} s, {per_particle * 1e6:.2f} µs per particle "
            f"({per_particle / first[1]:.2f}× the first; N log N alone: {log_growth:.2f}×)"
        )


def uniform_ball(n: int, radius: float = 10.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """N equal masses (1 Msun in all) uniform in a ball; softening half the mean spacing (AU)."""
    rng = np.random.default_rng(1)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    pos = radius * rng.random(n)[:, None] ** (1 / 3) * direction
    return pos, np.full(n, 1.0 / n), np.full(n, 0.5 * radius * n ** (-1 / 3))


if __name__ == "__main__":
    main()
