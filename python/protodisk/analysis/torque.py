"""Gravitational torques of the gas on a planet and the angular-momentum budget
(SPEC §8.10).

The force is the integrator's: spline softening with the mutual length
ε_ab = (ε_gas + ε_p)/2 (SPEC §3), summed directly over the N gas particles.
Torques are about the star, z component, in Msun AU² yr⁻²; every function
works on plain arrays (positions in AU, masses in Msun) so that it serves a
snapshot as well as a running simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from protodisk import units

#: Code torque (Msun AU² per code time²) to Msun AU² yr⁻².
TORQUE_PER_CODE = units.CODE_TIME_PER_YEAR**2
#: G in AU³ Msun⁻¹ yr⁻² (4π²).
G_YEARS = units.G * units.CODE_TIME_PER_YEAR**2


def spline_force_factor(u: ArrayLike) -> np.ndarray:
    """f(u) of SPEC §3: the pull of a softened mass m at r = u ε is G m r f(u)/ε³
    (f = 1/u³ beyond u = 2, Newtonian)."""
    u = np.asarray(u, dtype=float)
    inner = 4.0 / 3.0 - 1.2 * u**2 + 0.5 * u**3
    with np.errstate(divide="ignore"):
        middle = 8.0 / 3.0 - 3.0 * u + 1.2 * u**2 - u**3 / 6.0 - 1.0 / (15.0 * u**3)
        newtonian = 1.0 / u**3
    return np.where(u < 1.0, inner, np.where(u < 2.0, middle, newtonian))


def softened_accelerations(
    target_pos: ArrayLike,
    target_softening: float,
    source_pos: ArrayLike,
    source_mass: ArrayLike,
    source_softening: ArrayLike,
) -> np.ndarray:
    """Acceleration of one target from each source, shape (N, 3), AU per code time²:
    a = −G m_b r_ab f(r_ab/ε_ab)/ε_ab³ with r_ab = r_target − r_b and the mutual
    softening ε_ab = (ε_target + ε_b)/2 (AU)."""
    separation = np.asarray(target_pos, dtype=float) - np.asarray(source_pos, dtype=float)
    distance = np.linalg.norm(separation, axis=1)
    mutual = 0.5 * (target_softening + np.asarray(source_softening, dtype=float))
    factor = units.G * np.asarray(source_mass, dtype=float) * spline_force_factor(distance / mutual)
    return -separation * (factor / mutual**3)[:, None]


def gas_torques(
    gas_pos: ArrayLike,
    gas_mass: ArrayLike,
    gas_softening: ArrayLike,
    planet_pos: ArrayLike,
    planet_mass: float,
    planet_softening: float,
    star_pos: ArrayLike,
) -> np.ndarray:
    """z torque about the star of each gas particle on the planet,
    ((r_p − r_*) × m_p a_{j→p})_z, shape (N,), Msun AU² yr⁻²."""
    acc = softened_accelerations(planet_pos, planet_softening, gas_pos, gas_mass, gas_softening)
    lever = np.asarray(planet_pos, dtype=float) - np.asarray(star_pos, dtype=float)
    return planet_mass * (lever[0] * acc[:, 1] - lever[1] * acc[:, 0]) * TORQUE_PER_CODE


@dataclass(frozen=True, eq=False)
class Torques:
    """The gas's torque on a planet about the star (Msun AU² yr⁻²).

    Attributes:
        total: all the gas.
        total_excl_hill: the gas farther than f r_H from the planet.
        inner, outer: that torque split by cylindrical R about the star < a, > a.
        exclusion_radius_au: f r_H, AU.
        per_particle: each gas particle's torque, Msun AU² yr⁻².
        radius_au: each gas particle's cylindrical R about the star, AU.
        outside_hill: which gas particles count in ``total_excl_hill``.
    """

    total: float
    total_excl_hill: float
    inner: float
    outer: float
    exclusion_radius_au: float
    per_particle: np.ndarray
    radius_au: np.ndarray
    outside_hill: np.ndarray

    def density(self, edges_au: ArrayLike) -> np.ndarray:
        """dΓ/dR of the gas outside f r_H in bins of R with these edges (AU),
        Msun AU yr⁻²; Σ dΓ/dR ΔR over bins covering the disk is ``total_excl_hill``."""
        edges = np.asarray(edges_au, dtype=float)
        summed, _ = np.histogram(
            self.radius_au[self.outside_hill], edges, weights=self.per_particle[self.outside_hill]
        )
        return summed / np.diff(edges)


def split_torques(
    per_particle: ArrayLike,
    gas_pos: ArrayLike,
    planet_pos: ArrayLike,
    star_pos: ArrayLike,
    a_au: float,
    exclusion_radius_au: float,
) -> Torques:
    """Totals of per-particle torques (Msun AU² yr⁻²): all, outside the
    exclusion radius (AU) around the planet, and that split at cylindrical
    R = a (AU) about the star."""
    torque = np.asarray(per_particle, dtype=float)
    pos = np.asarray(gas_pos, dtype=float)
    relative = pos - np.asarray(star_pos, dtype=float)
    radius = np.hypot(relative[:, 0], relative[:, 1])
    outside = np.linalg.norm(pos - np.asarray(planet_pos, dtype=float), axis=1) >= (
        exclusion_radius_au
    )
    inner = outside & (radius < a_au)
    return Torques(
        total=float(torque.sum()),
        total_excl_hill=float(torque[outside].sum()),
        inner=float(torque[inner].sum()),
        outer=float(torque[outside & ~inner].sum()),
        exclusion_radius_au=float(exclusion_radius_au),
        per_particle=torque,
        radius_au=radius,
        outside_hill=outside,
    )


def planet_torques(
    snapshot: object,
    planet: int = 0,
    hill_fraction: float = 1.0,
    hill_radius_au: float | None = None,
    a_au: float | None = None,
) -> Torques:
    """The torques of a snapshot's gas on one planet particle (SPEC §8.10).

    Args:
        snapshot: a Snapshot (gas with pos, mass, softening; star; planets).
        planet: index of the planet.
        hill_fraction: f of the exclusion radius f r_H.
        hill_radius_au: r_H (AU), e.g. of the captured envelope (SPEC §8.2);
            by default that of the planet particle at its distance from the star.
        a_au: where the inner and outer disk meet (AU); by default the planet's
            distance from the star.
    """
    from protodisk.ic.disk import hill_radius

    if snapshot.count("planets") <= planet:
        raise ValueError(
            f"planet: the snapshot has {snapshot.count('planets')} planet(s), no {planet}"
        )
    gas, star, planets = snapshot.gas, snapshot.star, snapshot.planets
    planet_pos, star_pos = planets["pos"][planet], star["pos"][0]
    distance = float(np.linalg.norm(planet_pos - star_pos))
    if hill_radius_au is None:
        hill_radius_au = hill_radius(distance, planets["mass"][planet], star["mass"][0])
    per_particle = gas_torques(
        gas["pos"],
        gas["mass"],
        gas["softening"],
        planet_pos,
        planets["mass"][planet],
        planets["softening"][planet],
        star_pos,
    )
    return split_torques(
        per_particle,
        gas["pos"],
        planet_pos,
        star_pos,
        distance if a_au is None else a_au,
        hill_fraction * hill_radius_au,
    )


def indirect_torque(
    body_pos: ArrayLike,
    body_mass: float,
    star_pos: ArrayLike,
    star_softening: float,
    gas_pos: ArrayLike,
    gas_mass: ArrayLike,
) -> float:
    """z torque about the star (Msun AU² yr⁻²) on a body of mass ``body_mass``
    (Msun) at ``body_pos`` (AU) from the gas's pull on the star: the star is a
    particle the gas accelerates (a_*), so about the star the body feels −a_*
    besides the gas's own pull, and Γ_ind = −M ((r − r_*) × a_*)_z. Every pair
    with the star is softened with ε_* (``star_softening``, AU; SPEC §3).

    The orbit about the star that the analysis measures changes by Γ + Γ_ind,
    not by Γ alone: a lopsided disk (its m = 1 part) pulls the star off the
    disk's centre and torques the planet's heliocentric orbit through it."""
    gas_mass = np.asarray(gas_mass, dtype=float)
    star_pull = softened_accelerations(
        star_pos, star_softening, gas_pos, gas_mass, np.full(len(gas_mass), star_softening)
    ).sum(axis=0)
    lever = np.asarray(body_pos, dtype=float) - np.asarray(star_pos, dtype=float)
    return float(-body_mass * (lever[0] * star_pull[1] - lever[1] * star_pull[0]) * TORQUE_PER_CODE)


def torque_from_accelerations(
    pos: ArrayLike,
    acc: ArrayLike,
    mass: ArrayLike,
    star_pos: ArrayLike,
    star_acc: ArrayLike,
) -> float:
    """z torque about the star (Msun AU² yr⁻²) on a set of particles, from
    their accelerations as the integrator applied them (positions AU,
    accelerations AU per code time², masses Msun): Σ m ((r − r_*) × (a − a_*))_z.

    Forces between members of the set are central and cancel pairwise, and the
    star's own pull is central about it, so what is left is the torque of
    everything else on the set — gravity, pressure and viscosity alike — with
    the indirect term of the star's acceleration (``indirect_torque``) inside."""
    lever = np.asarray(pos, dtype=float) - np.asarray(star_pos, dtype=float)
    relative = np.asarray(acc, dtype=float) - np.asarray(star_acc, dtype=float)
    arm = lever[..., 0] * relative[..., 1] - lever[..., 1] * relative[..., 0]
    return float(np.sum(np.asarray(mass, dtype=float) * arm) * TORQUE_PER_CODE)


