"""Analysis (SPEC §8) on data constructed with known answers."""

import math

import numpy as np
import pytest

from protodisk import analysis, ic, units
from protodisk.snapshot import Snapshot


def kepler_state(a, e, inclination_deg, true_anomaly, mu):
    p = a * (1 - e**2)
    r = p / (1 + e * np.cos(true_anomaly))
    pos = np.array([r * np.cos(true_anomaly), r * np.sin(true_anomaly), 0.0])
    vel = np.sqrt(mu / p) * np.array([-np.sin(true_anomaly), e + np.cos(true_anomaly), 0.0])
    i = np.radians(inclination_deg)
    tilt = np.array([[1, 0, 0], [0, np.cos(i), -np.sin(i)], [0, np.sin(i), np.cos(i)]])
    return tilt @ pos, tilt @ vel


@pytest.mark.parametrize("e", [0.0, 0.1, 0.5, 0.9])
@pytest.mark.parametrize("inclination", [0.0, 10.0, 60.0, 150.0])
def test_orbital_elements_of_exact_kepler_states(e, inclination):
    mu = 1.001
    for nu in (0.3, 2.0, 4.5):
        pos, vel = kepler_state(5.2, e, inclination, nu, mu)
        orbit = analysis.orbital_elements(pos, vel, mu)
        assert orbit.a_au == pytest.approx(5.2, abs=1e-10)
        assert orbit.eccentricity == pytest.approx(e, abs=1e-10)
        assert orbit.inclination_deg == pytest.approx(inclination, abs=1e-8)


def envelope_snapshot(seed=1, shuffle=False):
    """A planet at 5.2 AU with 200 dense particles inside 0.1 AU (the envelope), 100
    dense decoys 0.5–0.6 AU away (outside r_H ≈ 0.36 AU) and 100 thin ones at 0.2 AU."""
    rng = np.random.default_rng(seed)
    planet = np.array([5.2, 0.0, 0.0])
    hill_density = 9 / (4 * math.pi * 5.2**3)

    def shell(n, r_lo, r_hi):
        direction = rng.normal(size=(n, 3))
        direction /= np.linalg.norm(direction, axis=1)[:, None]
        return planet + direction * rng.uniform(r_lo, r_hi, (n, 1))

    pos = np.vstack([shell(200, 0.0, 0.1), shell(100, 0.5, 0.6), shell(100, 0.2, 0.21)])
    rho = np.concatenate([np.full(200, 10.0), np.full(100, 10.0), np.full(100, 0.1)]) * hill_density
    ids = np.arange(400)
    order = rng.permutation(400) if shuffle else np.arange(400)
    gas = {
        "id": ids[order],
        "mass": np.full(400, 1e-7),
        "pos": pos[order],
        "vel": np.tile([0.0, 5.2**-0.5, 0.0], (400, 1)),  # moving with the planet
        "softening": np.full(400, 0.01),
        "temperature": np.full(400, 50.0),
        "rho": rho[order],
    }
    star = {
        "id": np.array([400]),
        "mass": np.array([1.0]),
        "pos": np.zeros((1, 3)),
        "vel": np.zeros((1, 3)),
        "softening": np.array([0.4]),
    }
    planets = {
        "id": np.array([401]),
        "mass": np.array([units.MJUP_MSUN]),
        "pos": planet[None],
        "vel": np.array([[0.0, 5.2**-0.5, 0.0]]),
        "softening": np.array([0.07]),
    }
    return Snapshot(gas=gas, star=star, planets=planets)


def test_hill_iteration_captures_exactly_the_envelope():
    result = analysis.captured_envelope(envelope_snapshot())
    assert np.array_equal(result.member_ids, np.arange(200))
    assert result.mass_msun == pytest.approx(units.MJUP_MSUN + 200e-7, rel=1e-12)
    assert result.iterations <= 4
    shuffled = analysis.captured_envelope(envelope_snapshot(shuffle=True))
    assert np.array_equal(shuffled.member_ids, result.member_ids)
    assert shuffled.mass_msun == result.mass_msun
    assert np.array_equal(shuffled.centre_au, result.centre_au)


