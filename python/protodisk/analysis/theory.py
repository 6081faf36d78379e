"""Linear theory for comparison (SPEC §8.9): the type-I migration rate of
Tanaka, Takeuchi & Ward (2002, eq. 70; 3D isothermal disk),

    da/dt = −(2.728 + 1.082 α_Σ) (M_p/M_*) (Σ_p a²/M_*) (a/H_p)² a Ω_p,

i.e. da/dt = 2Γ/(M_p a Ω_p) with their torque
Γ = −(1.364 + 0.541 α_Σ) (q/h)² Σ_p a⁴ Ω_p² (q = M_p/M_*, h = H_p/a),
evaluated from a run's own disk at the planet's orbit: Σ_p and
α_Σ = −d ln Σ/d ln R from a power law fitted to the gas over a ± 2 H_p,
H_p = c_s/Ω_p with the isothermal sound speed of the gas temperature there,
and the Keplerian Ω_p = sqrt(G M_*/a³) of the star.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from protodisk import units
from protodisk.analysis.orbit import planet_orbit

#: TTW02 eq. 70 coefficients of da/dt: −(A + B α_Σ) ... (twice those of the torque).
TANAKA_RATE_CONSTANT = 2.728
TANAKA_RATE_SLOPE = 1.082
#: Half-width of the annulus around the planet that Σ and T are fitted over, in H_p.
FIT_HALF_WIDTH_SCALE_HEIGHTS = 2.0
#: Fewest gas particles the annulus must hold for a fit.
MIN_FIT_PARTICLES = 20


def tanaka_migration_rate(
    a_au: float,
    sigma_msun_per_au2: float,
    aspect_ratio: float,
    alpha_sigma: float,
    planet_mass_msun: float,
    star_mass_msun: float = 1.0,
) -> float:
    """The TTW02 type-I migration rate da/dt in AU/yr (negative: inward for α_Σ > −2.52).

    Args:
        a_au: the planet's semi-major axis, AU.
        sigma_msun_per_au2: gas surface density Σ_p at a, Msun/AU².
        aspect_ratio: h = H_p/a at the planet (dimensionless).
        alpha_sigma: α_Σ = −d ln Σ/d ln R at the planet (1.5 for Σ ∝ R^-3/2).
        planet_mass_msun, star_mass_msun: masses, Msun.
    """
    for name, value in (
        ("a_au", a_au),
        ("sigma_msun_per_au2", sigma_msun_per_au2),
        ("aspect_ratio", aspect_ratio),
        ("planet_mass_msun", planet_mass_msun),
        ("star_mass_msun", star_mass_msun),
    ):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: expected a finite number > 0")
    if not math.isfinite(alpha_sigma):
        raise ValueError(f"alpha_sigma = {alpha_sigma!r}: expected a finite number")
    omega = math.sqrt(units.G * star_mass_msun / a_au**3)  # per code time
    rate_code = (
        -(TANAKA_RATE_CONSTANT + TANAKA_RATE_SLOPE * alpha_sigma)
        * (planet_mass_msun / star_mass_msun)
        * (sigma_msun_per_au2 * a_au**2 / star_mass_msun)
        / aspect_ratio**2
        * a_au
        * omega
    )
    return rate_code * units.CODE_TIME_PER_YEAR


def tanaka_torque(
    a_au: float,
    sigma_msun_per_au2: float,
    aspect_ratio: float,
    alpha_sigma: float,
    planet_mass_msun: float,
    star_mass_msun: float = 1.0,
) -> float:
    """The TTW02 torque Γ = −(1.364 + 0.541 α_Σ)(q/h)² Σ_p a⁴ Ω_p² in Msun AU² yr⁻²
    (arguments as for ``tanaka_migration_rate``)."""
    rate = tanaka_migration_rate(
        a_au, sigma_msun_per_au2, aspect_ratio, alpha_sigma, planet_mass_msun, star_mass_msun
    )
    omega_per_yr = math.sqrt(units.G * star_mass_msun / a_au**3) * units.CODE_TIME_PER_YEAR
    return 0.5 * rate * planet_mass_msun * a_au * omega_per_yr


@dataclass(frozen=True)
class LinearTheory:
    """The TTW02 rate of a snapshot's planet and the inputs it was evaluated from."""

    #: da/dt, AU/yr.
    migration_rate_au_per_yr: float
    #: The planet's heliocentric semi-major axis, AU.
    a_au: float
    #: Σ_p at a from the fitted power law, Msun/AU².
    sigma_msun_per_au2: float
    #: h = H_p/a with H_p = c_s/Ω_p.
    aspect_ratio: float
    #: α_Σ = −d ln Σ/d ln R over the fit annulus.
    alpha_sigma: float
    #: Keplerian Ω_p = sqrt(G M_*/a³), rad/yr.
    omega_per_yr: float
    #: Isothermal sound speed at a, AU/yr.
    sound_speed_au_per_yr: float
    planet_mass_msun: float
    star_mass_msun: float
    #: (inner, outer) radius of the fit annulus a ± 2 H_p, AU.
    fit_range_au: tuple[float, float]
    #: Gas particles in the annulus.
    fit_particles: int
    #: Time of the snapshot evaluated, years.
    time_years: float

    def as_dict(self, prefix: str = "linear_theory_") -> dict:
        """Flat ``{prefix + field: value}`` (the tuple as a list), for JSON and tables."""
        return {
            f"{prefix}{k}": list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()
        }


