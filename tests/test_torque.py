"""Torques of the gas on the planet and the angular-momentum budget (SPEC §8.10)."""

import math

import numpy as np
import pandas as pd
import pytest

from protodisk import analysis, gravity, ic, units
from protodisk.analysis import torque
from protodisk.ic.disk import hill_radius
from protodisk.snapshot import Snapshot

#: G in AU³ Msun⁻¹ yr⁻², written out: the code's time unit is 1/(2π) yr.
G_YEARS = 4.0 * math.pi**2
STAR_POS = np.array([0.3, -0.2, 0.1])
PLANET_MASS = units.MJUP_MSUN


def family(pos, mass, softening, vel=None, first_id=0):
    n = len(pos)
    return {
        "id": np.arange(first_id, first_id + n),
        "mass": np.broadcast_to(np.asarray(mass, dtype=float), (n,)).copy(),
        "pos": np.asarray(pos, dtype=float),
        "vel": np.zeros((n, 3)) if vel is None else np.asarray(vel, dtype=float),
        "softening": np.broadcast_to(np.asarray(softening, dtype=float), (n,)).copy(),
    }


def snapshot_with(gas_pos, gas_mass=1e-7, planet_pos=(5.2, 0.0, 0.0), star_pos=(0, 0, 0)):
    gas = family(gas_pos, gas_mass, 0.09) | {"temperature": np.full(len(gas_pos), 50.0)}
    star = family(np.array([star_pos]), 1.0, 0.4, first_id=len(gas_pos))
    planet = family(np.array([planet_pos]), PLANET_MASS, 0.07, first_id=len(gas_pos) + 1)
    return Snapshot(gas=gas, star=star, planets=planet)


# f(u) of SPEC §3 by hand: 4/3 − 6/5 u² + u³/2 at u = 1/2; 8/3 − 3u + 6/5 u² − u³/6 −
# 1/(15u³) at u = 3/2; 1/u³ at u = 3.
SPLINE_BY_HAND = {
    0.5: 4 / 3 - 6 / 5 * 0.25 + 0.125 / 2,
    1.5: 8 / 3 - 4.5 + 6 / 5 * 2.25 - 3.375 / 6 - 1 / (15 * 3.375),
    3.0: 1 / 27,
}


@pytest.mark.parametrize("u", sorted(SPLINE_BY_HAND))
def test_torque_of_one_gas_particle_is_that_of_the_softened_pull(u):
    mutual = (0.07 + 0.09) / 2  # ε_ab of the planet (0.07 AU) and the gas (0.09 AU)
    planet = STAR_POS + np.array([5.2, 0.0, 0.0])
    offset = u * mutual * np.array([0.6, 0.48, 0.64])  # a unit vector times r
    gas = planet + offset
    snap = snapshot_with(gas[None], gas_mass=2e-6, planet_pos=planet, star_pos=STAR_POS)
    result = torque.planet_torques(snap, hill_fraction=0.0)
    # a_p = G m r f(u)/ε³ towards the gas; lever arm (5.2, 0, 0) from the star, so
    # Γ = m_p · 5.2 · a_y.
    pull_y = G_YEARS * 2e-6 * offset[1] * SPLINE_BY_HAND[u] / mutual**3
    expected = PLANET_MASS * 5.2 * pull_y
    assert result.total == pytest.approx(expected, rel=1e-12)
    assert result.total_excl_hill == result.total
    # The engine's direct summation gives the same force.
    acc, _ = gravity.accelerations(
        np.vstack([planet, gas]), [PLANET_MASS, 2e-6], [0.07, 0.09], method="direct"
    )
    engine = PLANET_MASS * 5.2 * acc[0, 1] * units.CODE_TIME_PER_YEAR**2
    assert result.total == pytest.approx(engine, rel=1e-10)


def ring(radius, n=360, weight=None):
    phi = 2 * math.pi * np.arange(n) / n
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.zeros(n)])
    return pos, (np.ones(n) if weight is None else weight(phi)) * 1e-6


def ring_torques(weight=None):
    inner_pos, inner_mass = ring(3.0, weight=weight)
    outer_pos, outer_mass = ring(8.0, weight=weight)
    snap = snapshot_with(
        np.vstack([inner_pos, outer_pos]), np.concatenate([inner_mass, outer_mass])
    )
    return torque.planet_torques(snap, a_au=5.2)


