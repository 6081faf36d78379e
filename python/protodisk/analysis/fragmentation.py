"""A disk's fragmentation through a run (SPEC §8.6, §8.8): its bound clumps in
every snapshot, tracked, and the time the first formed; what ``analyze_run``
reports for a run without a planet."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from protodisk.analysis.clumps import Clump, Merger, Track, find_clumps, track_clumps


def hill_density(star_mass_msun: float, radius_au: float) -> float:
    """The Hill density 9 M_*/(4π R³) (Msun/AU³): gas denser than it at R is
    bound against the star's tide (SPEC §8.2)."""
    return 9.0 * star_mass_msun / (4.0 * math.pi * radius_au**3)


def outer_edge_radius(snapshot: object) -> float:
    """The disk's outer edge (AU): the model's R_out from the snapshot's metadata,
    else the farthest gas from the star in the plane."""
    disk = snapshot.metadata.get("disk") if isinstance(snapshot.metadata, dict) else None
    if isinstance(disk, dict) and disk.get("r_out_au"):
        return float(disk["r_out_au"])
    offset = snapshot.gas["pos"][:, :2] - snapshot.star["pos"][0, :2]
    return float(np.hypot(offset[:, 0], offset[:, 1]).max())


def default_clump_density(snapshot: object) -> float:
    """The peak density a clump needs by default (Msun/AU³): the Hill density at
    the disk's outer edge, the lowest at which gas anywhere in the disk is
    tidally bound; the Hill iteration then requires each member to exceed
    the Hill density at the clump."""
    return hill_density(float(snapshot.star["mass"][0]), outer_edge_radius(snapshot))


#: Columns of analysis/clumps.csv (ClumpHistory.table).
CLUMP_COLUMNS = ("clump", "formed_years", "time_years", "mass_mjup", "a_au", "e", "merged_into")


@dataclass(frozen=True)
class ClumpHistory:
    """The clumps of a run: per snapshot (time in years, clumps), their tracks and mergers."""

    found: list[tuple[float, list[Clump]]]
    tracks: list[Track]
    mergers: list[Merger]

    @property
    def final_count(self) -> int:
        """Bound clumps in the last snapshot."""
        return len(self.found[-1][1]) if self.found else 0

    @property
    def first_clump_years(self) -> float | None:
        """When the first clump formed (years), None when none did."""
        return min((t.formed_years for t in self.tracks), default=None)

    def table(self) -> pd.DataFrame:
        """One row per clump per snapshot it is found in (analysis/clumps.csv):
        ``clump`` (its track's index), ``formed_years``, ``time_years``,
        ``mass_mjup`` (its Hill envelope), ``a_au`` and ``e`` (its orbit about the
        star), ``merged_into`` (the clump it merged into, after its last row; -1
        when it did not merge)."""
        columns = {name: [] for name in CLUMP_COLUMNS}
        for index, track in enumerate(self.tracks):
            rows = len(track.times_years)
            merged = -1 if track.merged_into is None else track.merged_into
            for name, values in (
                ("clump", [index] * rows),
                ("formed_years", [track.formed_years] * rows),
                ("time_years", track.times_years),
                ("mass_mjup", track.masses_mjup),
                ("a_au", track.a_au),
                ("e", track.eccentricity),
                ("merged_into", [merged] * rows),
            ):
                columns[name].extend(values)
        return pd.DataFrame(columns)


def clump_history(
    files: list[Path], density: float, load: Callable[[Path], object]
) -> ClumpHistory:
    """The clumps denser than ``density`` (Msun/AU³) in each snapshot file
    (time order), loaded by ``load``, tracked by shared particle ids."""
    found = []
    for path in files:
        snapshot = load(path)
        found.append((float(snapshot.time_years), find_clumps(snapshot, density)))
    tracks, mergers = track_clumps(found)
    return ClumpHistory(found, tracks, mergers)
