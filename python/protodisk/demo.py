"""The main job until the simulation lands: tree gravity on the standard disk.

Builds a 0.01 Msun disk of gas particles from 1 to 25 AU (Σ ∝ R^-1.5,
H/R = 0.05, SPEC §3 softening) with a 1 M_Jup planet at 5.2 AU, and reports
the tree's accuracy against direct summation and both timings.
Run with ``python -m protodisk.demo`` (``make demo``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from protodisk import gravity, ic, units


def standard_disk(n_particles: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (AU), masses (Msun) and softenings (AU) of the standard disk's
    gas (SPEC §7, 10) with its 1 M_Jup planet at 5.2 AU as the last particle."""
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=n_particles, seed=seed)
    gas, planet = snap.gas, snap.planets
    return (
        np.vstack([gas["pos"], planet["pos"]]),
        np.concatenate([gas["mass"], planet["mass"]]),
        np.concatenate([gas["softening"], planet["softening"]]),
    )


def relative_errors(acc: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """|a − a_ref| / |a_ref| per particle."""
    return np.linalg.norm(acc - reference, axis=1) / np.linalg.norm(reference, axis=1)


def main(argv: list[str] | None = None) -> None:
    """Measures tree gravity against direct summation on the standard disk."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=20_000)
    parser.add_argument("--theta", type=float, default=gravity.DEFAULT_THETA)
    args = parser.parse_args(argv)
    pos, mass, softening = standard_disk(args.particles)
    print(
        f"Standard disk: {args.particles} gas particles, 0.01 Msun from 1 to 25 AU, "
        f"1 M_Jup planet at 5.2 AU; disk self-gravity only (no star)."
    )
    start = time.perf_counter()
    reference, _ = gravity.accelerations(pos, mass, softening, method="direct")
    direct_seconds = time.perf_counter() - start
    start = time.perf_counter()
    acc, _ = gravity.accelerations(pos, mass, softening, theta=args.theta)
    tree_seconds = time.perf_counter() - start
    errors = relative_errors(acc, reference)
    print(f"  direct summation: {direct_seconds:.3f} s")
    print(
        f"  tree (θ = {args.theta}, multipole order {gravity.MULTIPOLE_ORDER}): "
        f"{tree_seconds:.3f} s, {direct_seconds / tree_seconds:.1f}× faster"
    )
    print(
        f"  relative acceleration error: median {np.median(errors):.2e}, "
        f"99th percentile {np.percentile(errors, 99):.2e}, max {errors.max():.2e}"
    )
    planet_acc = np.linalg.norm(acc[-1]) * units.AU_CM / units.TIME_UNIT_S**2
    print(f"  the disk's pull on the planet: {planet_acc:.3e} cm/s²")


if __name__ == "__main__":
    main()
