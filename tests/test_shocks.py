"""Sod shock tube and Sedov–Taylor blast against their exact solutions (SPEC §4).

Both run adiabatic SPH (α = 1, β = 2, Balsara on) with the global-step
leapfrog of hydro_runs on cubic lattices, with 64 neighbours: on a cubic
lattice the default 32 puts h at exactly one spacing and the second shell on
the kernel's edge, too few neighbours to carry a density jump of 8.
"""

import numpy as np
import pytest
from hydro_runs import evolve, lattice, riemann

from protodisk.reference import sedov_start, shock_front

NEIGHBOURS = 64


def sod(spacing: float):
    """Sod's problem (ρ, P) = (1, 1) | (0.125, 0.1), γ = 1.4, at t = 0.2.

    A tube x ∈ [−1, 1] with free ends and free sides |y|, |z| ≤ 0.6: by t = 0.2
    the waves from the ends and sides travel at most c t ≈ 0.24, so the core
    |x| < 0.45, |y|, |z| < 0.25 sees the one-dimensional problem. Equal
    particle masses: the right lattice has twice the spacing.
    """
    left = lattice((-1.0, -0.6, -0.6), (0.0, 0.6, 0.6), spacing)
    right = lattice((0.0, -0.6, -0.6), (1.0, 0.6, 0.6), 2 * spacing)
    pos = np.vstack([left, right])
    mass = np.full(len(pos), spacing**3)
    u = np.where(pos[:, 0] < 0, 1.0 / (0.4 * 1.0), 0.1 / (0.4 * 0.125))
    pos, vel, u, result, energies = evolve(
        pos, np.zeros_like(pos), mass, u, 0.2, 1.4, n_neighbours=NEIGHBOURS
    )
    core = (np.abs(pos[:, 0]) < 0.45) & np.all(np.abs(pos[:, 1:]) < 0.25, axis=1)
    exact = riemann((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 1.4, pos[core, 0], 0.2)
    errors = {
        "rho": np.mean(np.abs(result.rho[core] - exact[:, 0])),
        "v": np.mean(np.abs(vel[core, 0] - exact[:, 1])),
        "P": np.mean(np.abs(result.pressure[core] - exact[:, 2])),
    }
    return errors, energies


@pytest.fixture(scope="module")
def sod_runs():
    return {spacing: sod(spacing) for spacing in (0.08, 0.06)}


def test_sod_density_l1_error_is_bounded_and_falls_with_resolution(sod_runs):
    # The shock and the contact (jumps of 0.14 and 0.16) are spread over
    # ~3h ≈ 0.23 at spacing 0.06 (h ≈ 1.26 spacings), which alone gives an L1
    # of ≈ 0.04 over the 0.9-long core; the bound allows that plus noise.
    coarse, fine = sod_runs[0.08][0], sod_runs[0.06][0]
    assert fine["rho"] < 0.05
    assert fine["rho"] < 0.8 * coarse["rho"]
    # Pressure carries the blip of standard SPH at the contact on top.
    assert fine["v"] < 0.1 and fine["P"] < 0.07


def test_adiabatic_run_conserves_total_energy(sod_runs):
    energies = sod_runs[0.06][1]
    assert np.max(np.abs(energies / energies[0] - 1)) < 1e-3


def test_sedov_blast_shock_radius():
    """E = 1 into cold gas of ρ = 1, γ = 5/3: R = 1.15167 (E t²/ρ)^(1/5).

    The shock front is where the radial density profile falls halfway from
    its peak back to the ambient density; 32³ particles in [−0.5, 0.5]³.
    """
    pos, mass, u = sedov_start(32)
    t_end = 0.05
    pos, _, _, result, _ = evolve(
        pos, np.zeros_like(pos), mass, u, t_end, 5.0 / 3.0, n_neighbours=NEIGHBOURS
    )
    _, profile, shock = shock_front(pos, result.rho)
    peak = int(np.argmax(profile))
    expected = 1.15167 * t_end**0.4
    assert shock == pytest.approx(expected, rel=0.05)
    assert profile[peak] > 2.0  # the compressed shell (4 for a resolved strong shock)
