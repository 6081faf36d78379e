"""Disks from a grid model (SPEC §7): a 2D (R, z) grid of ρ, T and Ω.

The grid holds the upper half (z ≥ 0) of a disk symmetric about z = 0.
Particles are placed by acceptance/rejection with p(R, z) ∝ R ρ(R, z)
against the constant envelope max p, with alternating signs of z and
uniform azimuths; T and Ω come by bilinear interpolation, v_φ = Ω R.

File format (HDF5 datasets or .npz arrays, names carry the units):

=====================  ============  =====================================
name                   shape         meaning
=====================  ============  =====================================
``radius_au``          (n_R,)        cylindrical radii, increasing, AU
``z_au``               (n_z,)        heights, increasing from 0, AU
``density_msun_au3``   (n_R, n_z)    gas density, Msun/AU³ (≥ 0)
``temperature_k``      (n_R, n_z)    temperature, K (> 0)
``omega_rad_per_yr``   (n_R, n_z)    angular velocity, rad/yr
=====================  ============  =====================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from protodisk import units
from protodisk.ic.disk import gas_softening, with_star_and_planets
from protodisk.ic.models import Disk, Planet, Star
from protodisk.snapshot import Snapshot

GRID_FIELDS = ("radius_au", "z_au", "density_msun_au3", "temperature_k", "omega_rad_per_yr")


class GridFileError(ValueError):
    """A grid model that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class GridModel:
    """A validated (R, z) grid model in the units of its field names."""

    radius_au: np.ndarray
    z_au: np.ndarray
    density_msun_au3: np.ndarray
    temperature_k: np.ndarray
    omega_rad_per_yr: np.ndarray

    @classmethod
    def load(cls, source: str | Path | Mapping[str, np.ndarray]) -> GridModel:
        """Reads a grid from an HDF5 or .npz file, or takes a mapping of arrays."""
        where = "arrays" if isinstance(source, Mapping) else str(source)
        if isinstance(source, Mapping):
            arrays = {k: np.asarray(v, dtype=float) for k, v in source.items()}
        else:
            path = Path(source)
            if not path.is_file():
                raise GridFileError(f"{where}: no such file")
            try:
                if path.suffix == ".npz":
                    with np.load(path) as data:
                        arrays = {k: np.asarray(data[k], dtype=float) for k in data.files}
                else:
                    with h5py.File(path, "r") as data:
                        arrays = {k: np.asarray(data[k], dtype=float) for k in data}
            except (OSError, ValueError, KeyError) as error:
                raise GridFileError(
                    f"{where}: not a readable HDF5 or .npz file ({error})"
                ) from None
        missing = [name for name in GRID_FIELDS if name not in arrays]
        if missing:
            raise GridFileError(f"{where}: missing {', '.join(missing)} (needs {GRID_FIELDS})")
        model = cls(**{name: arrays[name] for name in GRID_FIELDS})
        model._check(where)
        return model

    def _check(self, where: str) -> None:
        for name in ("radius_au", "z_au"):
            axis = getattr(self, name)
            if axis.ndim != 1 or len(axis) < 2 or not np.all(np.diff(axis) > 0):
                raise GridFileError(f"{where}: {name} must be a strictly increasing 1D array")
        if self.radius_au[0] < 0:
            raise GridFileError(f"{where}: radius_au starts at {self.radius_au[0]} (< 0)")
        if self.z_au[0] != 0:
            raise GridFileError(f"{where}: z_au must start at 0 (the midplane), not {self.z_au[0]}")
        shape = (len(self.radius_au), len(self.z_au))
        for name in ("density_msun_au3", "temperature_k", "omega_rad_per_yr"):
            array = getattr(self, name)
            if array.shape != shape:
                raise GridFileError(f"{where}: {name} has shape {array.shape}, expected {shape}")
            if not np.all(np.isfinite(array)):
                raise GridFileError(f"{where}: {name} holds non-finite values")
        if np.any(self.density_msun_au3 < 0) or not np.any(self.density_msun_au3 > 0):
            raise GridFileError(f"{where}: density_msun_au3 must be >= 0 and not all zero")
        if np.any(self.temperature_k <= 0):
            raise GridFileError(f"{where}: temperature_k must be > 0")

    def interpolator(self, values: np.ndarray) -> RegularGridInterpolator:
        """Bilinear interpolation of a grid field at (R, |z|)."""
        return RegularGridInterpolator((self.radius_au, self.z_au), values, method="linear")

    def mass(self) -> float:
        """Gas mass (Msun) of the bilinear model, both halves: 2 ∫∫ 2π R ρ dR dz.

        Exact for the interpolant: within a cell the z integral is the
        trapezoid and the R integrand is quadratic, so Simpson's rule is exact.
        """
        rho, radius, dz = self.density_msun_au3, self.radius_au, np.diff(self.z_au)
        column = 0.5 * ((rho[:, 1:] + rho[:, :-1]) * dz).sum(axis=1)  # ∫ ρ dz at grid radii
        r0, r1 = radius[:-1], radius[1:]
        c0, c1 = column[:-1], column[1:]
        middle = 0.5 * (r0 + r1)
        integral = (r1 - r0) / 6 * (r0 * c0 + 4 * middle * 0.5 * (c0 + c1) + r1 * c1)
        return float(2 * 2 * math.pi * integral.sum())