def test_symmetric_rings_exert_no_torque_and_a_ring_ahead_pulls_forward():
    symmetric = ring_torques()
    scale = np.abs(symmetric.per_particle).sum()
    for value in (symmetric.total, symmetric.inner, symmetric.outer):
        assert abs(value) < 1e-13 * scale
    # More mass ahead of the planet (0 < φ < π, the direction of the orbit) pulls it
    # forward: positive torque from either ring; the mirror image pulls it back.
    ahead = ring_torques(lambda phi: 1 + 0.5 * np.sin(phi))
    behind = ring_torques(lambda phi: 1 - 0.5 * np.sin(phi))
    assert ahead.inner > 0 and ahead.outer > 0
    assert behind.inner == pytest.approx(-ahead.inner, rel=1e-9)
    assert behind.outer == pytest.approx(-ahead.outer, rel=1e-9)
    assert ahead.inner + ahead.outer == pytest.approx(ahead.total_excl_hill, rel=1e-12)
    # The torque density integrates to the torque: one bin holds each ring.
    edges = np.array([1.0, 5.2, 25.0])
    assert ahead.density(edges) * np.diff(edges) == pytest.approx([ahead.inner, ahead.outer])


def test_the_gas_pull_on_the_star_torques_the_orbit_about_the_star():
    """Γ_ind: a ring centred on the star pulls it nowhere; a lump of gas off the
    planet's axis pulls the star towards itself, and about the star the planet
    feels the opposite pull. Checked against the engine's direct summation of
    the star's acceleration, with every star pair softened with ε_* (SPEC §3)."""
    ring_pos, ring_mass = ring(8.0)
    lever = np.array([5.2, 0.0, 0.0])
    centred = torque.indirect_torque(
        STAR_POS + lever, PLANET_MASS, STAR_POS, 0.4, STAR_POS + ring_pos, ring_mass
    )
    planet_scale = PLANET_MASS * 5.2 * G_YEARS * ring_mass.sum() / 8.0**2
    assert abs(centred) < 1e-12 * planet_scale
    # A lump at +y pulls the star to +y; the planet at +x, moving to +y, is held back.
    lump = STAR_POS + np.array([[0.0, 3.0, 0.2], [0.1, 3.1, -0.2]])
    lump_mass = np.array([2e-4, 1e-4])
    behind = torque.indirect_torque(STAR_POS + lever, PLANET_MASS, STAR_POS, 0.4, lump, lump_mass)
    assert behind < 0
    acc, _ = gravity.accelerations(
        np.vstack([STAR_POS, lump]), [1.0, *lump_mass], [0.4, 0.4, 0.4], method="direct"
    )
    star_pull_y = acc[0, 1] * units.CODE_TIME_PER_YEAR**2
    assert behind == pytest.approx(-PLANET_MASS * 5.2 * star_pull_y, rel=1e-10)
    # Far from the star the pull is Newtonian: G m / d² from each lump particle.
    distance = np.linalg.norm(lump - STAR_POS, axis=1)
    newtonian_y = (G_YEARS * lump_mass * (lump - STAR_POS)[:, 1] / distance**3).sum()
    assert behind == pytest.approx(-PLANET_MASS * 5.2 * newtonian_y, rel=1e-12)


