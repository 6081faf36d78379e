"""Splatter render time against pynbody's render_image, same particles, same run.

Run by hand: ``.venv/bin/python benchmarks/render.py``. Two sets of 1e6 gas
particles, column density across 60 AU into 500² and 1000² pixels: the
standard disk face-on, and particles uniform in a 60 AU cube (the case the
issue quotes pynbody's time for; its particles are larger against a
pixel). Smoothing lengths are computed once beforehand for both codes, both
are warmed up, pynbody runs with its approximate mode off; each time is the
best of ``--repeats`` runs. Prints times, the ratio, and each image's total
mass against the particles' (in the view).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import warnings

import numpy as np

from protodisk import ic, render, sph
from protodisk.snapshot import Snapshot


def best_time(function, repeats: int):
    """The shortest of ``repeats`` calls, and the last result."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return result, best


def compare(name: str, snap, args, pynbody) -> None:
    """Times both codes on the gas of ``snap`` (its ``h`` set) at both sizes."""
    n = snap.count("gas")
    if pynbody is not None:
        f = pynbody.new(gas=n)
        f["pos"] = pynbody.array.SimArray(snap.gas["pos"], "au")
        f["mass"] = pynbody.array.SimArray(snap.gas["mass"], "Msol")
        f["smooth"] = pynbody.array.SimArray(snap.gas["h"], "au")
        f["rho"] = pynbody.array.SimArray(np.ones(n), "Msol au^-3")
        pynbody.sph.render_image(
            f, quantity="rho", width=60.0, resolution=64, approximate_fast=False
        )
    render.splatter(snap, render.View.face_on(60.0, 64), threads=args.threads)
    inside = np.all(np.abs(snap.gas["pos"][:, :2]) < 30.0, axis=1)
    print(
        f"{name}: {n} particles, {args.threads} threads; median h "
        f"{np.median(snap.gas['h']) / (60.0 / 500):.2f} pixels at 500²; mass in view "
        f"{snap.gas['mass'][inside].sum():.6e} Msun"
    )
    for pixels in (500, 1000):
        view = render.View.face_on(60.0, pixels)
        ours, ours_s = best_time(
            lambda view=view: render.splatter(snap, view, threads=args.threads), args.repeats
        )
        line = (
            f"  {pixels}²: protodisk {ours_s:.3f} s (mass {ours.data.sum() * view.pixel_au**2:.6e})"
        )
        if pynbody is not None:
            theirs, theirs_s = best_time(
                lambda pixels=pixels: pynbody.sph.render_image(
                    f,
                    quantity="rho",
                    width=60.0,
                    resolution=pixels,
                    approximate_fast=False,
                    out_units="Msol au^-2",
                ),
                args.repeats,
            )
            mass = float(np.sum(theirs)) * view.pixel_au**2
            line += f", pynbody {theirs_s:.3f} s (mass {mass:.6e}); ratio {theirs_s / ours_s:.2f}"
        print(line)


def uniform_cube(snap: Snapshot, seed: int) -> Snapshot:
    """The gas of ``snap`` moved to uniform positions in a cube 60 AU wide."""
    rng = np.random.default_rng(seed)
    position = rng.uniform(-30.0, 30.0, (snap.count("gas"), 3))
    return dataclasses.replace(snap, gas={**snap.gas, "pos": position})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=1_000_000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    try:
        import pynbody
    except ImportError:
        pynbody = None
    else:
        warnings.simplefilter("ignore")
    disk = ic.disk(ic.Star(), ic.Disk(), [], n_particles=args.particles, seed=1)
    cube = uniform_cube(disk, seed=1)
    for snap in (disk, cube):
        snap.gas["h"] = sph.smoothing_lengths(snap.gas["pos"], threads=args.threads)
    compare("standard disk, face-on", disk, args, pynbody)
    compare("uniform cube", cube, args, pynbody)


if __name__ == "__main__":
    main()