def test_a_hill_iteration_that_cycles_keeps_the_gas_bound_from_every_centre_of_the_cycle():
    # A seed of 3e-3 Msun 10 AU from a 1 Msun star: r_H = 1 AU. Gas C (as heavy
    # as the seed, 0.5 AU starward) is denser than the Hill density at 10 AU but
    # not at the centre it pulls the seed to (9.76 AU: ρ_H grows as r⁻³), so the
    # members swing between {C, D} and {D}; D (light, dense) is in both.
    from protodisk.analysis.planet import GasById, hill_iteration

    def hill_density_at(r):
        return 9.0 / (4.0 * math.pi * r**3)

    pos = np.array([[9.5, 0.0, 0.0], [10.3, 0.0, 0.0]])
    rho = np.array([1.03 * hill_density_at(10.0), 100.0 * hill_density_at(10.0)])
    mass = np.array([3e-3, 1e-4])
    assert rho[0] < hill_density_at((3e-3 * 10.0 + mass @ pos[:, 0]) / (3e-3 + mass.sum()))
    gas = GasById(
        np.arange(2), pos, np.zeros((2, 3)), mass, np.array([7, 8]), rho, np.zeros(3), 1.0, None
    )
    seed_pos, seed_vel = np.array([10.0, 0.0, 0.0]), np.zeros(3)
    envelope, members = hill_iteration(gas, 3e-3, seed_pos, seed_vel)
    assert members.tolist() == [1] and envelope.member_ids.tolist() == [8]
    assert envelope.mass_msun == 3e-3 + 1e-4
    centre = (3e-3 * 10.0 + 1e-4 * 10.3) / (3e-3 + 1e-4)
    assert envelope.centre_au == pytest.approx([centre, 0.0, 0.0], rel=1e-15)
    assert envelope.hill_radius_au == pytest.approx(centre * ((3e-3 + 1e-4) / 3.0) ** (1 / 3))


def test_rates_recover_a_slope_and_its_error():
    rng = np.random.default_rng(7)
    t = np.linspace(0, 100, 200)
    sigma = 0.002
    analytic_error = sigma / np.sqrt(np.sum((t - t.mean()) ** 2))
    slopes, errors = [], []
    for _ in range(20):
        a = 5.2 - 0.01 * t + rng.normal(0, sigma, t.size)
        rate = analysis.fit_rate(t, a, window=(0, 100))
        slopes.append(rate.value)
        errors.append(rate.error)
        assert abs(rate.value + 0.01) < 4 * rate.error
    assert np.mean(errors) == pytest.approx(analytic_error, rel=0.3)
    assert np.std(slopes) == pytest.approx(analytic_error, rel=0.4)


def test_automatic_window_leaves_out_the_transient():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 100, 400)
    a = 5.2 - 0.01 * t + 0.2 * np.exp(-t / 3) + rng.normal(0, 1e-3, t.size)
    rate = analysis.fit_rate(t, a)
    assert rate.window[0] > 10
    assert rate.value == pytest.approx(-0.01, rel=0.02)
    with pytest.raises(ValueError, match="window"):
        analysis.fit_rate(t, a, window=(200, 300))


@pytest.fixture(scope="module")
def spiral_disk():
    """The IC disk with azimuths redrawn from 1 + 0.3 cos(2φ − 2 ln R): an m = 2 spiral."""
    snap = ic.disk(ic.Star(), ic.Disk(), [], n_particles=200_000, seed=4)
    pos = snap.gas["pos"]
    radius = np.hypot(pos[:, 0], pos[:, 1])
    rng = np.random.default_rng(2)
    phi = np.empty(len(radius))
    todo = np.arange(len(radius))
    while len(todo):
        trial = rng.uniform(-np.pi, np.pi, len(todo))
        accept = rng.uniform(0, 1.3, len(todo)) < 1 + 0.3 * np.cos(
            2 * trial - 2 * np.log(radius[todo])
        )
        phi[todo[accept]] = trial[accept]
        todo = todo[~accept]
    snap.gas["pos"] = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), pos[:, 2]])
    return snap


