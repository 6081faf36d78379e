"""Viewer: an 800×800 frame of a 1e6-particle snapshot, served by the viewer's
app after the snapshot is loaded, against the same render called directly.

Run by hand: ``.venv/bin/python benchmarks/viewer.py [--particles 1000000]``.
The snapshot carries its smoothing lengths, as a simulation's snapshots do.
Prints the time of the first request (loading the file), of new views of the
loaded snapshot (each a different orientation, so no cache hit), of a cached
view, and of ``render.splatter`` alone on the same view (the baseline).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from starlette.testclient import TestClient

from protodisk import ic, sph
from protodisk.render import View, splatter
from protodisk.viewer import create_app


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=1_000_000)
    parser.add_argument("--pixels", type=int, default=800)
    args = parser.parse_args()
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=args.particles)
    snap.gas["h"] = sph.smoothing_lengths(snap.gas["pos"])
    with tempfile.TemporaryDirectory() as folder:
        snap.save(Path(folder) / "snapshots" / "snapshot_00000.h5")
        client = TestClient(create_app(folder))
        params = {"pixels": args.pixels, "width": 60}
        start = time.perf_counter()
        assert client.get("/api/render", params=params).status_code == 200
        first = time.perf_counter() - start
        times = []
        for k in range(5):
            tilt = f"0,{-0.2 * (k + 1)},-1"
            start = time.perf_counter()
            assert client.get("/api/render", params={**params, "look": tilt}).status_code == 200
            times.append(time.perf_counter() - start)
        start = time.perf_counter()
        client.get("/api/render", params={**params, "look": tilt})
        cached = time.perf_counter() - start
    start = time.perf_counter()
    splatter(snap, View(look_along=(0, -0.2, -1), width_au=60, pixels=args.pixels))
    direct = time.perf_counter() - start
    new_view = statistics.median(times)
    print(f"{args.particles} particles, {args.pixels}² pixels:")
    print(f"  first request (loads the snapshot): {first:.2f} s")
    print(f"  a new view of the loaded snapshot: {new_view:.3f} s (median of 5; target < 0.5 s)")
    print(f"  a cached view: {cached * 1000:.1f} ms")
    print(f"  splatter alone (baseline): {direct:.3f} s; serving adds {new_view / direct:.2f}×")


if __name__ == "__main__":
    main()
