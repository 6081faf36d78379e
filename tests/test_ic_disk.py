"""The equilibrium disk of SPEC §7: sampling, temperature, softening, gravity, Q."""

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import integrate, special, stats

from protodisk import ic, units
from protodisk.ic.disk import disk_gravity, disk_gravity_series, surface_density

STAR, DISK, PLANET = ic.Star(), ic.Disk(), ic.Planet()


@pytest.fixture(scope="module")
def snap_100k():
    return ic.disk(STAR, DISK, [PLANET], n_particles=100_000, seed=7)


def test_mass_and_radial_range(snap_100k):
    gas = snap_100k.gas
    assert gas["mass"].sum() == pytest.approx(DISK.mass_msun, rel=1e-12)
    radius = np.hypot(gas["pos"][:, 0], gas["pos"][:, 1])
    assert radius.min() > DISK.r_in_au and radius.max() < DISK.r_out_au


def test_radial_distribution_and_surface_density_slope(snap_100k):
    radius = np.hypot(snap_100k.gas["pos"][:, 0], snap_100k.gas["pos"][:, 1])
    s_in, s_out = math.sqrt(DISK.r_in_au), math.sqrt(DISK.r_out_au)
    cdf = lambda r: (np.sqrt(r) - s_in) / (s_out - s_in)  # noqa: E731
    assert stats.kstest(radius, cdf).pvalue > 0.01
    edges = np.geomspace(2.0, 20.0, 16)
    counts, _ = np.histogram(radius, edges)
    sigma = counts / (np.pi * np.diff(edges**2))
    slope = np.polyfit(np.log(np.sqrt(edges[1:] * edges[:-1])), np.log(sigma), 1)[0]
    assert slope == pytest.approx(-1.5, abs=0.05)


def test_vertical_thickness(snap_100k):
    pos = snap_100k.gas["pos"]
    radius = np.hypot(pos[:, 0], pos[:, 1])
    for lo, hi in [(2, 4), (4, 8), (8, 16)]:
        band = (radius > lo) & (radius < hi)
        rms = np.sqrt(np.mean((pos[band, 2] / radius[band]) ** 2))
        assert rms == pytest.approx(DISK.aspect_ratio, rel=0.03)


def test_temperature_profile_cap_and_floor():
    t1 = ic.disk.__globals__["temperature"](np.array([1.0, 0.01, 100.0]), STAR, DISK)
    assert t1[0] == pytest.approx(538.0, abs=2.0)
    assert t1[1] == DISK.temperature_cap_k and t1[2] == DISK.temperature_floor_k


def test_softening_lengths():
    snap = ic.disk(STAR, DISK, [PLANET], n_particles=80_000, seed=1)
    assert snap.gas["softening"][0] == pytest.approx(0.093, abs=0.001)
    assert snap.planets["softening"][0] == pytest.approx(0.072, abs=0.001)
    assert snap.star["softening"][0] == 0.4


def _ring_sum_acceleration(radius: float) -> float:
    """−dΦ/dR of the razor-thin disk as a sum of rings (elliptic integrals)."""

    def potential(r: float) -> float:
        def ring(a: float) -> float:
            m = 4 * a * r / (a + r) ** 2
            if m >= 1.0:  # the log singularity itself: integrable, skip the point
                return 0.0
            return -2 * units.G * special.ellipk(m) / (math.pi * (a + r))

        f = lambda a: 2 * math.pi * a * surface_density(a, DISK) * ring(a)  # noqa: E731
        return integrate.quad(
            f, DISK.r_in_au, DISK.r_out_au, points=[r], limit=400, epsabs=0, epsrel=1e-10
        )[0]

    step = 1e-4 * radius
    return -(potential(radius + step) - potential(radius - step)) / (2 * step)


# quad flags round-off near the ring's logarithmic singularity at a = R; the
# comparison below shows the integral is still good to 2e-4.
@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("radius", [2.0, 5.2, 12.0, 22.0])
def test_legendre_series_matches_the_ring_sum(radius):
    expected = _ring_sum_acceleration(radius)
    series = disk_gravity_series(np.array([radius]), DISK)[0]
    assert series == pytest.approx(expected, rel=2e-4)
    assert disk_gravity(np.array([radius]), DISK)[0] == pytest.approx(series, rel=1e-5)


def test_legendre_series_converges():
    radius = np.array([1.5, 5.2, 20.0])
    coarse = disk_gravity_series(radius, DISK, max_degree=4000)
    fine = disk_gravity_series(radius, DISK, max_degree=16000)
    assert np.allclose(coarse, fine, rtol=1e-5)


