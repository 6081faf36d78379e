"""The planet's orbit, mass and torques through a run (SPEC §8.3, §8.10)."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from protodisk import units
from protodisk.analysis import torque
from protodisk.analysis.orbit import is_fixed_orbit, orbital_elements, planet_orbit
from protodisk.analysis.planet import captured_envelope
from protodisk.atomic import atomic_path
from protodisk.snapshot import Snapshot

COLUMNS = (
    "time_years",
    "a_au",
    "e",
    "inclination_deg",
    "mass_mjup",
    "hill_radius_au",
    "n_members",
    "torque_total",
    "torque_total_excl_hill",
    "torque_inner",
    "torque_outer",
    "torque_indirect",
    "torque_envelope",
    "jdot_accreted",
    "dadt_torque",
    "dadt_budget",
)


@dataclass(frozen=True, eq=False)
class SnapshotState:
    """What one snapshot gives the history: its row up to the torques, the star's
    mass (Msun), the planet's member ids and every gas particle's z angular
    momentum about the star (Msun AU² yr⁻¹) by sorted id."""

    row: tuple
    star_mass_msun: float
    member_ids: np.ndarray
    gas_ids: np.ndarray
    gas_angular_momentum: np.ndarray

    def angular_momentum_of(self, ids: np.ndarray) -> np.ndarray:
        """The z angular momenta (Msun AU² yr⁻¹) of these gas ids."""
        return self.gas_angular_momentum[np.searchsorted(self.gas_ids, ids)]


def snapshot_state(path: Path, planet: int) -> SnapshotState:
    """The history row of a snapshot file up to the torques (SPEC §8.1, §8.2,
    §8.10: Γ on the planet particle, Hill exclusion f = 1 with the envelope's
    r_H, split at the envelope's a; the indirect and envelope torques), and
    what J̇_acc needs from it. The orbit
    is the envelope's centre of mass's, or for a fixed-orbit planet (SPEC
    §8.11) the planet particle's own, so that it stays fixed to round-off."""
    snap = Snapshot.load(path)
    envelope = captured_envelope(snap, planet)
    star, gas = snap.star, snap.gas
    if is_fixed_orbit(snap, planet):
        # Held on its orbit (SPEC §8.11): the orbit is the planet particle's, which
        # the envelope's centre of mass only jitters about; the mass is the envelope's.
        orbit = planet_orbit(snap, planet)
    else:
        orbit = orbital_elements(
            envelope.centre_au - star["pos"][0],
            envelope.velocity - star["vel"][0],
            units.G * (star["mass"][0] + envelope.mass_msun),
        )
    torques = torque.planet_torques(
        snap, planet, hill_radius_au=envelope.hill_radius_au, a_au=orbit.a_au
    )
    # The star's pull by the gas outside the exclusion torques the envelope's
    # heliocentric orbit as a whole (the envelope's own pull on the star is in
    # the two-body orbit, through M_* + M_p).
    outside = torques.outside_hill
    indirect = torque.indirect_torque(
        envelope.centre_au,
        envelope.mass_msun,
        star["pos"][0],
        float(star["softening"][0]),
        gas["pos"][outside],
        gas["mass"][outside],
    )
    by_id = np.argsort(gas["id"], kind="stable")
    # What the integrator's accelerations give beyond Γ and Γ_ind: the pull of the
    # unbound gas within r_H on the planet, and pressure, viscosity and gravity of
    # the gas outside the envelope on its members (NaN without accelerations).
    envelope_torque = (
        _torque_on_planet_and_members(snap, planet, by_id, envelope.member_ids)
        - torques.total_excl_hill
        - indirect
    )
    momentum = torque.angular_momentum_z(
        gas["pos"][by_id], gas["vel"][by_id], gas["mass"][by_id], star["pos"][0], star["vel"][0]
    )
    row = (
        snap.time_years,
        orbit.a_au,
        orbit.eccentricity,
        orbit.inclination_deg,
        units.msun_to_mjup(envelope.mass_msun),
        envelope.hill_radius_au,
        len(envelope.member_ids),
        torques.total,
        torques.total_excl_hill,
        torques.inner,
        torques.outer,
        indirect,
        envelope_torque,
    )
    return SnapshotState(
        row, float(star["mass"][0]), envelope.member_ids, gas["id"][by_id], momentum
    )


def _torque_on_planet_and_members(
    snap: Snapshot, planet: int, by_id: np.ndarray, member_ids: np.ndarray
) -> float:
    """z torque about the star (Msun AU² yr⁻²) on the planet particle and its
    members from the accelerations the integrator gave them (gravity,
    pressure, viscosity and the star's acceleration: ``torque_from_accelerations``);
    NaN when the snapshot holds no accelerations (files from other codes)."""
    gas, star, planets = snap.gas, snap.star, snap.planets
    if not all("acc" in family for family in (gas, star, planets)):
        return math.nan
    members = by_id[np.searchsorted(gas["id"][by_id], member_ids)]
    return torque.torque_from_accelerations(
        np.vstack([gas["pos"][members], planets["pos"][planet : planet + 1]]),
        np.vstack([gas["acc"][members], planets["acc"][planet : planet + 1]]),
        np.concatenate([gas["mass"][members], planets["mass"][planet : planet + 1]]),
        star["pos"][0],
        star["acc"][0],
    )


def budget_columns(earlier: SnapshotState | None, later: SnapshotState) -> tuple:
    """(jdot_accreted, dadt_torque, dadt_budget) of a snapshot's row: J̇_acc and
    Ṁ_p over the interval since the earlier snapshot (NaN for the first), the
    rate from the disk's torque (outside r_H) and that from the whole budget,
    the indirect torque included."""
    now = dict(zip(COLUMNS, later.row, strict=False))
    a, e, mass = now["a_au"], now["e"], units.mjup_to_msun(now["mass_mjup"])
    disk_torque = now["torque_total_excl_hill"]
    envelope_torque = now["torque_envelope"] if math.isfinite(now["torque_envelope"]) else 0.0
    heliocentric_torque = disk_torque + now["torque_indirect"] + envelope_torque
    from_torque = float(torque.dadt_torque(a, e, mass, later.star_mass_msun, disk_torque))
    if earlier is None:
        return math.nan, from_torque, math.nan
    before = dict(zip(COLUMNS, earlier.row, strict=False))
    interval = now["time_years"] - before["time_years"]
    joined = np.setdiff1d(later.member_ids, earlier.member_ids)
    left = np.setdiff1d(earlier.member_ids, later.member_ids)
    jdot = torque.jdot_accreted(
        earlier.angular_momentum_of(joined), later.angular_momentum_of(left), interval
    )
    mass_rate = (mass - units.mjup_to_msun(before["mass_mjup"])) / interval
    budget = torque.dadt_budget(
        a, e, mass, later.star_mass_msun, heliocentric_torque, jdot, mass_rate
    )
    return jdot, from_torque, float(budget)


def planet_history(
    run: str | Path, planet: int = 0, workers: int = 2, every: int = 1
) -> pd.DataFrame:
    """A pandas DataFrame of the planet through a run's snapshots (a run
    directory, its snapshots/ folder, or a folder of *.h5), one row per
    snapshot (columns and units in docs/formats.md), computed in parallel and
    cached in RUN/analysis/history_planet{N}.csv (recomputed when any snapshot
    is newer than the cache, or the cache lacks a column).

    ``every`` = k > 1 takes every k-th snapshot from the first (J̇_acc and
    the budget then come from k times the spacing: how they depend on it);
    such a history is not cached."""
    from protodisk.render.movie import snapshot_files

    if not (isinstance(every, int) and every >= 1):
        raise ValueError(f"every = {every!r}: expected a whole number >= 1")
    run = Path(run)
    files = snapshot_files(run)[::every]
    cache = (run if run.is_dir() else run.parent) / "analysis" / f"history_planet{planet}.csv"
    newest = max(f.stat().st_mtime for f in files)
    if every == 1 and cache.is_file() and cache.stat().st_mtime >= newest:
        cached = pd.read_csv(cache)
        if len(cached) == len(files) and list(cached.columns) == list(COLUMNS):
            return cached
    rows, earlier = [], None
    with ThreadPoolExecutor(workers) as pool:
        for state in pool.map(lambda f: snapshot_state(f, planet), files):
            rows.append(state.row + budget_columns(earlier, state))
            earlier = state
    history = pd.DataFrame(rows, columns=list(COLUMNS))
    if every == 1:
        with atomic_path(cache) as temporary:
            history.to_csv(temporary, index=False)
    return history.astype({"n_members": np.int64})