def _power_law_exponent(radius: np.ndarray, weight: np.ndarray, low: float, high: float) -> float:
    """Maximum-likelihood k of a density ∝ R^k on [low, high] for weighted samples
    R (the mass of a disk with Σ ∝ R^-α has k = 1 − α per unit R)."""
    mean_log = float(np.average(np.log(radius), weights=weight))

    def mean_log_of(k: float) -> float:
        # <ln R> of p(R) ∝ R^k on [low, high]; s = k + 1.
        s = k + 1.0
        ll, lh = math.log(low), math.log(high)
        if abs(s) < 1e-8:
            return 0.5 * (ll + lh)
        x_low, x_high = s * ll, s * lh
        # (R^s ln R / s − R^s / s²) evaluated, divided by R^s / s.
        shift = max(x_low, x_high)
        e_low, e_high = math.exp(x_low - shift), math.exp(x_high - shift)
        return (e_high * lh - e_low * ll) / (e_high - e_low) - 1.0 / s

    # <ln R> grows monotonically with k: bisect.
    lo_k, hi_k = -60.0, 60.0
    for _ in range(200):
        mid = 0.5 * (lo_k + hi_k)
        if mean_log_of(mid) < mean_log:
            lo_k = mid
        else:
            hi_k = mid
    return 0.5 * (lo_k + hi_k)


def linear_theory(snapshot: object, planet: int = 0, mu: float | None = None) -> LinearTheory:
    """The TTW02 rate of a planet in a snapshot's disk (SPEC §8.9; use the run's first
    snapshot, the initial disk).

    a is the planet particle's heliocentric semi-major axis; the star's mass is
    the star particle's. H_p = c_s/Ω_p needs c_s, which needs Σ's fit annulus
    a ± 2 H_p: starting from the gas within 10% of a, c_s at a comes from a
    power law fitted to the gas temperatures (T = K c_s², μ from the snapshot's
    metadata, else 2), then the annulus is redrawn, twice more. Over the final
    annulus α_Σ is the maximum-likelihood power law of the gas mass per radius,
    and Σ_p = that power law's value at a, normalised to the annulus mass.

    Raises:
        ValueError: no such planet, or fewer than 20 gas particles around a.
    """
    star_mass = float(snapshot.star["mass"][0])
    if snapshot.count("planets") <= planet or planet < 0:
        raise ValueError(
            f"planet: the snapshot has {snapshot.count('planets')} planet(s), no {planet}"
        )
    planet_mass = float(snapshot.planets["mass"][planet])
    a = planet_orbit(snapshot, planet).a_au
    if not (math.isfinite(a) and a > 1e-100):
        raise ValueError(f"planet {planet}: a = {a!r} AU (expected a bound orbit, a finite a > 0)")
    if mu is None:
        disk = snapshot.metadata.get("disk") if isinstance(snapshot.metadata, dict) else None
        mu = float(disk.get("mu", 2.0)) if isinstance(disk, dict) else 2.0
    kelvin = units.kelvin_per_code_specific_energy(mu)
    offset = snapshot.gas["pos"] - snapshot.star["pos"][0]
    radius = np.hypot(offset[:, 0], offset[:, 1])
    mass = np.asarray(snapshot.gas["mass"], dtype=float)
    temperature = np.asarray(snapshot.gas["temperature"], dtype=float)
    omega = math.sqrt(units.G * star_mass / a**3)
    low, high = 0.9 * a, 1.1 * a
    for _ in range(3):
        inside = (radius > low) & (radius < high)
        if inside.sum() < MIN_FIT_PARTICLES:
            raise ValueError(
                f"planet {planet} at a = {a:.4g} AU: {int(inside.sum())} gas particles within "
                f"{low:.4g}–{high:.4g} AU (expected at least {MIN_FIT_PARTICLES} to fit Σ and T)"
            )
        slope, intercept = np.polyfit(np.log(radius[inside]), np.log(temperature[inside]), 1)
        temperature_at_a = math.exp(intercept + slope * math.log(a))
        sound_speed = math.sqrt(temperature_at_a / kelvin)
        scale_height = sound_speed / omega
        low = max(a - FIT_HALF_WIDTH_SCALE_HEIGHTS * scale_height, 1e-3 * a)
        high = a + FIT_HALF_WIDTH_SCALE_HEIGHTS * scale_height
    inside = (radius > low) & (radius < high)
    if inside.sum() < MIN_FIT_PARTICLES:
        raise ValueError(
            f"planet {planet} at a = {a:.4g} AU: {int(inside.sum())} gas particles within "
            f"{low:.4g}–{high:.4g} AU (expected at least {MIN_FIT_PARTICLES} to fit Σ)"
        )
    k = _power_law_exponent(radius[inside], mass[inside], low, high)
    alpha = 1.0 - k
    # Mass in the annulus = ∫ 2π R Σ_p (R/a)^-α dR over [low, high].
    s = 2.0 - alpha
    if abs(s) < 1e-10:
        integral = 2.0 * math.pi * a**2 * math.log(high / low)
    else:
        integral = 2.0 * math.pi * a**alpha * (high**s - low**s) / s
    sigma = float(mass[inside].sum()) / integral
    aspect_ratio = scale_height / a
    rate = tanaka_migration_rate(a, sigma, aspect_ratio, alpha, planet_mass, star_mass)
    return LinearTheory(
        migration_rate_au_per_yr=rate,
        a_au=float(a),
        sigma_msun_per_au2=sigma,
        aspect_ratio=float(aspect_ratio),
        alpha_sigma=float(alpha),
        omega_per_yr=omega * units.CODE_TIME_PER_YEAR,
        sound_speed_au_per_yr=sound_speed * units.CODE_TIME_PER_YEAR,
        planet_mass_msun=planet_mass,
        star_mass_msun=star_mass,
        fit_range_au=(float(low), float(high)),
        fit_particles=int(inside.sum()),
        time_years=float(snapshot.time_years),
    )