@pytest.mark.parametrize("fraction", [1.0, 1.5])
def test_hill_exclusion_removes_exactly_the_gas_within_f_hill_radii(fraction):
    rng = np.random.default_rng(4)
    planet = np.array([5.2, 0.0, 0.0])
    r_hill = hill_radius(5.2, PLANET_MASS, 1.0)
    direction = rng.normal(size=(400, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    distance = r_hill * np.concatenate([rng.uniform(0.05, 2.5, 396), [0.999, 1.001, 1.499, 1.501]])
    gas = planet + direction * distance[:, None]
    full = torque.planet_torques(snapshot_with(gas), hill_fraction=fraction)
    inside = distance < fraction * r_hill
    assert full.exclusion_radius_au == pytest.approx(fraction * r_hill)
    assert np.array_equal(full.outside_hill, ~inside)
    without = torque.planet_torques(snapshot_with(gas[~inside]), hill_fraction=0.0)
    assert full.total_excl_hill == pytest.approx(without.total, rel=1e-12)
    assert full.total - full.total_excl_hill == pytest.approx(
        full.per_particle[inside].sum(), rel=1e-12
    )


def test_implied_rates_recover_an_analytic_migration_with_accretion():
    """a(t) = a0 e^(−t/τ_a), M_p(t) = M0 (1 + t/τ_m), e = 0.05; the gas brings 1.2
    times the planet's specific angular momentum; Γ is what dL/dt leaves over."""
    star, e, h = 1.0, 0.05, 1e-4
    time = np.linspace(0.0, 300.0, 7)

    def orbit(t):
        a = 5.2 * np.exp(-t / 2000.0)
        mass = PLANET_MASS * (1 + t / 500.0)
        momentum = mass * np.sqrt(G_YEARS * (star + mass) * a * (1 - e**2))
        return a, mass, momentum

    a, mass, momentum = orbit(time)
    momentum_rate = (orbit(time + h)[2] - orbit(time - h)[2]) / (2 * h)
    mass_rate = PLANET_MASS / 500.0
    jdot = 1.2 * mass_rate * momentum / mass
    gamma = momentum_rate - jdot
    assert torque.dadt_budget(a, e, mass, star, gamma, jdot, mass_rate) == pytest.approx(
        -a / 2000.0, rel=1e-6
    )
    # Without accretion the torque is all of dL/dt, and Γ alone gives the rate.
    fixed = PLANET_MASS * np.sqrt(G_YEARS * (star + PLANET_MASS) * (1 - e**2))
    gamma_alone = fixed * np.sqrt(5.2) * np.exp(-time / 4000.0) * (-1 / 4000.0)
    assert torque.dadt_torque(a, e, PLANET_MASS, star, gamma_alone) == pytest.approx(
        -a / 2000.0, rel=1e-12
    )


def accreting_run(folder):
    """Two snapshots 2 yr apart: the planet's 200-particle envelope, and 50 dense
    particles outside r_H in the first that are inside it in the second."""
    rng = np.random.default_rng(3)
    planet = np.array([5.2, 0.0, 0.0])
    speed = 5.2**-0.5

    def shell(n, r_lo, r_hi):
        direction = rng.normal(size=(n, 3))
        direction /= np.linalg.norm(direction, axis=1)[:, None]
        return planet + direction * rng.uniform(r_lo, r_hi, (n, 1))

    hill_density = 9 / (4 * math.pi * 5.2**3)
    envelope, far, near = shell(200, 0.0, 0.1), shell(50, 0.6, 0.7), shell(50, 0.0, 0.1)
    far_vel = np.tile([0.0, speed, 0.0], (50, 1)) + rng.normal(0, 0.05, (50, 3))
    snapshots = []
    for k, (joining, joining_vel) in enumerate(((far, far_vel), (near, None))):
        pos = np.vstack([envelope, joining])
        vel = np.tile([0.0, speed, 0.0], (250, 1))
        if joining_vel is not None:
            vel[200:] = joining_vel
        gas = family(pos, 1e-7, 0.01, vel) | {
            "temperature": np.full(250, 50.0),
            "rho": np.full(250, 10 * hill_density),
        }
        snap = Snapshot(
            gas=gas,
            star=family(np.zeros((1, 3)), 1.0, 0.4, first_id=250),
            planets=family(planet[None], PLANET_MASS, 0.07, [[0.0, speed, 0.0]], 251),
            time=units.years_to_code(2.0 * k),
        )
        snap.save(folder / "snapshots" / f"snapshot_{k:04d}.h5")
        snapshots.append(snap)
    # Angular momentum of the joining gas before it joined, Msun AU² yr⁻¹, per 2 yr.
    carried = 1e-7 * (far[:, 0] * far_vel[:, 1] - far[:, 1] * far_vel[:, 0]).sum()
    return snapshots, carried * units.CODE_TIME_PER_YEAR / 2.0


def test_history_carries_torques_and_the_accreted_angular_momentum(tmp_path):
    (tmp_path / "snapshots").mkdir()
    snapshots, expected_jdot = accreting_run(tmp_path)
    # A cache of an older version, without the torque columns, newer than the snapshots.
    old = tmp_path / "analysis" / "history_planet0.csv"
    old.parent.mkdir()
    pd.DataFrame({"time_years": [0.0, 2.0], "a_au": [5.2, 5.2]}).to_csv(old, index=False)
    history = analysis.planet_history(tmp_path)
    assert list(history["n_members"]) == [200, 250]
    assert math.isnan(history["jdot_accreted"][0]) and math.isnan(history["dadt_budget"][0])
    assert history["jdot_accreted"][1] == pytest.approx(expected_jdot, rel=1e-10)
    envelope_r_hill = history["hill_radius_au"][1]
    direct = torque.planet_torques(snapshots[1], hill_radius_au=envelope_r_hill, a_au=5.2)
    assert history["torque_total"][1] == pytest.approx(direct.total, rel=1e-12)
    assert history["torque_total_excl_hill"][1] == 0.0  # every particle is inside r_H
    assert history["torque_inner"][1] == 0.0 and history["torque_outer"][1] == 0.0
    assert history["torque_indirect"][1] == 0.0  # nor any gas outside to pull the star
    assert history["torque_envelope"].isna().all()  # snapshots without accelerations
    assert history["dadt_torque"][1] == 0.0
    # With Γ = 0 the budget is the accretion's alone.
    a, e = history["a_au"][1], history["e"][1]
    mass = units.mjup_to_msun(history["mass_mjup"])
    mass_rate = (mass[1] - mass[0]) / 2.0
    assert mass_rate == pytest.approx(50e-7 / 2.0, rel=1e-9)
    assert history["dadt_budget"][1] == pytest.approx(
        float(torque.dadt_budget(a, e, mass[1], 1.0, 0.0, expected_jdot, mass_rate)), rel=1e-10
    )
    assert pd.read_csv(old).columns.tolist() == history.columns.tolist()


def test_standard_disk_torques_add_up_and_vanish_for_its_mirror_image():
    """The initial 5000-particle standard disk: the parts add up to the totals, and
    the disk together with its mirror image about the planet's radius (y → −y)
    exerts no torque, in each part, at this resolution."""
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=5000, seed=2)
    result = torque.planet_torques(snap)
    assert result.inner + result.outer == pytest.approx(result.total_excl_hill, rel=1e-12)
    edges = np.linspace(0.0, 30.0, 301)
    assert (result.density(edges) * 0.1).sum() == pytest.approx(result.total_excl_hill, rel=1e-9)
    # The planet sits on the x axis; the mirrored particles' torques cancel the originals'.
    mirrored = snap.gas["pos"] * [1.0, -1.0, 1.0]
    gas_pos = np.vstack([snap.gas["pos"], mirrored])
    planet = snap.planets
    per_particle = torque.gas_torques(
        gas_pos,
        np.tile(snap.gas["mass"], 2),
        np.tile(snap.gas["softening"], 2),
        planet["pos"][0],
        planet["mass"][0],
        planet["softening"][0],
        np.zeros(3),
    )
    both = torque.split_torques(per_particle, gas_pos, planet["pos"][0], np.zeros(3), 5.2, 0.36)
    scale = np.abs(per_particle).sum()
    for value in (both.total, both.total_excl_hill, both.inner, both.outer):
        assert abs(value) < 1e-12 * scale
    assert abs(result.inner) > 1e-9 * scale  # one side alone does not cancel


def test_analyze_writes_the_torque_density_figures_and_window_means(tmp_path):
    from test_cli_analyze import write_run

    from protodisk.analysis.report import analyze_run

    report = analyze_run(write_run(tmp_path / "run"))
    out = report.directory
    assert (out / "torque.png").is_file() and (out / "torque_density.png").is_file()
    density = pd.read_csv(out / "torque_density_planet0.csv")
    assert density.columns.tolist() == ["R_au", "dgamma_dR"]
    history = pd.read_csv(out / "history.csv")
    low, high = report.summary["fit_window_years"]
    window = history[(history["time_years"] >= low) & (history["time_years"] <= high)]
    # The window's dΓ/dR integrates to its mean torque of the gas outside r_H.
    assert (density["dgamma_dR"] * np.diff(density["R_au"])[0]).sum() == pytest.approx(
        window["torque_total_excl_hill"].mean(), rel=1e-9
    )
    for key, column in (
        ("torque_inner_msun_au2_per_yr2", "torque_inner"),
        ("migration_rate_from_torque_au_per_yr", "dadt_torque"),
        ("migration_rate_from_budget_au_per_yr", "dadt_budget"),
    ):
        assert report.summary[key] == pytest.approx(window[column].mean(), rel=1e-12)
    assert "from the torque" in report.sentence()


def test_a_history_from_every_other_snapshot_has_their_rows_and_is_not_cached(tmp_path):
    from test_cli_analyze import write_run

    run = write_run(tmp_path / "run")
    full = analysis.planet_history(run)
    cache = run / "analysis" / "history_planet0.csv"
    stamp = cache.stat().st_mtime_ns
    half = analysis.planet_history(run, every=2)
    assert half["time_years"].tolist() == full["time_years"][::2].tolist()
    # What one snapshot gives is the same; J̇_acc and the budget span two intervals.
    for column in ("a_au", "mass_mjup", "torque_total", "torque_indirect", "dadt_torque"):
        assert half[column].tolist() == full[column][::2].tolist(), column
    assert cache.stat().st_mtime_ns == stamp and len(pd.read_csv(cache)) == len(full)
    with pytest.raises(ValueError, match="every = 0"):
        analysis.planet_history(run, every=0)


def test_the_torque_from_accelerations_leaves_out_internal_and_central_forces():
    """A bound pair pulling on each other, both pulled by the star: no torque; a
    tangential push on one of them: that push's torque; a star accelerated by a
    lump: the indirect torque of the pair's mass at its centre."""
    pair = STAR_POS + np.array([[5.2, 0.0, 0.0], [5.3, 0.1, 0.0]])
    mass = np.array([PLANET_MASS, 1e-6])
    mutual = 3.0 * (pair[0] - pair[1])  # equal and opposite, along the line between them
    central = -(pair - STAR_POS) * 0.04
    acc = central + np.array([-mutual / mass[0], mutual / mass[1]]) * 1e-6
    assert abs(torque.torque_from_accelerations(pair, acc, mass, STAR_POS, [0, 0, 0])) < 1e-18
    push = acc + np.array([[0.0, 0.01, 0.0], [0.0, 0.0, 0.0]])
    assert torque.torque_from_accelerations(pair, push, mass, STAR_POS, np.zeros(3)) == (
        pytest.approx(PLANET_MASS * 5.2 * 0.01 * torque.TORQUE_PER_CODE, rel=1e-12)
    )
    lump, lump_mass = np.array([[-3.0, 4.0, 0.0]]) + STAR_POS, np.array([1e-3])
    star_acc = torque.softened_accelerations(STAR_POS, 0.4, lump, lump_mass, [0.4]).sum(axis=0)
    centre = (mass[:, None] * pair).sum(axis=0) / mass.sum()
    indirect = torque.indirect_torque(centre, mass.sum(), STAR_POS, 0.4, lump, lump_mass)
    assert torque.torque_from_accelerations(pair, acc, mass, STAR_POS, star_acc) == (
        pytest.approx(indirect, rel=1e-12)
    )


def test_the_leapfrog_changes_a_set_s_angular_momentum_by_its_torque_from_accelerations():
    """On one rung the kick-drift-kick leapfrog changes the z angular momentum
    about the star of any fixed set of particles on it (and the star) by
    Δt/2 (τ(t) + τ(t + Δt)), τ from the accelerations (drifts keep
    (r − r_*) × (v − v_*)): here the planet and the gas within 1 AU of it,
    whose torque is not the planet's alone."""
    from protodisk import Simulation

    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=3000, seed=2)
    sim = Simulation(snap, {"numerics": {"base_step_years": 0.02}})
    near = np.linalg.norm(sim.gas["pos"] - sim.planets["pos"][0], axis=1) < 1.0
    ids = sim.gas["id"][near]
    assert len(ids) >= 10

    def momentum_and_torques():
        gas, star, planets = sim.gas, sim.star, sim.planets
        chosen = np.isin(gas["id"], ids)
        pos, vel, acc = (np.vstack([gas[k][chosen], planets[k]]) for k in ("pos", "vel", "acc"))
        mass = np.concatenate([gas["mass"][chosen], planets["mass"]])
        momentum = torque.angular_momentum_z(pos, vel, mass, star["pos"][0], star["vel"][0])
        on_set = torque.torque_from_accelerations(pos, acc, mass, star["pos"][0], star["acc"][0])
        on_planet = torque.torque_from_accelerations(
            planets["pos"], planets["acc"], planets["mass"], star["pos"][0], star["acc"][0]
        )
        return momentum.sum(), on_set, on_planet

    before = momentum_and_torques()
    for _ in range(3):
        start = sim.time_years
        sim.step()
        rungs = np.concatenate(
            [sim.gas["rung"][np.isin(sim.gas["id"], ids)], sim.planets["rung"], sim.star["rung"]]
        )
        assert rungs.max() == 0  # the set and the star kick and drift together
        after = momentum_and_torques()
        step = sim.time_years - start
        change = after[0] - before[0]
        assert change == pytest.approx(0.5 * step * (before[1] + after[1]), rel=1e-8)
        assert abs(change - 0.5 * step * (before[2] + after[2])) > 0.1 * abs(change)
        before = after


