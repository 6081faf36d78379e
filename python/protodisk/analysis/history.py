"""The planet's orbit and mass through a run (SPEC §8.3)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from protodisk import units
from protodisk.analysis.orbit import orbital_elements
from protodisk.analysis.planet import captured_envelope
from protodisk.snapshot import Snapshot

COLUMNS = ("time_years", "a_au", "e", "inclination_deg", "mass_mjup", "hill_radius_au", "n_members")


def snapshot_row(path: Path, planet: int) -> tuple:
    """One history row of a snapshot file."""
    snap = Snapshot.load(path)
    envelope = captured_envelope(snap, planet)
    star = snap.star
    orbit = orbital_elements(
        envelope.centre_au - star["pos"][0],
        envelope.velocity - star["vel"][0],
        units.G * (star["mass"][0] + envelope.mass_msun),
    )
    return (
        snap.time_years,
        orbit.a_au,
        orbit.eccentricity,
        orbit.inclination_deg,
        units.msun_to_mjup(envelope.mass_msun),
        envelope.hill_radius_au,
        len(envelope.member_ids),
    )


def planet_history(run: str | Path, planet: int = 0, workers: int = 2) -> pd.DataFrame:
    """A pandas DataFrame of the planet through a run's snapshots (a run
    directory, its snapshots/ folder, or a folder of *.h5), one row per
    snapshot, computed in parallel and cached in RUN/analysis/history.csv
    (recomputed when any snapshot is newer than the cache)."""
    from protodisk.render.movie import snapshot_files

    run = Path(run)
    files = snapshot_files(run)
    cache = (run if run.is_dir() else run.parent) / "analysis" / f"history_planet{planet}.csv"
    newest = max(f.stat().st_mtime for f in files)
    if cache.is_file() and cache.stat().st_mtime >= newest:
        cached = pd.read_csv(cache)
        if len(cached) == len(files):
            return cached
    with ThreadPoolExecutor(workers) as pool:
        rows = list(pool.map(lambda f: snapshot_row(f, planet), files))
    history = pd.DataFrame(rows, columns=list(COLUMNS))
    cache.parent.mkdir(parents=True, exist_ok=True)
    history.to_csv(cache, index=False)
    return history.astype({"n_members": np.int64})
