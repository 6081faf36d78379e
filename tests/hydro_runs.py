"""Test harness for hydrodynamics runs: a global-step kick-drift-kick leapfrog
over protodisk.sph.hydro (the simulation's block-step integrator is the
integrator's business) and the exact solutions the runs are held to."""

from __future__ import annotations

import math

import numpy as np

from protodisk import sph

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


def lattice(lo, hi, spacing):
    """Points of a cubic lattice filling the box lo..hi (cell centres)."""
    axes = [np.arange(a + 0.5 * spacing, b, spacing) for a, b in zip(lo, hi, strict=True)]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T.copy()


def riemann(left, right, gamma, x, t):
    """Exact solution (ρ, v, P) of the ideal-gas Riemann problem at x/t (Toro 2009, ch. 4).

    left, right: (ρ, v, P) on either side of x = 0 at t = 0.
    """
    (rho_l, v_l, p_l), (rho_r, v_r, p_r) = left, right
    c_l, c_r = math.sqrt(gamma * p_l / rho_l), math.sqrt(gamma * p_r / rho_r)

    def side(p, rho, pk, ck):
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