def test_surface_density_slope_and_the_spiral_mode(spiral_disk):
    edges = np.geomspace(2.0, 20.0, 11)
    centres, sigma = analysis.surface_density(spiral_disk, edges)
    slope = np.polyfit(np.log(centres), np.log(sigma), 1)[0]
    assert slope == pytest.approx(-1.5, abs=0.05)
    modes = analysis.fourier_modes(spiral_disk, edges)
    assert np.all(np.argmax(modes, axis=1) == 1)  # m = 2 dominates every ring
    assert np.mean(modes[:, 1]) == pytest.approx(0.3, abs=0.03)
    power = analysis.power_at_lindblad_resonances(modes, centres, planet_a_au=8.0)
    assert power[1].inner == pytest.approx(0.3, abs=0.05)
    deviation = analysis.largest_relative_deviation(
        analysis.surface_density_map(spiral_disk, edges, 32)
    )
    assert np.all(deviation > 0.2)


def test_spin_of_a_uniformly_rotating_sphere():
    rng = np.random.default_rng(5)
    n, radius, omega = 50_000, 0.1, 2.0
    points = rng.uniform(-1, 1, (3 * n, 3))
    points = points[np.linalg.norm(points, axis=1) < 1][:n] * radius
    velocity = omega * np.column_stack([-points[:, 1], points[:, 0], np.zeros(n)])
    mass = np.full(n, 1e-3 / n)
    result = analysis.spin(points + [5, 0, 0], velocity + [0, 0.4, 0], mass)
    expected = 0.4 * 1e-3 * radius**2 * omega
    assert result.angular_momentum[2] == pytest.approx(expected, rel=0.01)
    assert result.period == pytest.approx(2 * np.pi / omega, rel=0.01)
    assert result.shrunken_period < result.period


def test_toomre_q_of_the_ic_disk_matches_the_model():
    snap = ic.disk(ic.Star(), ic.Disk(mass_msun=0.05), [], n_particles=100_000, seed=3)
    edges = np.linspace(3.0, 20.0, 9)
    centres, q = analysis.toomre_q_profile(snap, edges)
    model = ic.toomre_q(centres, ic.Star(), ic.Disk(mass_msun=0.05))
    assert np.allclose(q, model, rtol=0.1)


def test_planet_history_of_a_run_and_its_cache(tmp_path):
    snap = envelope_snapshot()
    (tmp_path / "snapshots").mkdir()
    for k in range(3):
        snap.time = units.years_to_code(2.5 * k)
        snap.save(tmp_path / "snapshots" / f"snapshot_{k:04d}.h5")
    history = analysis.planet_history(tmp_path)
    assert list(history["time_years"]) == pytest.approx([0.0, 2.5, 5.0])
    assert np.all(history["n_members"] == 200)
    # Circular speed for μ = 1, fitted with μ = 1 + M_p: a = 5.2/(1 + M_p) to first order.
    assert np.allclose(
        history["a_au"], 5.2 / (1 + history["mass_mjup"] * units.MJUP_MSUN), rtol=1e-4
    )
    assert (tmp_path / "analysis" / "history_planet0.csv").is_file()
    again = analysis.planet_history(tmp_path)
    assert np.allclose(again["mass_mjup"], history["mass_mjup"])
    rates = analysis.fit_rates(history)
    assert abs(rates.migration_au_per_yr.value) < 1e-9


def test_bad_input_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="no snapshot files"):
        analysis.planet_history(tmp_path)
    no_planet = ic.disk(ic.Star(), ic.Disk(), [], n_particles=1000)
    with pytest.raises(ValueError, match="planet"):
        analysis.captured_envelope(no_planet)
    with pytest.raises(ValueError, match="planet"):
        analysis.planet_orbit(no_planet)


def test_linear_theory_rate():
    # SPEC §8.9: for the standard disk, −217.5 (M_D/Msun)(M_p/Msun) AU/yr at any a.
    sigma = 0.01 / (16 * math.pi) * 5.2**-1.5
    assert analysis.tanaka_migration_rate(
        5.2, sigma, 0.05, 1.5, units.MJUP_MSUN, 1.0
    ) == pytest.approx(-217.5 * 0.01 * 9.547919e-4, rel=5e-4)  # SPEC rounds 217.55


