"""Disks from grid models (SPEC §7): the power-law disk through a grid and back."""

import math

import h5py
import numpy as np
import pytest

from protodisk import ic, units
from protodisk.ic.disk import midplane_density_scale, surface_density

DISK = ic.Disk()


def power_law_grid(n_r=300, n_z=400):
    """The standard disk's ρ, T and Keplerian Ω on an (R, z) grid, units of GRID_FIELDS."""
    radius = np.linspace(0.5, 27.0, n_r)
    z = np.linspace(0.0, 4 * DISK.aspect_ratio * DISK.r_out_au, n_z)
    r, zz = np.meshgrid(radius, z, indexing="ij")
    inside = (r > DISK.r_in_au) & (r < DISK.r_out_au)
    rho = np.where(
        inside,
        midplane_density_scale(DISK)
        * r**-2.5
        * np.exp(-(zz**2) / (2 * (DISK.aspect_ratio * r) ** 2)),
        0.0,
    )
    temperature = 538.0 / r
    omega = units.CODE_TIME_PER_YEAR * r**-1.5  # Keplerian, rad/yr
    return {
        "radius_au": radius,
        "z_au": z,
        "density_msun_au3": rho,
        "temperature_k": temperature,
        "omega_rad_per_yr": omega,
    }


@pytest.fixture(scope="module")
def imported():
    return ic.from_grid(power_law_grid(), n_particles=40_000, seed=3)


def test_surface_density_and_thickness_are_reproduced(imported):
    pos = imported.gas["pos"]
    radius = np.hypot(pos[:, 0], pos[:, 1])
    edges = np.geomspace(2.0, 20.0, 9)
    counts, _ = np.histogram(radius, edges)
    sigma = counts * imported.gas["mass"][0] / (np.pi * np.diff(edges**2))
    centres = np.sqrt(edges[1:] * edges[:-1])
    # Σ of a bin: the analytic R^-3/2 law averaged over the bin's area.
    expected = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        r = np.linspace(a, b, 400)
        bin_mass = np.trapezoid(2 * np.pi * r * surface_density(r, DISK), r)
        expected.append(bin_mass / (np.pi * (b**2 - a**2)))
    assert np.allclose(sigma, expected, rtol=0.05), (centres, sigma / expected)
    for lo, hi in [(2, 5), (5, 10), (10, 20)]:
        band = (radius > lo) & (radius < hi)
        rms = math.sqrt(np.mean((pos[band, 2] / radius[band]) ** 2))
        assert rms == pytest.approx(DISK.aspect_ratio, rel=0.05)


def test_total_mass_and_no_particle_where_the_density_vanishes(imported):
    assert imported.gas["mass"].sum() == pytest.approx(DISK.mass_msun, rel=0.01)
    radius = np.hypot(imported.gas["pos"][:, 0], imported.gas["pos"][:, 1])
    grid = power_law_grid()
    density = ic.GridModel.load(grid).interpolator(grid["density_msun_au3"])
    at = np.column_stack([radius, np.abs(imported.gas["pos"][:, 2])])
    assert np.all(density(at) > 0)
    assert np.sum(imported.gas["pos"][:, 2] > 0) == len(radius) // 2  # signs alternate


def test_velocities_and_temperatures_are_interpolated(imported):
    pos, vel = imported.gas["pos"], imported.gas["vel"]
    radius = np.hypot(pos[:, 0], pos[:, 1])
    v_phi = (pos[:, 0] * vel[:, 1] - pos[:, 1] * vel[:, 0]) / radius
    # Linear interpolation across ΔR = 0.09 AU errs by ΔR²/8 · |f''/f| ≤ 4e-3 at 1 AU.
    assert np.allclose(v_phi, radius**-0.5, rtol=5e-3)
    assert np.allclose(imported.gas["temperature"], 538.0 / radius, rtol=5e-3)


def test_files_in_both_formats_give_the_same_disk(tmp_path):
    grid = power_law_grid(60, 80)
    np.savez(tmp_path / "grid.npz", **grid)
    with h5py.File(tmp_path / "grid.h5", "w") as f:
        for name, values in grid.items():
            f[name] = values
    a = ic.from_grid(tmp_path / "grid.npz", n_particles=1000, seed=2)
    b = ic.from_grid(tmp_path / "grid.h5", n_particles=1000, seed=2)
    assert np.array_equal(a.gas["pos"], b.gas["pos"])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda g: g.pop("temperature_k"), "missing temperature_k"),
        (lambda g: g.update(z_au=g["z_au"] + 0.1), "z_au must start at 0"),
        (lambda g: g.update(radius_au=g["radius_au"][::-1]), "radius_au must be"),
        (lambda g: g.update(temperature_k=-g["temperature_k"]), "temperature_k must be > 0"),
        (lambda g: g.update(density_msun_au3=g["density_msun_au3"][:, :5]), "density_msun_au3 has"),
        (lambda g: g.update(density_msun_au3=-g["density_msun_au3"]), "density_msun_au3 must"),
    ],
)
def test_malformed_grids_are_refused(change, message):
    grid = power_law_grid(20, 30)
    change(grid)
    with pytest.raises(ic.GridFileError, match=message):
        ic.from_grid(grid, n_particles=1000)


def test_unreadable_and_missing_files_are_refused(tmp_path):
    (tmp_path / "bad.h5").write_bytes(b"not an hdf5 file")
    with pytest.raises(ic.GridFileError, match="bad.h5: not a readable"):
        ic.from_grid(tmp_path / "bad.h5", n_particles=1000)
    with pytest.raises(ic.GridFileError, match="no such file"):
        ic.from_grid(tmp_path / "missing.npz", n_particles=1000)