def angular_momentum_z(
    pos: ArrayLike, vel: ArrayLike, mass: ArrayLike, star_pos: ArrayLike, star_vel: ArrayLike
) -> np.ndarray:
    """z angular momentum about the star of each particle (positions AU,
    velocities code units, masses Msun), Msun AU² yr⁻¹."""
    r = np.asarray(pos, dtype=float) - np.asarray(star_pos, dtype=float)
    v = np.asarray(vel, dtype=float) - np.asarray(star_vel, dtype=float)
    return np.asarray(mass) * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]) * units.CODE_TIME_PER_YEAR


def jdot_accreted(
    joined_angular_momentum: ArrayLike,
    left_angular_momentum: ArrayLike,
    interval_years: float,
) -> float:
    """J̇_acc (Msun AU² yr⁻²): the z angular momentum about the star (Msun AU² yr⁻¹)
    of the gas that joined the planet's member list, less that of the gas that
    left it, each taken outside the planet (before joining, after leaving), per
    year of the interval between the two member lists."""
    return (
        float(np.sum(joined_angular_momentum)) - float(np.sum(left_angular_momentum))
    ) / interval_years


def orbital_angular_momentum(
    a_au: ArrayLike, e: ArrayLike, mass_msun: ArrayLike, star_mass_msun: float
) -> np.ndarray:
    """L = M_p √(G (M_* + M_p) a (1 − e²)) of SPEC §8.10, Msun AU² yr⁻¹."""
    mass = np.asarray(mass_msun, dtype=float)
    return mass * np.sqrt(
        G_YEARS * (star_mass_msun + mass) * np.asarray(a_au) * (1.0 - np.asarray(e) ** 2)
    )


