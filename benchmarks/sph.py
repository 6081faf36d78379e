"""SPH cost: density + forces and the neighbour search alone, against scipy.

Run by hand: ``.venv/bin/python benchmarks/sph.py``. On the standard disk
(SPEC §10) of N = 1e5 and 1e6 gas particles with 32 neighbours, 2 threads,
prints microseconds per particle of protodisk's neighbour search and of its
whole hydro evaluation (tree, h, neighbour lists, density, div/curl, EOS,
forces and du/dt), and of the same work done by scipy's cKDTree (k-nearest
query, 2 workers) plus numpy (gather density and pressure forces over the
k nearest), measured in the same run, with the ratios.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial import cKDTree

from protodisk import sph
from protodisk.gravity import standard_disk_point_masses as standard_disk


def kernel(q: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic spline W and dW/dr for q = r/h (SPEC §4), numpy."""
    w = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))
    dw = np.where(q < 1, -3 * q + 2.25 * q**2, np.where(q < 2, -0.75 * (2 - q) ** 2, 0.0))
    return w / (np.pi * h**3), dw / (np.pi * h**4)


def scipy_hydro(pos, mass, c2, n):
    tree = cKDTree(pos)
    distance, index = tree.query(pos, k=n + 1, workers=2)
    h = 0.5 * distance[:, -1]
    w, _ = kernel(distance / h[:, None], h[:, None])
    rho = np.sum(mass[index] * w, axis=1)
    pressure = rho * c2
    offset = pos[:, None, :] - pos[index]
    _, dw = kernel(distance / h[:, None], h[:, None])
    with np.errstate(invalid="ignore", divide="ignore"):
        grad = np.where(distance[..., None] > 0, dw[..., None] * offset / distance[..., None], 0)
    bracket = pressure[:, None] / rho[:, None] ** 2 + pressure[index] / rho[index] ** 2
    return -np.sum((mass[index] * bracket)[..., None] * grad, axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    warm = standard_disk(5000)[0]
    sph.smoothing_lengths(warm)
    print(f"threads = {args.threads}; microseconds per particle")
    print(f"{'N':>9} {'task':<34} {'protodisk':>10} {'scipy':>10} {'ratio':>7}")
    for n in args.sizes:
        pos, mass, _ = standard_disk(n)
        pos, mass = pos[:-1], mass[:-1]
        c2 = np.full(n, 1e-3)
        start = time.perf_counter()
        sph.smoothing_lengths(pos, threads=args.threads)
        ours_knn = time.perf_counter() - start
        start = time.perf_counter()
        cKDTree(pos).query(pos, k=33, workers=args.threads)
        theirs_knn = time.perf_counter() - start
        start = time.perf_counter()
        sph.hydro(
            pos,
            np.zeros_like(pos),
            mass,
            np.full(n, 100.0),
            "isothermal-fixed",
            threads=args.threads,
        )
        ours = time.perf_counter() - start
        start = time.perf_counter()
        scipy_hydro(pos, mass, c2, 32)
        theirs = time.perf_counter() - start
        for task, a, b in [
            ("neighbour search (h)", ours_knn, theirs_knn),
            ("h + density + forces", ours, theirs),
        ]:
            print(f"{n:>9} {task:<34} {1e6 * a / n:>10.2f} {1e6 * b / n:>10.2f} {b / a:>7.2f}")


if __name__ == "__main__":
    main()