def test_toomre_q_power_law_and_target():
    radius = np.array([2.0, 8.0])
    q = ic.toomre_q(radius, STAR, DISK)
    assert q[1] / q[0] == pytest.approx(4.0**-0.5, rel=1e-12)
    snap = ic.disk(STAR, DISK, [PLANET], n_particles=1000, toomre_q_min=1.6)
    assert snap.metadata["toomre_q_outer_edge"] == pytest.approx(1.6, rel=1e-2)
    assert len(snap.metadata["toomre_q_planets"]) == 1


def test_seeds_name_disks_exactly():
    a = ic.disk(STAR, DISK, [PLANET], n_particles=2000, seed=3)
    b = ic.disk(STAR, DISK, [PLANET], n_particles=2000, seed=3)
    c = ic.disk(STAR, DISK, [PLANET], n_particles=2000, seed=4)
    assert all(np.array_equal(a.gas[k], b.gas[k]) for k in a.gas)
    assert not np.array_equal(a.gas["pos"], c.gas["pos"])


def test_total_momentum_is_zero_and_planet_is_circular():
    snap = ic.disk(STAR, DISK, [PLANET], n_particles=5000, seed=2)
    momentum = sum(
        (f["mass"][:, None] * f["vel"]).sum(axis=0) for f in (snap.gas, snap.star, snap.planets)
    )
    assert np.all(np.abs(momentum) < 1e-15)
    pos, vel = snap.planets["pos"][0], snap.planets["vel"][0]
    assert np.linalg.norm(pos) == pytest.approx(5.2) and abs(pos @ vel) < 1e-12


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: ic.Disk(r_in_au=5, r_out_au=2), "r_in_au"),
        (lambda: ic.Disk(mass_msun=0), "mass_msun"),
        (lambda: ic.Disk(mass_msun=-1), "mass_msun"),
        (lambda: ic.Disk(unknown=1), "unknown"),
        (lambda: ic.disk(STAR, DISK, [ic.Planet(semi_major_axis_au=30)], 1000), "semi_major_axis"),
        (lambda: ic.disk(STAR, DISK, [ic.Planet(semi_major_axis_au=0.5)], 1000), "semi_major_axis"),
        (lambda: ic.disk(STAR, DISK, [PLANET], n_particles=50), "n_particles"),
    ],
)
def test_bad_input_names_the_field(build, field):
    with pytest.raises((ValueError, ValidationError), match=field):
        build()


def test_planet_outside_the_disk_when_allowed():
    planet = ic.Planet(semi_major_axis_au=30, allow_outside_disk=True)
    snap = ic.disk(STAR, DISK, [planet], n_particles=1000)
    assert np.linalg.norm(snap.planets["pos"][0]) == pytest.approx(30)


def test_the_disk_starts_in_radial_equilibrium():
    """Gravity (tree, star included) and SPH pressure balance v_φ²/R.

    SPEC §7 asks for 2%; the median in each radial bin is held to 0.5%, below
    the size of the pressure correction (2.5 η_H² ≈ 0.6%, checked too).
    """
    from protodisk import gravity, sph

    snap = ic.disk(STAR, DISK, [], n_particles=100_000, seed=11)
    gas, star = snap.gas, snap.star
    pos = np.vstack([gas["pos"], star["pos"]])
    mass = np.append(gas["mass"], star["mass"])
    softening = np.append(gas["softening"], star["softening"])
    acc, _ = gravity.accelerations(pos, mass, softening)
    radius_table, temperature_table = sph.power_law_temperature_table(
        float(ic.disk.__globals__["temperature"](np.array([1.0]), STAR, DISK)[0])
    )
    hydro = sph.hydro(
        gas["pos"],
        gas["vel"],
        gas["mass"],
        gas["temperature"],
        "isothermal-profile",
        profile_radius_au=radius_table,
        profile_temperature_k=temperature_table,
    )
    total = acc[:-1] + hydro.acc
    radius = np.hypot(gas["pos"][:, 0], gas["pos"][:, 1])
    radial = (total[:, 0] * gas["pos"][:, 0] + total[:, 1] * gas["pos"][:, 1]) / radius
    v_phi2 = gas["vel"][:, 0] ** 2 + gas["vel"][:, 1] ** 2
    balance = -radial * radius / v_phi2 - 1
    edges = np.geomspace(2.0, 20.0, 10)
    which = np.digitize(radius, edges)
    for k in range(1, len(edges)):
        assert abs(np.median(balance[which == k])) < 0.005, (edges[k - 1], edges[k])
    # Without the pressure force the same velocities are off by more than that.
    gravity_only = (acc[:-1, 0] * gas["pos"][:, 0] + acc[:-1, 1] * gas["pos"][:, 1]) / radius
    bulk = (radius > 2) & (radius < 20)
    assert abs(np.median((-gravity_only * radius / v_phi2 - 1)[bulk])) > 0.005
