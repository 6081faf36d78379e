"""The planet's spin (SPEC §8.7)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: Jupiter's mean density, Msun/AU³ (SPEC §8.7).
RHO_JUPITER = 2.25e6


@dataclass(frozen=True)
class Spin:
    """Spin angular momentum about the centre of mass (Msun AU² per code time),
    the rotation period (code units) of the particles as they are, and the
    period the planet would have shrunk to Jupiter's density (code units)."""

    angular_momentum: np.ndarray
    period: float
    shrunken_period: float


def spin(positions_au: ArrayLike, velocities: ArrayLike, masses_msun: ArrayLike) -> Spin:
    """Spin of a set of particles (the planet particle and its members).

    The period is 2π I/L with I the moment of inertia about the spin axis;
    the shrunken period is (2/5) M (M/((4/3)π ρ_Jup))^(2/3) 2π/L.
    """
    x, v, m = (np.asarray(a, dtype=float) for a in (positions_au, velocities, masses_msun))
    total = m.sum()
    r = x - (m[:, None] * x).sum(axis=0) / total
    u = v - (m[:, None] * v).sum(axis=0) / total
    angular_momentum = (m[:, None] * np.cross(r, u)).sum(axis=0)
    size = np.linalg.norm(angular_momentum)
    axis = angular_momentum / size
    perpendicular2 = (r**2).sum(axis=1) - (r @ axis) ** 2
    inertia = float((m * perpendicular2).sum())
    radius_jupiter_density = (total / (4.0 / 3.0 * math.pi * RHO_JUPITER)) ** (1.0 / 3.0)
    shrunken = 0.4 * total * radius_jupiter_density**2 * 2.0 * math.pi / size
    return Spin(angular_momentum, 2.0 * math.pi * inertia / size, float(shrunken))


def planet_spin(snapshot: object, planet: int = 0) -> Spin:
    """Spin of a planet particle together with its captured envelope (SPEC §8.2, §8.7)."""
    from protodisk.analysis.planet import captured_envelope

    envelope = captured_envelope(snapshot, planet)
    if len(envelope.member_ids) == 0:
        raise ValueError(f"planet: planet {planet} has no captured envelope to spin")
    members = np.isin(snapshot.gas["id"], envelope.member_ids)
    p = snapshot.planets
    return spin(
        np.vstack([p["pos"][planet], snapshot.gas["pos"][members]]),
        np.vstack([p["vel"][planet], snapshot.gas["vel"][members]]),
        np.concatenate([[p["mass"][planet]], snapshot.gas["mass"][members]]),
    )
