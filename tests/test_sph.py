"""protodisk.sph: density, neighbours, EOS, cooling, determinism and errors."""

import numpy as np
import pytest

from protodisk import InvalidArgumentError, sph, units


def lattice(n_side, spacing=1.0):
    g = np.arange(n_side) * spacing
    return np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T.copy()


def test_lattice_density_is_exact_in_the_interior():
    pos = lattice(14, 0.5)
    mass = np.full(len(pos), 0.125 * 3.0)  # density 3
    rho, h = sph.density(pos, mass)
    interior = np.all((pos > 2.0) & (pos < 4.5), axis=1)
    assert np.all(np.abs(rho[interior] / 3.0 - 1) < 0.01)
    assert np.allclose(h[interior], 0.5)  # the 32nd neighbour of a cubic lattice is at 2 spacings


def test_exactly_n_neighbours_within_2h():
    rng = np.random.default_rng(5)
    pos = rng.normal(size=(1500, 3))
    for n in (10, 32):
        _, h = sph.density(pos, np.ones(len(pos)), n_neighbours=n)
        distance = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
        inside = (distance <= 2 * h[:, None]).sum(axis=1) - 1
        assert np.all(inside == n)


def test_smoothing_lengths_alone_match_the_density_loop():
    pos = np.random.default_rng(8).normal(size=(2000, 3))
    _, h = sph.density(pos, np.ones(len(pos)))
    assert np.array_equal(sph.smoothing_lengths(pos), h)


def random_gas(n=2000, seed=6):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)) * 3 + [10, 0, 0], rng.normal(size=(n, 3)), np.full(n, 1e-6)


def test_isothermal_profile_follows_the_table():
    pos, vel, mass = random_gas()
    radius_table = np.array([1.0, 5.0, 10.0, 20.0])
    temperature_table = np.array([500.0, 300.0, 100.0, 50.0])
    result = sph.hydro(
        pos,
        vel,
        mass,
        np.zeros(len(pos)),
        "isothermal-profile",
        profile_radius_au=radius_table,
        profile_temperature_k=temperature_table,
    )
    radius = np.hypot(pos[:, 0], pos[:, 1])
    assert np.allclose(result.temperature, np.interp(radius, radius_table, temperature_table))
    c2 = result.temperature / units.kelvin_per_code_specific_energy(2.0)
    assert np.allclose(result.pressure, result.rho * c2) and np.allclose(result.sound_speed**2, c2)


def test_default_table_has_cap_and_floor():
    radius, temperature = sph.power_law_temperature_table(538.0)
    assert temperature.max() == 5000.0 and temperature.min() == 17.0
    middle = (radius > 0.2) & (radius < 20)
    assert np.allclose(temperature[middle] * radius[middle], 538.0)


def test_isothermal_fixed_and_adiabatic_states():
    pos, vel, mass = random_gas()
    temperature = np.linspace(20, 200, len(pos))
    fixed = sph.hydro(pos, vel, mass, temperature, "isothermal-fixed")
    assert np.array_equal(fixed.temperature, temperature)
    assert np.all(fixed.du_dt == 0)
    u = np.linspace(1e-3, 1e-1, len(pos))
    adiabatic = sph.hydro(pos, vel, mass, u, "adiabatic", gamma=1.4)
    assert np.allclose(adiabatic.pressure, 0.4 * adiabatic.rho * u)
    assert np.allclose(adiabatic.sound_speed, np.sqrt(1.4 * adiabatic.pressure / adiabatic.rho))
    assert np.any(adiabatic.du_dt != 0)


def test_adiabatic_capped_never_exceeds_the_cap():
    pos, vel, mass = random_gas()
    u = np.geomspace(1e-4, 10.0, len(pos))
    capped = sph.hydro(pos, vel, mass, u, "adiabatic-capped", temperature_max_k=1500.0)
    assert capped.temperature.max() <= 1500.0 * (1 + 1e-12)
    assert np.isclose(capped.temperature.max(), 1500.0)


def test_constant_cooling_decays_exponentially():
    pos = np.zeros((5, 3)) + [5.0, 0, 0]
    u0 = np.linspace(1.0, 2.0, 5)
    u, tau, dt = u0.copy(), 3.0, 0.01
    for _ in range(500):
        u = sph.cooled_internal_energy(pos, u, dt, cooling_time=tau)
    assert np.allclose(u, u0 * np.exp(-5.0 / tau), rtol=1e-6, atol=0)
    beta = sph.cooled_internal_energy(pos, u0, 1.0, cooling_beta=2.0, floor=np.full(5, 1.5))
    omega = 5.0**-1.5
    assert np.allclose(beta, np.maximum(u0 * np.exp(-omega / 2.0), 1.5))


def test_one_and_two_threads_give_identical_bits():
    pos, vel, mass = random_gas(3000)
    u = np.ones(len(pos))
    one = sph.hydro(pos, vel, mass, u, "adiabatic", threads=1)
    two = sph.hydro(pos, vel, mass, u, "adiabatic", threads=2)
    for name in ("rho", "h", "acc", "du_dt", "div_v", "curl_v"):
        assert np.array_equal(getattr(one, name), getattr(two, name))


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"h": np.zeros(100)}, "h"),
        ({"h": -np.ones(100)}, "h"),
        ({"n_neighbours": 1}, "n_neighbours"),
        ({"n_neighbours": 100}, "n_neighbours"),
        (
            {
                "eos": "isothermal-profile",
                "profile_radius_au": [1, 2],
                "profile_temperature_k": [10, -5],
            },
            "profile_temperature",
        ),
        (
            {
                "eos": "isothermal-profile",
                "profile_radius_au": [2, 1],
                "profile_temperature_k": [10, 5],
            },
            "profile_radius",
        ),
        (
            {
                "eos": "isothermal-profile",
                "profile_radius_au": [1, 2],
                "profile_temperature_k": [10],
            },
            "profile_temperature",
        ),
        ({"eos": "adiabatic", "gamma": 1.0}, "gamma"),
        ({"eos": "polytrope"}, "eos"),
        ({"alpha": -1.0}, "alpha"),
    ],
)
def test_bad_input_is_refused_naming_it(kwargs, argument):
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(100, 3))
    kwargs = {"eos": "isothermal-fixed", **kwargs}
    eos = kwargs.pop("eos")
    with pytest.raises(InvalidArgumentError, match=f"^{argument}"):
        sph.hydro(pos, np.zeros_like(pos), np.ones(100), np.ones(100), eos, **kwargs)


def test_negative_temperature_and_coincident_particles_are_refused():
    pos = np.random.default_rng(2).normal(size=(50, 3))
    with pytest.raises(ValueError, match="^thermal"):
        sph.hydro(pos, np.zeros_like(pos), np.ones(50), -np.ones(50), "isothermal-fixed")
    stacked = np.zeros((50, 3))
    with pytest.raises(ValueError, match="smoothing length is 0"):
        sph.density(stacked, np.ones(50))
