"""Snapshot HDF5 files: exact round trip, layout, atomic writes, bad files."""

import hashlib
import os
import stat
from pathlib import Path

import h5py
import numpy as np
import pytest

from protodisk import ic, units
from protodisk.errors import InputFileError
from protodisk.simulation import SNAPSHOT_BODY_FIELDS, SNAPSHOT_GAS_FIELDS
from protodisk.snapshot import PART_TYPES, Snapshot


@pytest.fixture(scope="module")
def snap():
    return ic.disk(ic.Star(), ic.Disk(), [ic.Planet(), ic.Planet(semi_major_axis_au=12.0)], 2000)


def test_round_trip_is_exact(tmp_path, snap):
    snap.time = 12.5
    snap.save(tmp_path / "s.h5")
    back = Snapshot.load(tmp_path / "s.h5")
    assert back.time == snap.time and back.metadata == snap.metadata
    for family in ("gas", "star", "planets"):
        mine, theirs = getattr(snap, family), getattr(back, family)
        assert mine.keys() == theirs.keys()
        for name in mine:
            assert (
                np.array_equal(mine[name], theirs[name]) and mine[name].dtype == theirs[name].dtype
            )


def test_gadget_layout(tmp_path, snap):
    snap.save(tmp_path / "s.h5")
    with h5py.File(tmp_path / "s.h5") as f:
        assert list(f["Header"].attrs["NumPart_ThisFile"]) == [2000, 0, 0, 0, 1, 2]
        assert f["PartType0/Coordinates"].shape == (2000, 3)
        assert f["PartType4/Masses"][0] == 1.0
        assert f["PartType0/Coordinates"].attrs["units"] == "AU"


def test_writes_are_atomic_and_leave_no_temporary_files(tmp_path, snap):
    target = tmp_path / "s.h5"
    target.write_bytes(b"old")
    snap.save(target)
    assert [p.name for p in tmp_path.iterdir()] == ["s.h5"]


def test_bad_files_are_named_in_the_error(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"garbage")
    with pytest.raises(InputFileError, match="bad.h5: not a protodisk snapshot"):
        Snapshot.load(bad)
    with pytest.raises(InputFileError, match="missing.h5: no such snapshot file"):
        Snapshot.load(tmp_path / "missing.h5")


def test_files_get_the_umask_permissions(tmp_path, snap):
    previous = os.umask(0o022)
    try:
        snap.save(tmp_path / "s.h5")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "s.h5").stat().st_mode) == 0o644


def set_element(name, index, value):
    def edit(f):
        data = f[name][()]
        data[index] = value
        f[name][...] = data

    return edit


def replace(name, data):
    def edit(f):
        attrs = dict(f[name].attrs)
        del f[name]
        f[name] = data
        f[name].attrs.update(attrs)

    return edit


def set_attribute(group, key, value):
    def edit(f):
        f[group].attrs[key] = value

    return edit


def delete(name):
    def edit(f):
        del f[name]

    return edit


def add_h(values):
    def edit(f):
        f["PartType0/h"] = values
        f["PartType0/h"].attrs["protodisk_name"] = "h"

    return edit


