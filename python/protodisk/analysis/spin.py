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
