"""Analytic solutions and set-ups the tests and the validation hold the code to:
the ideal-gas Riemann problem (Sod's shock tube), the Sedov–Taylor blast
radius, the Evrard sphere, and cubic lattices to start them on."""

from __future__ import annotations

import math

import numpy as np


def lattice(lo: tuple, hi: tuple, spacing: float) -> np.ndarray:
    """Points of a cubic lattice filling the box lo..hi (cell centres), AU."""
    axes = [np.arange(a + 0.5 * spacing, b, spacing) for a, b in zip(lo, hi, strict=True)]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T.copy()


def riemann(left: tuple, right: tuple, gamma: float, x: np.ndarray, t: float) -> np.ndarray:
    """Exact solution (ρ, v, P) of the ideal-gas Riemann problem at x/t (Toro 2009, ch. 4).

    left, right: (ρ, v, P) on either side of x = 0 at t = 0.
    """
    (rho_l, v_l, p_l), (rho_r, v_r, p_r) = left, right
    c_l, c_r = math.sqrt(gamma * p_l / rho_l), math.sqrt(gamma * p_r / rho_r)

    def side(p: float, rho: float, pk: float, ck: float) -> tuple[float, float]:
        if p > pk:  # shock
            a, b = 2 / ((gamma + 1) * rho), (gamma - 1) / (gamma + 1) * pk
            f = (p - pk) * math.sqrt(a / (p + b))
            df = math.sqrt(a / (b + p)) * (1 - (p - pk) / (2 * (b + p)))
        else:  # rarefaction
            f = 2 * ck / (gamma - 1) * ((p / pk) ** ((gamma - 1) / (2 * gamma)) - 1)
            df = (p / pk) ** (-(gamma + 1) / (2 * gamma)) / (rho * ck)
        return f, df

    p = 0.5 * (p_l + p_r)
    for _ in range(100):
        fl, dfl = side(p, rho_l, p_l, c_l)
        fr, dfr = side(p, rho_r, p_r, c_r)
        step = (fl + fr + v_r - v_l) / (dfl + dfr)
        p = max(p - step, 1e-12)
        if abs(step) < 1e-14 * p:
            break
    v_star = 0.5 * (v_l + v_r) + 0.5 * (side(p, rho_r, p_r, c_r)[0] - side(p, rho_l, p_l, c_l)[0])
    g1 = (gamma - 1) / (gamma + 1)
    out = np.empty((len(x), 3))
    for i, s in enumerate(np.asarray(x) / t):
        if s < v_star:
            rho, v0, pk, ck, sign = rho_l, v_l, p_l, c_l, -1
        else:
            rho, v0, pk, ck, sign = rho_r, v_r, p_r, c_r, 1
        if p > pk:  # shock on this side
            shock_speed = v0 + sign * ck * math.sqrt(
                (gamma + 1) / (2 * gamma) * p / pk + (gamma - 1) / (2 * gamma)
            )
            behind = sign * (s - shock_speed) < 0
            rho_star = rho * (p / pk + g1) / (g1 * p / pk + 1)
            out[i] = (rho_star, v_star, p) if behind else (rho, v0, pk)
        else:
            c_star = ck * (p / pk) ** ((gamma - 1) / (2 * gamma))
            head, tail = v0 + sign * ck, v_star + sign * c_star
            if sign * (s - head) > 0:
                out[i] = (rho, v0, pk)
            elif sign * (s - tail) < 0:
                out[i] = (rho * (p / pk) ** (1 / gamma), v_star, p)
            else:
                v = 2 / (gamma + 1) * (-sign * ck + (gamma - 1) / 2 * v0 + s)
                c = -sign * (v - s)
                rho_fan = rho * (c / ck) ** (2 / (gamma - 1))
                out[i] = (rho_fan, v, pk * (c / ck) ** (2 * gamma / (gamma - 1)))
    return out


#: ξ_0 of the Sedov–Taylor solution for γ = 5/3.
SEDOV_XI_5_3 = 1.15167


def sedov_radius(energy: float, density: float, t: float, gamma: float = 5.0 / 3.0) -> float:
    """Shock radius R = ξ_0 (E t²/ρ)^(1/5) of the Sedov–Taylor blast (ξ_0 = 1.15167 for γ = 5/3)."""
    if abs(gamma - 5.0 / 3.0) > 1e-9:
        raise ValueError(f"gamma = {gamma}: ξ_0 is tabulated here for γ = 5/3 only")
    return SEDOV_XI_5_3 * (energy * t**2 / density) ** 0.2


def evrard_sphere(n: int, seed: int = 1) -> np.ndarray:
    """Positions of the Evrard sphere (M = R = 1, ρ ∝ 1/r): r = sqrt(U), isotropic."""
    rng = np.random.Generator(np.random.MT19937(seed))
    r = np.sqrt(rng.random(n))
    cos_theta = 2.0 * rng.random(n) - 1.0
    phi = 2.0 * math.pi * rng.random(n)
    sin_theta = np.sqrt(1.0 - cos_theta**2)
    x, y = r * sin_theta * np.cos(phi), r * sin_theta * np.sin(phi)
    return np.column_stack([x, y, r * cos_theta])


def sedov_start(cells: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Sedov blast's start: cells³ particles on a lattice in [−0.5, 0.5]³ of
    density 1, cold (u = 1e-6) but for E = 1 spread over the central few cells.
    Returns positions, masses and specific internal energies."""
    spacing = 1.0 / cells
    pos = lattice((-0.5,) * 3, (0.5,) * 3, spacing)
    mass = np.full(len(pos), spacing**3)
    weight = np.clip(1 - np.linalg.norm(pos, axis=1) / (4 * spacing), 0, None) ** 2
    return pos, mass, 1e-6 + weight / np.sum(weight * mass)


def shock_front(
    pos: np.ndarray, rho: np.ndarray, ambient: float = 1.0, r_max: float = 0.5, bins: int = 50
) -> tuple[np.ndarray, np.ndarray, float]:
    """The radial density profile (bin centres, mean ρ per bin; 0 in empty bins,
    e.g. an evacuated centre) and the radius where it falls halfway from its
    peak back to ``ambient`` beyond the peak, interpolated between bins."""
    edges = np.linspace(0.0, r_max, bins + 1)
    which = np.digitize(np.linalg.norm(pos, axis=1), edges) - 1
    profile = np.array([rho[which == k].mean() if np.any(which == k) else 0.0 for k in range(bins)])
    centres = 0.5 * (edges[1:] + edges[:-1])
    peak = int(np.argmax(profile))
    half = 0.5 * (profile[peak] + ambient)
    after = peak + int(np.argmax(profile[peak:] < half))
    fraction = (profile[after - 1] - half) / (profile[after - 1] - profile[after])
    return (
        centres,
        profile,
        float(centres[after - 1] + fraction * (centres[after] - centres[after - 1])),
    )