def disk_with_blobs(centres, seed=6, n_blob=300):
    """The smooth IC disk plus dense blobs of n_blob particles (radius 0.03 AU)."""
    snap = ic.disk(ic.Star(), ic.Disk(), [], n_particles=20_000, seed=seed)
    rng = np.random.default_rng(seed)
    gas = snap.gas
    m = gas["mass"][0]
    blobs = []
    for centre in centres:
        direction = rng.normal(size=(n_blob, 3))
        direction /= np.linalg.norm(direction, axis=1)[:, None]
        blobs.append(np.asarray(centre) + direction * 0.03 * rng.random((n_blob, 1)) ** (1 / 3))
    extra = np.vstack(blobs)
    n_extra = len(extra)
    speed = np.linalg.norm(extra[:, :2], axis=1) ** -0.5
    radius = np.linalg.norm(extra[:, :2], axis=1)
    vel = np.column_stack(
        [-extra[:, 1] / radius * speed, extra[:, 0] / radius * speed, np.zeros(n_extra)]
    )
    snap.gas = {
        "id": np.concatenate([gas["id"], 100_000 + np.arange(n_extra)]),
        "mass": np.concatenate([gas["mass"], np.full(n_extra, m)]),
        "pos": np.vstack([gas["pos"], extra]),
        "vel": np.vstack([gas["vel"], vel]),
        "softening": np.concatenate([gas["softening"], np.full(n_extra, gas["softening"][0])]),
        "temperature": np.concatenate([gas["temperature"], np.full(n_extra, 30.0)]),
    }
    return snap, m


def test_clumps_found_with_their_masses_and_none_in_a_smooth_disk():
    snap, m = disk_with_blobs([(10.0, 0.0, 0.0), (-15.0, 0.0, 0.0)])
    clumps = analysis.find_clumps(snap, density_threshold=0.01)
    assert len(clumps) == 2
    for clump in clumps:
        assert clump.envelope.mass_msun == pytest.approx(300 * m, rel=0.01)
    assert sorted(round(c.a_au) for c in clumps) == [10, 15]
    smooth = ic.disk(ic.Star(), ic.Disk(), [], n_particles=20_000, seed=6)
    assert analysis.find_clumps(smooth, density_threshold=0.01) == []


def test_clump_tracks_record_a_merger():
    first, _ = disk_with_blobs([(10.0, 0.0, 0.0), (10.0, 0.5, 0.0)])
    second, _ = disk_with_blobs([(10.0, 0.25, 0.0)], n_blob=600)
    # The merged blob holds both earlier blobs' particles (same ids).
    second.gas["id"][-600:] = first.gas["id"][-600:]
    history = [(0.0, analysis.find_clumps(first, 0.01)), (2.5, analysis.find_clumps(second, 0.01))]
    assert [len(c) for _, c in history] == [2, 1]
    tracks, mergers = analysis.track_clumps(history)
    assert len(tracks) == 2 and len(mergers) == 1
    assert mergers[0].time_years == 2.5 and set(mergers[0].tracks) == {0, 1}
    survivor = tracks[mergers[0].into]
    assert survivor.times_years == [0.0, 2.5] and survivor.formed_years == 0.0
    # analysis/clumps.csv: the survivor's two rows, the merged clump's one row
    # naming the survivor, and the masses add up across the merger.
    from protodisk.analysis.fragmentation import ClumpHistory

    table = ClumpHistory(history, tracks, mergers).table()
    merged = 1 - mergers[0].into
    assert table.groupby("clump").size().to_dict() == {mergers[0].into: 2, merged: 1}
    assert table.loc[table["clump"] == merged, "merged_into"].tolist() == [mergers[0].into]
    assert (table.loc[table["clump"] == mergers[0].into, "merged_into"] == -1).all()
    before = table.loc[table["time_years"] == 0.0, "mass_mjup"].sum()
    after = table.loc[table["time_years"] == 2.5, "mass_mjup"].sum()
    assert after == pytest.approx(before, rel=0.01)


def test_gap_opening_depth_and_classification():
    t = np.linspace(0, 300, 121)
    a = np.where(t < 100, 5.2 - 0.002 * t, 5.0)
    gap = analysis.gap_opening(
        {"time_years": t, "a_au": a}, window_years=30, threshold_au_per_yr=2e-4
    )
    assert gap.opened and 100 <= gap.time_years <= 140
    migrating = analysis.gap_opening({"time_years": t, "a_au": 5.2 - 0.002 * t})
    assert not migrating.opened
    centres = np.linspace(2, 10, 200)
    sigma = centres**-1.5 * np.where(np.abs(centres - 5.2) < 0.3, 0.1, 1.0)
    assert analysis.gap_depth(centres, sigma, 5.2, 0.15) == pytest.approx(0.9, abs=0.01)
    assert analysis.gap_depth(centres, centres**-1.5, 5.2, 0.15) == pytest.approx(0.0, abs=1e-3)
    assert analysis.classify(gap, 0, 0) == analysis.GAP
    assert analysis.classify(migrating, 0, 0) == analysis.TYPE_I
    assert analysis.classify(migrating, 2, 0) == analysis.TRIGGERED
    assert analysis.classify(gap, 2, 3) == analysis.UNSTABLE


