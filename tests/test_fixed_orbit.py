"""Fixed-orbit planets (SPEC §8.11): a planet held on its initial circular
orbit about the star feels no force, so at the end of every base step it is
at its initial distance a from the star and its azimuth has advanced by
Ω t, Ω = sqrt(G (M_* + M_p)/a³); it still pulls the gas and the star, and a
resumed run continues with the same bits."""

import dataclasses
import math

import h5py
import numpy as np
import pytest
from pydantic import ValidationError

from protodisk import Run, Snapshot, units
from protodisk.analysis.torque import softened_accelerations
from protodisk.config import RunFile, SimulationConfig
from protodisk.errors import ConfigError
from protodisk.ic.disk import disk
from protodisk.ic.models import Disk, Planet, Star

BASE_STEP_YEARS = 0.25
STEPS = 4


def tiny_disk(fixed_orbit, n=1500, seed=2):
    planet = Planet(phase_deg=40.0, fixed_orbit=fixed_orbit)
    return disk(Star(), Disk(), [planet], n_particles=n, seed=seed)


def config(run_dir):
    return SimulationConfig.model_validate(
        {
            "numerics": {"base_step_years": BASE_STEP_YEARS},
            "output": {"run_dir": str(run_dir), "snapshot_every_years": BASE_STEP_YEARS},
        }
    )


def relative_orbit(snapshot):
    """Position and velocity of the planet relative to the star."""
    star, planet = snapshot.star, snapshot.planets
    return planet["pos"][0] - star["pos"][0], planet["vel"][0] - star["vel"][0]


def wrapped(angle):
    """An angle difference brought into (−π, π]."""
    return math.remainder(angle, 2.0 * math.pi)


def departures(fixed_orbit, run_dir):
    """Relative departure of |r_p − r_*| from a and of the azimuth from
    φ0 + Ω t after each base step, and the run's last snapshot."""
    initial = tiny_disk(fixed_orbit)
    r0, _ = relative_orbit(initial)
    a, phase0 = math.hypot(r0[0], r0[1]), math.atan2(r0[1], r0[0])
    masses = initial.star["mass"][0] + initial.planets["mass"][0]
    omega = math.sqrt(units.G * masses / a**3)
    sim = Run.start(initial, config(run_dir), threads=2)
    rows = []
    for step in range(1, STEPS + 1):
        sim.run(t_end_years=step * BASE_STEP_YEARS, progress=False)
        snap = sim.snapshot()
        r, v = relative_orbit(snap)
        rows.append(
            (
                abs(np.linalg.norm(r) - a) / a,
                abs(wrapped(math.atan2(r[1], r[0]) - (phase0 + omega * snap.time))),
                abs(math.hypot(v[0], v[1]) - omega * a) / (omega * a),
                abs(r[2]) + abs(v[2]),
            )
        )
    return np.array(rows), sim


def test_a_fixed_orbit_planet_stays_on_its_circular_orbit(tmp_path):
    fixed, sim = departures(True, tmp_path / "fixed")
    radius, phase, speed, vertical = fixed.T
    assert radius.max() < 1e-12, radius
    assert phase.max() < 1e-10, phase
    assert speed.max() < 1e-12, speed
    assert vertical.max() == 0.0
    # The azimuth really advanced (a planet at rest would fail the phase test).
    snap = sim.snapshot()
    assert snap.time > 0 and units.code_to_years(snap.time) == pytest.approx(
        STEPS * BASE_STEP_YEARS
    )
    # The same run with a free planet leaves the analytic orbit by far more.
    free, _ = departures(False, tmp_path / "free")
    assert max(free[:, 0].max(), free[:, 1].max()) > 1e3 * 1e-10, free


def test_a_fixed_orbit_planet_still_pulls_the_star(tmp_path):
    # At the end of a base step the star's acceleration is the direct sum of
    # the gas's pull and the planet's (every pair softened with ε_*, SPEC §3).
    sim = Run.start(tiny_disk(True), config(tmp_path / "run"))
    sim.run(t_end_years=BASE_STEP_YEARS, progress=False)
    snap = sim.snapshot()
    star_pos, eps = snap.star["pos"][0], snap.star["softening"][0]

    def pull(family):
        arrays = getattr(snap, family)
        return softened_accelerations(
            star_pos, eps, arrays["pos"], arrays["mass"], np.full(len(arrays["mass"]), eps)
        ).sum(axis=0)

    gas_only, with_planet = pull("gas"), pull("gas") + pull("planets")
    acc = snap.star["acc"][0]
    assert np.linalg.norm(acc - with_planet) < 1e-10 * np.linalg.norm(acc)
    assert np.linalg.norm(acc - gas_only) > 0.1 * np.linalg.norm(acc)


