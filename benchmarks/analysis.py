"""Analysis cost: a planet history over many snapshots, and one large snapshot's
full analysis. Run by hand: ``.venv/bin/python benchmarks/analysis.py``
(defaults: 130 snapshots of 1e5 particles — 1.3 GB of files in a temporary
folder — and one of 1e6)."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from protodisk import analysis, ic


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
        for k in range(args.snapshots):
            snap.time = 16.0 * k
            snap.save(run / "snapshots" / f"snapshot_{k:04d}.h5")
        start = time.perf_counter()
        analysis.planet_history(run)
        print(
            f"history of {args.snapshots} snapshots of {args.particles} particles: "
            f"{time.perf_counter() - start:.2f} s"
        )
    big = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=args.large)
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
        f"full analysis of one {args.large}-particle snapshot: {time.perf_counter() - start:.2f} s"
    )


if __name__ == "__main__":
    main()
