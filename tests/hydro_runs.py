"""Test harness for hydrodynamics runs: a global-step kick-drift-kick leapfrog
over protodisk.sph.hydro (the simulation's block-step integrator is the
integrator's business) and the exact solutions the runs are held to."""

from __future__ import annotations

import numpy as np

from protodisk import sph
from protodisk.reference import lattice, riemann

__all__ = ["courant_step", "evolve", "lattice", "riemann", "total_energy"]

#: Courant factor of the global step.
COURANT = 0.3


def courant_step(
    result: sph.HydroResult, u: np.ndarray, alpha: float, beta: float, courant: float = COURANT
) -> float:
    """Global step: SPEC §6 Courant limit and the falling-energy limit, for every particle."""
    c = result.sound_speed
    dt = courant * result.h / (c + 0.6 * (alpha * c + beta * result.mu_max))
    falling = result.du_dt < 0
    energy = 0.25 * u[falling] / np.abs(result.du_dt[falling])
    return float(min(dt.min(), energy.min(initial=np.inf)))


def evolve(pos, vel, mass, u, t_end, gamma, alpha=1.0, beta=2.0, n_neighbours=32):
    """Advances adiabatic gas to t_end; returns (pos, vel, u, last result, energies)."""
    pos, vel, u = pos.copy(), vel.copy(), u.copy()
    kwargs = {"gamma": gamma, "alpha": alpha, "beta": beta, "n_neighbours": n_neighbours}
    result = sph.hydro(pos, vel, mass, u, "adiabatic", **kwargs)
    energies = [total_energy(vel, mass, u)]
    t = 0.0
    while t < t_end * (1 - 1e-12):
        dt = min(courant_step(result, u, alpha, beta), t_end - t)
        vel_half = vel + 0.5 * dt * result.acc
        u_half = np.maximum(u + 0.5 * dt * result.du_dt, 0.0)
        pos = pos + dt * vel_half
        predicted_vel = vel_half + 0.5 * dt * result.acc
        predicted_u = np.maximum(u_half + 0.5 * dt * result.du_dt, 0.0)
        result = sph.hydro(pos, predicted_vel, mass, predicted_u, "adiabatic", **kwargs)
        vel = vel_half + 0.5 * dt * result.acc
        u = np.maximum(u_half + 0.5 * dt * result.du_dt, 0.0)
        t += dt
        energies.append(total_energy(vel, mass, u))
    return pos, vel, u, result, np.array(energies)


def total_energy(vel, mass, u):
    """Kinetic plus thermal energy."""
    return float(np.sum(mass * (0.5 * np.sum(vel**2, axis=1) + u)))