def with_envelope(snapshot, n_blob=60, radius_au=0.03, seed=4):
    """The snapshot plus a dense ball of gas around planet 0, moving with it,
    that the Hill iteration (SPEC §8.2) captures as its envelope."""
    rng = np.random.default_rng(seed)
    gas, planet = snapshot.gas, snapshot.planets
    direction = rng.normal(size=(n_blob, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    ball = planet["pos"][0] + direction * radius_au * rng.random((n_blob, 1)) ** (1 / 3)
    extra = {
        "id": gas["id"].max() + 1 + np.arange(n_blob),
        "mass": np.full(n_blob, gas["mass"][0]),
        "pos": ball,
        "vel": np.repeat(planet["vel"][:1], n_blob, axis=0),
        "softening": np.full(n_blob, gas["softening"][0]),
        "temperature": np.full(n_blob, gas["temperature"][0]),
    }
    snapshot.gas = {name: np.concatenate([gas[name], extra[name]]) for name in gas}
    return snapshot


def test_a_fixed_orbit_planet_accretes_with_its_orbit_held(tmp_path):
    # SPEC §8.11 (accretion optional): the engine accretes nothing onto any
    # planet particle, fixed or free; the analysis counts the gas bound round
    # it in M_p and J̇_acc (SPEC §8.2, §8.10) as for a free planet, and takes
    # the orbit from the particle, which is held. The ball placed round the
    # planet here is not in equilibrium: it loses members as it expands.
    from protodisk.analysis import orbital_elements, planet_history
    from protodisk.analysis.orbit import is_fixed_orbit
    from protodisk.analysis.planet import captured_envelope

    initial = with_envelope(tiny_disk(True))
    sim = Run.start(initial, config(tmp_path / "run"), threads=1)
    sim.run(t_end_years=STEPS * BASE_STEP_YEARS, progress=False)
    assert is_fixed_orbit(sim.snapshot()) and not is_fixed_orbit(tiny_disk(False))
    history = planet_history(tmp_path / "run")
    assert len(history) == STEPS + 1
    particle_mjup = units.msun_to_mjup(initial.planets["mass"][0])
    assert (history["n_members"] > 0).all()
    assert (history["mass_mjup"] > particle_mjup).all()
    assert np.abs(history["a_au"] / 5.2 - 1.0).max() < 1e-12
    assert history["e"].max() < 1e-12
    assert np.isfinite(history["jdot_accreted"].iloc[1:]).all()
    assert np.isfinite(history["dadt_budget"].iloc[1:]).all()
    assert (history["jdot_accreted"].iloc[1:] != 0).any()
    assert sim.snapshot().planets["mass"][0] == initial.planets["mass"][0]
    # The envelope's own centre of mass is off the held orbit by far more.
    last = sim.snapshot()
    envelope = captured_envelope(last)
    star = last.star
    drifting = orbital_elements(
        envelope.centre_au - star["pos"][0],
        envelope.velocity - star["vel"][0],
        units.G * (star["mass"][0] + envelope.mass_msun),
    )
    assert abs(drifting.a_au / 5.2 - 1.0) > 1e-6


def checkpoint_arrays(run_dir):
    with h5py.File(run_dir / "checkpoints" / "checkpoint.h5", "r") as f:
        return {
            f"{family}/{name}": data[()]
            for family in ("gas", "bodies")
            for name, data in f[family].items()
        }


def test_a_resumed_fixed_orbit_run_gives_the_same_bits(tmp_path):
    end = 3 * BASE_STEP_YEARS
    Run.start(tiny_disk(True), config(tmp_path / "a")).run(t_end_years=end, progress=False)
    first = Run.start(tiny_disk(True), config(tmp_path / "b"))
    first.run(t_end_years=BASE_STEP_YEARS, progress=False)
    del first
    Run.resume(tmp_path / "b").run(t_end_years=end, progress=False)
    a, b = checkpoint_arrays(tmp_path / "a"), checkpoint_arrays(tmp_path / "b")
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), f"{name} differs"
    # The checkpoint holds the orbit: the planet's flag, radius and angular speed.
    assert list(a["bodies/fixed_orbit"]) == [0, 1]
    assert a["bodies/orbit_radius"][1] == pytest.approx(5.2, rel=1e-12)
    omega = math.sqrt((a["bodies/mass"][0] + a["bodies/mass"][1]) / 5.2**3)
    assert a["bodies/orbit_angular_speed"][1] == pytest.approx(omega, rel=1e-12)


def test_one_and_two_threads_give_the_same_bits_with_a_fixed_orbit(tmp_path):
    for threads in (1, 2):
        sim = Run.start(tiny_disk(True), config(tmp_path / str(threads)), threads=threads)
        sim.run(t_end_years=BASE_STEP_YEARS, progress=False)
    one, two = checkpoint_arrays(tmp_path / "1"), checkpoint_arrays(tmp_path / "2")
    for name in one:
        assert np.array_equal(one[name], two[name]), f"{name} differs"


@pytest.mark.parametrize(("field", "value"), [("eccentricity", 0.1), ("inclination_deg", 5.0)])
def test_an_eccentric_or_inclined_fixed_orbit_is_refused(tmp_path, field, value):
    with pytest.raises(ValidationError, match=rf"fixed_orbit[\s\S]*{field} = {value}"):
        Planet(fixed_orbit=True, **{field: value})
    run_file = tmp_path / "run.toml"
    run_file.write_text(f"[[planets]]\nfixed_orbit = true\n{field} = {value}\n")
    with pytest.raises(ConfigError, match=rf"planets\[0\]\.fixed_orbit = True: .*{field}"):
        RunFile.load(run_file)
    # A circular fixed orbit, and an eccentric free one, are accepted.
    Planet(fixed_orbit=True)
    Planet(**{field: value})


def test_fixed_orbit_must_be_a_boolean():
    with pytest.raises(ValidationError, match="fixed_orbit"):
        Planet(fixed_orbit="yes")


def test_a_fixed_orbit_that_the_metadata_cannot_place_is_refused(tmp_path):
    snap = tiny_disk(True)
    models = snap.metadata["planets"]
    doubled = dataclasses.replace(snap, metadata={**snap.metadata, "planets": models * 2})
    with pytest.raises(ConfigError, match=r"planets\[0\]\.fixed_orbit: .*2 planet\(s\)"):
        Run.start(doubled, config(tmp_path / "run"))
    assert not (tmp_path / "run" / "run.json").exists()


def test_a_snapshot_without_planet_models_has_no_fixed_orbit(tmp_path):
    snap = tiny_disk(True)
    bare = Snapshot(gas=snap.gas, star=snap.star, planets=snap.planets, metadata={})
    config_with_table = SimulationConfig.model_validate(
        {
            "physics": {"eos": "isothermal-fixed"},
            "numerics": {"base_step_years": BASE_STEP_YEARS},
            "output": {"run_dir": str(tmp_path / "run")},
        }
    )
    sim = Run.start(bare, config_with_table)
    sim.checkpoint()
    assert list(checkpoint_arrays(tmp_path / "run")["bodies/fixed_orbit"]) == [0, 0]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("drop", r'bodies: missing array "fixed_orbit"'),
        ("misspell", r'bodies: unknown array "fixed_orbits"'),
        ("two", r"bodies: fixed_orbit holds 2 \(expected 0 or 1\)"),
        ("star", r"fixed_orbit: body 1500 is the star"),
    ],
)
def test_the_engine_refuses_missing_unknown_or_bad_fixed_orbit_flags(change, message):
    from protodisk import _engine
    from protodisk.parameters import engine_section
    from protodisk.simulation import _engine_particles, engine_context

    snap = tiny_disk(False)
    sim_config = config("unused")
    gas, bodies = _engine_particles(snap, sim_config.physics, 1.0, np.array([False]))
    flags = bodies.pop("fixed_orbit")
    if change == "misspell":
        bodies["fixed_orbits"] = flags
    elif change == "two":
        bodies["fixed_orbit"] = np.array([0, 2], dtype=np.uint8)
    elif change == "star":
        bodies["fixed_orbit"] = np.array([1, 0], dtype=np.uint8)
    physics = engine_section(sim_config.physics.model_copy(update={"eos": "isothermal-fixed"}))
    numerics = engine_section(sim_config.numerics)
    context = engine_context(1.0, 1.0, None, None)
    with pytest.raises(_engine.InvalidArgumentError, match=message):
        _engine.Engine.create(gas, bodies, True, physics, numerics, context, 0.0)