def test_jacobi_constant_at_l4_and_members_to_be():
    snap = envelope_snapshot()
    mu = units.MJUP_MSUN / (1 + units.MJUP_MSUN)
    # Put gas at rest in the rotating frame at L4 (60° ahead of the planet).
    angle = np.pi / 3
    a = 5.2
    omega = np.sqrt((1 + units.MJUP_MSUN) / a**3)
    bary = np.array([a * mu, 0, 0])
    l4 = a * np.array([np.cos(angle), np.sin(angle), 0])  # equilateral with star and planet
    snap.star["pos"][0] = [0, 0, 0]
    snap.planets["pos"][0] = [a, 0, 0]
    snap.planets["vel"][0] = [0, omega * a, 0]
    snap.star["vel"][0] = [0, 0, 0]
    snap.gas["pos"][:] = l4
    bary_velocity = units.MJUP_MSUN * np.array([0, omega * a, 0]) / (1 + units.MJUP_MSUN)
    snap.gas["vel"][:] = bary_velocity + np.cross([0, 0, omega], l4 - bary)
    cj = analysis.jacobi_constant(snap)
    assert np.allclose(cj, analysis.l4_jacobi_constant(mu), rtol=1e-9)
    early = analysis.captured_envelope(envelope_snapshot())
    later_snap = envelope_snapshot()
    later_snap.gas["rho"][300:310] = later_snap.gas["rho"][0]  # ten thin ones become dense
    later = analysis.captured_envelope(later_snap)
    assert np.array_equal(analysis.members_to_be(early, later), np.arange(300, 310))


def test_planet_spin_of_a_rotating_envelope():
    snap = envelope_snapshot()
    offset = snap.gas["pos"] - snap.planets["pos"][0]
    omega = 3.0
    snap.gas["vel"] = snap.planets["vel"][0] + omega * np.column_stack(
        [-offset[:, 1], offset[:, 0], np.zeros(len(offset))]
    )
    result = analysis.planet_spin(snap)
    assert result.angular_momentum[2] > 0
    assert result.period == pytest.approx(2 * np.pi / omega, rel=0.05)
    with pytest.raises(ValueError, match="no captured envelope"):
        thin = envelope_snapshot()
        thin.gas["rho"][:] = 0.0
        analysis.planet_spin(thin)


def test_sliding_rates_follow_a_rate_that_changes():
    # a(t) with da/dt = -1e-3 AU/yr for t < 50 yr and -2e-3 after: the windows
    # wholly on one side recover their rate exactly (noise-free).
    time = np.arange(0.0, 100.01, 2.5)
    a = np.where(time < 50, 5.2 - 1e-3 * time, 5.2 - 0.05 - 2e-3 * (time - 50))
    sliding = analysis.sliding_rates(time, a, width_years=10.0)
    assert np.allclose(np.diff(sliding.start_years), 2.5)
    assert np.all(sliding.end_years - sliding.start_years == pytest.approx(10.0))
    early, late = sliding.end_years <= 50, sliding.start_years >= 50
    assert sliding.value[early] == pytest.approx(-1e-3, rel=1e-9)
    assert sliding.value[late] == pytest.approx(-2e-3, rel=1e-9)
    assert np.all(sliding.error[early | late] < 1e-12)
    assert sliding.end_years[-1] == pytest.approx(100.0)
    # A window wider than the run is one fit over all of it.
    whole = analysis.sliding_rates(time, a, width_years=500.0)
    assert len(whole.value) == 1 and whole.start_years[0] == 0 and whole.end_years[0] == 100
    with pytest.raises(ValueError, match="width_years"):
        analysis.sliding_rates(time, a, width_years=0.0)
