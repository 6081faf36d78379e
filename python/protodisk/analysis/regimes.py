"""Gaps, the Jacobi constant, and the classification of a run (SPEC §8.5, §8.8)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protodisk.analysis.rates import fit_rate

TYPE_I, GAP, TRIGGERED, UNSTABLE, STABLE = (
    "Type I migration",
    "gap formation",
    "planet-triggered fragmentation",
    "unstable disk",
    "stable disk",
)


@dataclass(frozen=True)
class Gap:
    """Whether and when the planet stopped migrating."""

    opened: bool
    time_years: float | None


def gap_opening(
    history: object, window_years: float = 30.0, threshold_au_per_yr: float = 2e-4
) -> Gap:
    """The first time at which |da/dt| over the trailing ``window_years`` falls
    below the threshold and stays below it to the end of the run."""
    t = np.asarray(history["time_years"], dtype=float)
    a = np.asarray(history["a_au"], dtype=float)
    ends = [k for k in range(len(t)) if t[k] - t[0] >= window_years]
    slow = []
    for k in ends:
        window = (t[k] - window_years, t[k])
        if np.sum((t >= window[0]) & (t <= window[1])) < 3:
            slow.append(False)
            continue
        slow.append(abs(fit_rate(t, a, window).value) < threshold_au_per_yr)
    for position, k in enumerate(ends):
        if all(slow[position:]):
            return Gap(True, float(t[k]))
    return Gap(False, None)


def gap_depth(centres_au: np.ndarray, sigma: np.ndarray, a_au: float, hill_au: float) -> float:
    """1 − ⟨Σ⟩/⟨Σ_fit⟩ over the bins with |R − a| < 2 r_H, with Σ_fit the power
    law through the flanks 2 r_H < |R − a| < 6 r_H: 0 for an undisturbed disk,
    1 for an empty gap."""
    offset = np.abs(centres_au - a_au)
    inside = (offset < 2 * hill_au) & (sigma > 0)
    flanks = (offset > 2 * hill_au) & (offset < 6 * hill_au) & (sigma > 0)
    if inside.sum() == 0 or flanks.sum() < 2:
        raise ValueError("centres_au: the bins do not resolve the planet's orbit and its flanks")
    slope, intercept = np.polyfit(np.log(centres_au[flanks]), np.log(sigma[flanks]), 1)
    expected = np.exp(intercept) * centres_au[inside] ** slope
    return float(1.0 - np.mean(sigma[inside]) / np.mean(expected))


def effective_potential(x: np.ndarray, y: np.ndarray, mass_ratio: float) -> np.ndarray:
    """Φ_eff of the circular restricted three-body problem in its rotating frame
    (units: separation 1, G (M_* + M_p) = 1; star at (−μ, 0), planet at (1 − μ, 0)):
    Φ_eff = −(1 − μ)/r_* − μ/r_p − (x² + y²)/2. Zero-velocity curves are its
    contours at −C_J/2."""
    mu = mass_ratio
    r_star = np.hypot(x + mu, y)
    r_planet = np.hypot(x - 1 + mu, y)
    return -(1 - mu) / r_star - mu / r_planet - 0.5 * (x**2 + y**2)


def jacobi_constant(snapshot: object, planet: int = 0) -> np.ndarray:
    """C_J = −2 Φ_eff − v_rot² of every gas particle, in the units of
    ``effective_potential``, the frame rotating with the star–planet line."""
    star, p = snapshot.star, snapshot.planets
    m_star, m_planet = star["mass"][0], p["mass"][planet]
    total = m_star + m_planet
    barycentre = (m_star * star["pos"][0] + m_planet * p["pos"][planet]) / total
    bary_velocity = (m_star * star["vel"][0] + m_planet * p["vel"][planet]) / total
    separation_vector = p["pos"][planet] - star["pos"][0]
    separation = np.linalg.norm(separation_vector)
    relative_velocity = p["vel"][planet] - star["vel"][0]
    omega = np.cross(separation_vector, relative_velocity)[2] / separation**2
    x_axis = separation_vector / separation
    y_axis = np.cross([0.0, 0.0, 1.0], x_axis)
    offset = snapshot.gas["pos"] - barycentre
    x, y = offset @ x_axis / separation, offset @ y_axis / separation
    velocity = snapshot.gas["vel"] - bary_velocity
    # Velocity in the rotating frame: v − Ω × r, then in units of Ω a.
    v_rot = velocity - np.cross([0.0, 0.0, omega], offset)
    scale = omega * separation
    vx, vy = v_rot @ x_axis / scale, v_rot @ y_axis / scale
    return -2 * effective_potential(x, y, m_planet / total) - (vx**2 + vy**2)


def classify(gap: Gap, clumps_exterior_to_planet: int, clumps_in_planet_free_twin: int) -> str:
    """The regime of a run by SPEC §8.8's criteria, strongest first."""
    if clumps_in_planet_free_twin > 0:
        return UNSTABLE
    if clumps_exterior_to_planet > 0:
        return TRIGGERED
    if gap.opened:
        return GAP
    return TYPE_I


def classify_disk(clumps_formed: int) -> str:
    """The regime of a run without planets: an unstable disk when any bound clump
    formed in it (the planet-free twin of SPEC §8.8), else a stable disk."""
    return UNSTABLE if clumps_formed > 0 else STABLE


def l4_jacobi_constant(mass_ratio: float) -> float:
    """C_J at the L4/L5 points: 3 − μ(1 − μ)."""
    return 3.0 - mass_ratio * (1.0 - mass_ratio)
