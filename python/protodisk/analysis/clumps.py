"""Gravitationally bound clumps in fragmenting disks, and their tracks (SPEC §8.6)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from protodisk import units
from protodisk.analysis.orbit import orbital_elements
from protodisk.analysis.planet import Envelope, GasById, gas_density, hill_iteration
from protodisk.ic.disk import hill_radius

#: A clump needs at least this many member particles.
MIN_MEMBERS = 10


@dataclass(frozen=True)
class Clump:
    """A bound clump: its Hill envelope and heliocentric orbit."""

    envelope: Envelope
    a_au: float
    eccentricity: float


def find_clumps(
    snapshot: object, density_threshold: float, min_members: int = MIN_MEMBERS
) -> list[Clump]:
    """Clumps: local density maxima above ``density_threshold`` (Msun/AU³),
    each grown by the Hill iteration of SPEC §8.2 from its peak particle,
    densest first; gas already in a clump cannot seed or join another."""
    gas = snapshot.gas
    rho = gas_density(snapshot)
    sorted_gas = GasById.of(snapshot, rho, indexed=True)
    rank = np.empty(len(rho), dtype=np.intp)
    rank[sorted_gas.by_id] = np.arange(len(rho))
    taken = np.zeros(len(rho), dtype=bool)  # in the order of sorted_gas
    star = snapshot.star
    clumps = []
    order = np.lexsort((gas["id"], -rho))  # densest first, ties by id
    order = order[rho[order] > density_threshold]
    alone = _alone(sorted_gas, gas["mass"][order], gas["pos"][order])
    for k, lone in zip(order, alone, strict=True):
        if taken[rank[k]]:
            continue
        if lone:  # no members, whatever the gas taken so far
            taken[rank[k]] = True
            continue
        envelope, members = hill_iteration(
            sorted_gas, gas["mass"][k], gas["pos"][k], gas["vel"][k], exclude=taken
        )
        taken[members] = True
        taken[rank[k]] = True
        if len(members) < min_members:
            continue
        orbit = orbital_elements(
            envelope.centre_au - star["pos"][0],
            envelope.velocity - star["vel"][0],
            units.G * (star["mass"][0] + envelope.mass_msun),
        )
        clumps.append(Clump(envelope, orbit.a_au, orbit.eccentricity))
    return clumps


def _alone(gas: GasById, seed_mass: np.ndarray, seed_pos: np.ndarray) -> np.ndarray:
    """Which seeds surely gather no gas in the first step of the Hill iteration
    (no particle within their r_H denser than their ρ_H, with a margin for the
    rounding of this vectorised form), and so end it with no members: in a
    smooth disk most particles above the threshold, each otherwise a Python
    loop of its own."""
    distance = np.linalg.norm(seed_pos - gas.star_pos, axis=1)
    hill = hill_radius(distance, seed_mass, gas.star_mass) * (1.0 + 1e-6)
    hill_density = 9.0 * gas.star_mass / (4.0 * math.pi * distance**3) * (1.0 - 1e-6)
    found = gas.tree.query_ball_point(seed_pos, hill)
    lengths = np.fromiter(map(len, found), dtype=np.intp, count=len(found))
    if lengths.sum() == 0:
        return np.ones(len(found), dtype=bool)
    near = np.concatenate([np.asarray(f, dtype=np.intp) for f in found])
    owner = np.repeat(np.arange(len(found)), lengths)
    close = np.linalg.norm(gas.pos[near] - seed_pos[owner], axis=1) < hill[owner]
    joins = close & (gas.rho[near] > hill_density[owner])
    return np.bincount(owner[joins], minlength=len(found)) == 0


@dataclass
class Track:
    """One clump through time: its formation time and, per snapshot, mass and orbit."""

    formed_years: float
    times_years: list[float] = field(default_factory=list)
    masses_mjup: list[float] = field(default_factory=list)
    a_au: list[float] = field(default_factory=list)
    eccentricity: list[float] = field(default_factory=list)
    merged_into: int | None = None


@dataclass(frozen=True)
class Merger:
    """Clumps that became one between two snapshots (indices into the tracks)."""

    time_years: float
    tracks: tuple[int, ...]
    into: int


def track_clumps(
    snapshots_clumps: list[tuple[float, list[Clump]]], overlap: float = 0.5
) -> tuple[list[Track], list[Merger]]:
    """Links clumps across snapshots by shared particle ids.

    ``snapshots_clumps``: (time in years, clumps) per snapshot, in time order.
    A clump continues the track of an earlier clump whose members it holds at
    least ``overlap`` of; when several tracks continue into one clump that is
    a merger, recorded, and the smaller tracks end there.
    """
    tracks: list[Track] = []
    mergers: list[Merger] = []
    active: dict[int, np.ndarray] = {}
    for time, clumps in snapshots_clumps:
        next_active: dict[int, np.ndarray] = {}
        for clump in clumps:
            ids = clump.envelope.member_ids
            parents = [
                t for t, old in active.items() if np.isin(old, ids).sum() >= overlap * len(old)
            ]
            if parents:
                heaviest = max(parents, key=lambda t: tracks[t].masses_mjup[-1])
                if len(parents) > 1:
                    for t in parents:
                        if t != heaviest:
                            tracks[t].merged_into = heaviest
                    mergers.append(Merger(time, tuple(sorted(parents)), heaviest))
                index = heaviest
            else:
                tracks.append(Track(formed_years=time))
                index = len(tracks) - 1
            track = tracks[index]
            track.times_years.append(time)
            track.masses_mjup.append(units.msun_to_mjup(clump.envelope.mass_msun))
            track.a_au.append(clump.a_au)
            track.eccentricity.append(clump.eccentricity)
            next_active[index] = ids
        active = next_active
    return tracks, mergers