def dadt_torque(
    a_au: ArrayLike, e: ArrayLike, mass_msun: ArrayLike, star_mass_msun: float, torque: ArrayLike
) -> np.ndarray:
    """da/dt (AU/yr) that the torque Γ (Msun AU² yr⁻²) alone gives a planet of
    fixed mass and eccentricity: dL/dt = Γ with L ∝ √a, so ȧ = 2 a Γ / L."""
    return (
        2.0
        * np.asarray(a_au)
        * np.asarray(torque)
        / orbital_angular_momentum(a_au, e, mass_msun, star_mass_msun)
    )


def dadt_budget(
    a_au: ArrayLike,
    e: ArrayLike,
    mass_msun: ArrayLike,
    star_mass_msun: float,
    torque: ArrayLike,
    jdot: ArrayLike,
    mass_rate_msun_per_yr: ArrayLike,
) -> np.ndarray:
    """da/dt (AU/yr) from the budget d/dt [M_p √(G (M_* + M_p) a (1 − e²))] = Γ + J̇_acc
    (SPEC §8.10) at fixed e and M_*, torques in Msun AU² yr⁻², Ṁ_p in Msun/yr:
    ȧ/a = 2 (Γ + J̇_acc)/L − 2 Ṁ_p/M_p − Ṁ_p/(M_* + M_p)."""
    mass = np.asarray(mass_msun, dtype=float)
    mass_rate = np.asarray(mass_rate_msun_per_yr, dtype=float)
    momentum = orbital_angular_momentum(a_au, e, mass, star_mass_msun)
    relative = (
        2.0 * (np.asarray(torque) + np.asarray(jdot)) / momentum
        - 2.0 * mass_rate / mass
        - mass_rate / (star_mass_msun + mass)
    )
    return np.asarray(a_au) * relative


def window_mean(time_years: ArrayLike, values: ArrayLike, window: tuple[float, float]) -> float:
    """Mean of the finite values at times inside the window (years); NaN if none."""
    t, y = np.asarray(time_years, dtype=float), np.asarray(values, dtype=float)
    chosen = (t >= window[0]) & (t <= window[1]) & np.isfinite(y)
    return float(y[chosen].mean()) if chosen.any() else math.nan
