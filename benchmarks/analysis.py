"""Analysis cost: a planet history over many snapshots, and one large snapshot's
full analysis. Run by hand: ``.venv/bin/python benchmarks/analysis.py``
(defaults: 130 snapshots of 1e5 particles — 1.3 GB of files in a temporary
folder — and one of 1e6). The history is timed twice: on snapshots as the
disk builder writes them (the Hill iteration computes the SPH densities) and
on snapshots carrying their densities, as a simulation writes them."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from protodisk import analysis, ic, sph


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--snapshots", type=int, default=130)
    parser.add_argument("--particles", type=int, default=100_000)
    parser.add_argument("--large", type=int, default=1_000_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        run = Path(folder)
        (run / "snapshots").mkdir()
        snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=args.particles)
        for label in ("densities computed", "densities stored"):
            if label == "densities stored":
                snap.gas["rho"], snap.gas["h"] = sph.density(snap.gas["pos"], snap.gas["mass"])
            for k in range(args.snapshots):
                snap.time = 16.0 * k
                snap.save(run / "snapshots" / f"snapshot_{k:04d}.h5")
            start = time.perf_counter()
            analysis.planet_history(run)
            print(
                f"history of {args.snapshots} snapshots of {args.particles} particles, "
                f"{label}: {time.perf_counter() - start:.2f} s"
            )
    big = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=args.large)
    for label in ("densities computed", "densities stored"):
        if label == "densities stored":
            big.gas["rho"], big.gas["h"] = sph.density(big.gas["pos"], big.gas["mass"])
        start = time.perf_counter()
        analysis.captured_envelope(big)
        edges = np.geomspace(1.0, 25.0, 60)
        centres, _ = analysis.surface_density(big, edges)
        analysis.toomre_q_profile(big, edges)
        modes = analysis.fourier_modes(big, edges)
        analysis.power_at_lindblad_resonances(modes, centres, 5.2)
        analysis.largest_relative_deviation(analysis.surface_density_map(big, edges))
        analysis.jacobi_constant(big)
        print(
            f"full analysis of one {args.large}-particle snapshot, {label}: "
            f"{time.perf_counter() - start:.2f} s"
        )


if __name__ == "__main__":
    main()
