"""Snapshot HDF5 files: exact round trip, layout, atomic writes, bad files."""

import h5py
import numpy as np
import pytest

from protodisk import ic
from protodisk.snapshot import Snapshot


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
    with pytest.raises(ValueError, match="bad.h5: not a protodisk snapshot"):
        Snapshot.load(bad)
    with pytest.raises(FileNotFoundError, match="missing.h5"):
        Snapshot.load(tmp_path / "missing.h5")
