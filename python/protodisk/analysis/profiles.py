"""Disk structure (SPEC §8.4): Σ(R), the (R, φ) map and δΣ/Σ, azimuthal modes
and their power at the Lindblad resonances, and Toomre Q(R) of a snapshot.
Radii and azimuths are measured from the star, in the disk plane."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from protodisk import units


def _polar(snapshot: object) -> tuple[np.ndarray, np.ndarray]:
    offset = snapshot.gas["pos"] - snapshot.star["pos"][0]
    return np.hypot(offset[:, 0], offset[:, 1]), np.arctan2(offset[:, 1], offset[:, 0])


def surface_density(snapshot: object, edges_au: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Azimuthally averaged Σ(R) (Msun/AU²) in radial bins: (bin centres in AU, Σ)."""
    edges = np.asarray(edges_au, dtype=float)
    radius, _ = _polar(snapshot)
    mass, _ = np.histogram(radius, edges, weights=snapshot.gas["mass"])
    return 0.5 * (edges[1:] + edges[:-1]), mass / (math.pi * np.diff(edges**2))


def surface_density_map(snapshot: object, edges_au: ArrayLike, n_phi: int = 64) -> np.ndarray:
    """Σ on an (R, φ) grid, Msun/AU², shape (n_R, n_phi)."""
    edges = np.asarray(edges_au, dtype=float)
    radius, azimuth = _polar(snapshot)
    phi_edges = np.linspace(-math.pi, math.pi, n_phi + 1)
    mass, _, _ = np.histogram2d(radius, azimuth, (edges, phi_edges), weights=snapshot.gas["mass"])
    area = 0.5 * np.diff(edges**2)[:, None] * np.diff(phi_edges)[None, :]
    return mass / area


def largest_relative_deviation(sigma_map: np.ndarray) -> np.ndarray:
    """max over φ of |δΣ/Σ| at each radius of an (R, φ) map."""
    mean = sigma_map.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.nanmax(np.abs(sigma_map / mean - 1.0), axis=1)


def fourier_modes(snapshot: object, edges_au: ArrayLike, m_max: int = 20) -> np.ndarray:
    """Amplitudes |Σ_j m_j e^{−i m φ_j}| / Σ_j m_j of δΣ/Σ in each ring, for m = 1…m_max.

    Shape (n_R, m_max); for Σ ∝ 1 + A cos(m φ) the amplitude of mode m is A/2
    times 2 = A (the one-sided convention: cos(mφ) counts fully).
    """
    edges = np.asarray(edges_au, dtype=float)
    radius, azimuth = _polar(snapshot)
    ring = np.digitize(radius, edges) - 1
    out = np.zeros((len(edges) - 1, m_max))
    mass = snapshot.gas["mass"]
    for k in range(len(edges) - 1):
        inside = ring == k
        total = mass[inside].sum()
        if total == 0:
            continue
        m = np.arange(1, m_max + 1)[:, None]
        phases = np.exp(-1j * m * azimuth[inside][None, :])
        out[k] = 2.0 * np.abs(phases @ mass[inside]) / total
    return out


def lindblad_radii(planet_a_au: float, m: int) -> tuple[float, float]:
    """Inner and outer Lindblad resonances R_L = (1 ∓ 1/m)^(2/3) a_p, AU."""
    return planet_a_au * (1 - 1 / m) ** (2 / 3), planet_a_au * (1 + 1 / m) ** (2 / 3)


@dataclass(frozen=True)
class ResonancePower:
    """Amplitude of mode m at its inner and outer Lindblad resonance."""

    m: int
    inner: float
    outer: float


def power_at_lindblad_resonances(
    modes: np.ndarray, centres_au: np.ndarray, planet_a_au: float
) -> list[ResonancePower]:
    """Mode amplitudes interpolated at each m's Lindblad resonances (m ≥ 2 for the inner one)."""
    out = []
    for m in range(1, modes.shape[1] + 1):
        inner, outer = lindblad_radii(planet_a_au, m)
        amplitude = modes[:, m - 1]
        at_inner, at_outer = np.interp(
            [inner, outer], centres_au, amplitude, left=np.nan, right=np.nan
        )
        out.append(ResonancePower(m, float(at_inner) if m > 1 else math.nan, float(at_outer)))
    return out


def toomre_q_profile(
    snapshot: object, edges_au: ArrayLike, mu: float = 2.0
) -> tuple[np.ndarray, np.ndarray]:
    """Toomre Q(R) = c_s κ/(π G Σ) of a snapshot: c_s from the mean gas
    temperature in each ring (isothermal, mean molecular weight μ), κ from the
    ring-mean rotation curve (κ² = R dΩ²/dR + 4Ω²), Σ from the particles.
    Use rings narrow enough for the rotation curve's slope to be resolved."""
    centres, sigma = surface_density(snapshot, edges_au)
    offset = snapshot.gas["pos"] - snapshot.star["pos"][0]
    velocity = snapshot.gas["vel"] - snapshot.star["vel"][0]
    radius = np.hypot(offset[:, 0], offset[:, 1])
    angular_velocity = (offset[:, 0] * velocity[:, 1] - offset[:, 1] * velocity[:, 0]) / radius**2
    ring = np.digitize(radius, np.asarray(edges_au, dtype=float)) - 1
    valid = (ring >= 0) & (ring < len(centres))
    mass = snapshot.gas["mass"][valid]

    def ring_mean(quantity: np.ndarray) -> np.ndarray:
        sums = np.bincount(ring[valid], weights=mass * quantity[valid], minlength=len(centres))
        return sums / np.bincount(ring[valid], weights=mass, minlength=len(centres))

    with np.errstate(invalid="ignore", divide="ignore"):
        omega = ring_mean(angular_velocity)
        temperature = ring_mean(snapshot.gas["temperature"])
        # κ² = R dΩ²/dR + 4Ω² = Ω² (d ln Ω²/d ln R + 4): the logarithmic slope
        # is smooth for power laws, where the two terms nearly cancel.
        kappa2 = omega**2 * (np.gradient(np.log(omega**2), np.log(centres)) + 4)
        sound_speed = np.sqrt(temperature / units.kelvin_per_code_specific_energy(mu))
        q = sound_speed * np.sqrt(np.clip(kappa2, 0, None)) / (math.pi * units.G * sigma)
    q[sigma == 0] = np.nan
    return centres, q