def test_the_envelope_torque_completes_the_torque_on_the_planet_and_its_members(tmp_path):
    """Snapshots of a real run carry the integrator's accelerations: Γ + Γ_ind +
    Γ_env is the torque from them on the planet and the members of each row
    (a disk whose planet starts with 60 cold gas particles about it)."""
    from protodisk import Simulation
    from protodisk.analysis.planet import captured_envelope

    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=1500, seed=2)
    gas, planet = snap.gas, snap.planets
    clump = np.random.default_rng(1).normal(0.0, 0.03, (60, 3))
    envelope = {
        "id": 10**6 + np.arange(60),
        "mass": np.full(60, gas["mass"][0]),
        "pos": planet["pos"][0] + clump,
        "vel": np.tile(planet["vel"][0], (60, 1)),
        "softening": np.full(60, gas["softening"][0]),
        "temperature": np.full(60, gas["temperature"].min()),
    }
    snap.gas = {k: np.concatenate([gas[k], envelope[k]]) for k in envelope}
    sim = Simulation(snap, {"numerics": {"base_step_years": 0.25}})
    snapshots = []
    for k in range(3):
        sim.step()
        snapshots.append(sim.snapshot())
        snapshots[-1].save(tmp_path / "snapshots" / f"snapshot_{k:04d}.h5")
    history = analysis.planet_history(tmp_path)
    for row, snap in zip(history.itertuples(), snapshots, strict=True):
        members = np.isin(snap.gas["id"], captured_envelope(snap).member_ids)
        assert members.sum() == row.n_members > 0
        pos, acc = (np.vstack([snap.gas[k][members], snap.planets[k]]) for k in ("pos", "acc"))
        mass = np.concatenate([snap.gas["mass"][members], snap.planets["mass"]])
        on_both = torque.torque_from_accelerations(
            pos, acc, mass, snap.star["pos"][0], snap.star["acc"][0]
        )
        parts = row.torque_total_excl_hill + row.torque_indirect + row.torque_envelope
        assert parts == pytest.approx(on_both, rel=1e-9, abs=1e-12 * abs(row.torque_total))
    # The budget's torque is the whole of it: dadt_budget with Γ_env left out differs.
    last = history.iloc[-1]
    mass = units.mjup_to_msun(history["mass_mjup"].to_numpy())
    mass_rate = (mass[-1] - mass[-2]) / 0.25
    without = torque.dadt_budget(
        last["a_au"],
        last["e"],
        mass[-1],
        1.0,
        last["torque_total_excl_hill"] + last["torque_indirect"],
        last["jdot_accreted"],
        mass_rate,
    )
    with_it = torque.dadt_budget(
        last["a_au"],
        last["e"],
        mass[-1],
        1.0,
        last["torque_total_excl_hill"] + last["torque_indirect"] + last["torque_envelope"],
        last["jdot_accreted"],
        mass_rate,
    )
    assert last["dadt_budget"] == pytest.approx(float(with_it), rel=1e-9)
    assert float(with_it) != pytest.approx(float(without), rel=1e-3)