def from_grid(
    source: str | Path | Mapping[str, np.ndarray],
    n_particles: int,
    seed: int = 1,
    star: Star | None = None,
    planets: Sequence[Planet] = (),
    softening_density_msun_au3: float = Disk().softening_density_msun_au3,
) -> Snapshot:
    """Builds a Snapshot from a grid model (file path or mapping of arrays).

    Gas masses are equal and add up to the grid model's mass; the gas
    softening follows SPEC §3 from that mass; planets start on Keplerian
    orbits; the star sits at the origin with the velocity that makes the
    total momentum zero.
    """
    if n_particles < 100:
        raise ValueError(f"n_particles: {n_particles} is too few (expected >= 100)")
    star = star or Star()
    model = GridModel.load(source)
    density = model.interpolator(model.density_msun_au3)
    rng = np.random.Generator(np.random.MT19937(seed))
    envelope = float(np.max(model.radius_au[:, None] * model.density_msun_au3))
    r_lo, r_hi = model.radius_au[0], model.radius_au[-1]
    z_hi = model.z_au[-1]
    # The expected acceptance rate is known exactly: ∫∫ p / (envelope × area).
    acceptance = model.mass() / (4 * math.pi) / (envelope * (r_hi - r_lo) * z_hi)
    accepted: list[np.ndarray] = []
    count = 0
    while count < n_particles:
        batch = int(min(2e7, max(1024, 1.1 * (n_particles - count) / acceptance)))
        candidate = np.column_stack([rng.uniform(r_lo, r_hi, batch), rng.uniform(0, z_hi, batch)])
        p = candidate[:, 0] * density(candidate)
        keep = candidate[rng.random(batch) * envelope < p]
        accepted.append(keep)
        count += len(keep)
    radius, height = np.concatenate(accepted)[:n_particles].T
    height = np.where(np.arange(n_particles) % 2 == 0, height, -height)
    azimuth = 2.0 * math.pi * rng.random(n_particles)
    at = np.column_stack([radius, np.abs(height)])
    temperature = model.interpolator(model.temperature_k)(at)
    omega = model.interpolator(model.omega_rad_per_yr)(at) / units.CODE_TIME_PER_YEAR
    v_phi = omega * radius
    cos_phi, sin_phi = np.cos(azimuth), np.sin(azimuth)
    gas_mass = model.mass() / n_particles
    gas = {
        "id": np.arange(n_particles, dtype=np.int64),
        "mass": np.full(n_particles, gas_mass),
        "pos": np.column_stack([radius * cos_phi, radius * sin_phi, height]),
        "vel": np.column_stack([-v_phi * sin_phi, v_phi * cos_phi, np.zeros(n_particles)]),
        "softening": np.full(n_particles, gas_softening(gas_mass, softening_density_msun_au3)),
        "temperature": temperature,
    }
    metadata = {
        "builder": "protodisk.ic.from_grid",
        "source": "arrays" if isinstance(source, Mapping) else str(source),
        "n_particles": n_particles,
        "seed": seed,
        "star": star.model_dump(),
        "planets": [p.model_dump() for p in planets],
    }
    # Planets start on Keplerian orbits: the grid's own gravity is not known here.
    return with_star_and_planets(gas, star, planets, lambda a: 0.0, metadata)
