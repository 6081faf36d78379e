"""The linear-theory (Tanaka, Takeuchi & Ward 2002) type-I rate of SPEC §8.9,
from its formula and from a run's own disk."""

import math

import pytest

from protodisk import analysis, ic, units


def by_hand(a, sigma, h, alpha, m_p, m_star):
    """SPEC §8.9 written out: da/dt = −(2.728 + 1.082 α)(M_p/M_*)(Σ a²/M_*)(a/H)² a Ω, AU/yr."""
    omega_per_yr = 2 * math.pi * math.sqrt(m_star / a**3)  # G = 1, 1 yr = 2π code units
    return (
        -(2.728 + 1.082 * alpha)
        * (m_p / m_star)
        * (sigma * a**2 / m_star)
        / h**2
        * a
        * omega_per_yr
    )


def model_sigma(disk, a):
    """Σ(a) of the power-law disk of SPEC §7, from its mass and edges."""
    sigma_1au = disk.mass_msun / (
        4 * math.pi * (math.sqrt(disk.r_out_au) - math.sqrt(disk.r_in_au))
    )
    return sigma_1au * a**-1.5


def test_the_standard_disk_reduces_to_spec_value():
    # SPEC §8.9: −217.5 (M_D/Msun)(M_p/Msun) AU/yr, −2.1e-3 AU/yr for 1 M_Jup, at any a.
    disk = ic.Disk()
    for a in (3.0, 5.2, 12.5):
        rate = analysis.tanaka_migration_rate(
            a, model_sigma(disk, a), 0.05, 1.5, units.MJUP_MSUN, 1.0
        )
        assert rate == pytest.approx(
            -217.5 * 0.01 * units.MJUP_MSUN, rel=5e-4
        )  # SPEC rounds 217.55
    assert rate == pytest.approx(-2.08e-3, rel=2e-3)


def test_formula_scalings():
    base = dict(a_au=5.2, sigma_msun_per_au2=1.6e-5, aspect_ratio=0.05, alpha_sigma=1.5)
    rate = analysis.tanaka_migration_rate(**base, planet_mass_msun=1e-3, star_mass_msun=1.0)
    assert rate == pytest.approx(by_hand(5.2, 1.6e-5, 0.05, 1.5, 1e-3, 1.0), rel=1e-12)
    # ∝ M_p, ∝ Σ, ∝ h^-2, ∝ M_*^-3/2 at fixed a, Σ, h.
    assert analysis.tanaka_migration_rate(**base, planet_mass_msun=3e-3) == pytest.approx(3 * rate)
    assert analysis.tanaka_migration_rate(
        **(base | {"sigma_msun_per_au2": 3.2e-5}), planet_mass_msun=1e-3
    ) == pytest.approx(2 * rate)
    assert analysis.tanaka_migration_rate(
        **(base | {"aspect_ratio": 0.1}), planet_mass_msun=1e-3
    ) == pytest.approx(rate / 4)
    assert analysis.tanaka_migration_rate(
        **base, planet_mass_msun=1e-3, star_mass_msun=2.0
    ) == pytest.approx(rate * 2**-1.5)
    # Linear in α_Σ: (2.728 + 1.082 α); inward unless α_Σ < −2.728/1.082.
    flat = analysis.tanaka_migration_rate(**(base | {"alpha_sigma": 0.0}), planet_mass_msun=1e-3)
    assert rate / flat == pytest.approx(1 + 1.082 * 1.5 / 2.728)
    assert flat < 0 and rate < flat
    turn = -2.728 / 1.082
    for alpha, sign in ((turn + 0.1, -1), (turn - 0.1, 1)):
        value = analysis.tanaka_migration_rate(
            **(base | {"alpha_sigma": alpha}), planet_mass_msun=1e-3
        )
        assert math.copysign(1, value) == sign
    # da/dt = 2Γ/(M_p a Ω).
    torque = analysis.tanaka_torque(**base, planet_mass_msun=1e-3)
    omega = 2 * math.pi * 5.2**-1.5
    assert torque == pytest.approx(0.5 * rate * 1e-3 * 5.2 * omega)
    assert torque == pytest.approx(
        -(1.364 + 0.541 * 1.5) * (1e-3 / 0.05) ** 2 * 1.6e-5 * 5.2**4 * omega**2
    )


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_formula_refuses_unphysical_inputs(value):
    with pytest.raises(ValueError, match="sigma_msun_per_au2"):
        analysis.tanaka_migration_rate(5.2, value, 0.05, 1.5, 1e-3)