N_GAS = 2000


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            set_element("PartType0/Coordinates", (7, 1), np.nan),
            "PartType0/Coordinates (pos): value nan at particle 7 (component 1); "
            "expected a finite number",
        ),
        (
            set_element("PartType0/Temperature", 11, np.inf),
            "PartType0/Temperature (temperature): value inf at particle 11; expected a finite",
        ),
        (
            set_element("PartType0/Masses", 3, -1.0),
            "PartType0/Masses (mass): value -1.0 at particle 3; expected >= 0 (Msun)",
        ),
        (
            set_element("PartType5/Softening", 1, 0.0),
            "PartType5/Softening (softening): value 0.0 at particle 1; expected > 0 (AU)",
        ),
        (
            add_h(np.r_[np.ones(5), -0.5, np.ones(N_GAS - 6)]),
            "PartType0/h (h): value -0.5 at particle 5; expected > 0 (AU)",
        ),
        (
            replace("PartType0/ParticleIDs", np.arange(N_GAS, dtype=float)),
            "PartType0/ParticleIDs (id): dtype float64; expected integers",
        ),
        (
            replace("PartType0/Masses", np.array([b"heavy"] * N_GAS)),
            "PartType0/Masses (mass): dtype |S5; expected numbers",
        ),
        (
            replace("PartType0/Velocities", np.zeros((N_GAS, 2))),
            f"PartType0/Velocities (vel): shape ({N_GAS}, 2); expected ({N_GAS}, 3)",
        ),
        (
            replace("PartType0/Masses", np.ones(N_GAS - 1)),
            f"PartType0/Masses (mass): shape ({N_GAS - 1},); expected ({N_GAS},) for the "
            f"header's {N_GAS} particles",
        ),
        (
            set_attribute("Header", "NumPart_ThisFile", np.array([N_GAS + 1, 0, 0, 0, 1, 2])),
            f"PartType0/Coordinates (pos): shape ({N_GAS}, 3); expected ({N_GAS + 1}, 3)",
        ),
        (
            set_attribute("Header", "NumPart_ThisFile", np.array([N_GAS, 0, 0, 0, 1, -2])),
            "Header/NumPart_ThisFile is [2000, 0, 0, 0, 1, -2]; expected 6 counts >= 0",
        ),
        (
            set_attribute("Header", "NumPart_ThisFile", np.array([N_GAS, 0, 0, 0, 0, 2])),
            "Header/NumPart_ThisFile gives 0 star particles (PartType4); expected exactly 1",
        ),
        (set_attribute("Header", "Time", np.nan), "Header/Time is nan; expected a finite"),
        (delete("PartType5/Velocities"), "PartType5 (planets) has no Velocities"),
        (delete("PartType4"), "no group PartType4 (star)"),
        (set_attribute("protodisk", "metadata", "[1, 2]"), "protodisk/metadata is '[1, 2]'"),
    ],
)
def test_bad_arrays_and_headers_are_named_and_the_file_is_left_alone(tmp_path, snap, edit, message):
    path = tmp_path / "s.h5"
    snap.save(path)
    with h5py.File(path, "r+") as f:
        edit(f)
    before = path.read_bytes()
    with pytest.raises(InputFileError) as error:
        Snapshot.load(path)
    assert str(error.value).startswith(f"{path}: {message}")
    assert path.read_bytes() == before


def test_older_snapshots_without_the_unit_attributes_still_load(tmp_path, snap):
    # The first snapshots (before pynbody's unit attributes) had no Time_GYR,
    # TimeYears nor EAGLE attributes; files from other GADGET writers may lack
    # protodisk_name: arrays are then known by their standard dataset names
    # (SmoothingLength, Density and Potential too).
    path = tmp_path / "old.h5"
    snap = simulation_like(snap)
    snap.save(path)
    with h5py.File(path, "r+") as f:
        for key in ("Time_GYR", "TimeYears"):
            del f["Header"].attrs[key]
        for group in ("PartType0", "PartType4", "PartType5"):
            for dataset in f[group].values():
                for key in ("VarDescription", "CGSConversionFactor", "protodisk_name"):
                    del dataset.attrs[key]
    back = Snapshot.load(path)
    for family in ("gas", "star", "planets"):
        for name, values in getattr(snap, family).items():
            assert np.array_equal(getattr(back, family)[name], values)
    assert back.metadata == snap.metadata


# -- GADGET names of the gas arrays, older snapshots ----------------------------------------

DATA = Path(__file__).parent / "data"
#: tests/data/snapshot_v0.h5: a 200-particle Simulation snapshot (adiabatic, one planet) as
#: protodisk wrote it before SmoothingLength/Density/Potential, with h, rho, potential.
SNAPSHOT_V0 = DATA / "snapshot_v0.h5"
SNAPSHOT_V0_SHA256 = "be77701ffa7e3838b5424c68e683f435ee9390a652c9425aa3d906f38ba10a05"


def simulation_like(snap, eos="adiabatic", gamma=1.4, mu=2.3):
    """The disk with the arrays and metadata a Simulation snapshot carries (fake values)."""
    gas, rng = dict(snap.gas), np.random.default_rng(5)
    n = len(gas["id"])
    gas["h"] = rng.uniform(0.1, 2.0, n)
    gas["rho"] = rng.uniform(1e-9, 1e-6, n)
    gas["potential"] = -rng.uniform(0.01, 1.0, n)
    metadata = dict(snap.metadata, config={"physics": {"eos": eos, "gamma": gamma, "mu": mu}})
    return Snapshot(gas=gas, star=snap.star, planets=snap.planets, time=3.0, metadata=metadata)


