"""The planet's captured envelope by the Hill-sphere iteration (SPEC §8.2)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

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


@dataclass(frozen=True, eq=False)
class GasById:
    """A snapshot's gas sorted by id, as the Hill iteration sums it (so that its
    results do not depend on the order of the particles), with the star; with
    a k-d tree of the positions when ``indexed``, so that an iteration around
    a small seed looks only at the gas near it (``find_clumps`` runs one per
    density peak)."""

    by_id: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    mass: np.ndarray
    ids: np.ndarray
    rho: np.ndarray
    star_pos: np.ndarray
    star_mass: float
    tree: cKDTree | None

    @classmethod
    def of(cls, snapshot: object, rho: np.ndarray | None = None, indexed: bool = False) -> GasById:
        """The gas of ``snapshot`` by id; ``rho`` its SPH densities in the snapshot's order."""
        gas = snapshot.gas
        by_id = np.argsort(gas["id"], kind="stable")
        pos = gas["pos"][by_id]
        return cls(
            by_id,
            pos,
            gas["vel"][by_id],
            gas["mass"][by_id],
            gas["id"][by_id],
            (gas_density(snapshot) if rho is None else rho)[by_id],
            snapshot.star["pos"][0],
            snapshot.star["mass"][0],
            cKDTree(pos) if indexed else None,
        )

    def near(self, centre: np.ndarray, radius: float) -> np.ndarray:
        """Ascending indices (into the sorted gas) of every particle within
        ``radius`` of ``centre``, and possibly a few just beyond it."""
        if self.tree is None:
            return np.arange(len(self.ids))
        # The tree rounds its distances its own way: a margin keeps every particle
        # that the iteration's own distance test puts inside.
        found = self.tree.query_ball_point(centre, radius * (1.0 + 1e-9))
        return np.sort(np.asarray(found, dtype=np.intp))


def hill_iteration(
    gas: GasById,
    seed_mass: float,
    seed_pos: np.ndarray,
    seed_vel: np.ndarray,
    exclude: np.ndarray | None = None,
) -> tuple[Envelope, np.ndarray]:
    """The Hill iteration of SPEC §8.2 around a seed (see ``hill_members``);
    ``exclude`` masks the sorted gas that may not join. Returns the envelope
    and its members' indices into the sorted gas, ascending.

    Where the member list does not settle but returns to one it had before
    (a loose clump whose centre swings between two sets of gas), the members
    are the gas in every list of that cycle: what is bound whichever of its
    centres is taken (SPEC §8.2 says "stop when nothing changes", which a
    cycle never does)."""
    seed_pos, seed_vel = np.asarray(seed_pos, dtype=float), np.asarray(seed_vel, dtype=float)
    members = np.empty(0, dtype=np.intp)
    centre, velocity = seed_pos, seed_vel
    seen: dict[bytes, int] = {}  # member list -> its place in ``lists``
    lists: list[np.ndarray] = []
    for iteration in range(1, MAX_ITERATIONS + 1):
        total = seed_mass + gas.mass[members].sum()
        distance = np.linalg.norm(centre - gas.star_pos)
        hill = hill_radius(distance, total, gas.star_mass)
        hill_density = 9.0 * gas.star_mass / (4.0 * math.pi * distance**3)
        near = gas.near(centre, hill)
        inside = near[np.linalg.norm(gas.pos[near] - centre, axis=1) < hill]
        dense = gas.rho[inside] > hill_density
        if exclude is not None:
            dense &= ~exclude[inside]
        new_members = inside[dense]
        if iteration > 1 and np.array_equal(new_members, members):
            envelope = Envelope(
                float(total), centre, velocity, float(hill), gas.ids[members], iteration
            )
            return envelope, members
        if new_members.tobytes() in seen:
            cycle = lists[seen[new_members.tobytes()] :]
            members = functools.reduce(np.intersect1d, cycle)
            total, centre, velocity = _centre_of_mass(gas, seed_mass, seed_pos, seed_vel, members)
            hill = hill_radius(np.linalg.norm(centre - gas.star_pos), total, gas.star_mass)
            envelope = Envelope(
                float(total), centre, velocity, float(hill), gas.ids[members], iteration
            )
            return envelope, members
        seen[new_members.tobytes()] = len(lists)
        lists.append(new_members)
        members = new_members
        total, centre, velocity = _centre_of_mass(gas, seed_mass, seed_pos, seed_vel, members)
    raise RuntimeError(f"Hill iteration did not converge in {MAX_ITERATIONS} iterations")


def _centre_of_mass(
    gas: GasById,
    seed_mass: float,
    seed_pos: np.ndarray,
    seed_vel: np.ndarray,
    members: np.ndarray,
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (Msun), centre of mass (AU) and its velocity of the seed and ``members``."""
    m = gas.mass[members]
    total = seed_mass + m.sum()
    centre = (seed_mass * seed_pos + (m[:, None] * gas.pos[members]).sum(axis=0)) / total
    velocity = (seed_mass * seed_vel + (m[:, None] * gas.vel[members]).sum(axis=0)) / total
    return total, centre, velocity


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
    gas = GasById.of(snapshot, rho)
    excluded = None if exclude is None else exclude[gas.by_id]
    return hill_iteration(gas, seed_mass, seed_pos, seed_vel, excluded)[0]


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
