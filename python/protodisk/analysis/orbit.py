"""Two-body orbits (SPEC §8.1): heliocentric elements from relative states."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from protodisk import units


@dataclass(frozen=True)
class Orbit:
    """Osculating elements: semi-major axis (AU), eccentricity, inclination (degrees)."""

    a_au: float
    eccentricity: float
    inclination_deg: float


def orbital_elements(position_au: ArrayLike, velocity: ArrayLike, mu: float) -> Orbit:
    """Elements of the relative orbit with position (AU) and velocity (code units,
    AU per code time) relative to the star, and μ = G (M_* + M_p) in code units.

    a = (2/r − v²/μ)^-1; e from the Laplace–Runge–Lenz vector; i from the
    angular momentum's tilt from +z.
    """
    r = np.asarray(position_au, dtype=float)
    v = np.asarray(velocity, dtype=float)
    distance, speed2 = np.linalg.norm(r), float(v @ v)
    a = 1.0 / (2.0 / distance - speed2 / mu)
    eccentricity_vector = ((speed2 - mu / distance) * r - float(r @ v) * v) / mu
    h = np.cross(r, v)
    inclination = np.degrees(np.arccos(np.clip(h[2] / np.linalg.norm(h), -1.0, 1.0)))
    return Orbit(float(a), float(np.linalg.norm(eccentricity_vector)), float(inclination))


def planet_orbit(snapshot: object, planet: int = 0, planet_mass_msun: float | None = None) -> Orbit:
    """Heliocentric orbit of a planet of a Snapshot; its mass defaults to the particle's
    (pass the captured mass of SPEC §8.2 to use the envelope's)."""
    star = snapshot.star
    if snapshot.count("planets") <= planet:
        raise ValueError(
            f"planet: the snapshot has {snapshot.count('planets')} planet(s), no {planet}"
        )
    mass = snapshot.planets["mass"][planet] if planet_mass_msun is None else planet_mass_msun
    mu = units.G * (star["mass"][0] + mass)
    return orbital_elements(
        snapshot.planets["pos"][planet] - star["pos"][0],
        snapshot.planets["vel"][planet] - star["vel"][0],
        mu,
    )


def is_fixed_orbit(snapshot: object, planet: int = 0) -> bool:
    """Whether the planet is held on its initial circular orbit (SPEC §8.11):
    ``fixed_orbit`` of its model in the snapshot's metadata (the disk builder's
    planet models, under "initial" in the snapshots of a run); False without them."""
    metadata = snapshot.metadata if isinstance(snapshot.metadata, dict) else {}
    models = metadata.get("planets")
    initial = metadata.get("initial")
    if models is None and isinstance(initial, dict):
        models = initial.get("planets")
    if not isinstance(models, list) or len(models) != snapshot.count("planets"):
        return False
    model = models[planet]
    return isinstance(model, dict) and model.get("fixed_orbit", False) is True