def test_the_older_snapshot_fixture_still_loads_with_identical_arrays(tmp_path):
    before = SNAPSHOT_V0.read_bytes()
    assert hashlib.sha256(before).hexdigest() == SNAPSHOT_V0_SHA256
    with h5py.File(SNAPSHOT_V0, "r") as f:
        assert "h" in f["PartType0"] and "SmoothingLength" not in f["PartType0"]
        raw = {
            family: {d.attrs["protodisk_name"]: d[()] for d in f[group].values()}
            for family, group in PART_TYPES.items()
        }
    old = Snapshot.load(SNAPSHOT_V0)
    assert set(old.gas) == set(SNAPSHOT_GAS_FIELDS) and set(old.star) == set(SNAPSHOT_BODY_FIELDS)
    for family in ("gas", "star", "planets"):
        arrays = getattr(old, family)
        assert arrays.keys() == raw[family].keys()
        for name, values in raw[family].items():
            assert np.array_equal(arrays[name], values) and arrays[name].dtype == values.dtype
    assert (old.count("gas"), old.count("planets")) == (200, 1)
    assert old.metadata["config"]["physics"]["eos"] == "adiabatic"
    assert SNAPSHOT_V0.read_bytes() == before
    # Re-saved, it gets the new names and comes back the same.
    old.save(tmp_path / "new.h5")
    with h5py.File(tmp_path / "new.h5", "r") as f:
        assert {"SmoothingLength", "Density", "Potential", "InternalEnergy"} <= set(f["PartType0"])
        assert not {"h", "rho", "potential"} & set(f["PartType0"])
    new = Snapshot.load(tmp_path / "new.h5")
    for family in ("gas", "star", "planets"):
        mine, theirs = getattr(old, family), getattr(new, family)
        assert mine.keys() == theirs.keys()
        for name in mine:
            assert np.array_equal(mine[name], theirs[name])


def test_gas_arrays_are_written_under_the_gadget_names_with_cgs_factors(tmp_path, snap):
    full = simulation_like(snap)
    full.save(tmp_path / "s.h5")
    au, msun, v = units.AU_CM, units.MSUN_G, units.VELOCITY_UNIT_CM_S
    expected = {
        "SmoothingLength": ("h", au, "U_L [cm]"),
        "Density": ("rho", msun / au**3, "U_M U_L^-3 [g cm^-3]"),
        "Potential": ("potential", v**2, "U_V^2 [cm^2 s^-2]"),
    }
    with h5py.File(tmp_path / "s.h5", "r") as f:
        gas = f["PartType0"]
        assert not {"h", "rho", "potential"} & set(gas)
        for dataset, (name, cgs, description) in expected.items():
            attrs = gas[dataset].attrs
            assert attrs["protodisk_name"] == name
            assert attrs["CGSConversionFactor"] == cgs
            assert attrs["Conversion factor to CGS (not including cosmological corrections)"] == cgs
            assert attrs["VarDescription"] == f"{name} {description}"
            assert np.array_equal(gas[dataset][()], full.gas[name])
        header = f["Header"].attrs
        assert header["UnitTime_in_s"] == units.TIME_UNIT_S
        assert header["UnitEnergy_in_cgs"] == msun * v**2
    back = Snapshot.load(tmp_path / "s.h5")
    assert back.gas.keys() == full.gas.keys()  # InternalEnergy is derived, not read back
    for name in full.gas:
        assert np.array_equal(back.gas[name], full.gas[name])


def test_internal_energy_is_written_for_adiabatic_runs_only(tmp_path, snap):
    simulation_like(snap, gamma=1.4, mu=2.3).save(tmp_path / "adiabatic.h5")
    with h5py.File(tmp_path / "adiabatic.h5", "r") as f:
        dataset = f["PartType0/InternalEnergy"]
        u_cgs = dataset[()] * dataset.attrs["CGSConversionFactor"]
        assert dataset.attrs["protodisk_derived_from"] == "temperature"
    # u = k_B T / ((γ − 1) μ m_H) in erg/g.
    expected = units.K_BOLTZMANN_CGS * snap.gas["temperature"] / (0.4 * 2.3 * units.M_HYDROGEN_G)
    assert np.allclose(u_cgs, expected, rtol=1e-12, atol=0)
    simulation_like(snap, eos="isothermal-profile").save(tmp_path / "isothermal.h5")
    snap.save(tmp_path / "initial.h5")  # no configuration: no equation of state
    for name in ("isothermal.h5", "initial.h5"):
        with h5py.File(tmp_path / name, "r") as f:
            assert "InternalEnergy" not in f["PartType0"]