def standard(n=200_000, seed=3, star=None, disk=None, planet=None):
    return ic.disk(
        star or ic.Star(), disk or ic.Disk(), [planet or ic.Planet()], n_particles=n, seed=seed
    )


def test_rate_of_the_standard_disk_from_its_particles():
    disk = ic.Disk()
    snap = standard()
    theory = analysis.linear_theory(snap)
    a = analysis.planet_orbit(snap).a_au
    # The inputs measured from the particles are those of the model at the planet's a.
    assert theory.a_au == pytest.approx(a, rel=1e-12)
    assert 5.2 < a < 5.3  # circular velocity with the disk's pull: a little beyond r = 5.2
    assert theory.aspect_ratio == pytest.approx(disk.aspect_ratio, rel=1e-6)
    assert theory.sigma_msun_per_au2 == pytest.approx(model_sigma(disk, a), rel=0.04)
    assert theory.alpha_sigma == pytest.approx(1.5, abs=0.3)
    h = disk.aspect_ratio * a
    assert theory.fit_range_au == pytest.approx((a - 2 * h, a + 2 * h), rel=1e-6)
    assert theory.star_mass_msun == 1.0 and theory.planet_mass_msun == units.MJUP_MSUN
    # The rate is the formula at those inputs, and close to the model's own value.
    assert theory.migration_rate_au_per_yr == pytest.approx(
        by_hand(
            a,
            theory.sigma_msun_per_au2,
            theory.aspect_ratio,
            theory.alpha_sigma,
            units.MJUP_MSUN,
            1.0,
        ),
        rel=1e-12,
    )
    model = by_hand(a, model_sigma(disk, a), disk.aspect_ratio, 1.5, units.MJUP_MSUN, 1.0)
    assert theory.migration_rate_au_per_yr == pytest.approx(model, rel=0.1)
    assert model == pytest.approx(-217.5 * 0.01 * units.MJUP_MSUN, rel=5e-4)  # SPEC rounds 217.55


def test_rate_from_particles_follows_planet_star_and_disk():
    reference = analysis.linear_theory(standard())
    # The gas of a seed is the same whatever the planet (only a shifts a little, with
    # the two-body μ): twice the planet mass, about twice the rate.
    heavy = analysis.linear_theory(standard(planet=ic.Planet(mass_mjup=2.0)))
    assert heavy.planet_mass_msun == pytest.approx(2 * units.MJUP_MSUN)
    assert heavy.migration_rate_au_per_yr == pytest.approx(
        2 * reference.migration_rate_au_per_yr, rel=0.05
    )
    # Twice the disk mass (the planet's a moves out a little with the disk's pull):
    # twice Σ at a, about twice the rate.
    massive = analysis.linear_theory(standard(disk=ic.Disk(mass_msun=0.02)))
    assert massive.sigma_msun_per_au2 == pytest.approx(
        model_sigma(ic.Disk(mass_msun=0.02), massive.a_au), rel=0.04
    )
    assert massive.migration_rate_au_per_yr == pytest.approx(
        2 * reference.migration_rate_au_per_yr, rel=0.05
    )
    # A planet further out: the same rate for Σ ∝ R^-3/2 and constant h (SPEC §8.9).
    outer = analysis.linear_theory(standard(planet=ic.Planet(semi_major_axis_au=10.0)))
    assert outer.a_au == pytest.approx(10.0, rel=0.02)
    assert outer.migration_rate_au_per_yr == pytest.approx(-217.5 * 0.01 * units.MJUP_MSUN, rel=0.1)
    # A thicker disk (h = 0.1): the rate falls as h^-2, about 4 times.
    thick = analysis.linear_theory(standard(disk=ic.Disk(aspect_ratio=0.1)))
    assert thick.aspect_ratio == pytest.approx(0.1, rel=1e-6)
    model = by_hand(thick.a_au, model_sigma(ic.Disk(), thick.a_au), 0.1, 1.5, units.MJUP_MSUN, 1.0)
    assert thick.migration_rate_au_per_yr == pytest.approx(model, rel=0.1)
    assert thick.migration_rate_au_per_yr == pytest.approx(
        reference.migration_rate_au_per_yr / 4, rel=0.15
    )


def test_rate_needs_gas_around_the_planet():
    snap = standard(n=2000, planet=ic.Planet(semi_major_axis_au=40.0, allow_outside_disk=True))
    with pytest.raises(ValueError, match="gas particles"):
        analysis.linear_theory(snap)
    with pytest.raises(ValueError, match="1 planet"):
        analysis.linear_theory(snap, planet=1)
