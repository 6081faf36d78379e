"""The planet's captured envelope by the Hill-sphere iteration (SPEC §8.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protodisk import sph
from protodisk.ic.disk import hill_radius

#: Iterations after which the Hill iteration is declared not to converge.
MAX_ITERATIONS = 100


@dataclass(frozen=True)
class Envelope:
    """The planet with its captured gas.

    Attributes:
        mass_msun: planet particle plus members, Msun.
        centre_au, velocity: centre of mass (AU) and its velocity (code units).
        hill_radius_au: r_H of the final mass at the final distance from the star.
        member_ids: ids of the captured gas particles, sorted.
        iterations: iterations until nothing changed.
    """

    mass_msun: float
    centre_au: np.ndarray
    velocity: np.ndarray
    hill_radius_au: float
    member_ids: np.ndarray
    iterations: int


def gas_density(snapshot: object) -> np.ndarray:
    """SPH densities of the gas: the snapshot's ``rho`` if it has one, else computed."""
    if "rho" in snapshot.gas:
        return snapshot.gas["rho"]
    return sph.density(snapshot.gas["pos"], snapshot.gas["mass"])[0]


def hill_members(
    snapshot: object,
    seed_mass: float,
    seed_pos: np.ndarray,
    seed_vel: np.ndarray,
    rho: np.ndarray | None = None,
    exclude: np.ndarray | None = None,
) -> Envelope:
    """The Hill iteration of SPEC §8.2 around a seed (a planet particle, or a
    density peak for clumps): r_H from the current mass and centre, ρ_H =
    9 M_*/(4π r_p³), members = gas within r_H of the centre denser than ρ_H,
    until the member set no longer changes. ``exclude`` masks gas (by the
    snapshot's order) that may not join. Sums run over members sorted by id,
    so the result does not depend on the order of the particles."""
    star_pos, star_mass = snapshot.star["pos"][0], snapshot.star["mass"][0]
    gas = snapshot.gas
    by_id = np.argsort(gas["id"], kind="stable")
    pos, vel, mass, ids = gas["pos"][by_id], gas["vel"][by_id], gas["mass"][by_id], gas["id"][by_id]
    rho = (gas_density(snapshot) if rho is None else rho)[by_id]
    allowed = np.ones(len(ids), dtype=bool) if exclude is None else ~exclude[by_id]
    centre, velocity = np.asarray(seed_pos, dtype=float), np.asarray(seed_vel, dtype=float)
    members = np.zeros(len(ids), dtype=bool)
    for iteration in range(1, MAX_ITERATIONS + 1):
        total = seed_mass + mass[members].sum()
        distance = np.linalg.norm(centre - star_pos)
        hill = hill_radius(distance, total, star_mass)
        hill_density = 9.0 * star_mass / (4.0 * math.pi * distance**3)
        inside = np.linalg.norm(pos - centre, axis=1) < hill
        new_members = inside & (rho > hill_density) & allowed
        if iteration > 1 and np.array_equal(new_members, members):
            return Envelope(float(total), centre, velocity, float(hill), ids[members], iteration)
        members = new_members
        m = mass[members]
        total = seed_mass + m.sum()
        centre = (
            seed_mass * np.asarray(seed_pos) + (m[:, None] * pos[members]).sum(axis=0)
        ) / total
        velocity = (
            seed_mass * np.asarray(seed_vel) + (m[:, None] * vel[members]).sum(axis=0)
        ) / total
    raise RuntimeError(f"Hill iteration did not converge in {MAX_ITERATIONS} iterations")


def captured_envelope(snapshot: object, planet: int = 0) -> Envelope:
    """The planet's captured envelope: the Hill iteration from the planet particle alone."""
    if snapshot.count("planets") <= planet:
        raise ValueError(
            f"planet: the snapshot has {snapshot.count('planets')} planet(s), no {planet}"
        )
    p = snapshot.planets
    return hill_members(snapshot, p["mass"][planet], p["pos"][planet], p["vel"][planet])


def members_to_be(earlier: Envelope, later: Envelope) -> np.ndarray:
    """Ids of the gas that joins the planet between two snapshots, sorted."""
    return np.setdiff1d(later.member_ids, earlier.member_ids)
