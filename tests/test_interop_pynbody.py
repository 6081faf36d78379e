"""pynbody opens protodisk's HDF5 snapshots without a plugin and agrees with them."""

import warnings

import numpy as np
import pytest

from protodisk import ic, units
from protodisk.snapshot import Snapshot

pynbody = pytest.importorskip("pynbody")


def test_pynbody_reads_families_counts_units_and_time(tmp_path):
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet(), ic.Planet(semi_major_axis_au=9.0)], 3000)
    snap.time = 40.0
    snap.save(tmp_path / "s.h5")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # no guessed units
        f = pynbody.load(str(tmp_path / "s.h5"))
        assert {fam.name for fam in f.families()} == {"gas", "star", "bh"}
        assert (len(f.gas), len(f.star), len(f.bh)) == (3000, 1, 2)
        assert np.allclose(f.gas["pos"].in_units("au"), snap.gas["pos"], rtol=1e-12)
        velocity_km_s = snap.gas["vel"] * units.VELOCITY_UNIT_CM_S / 1e5
        assert np.allclose(f.gas["vel"].in_units("km s^-1"), velocity_km_s, rtol=1e-12)
        # In grams: pynbody's Msol (1.989e33 g) is not astropy's IAU value.
        assert np.allclose(f.bh["mass"].in_units("g"), snap.planets["mass"] * units.MSUN_G)
        assert np.allclose(f.star["mass"].in_units("g"), units.MSUN_G, rtol=1e-12)
        assert np.array_equal(f.gas["iord"], snap.gas["id"])
        assert np.allclose(f.gas["temp"], snap.gas["temperature"])
        # Time_GYR holds the code's years / 1e9 (Kepler years of 2π code units).
        assert float(f.properties["time"].in_units("Gyr")) * 1e9 == pytest.approx(snap.time_years)
    assert Snapshot.load(tmp_path / "s.h5").count("planets") == 2
