"""tipsy files: round trips, pynbody in both directions, both byte orders, bad files."""

import struct
import warnings

import numpy as np
import pytest

from protodisk import ic
from protodisk.io import TipsyError, read_tipsy, write_tipsy
from protodisk.io.tipsy import AU_IN_KPC

pynbody = pytest.importorskip("pynbody")


@pytest.fixture(scope="module")
def snap():
    s = ic.disk(ic.Star(), ic.Disk(), [ic.Planet(), ic.Planet(semi_major_axis_au=9.0)], 3000)
    s.time = 25.0
    return s


def assert_float32_equal(a, b):
    assert np.allclose(a, b, rtol=2e-7, atol=0), np.max(np.abs(a / b - 1))


@pytest.mark.parametrize("big_endian", [True, False])
def test_round_trip_to_float32_precision(tmp_path, snap, big_endian):
    write_tipsy(snap, tmp_path / "disk.tipsy", big_endian=big_endian)
    back = read_tipsy(tmp_path / "disk.tipsy")
    assert back.metadata["byte_order"] == ("big" if big_endian else "little")
    assert back.time == pytest.approx(snap.time, rel=1e-15)
    for family in ("gas", "star", "planets"):
        mine, theirs = getattr(snap, family), getattr(back, family)
        assert np.array_equal(mine["id"], theirs["id"])
        for name in ("mass", "softening"):
            assert_float32_equal(theirs[name], mine[name])
        for name in ("pos", "vel"):
            nonzero = mine[name] != 0
            assert_float32_equal(theirs[name][nonzero], mine[name][nonzero])
    assert_float32_equal(back.gas["temperature"], snap.gas["temperature"])


def test_pynbody_reads_our_tipsy(tmp_path, snap):
    write_tipsy(snap, tmp_path / "disk.tipsy")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no "using default units"
        f = pynbody.load(str(tmp_path / "disk.tipsy"))
        assert (len(f.gas), len(f.dm), len(f.star)) == (3000, 2, 1)
        assert np.allclose(f.gas["pos"].in_units("au"), snap.gas["pos"], rtol=1e-6, atol=1e-6)
        # Velocities in G = 1 units: the same numbers, but pynbody's Msol (1.989e33 g)
        # is not the IAU one, so its cm/s differ from ours by 1.5e-4.
        assert str(f.dm["vel"].units) == str(f.infer_original_units("km s^-1"))
        assert np.allclose(np.asarray(f.dm["vel"]), snap.planets["vel"], rtol=1e-6)
        # Masses in solar masses (each code's own Msun: they differ by 5e-6 in grams).
        assert np.allclose(f.star["mass"].in_units("Msol"), 1.0, rtol=1e-6)
        assert np.array_equal(
            f["iord"], np.concatenate([snap.gas["id"], snap.planets["id"], snap.star["id"]])
        )
        # The time is stored in code units, the G = 1 unit of (AU, Msun).
        assert float(np.asarray(f.properties["time"])) == snap.time
        assert float(f.properties["time"].in_units("yr")) == pytest.approx(
            snap.time_years, rel=2e-4
        )


@pytest.mark.parametrize("byteswap", [True, False])
def test_we_read_tipsy_written_by_pynbody(tmp_path, byteswap):
    rng = np.random.default_rng(4)
    f = pynbody.new(gas=50, dm=3, star=1)
    f["pos"] = pynbody.array.SimArray(rng.normal(size=(54, 3)), "au")
    f["vel"] = pynbody.array.SimArray(rng.normal(size=(54, 3)), "km s^-1")
    f["mass"] = pynbody.array.SimArray(rng.random(54), "Msol")
    f["eps"] = pynbody.array.SimArray(np.full(54, 0.1), "au")
    f.gas["temp"] = pynbody.array.SimArray(rng.random(50) * 100, "K")
    f.properties["time"] = 0.0
    f._byteswap = byteswap
    f.write(fmt=pynbody.snapshot.tipsy.TipsySnap, filename=str(tmp_path / "theirs.tipsy"))
    # pynbody wrote in its default units (kpc, 1e10 Msun, G = 1); Gasoline's
    # convention is a .param file beside the snapshot that says so.
    (tmp_path / "theirs.param").write_text("dKpcUnit = 1.0\ndMsolUnit = 1e10\n")
    ours = read_tipsy(tmp_path / "theirs.tipsy")
    assert ours.metadata["byte_order"] == ("big" if byteswap else "little")
    assert (ours.count("gas"), ours.count("planets"), ours.count("star")) == (50, 3, 1)
    written = pynbody.load(str(tmp_path / "theirs.tipsy"))
    assert np.allclose(ours.gas["pos"], written.gas["pos"].in_units("au"), rtol=1e-6)
    # File velocities are in G = 1 units of (kpc, 1e10 Msun); ours of (AU, Msun).
    velocity = np.asarray(written.gas["vel"]) * np.sqrt(1e10 / (1.0 / AU_IN_KPC))
    assert np.allclose(ours.gas["vel"], velocity, rtol=1e-6)
    assert np.allclose(ours.star["mass"], written.star["mass"].in_units("Msol"), rtol=1e-6)


def test_truncated_and_corrupted_files_are_refused(tmp_path, snap):
    write_tipsy(snap, tmp_path / "disk.tipsy")
    raw = (tmp_path / "disk.tipsy").read_bytes()
    (tmp_path / "short.tipsy").write_bytes(raw[:-100])
    with pytest.raises(TipsyError, match="short.tipsy: truncated"):
        read_tipsy(tmp_path / "short.tipsy")
    (tmp_path / "tiny.tipsy").write_bytes(raw[:20])
    with pytest.raises(TipsyError, match="shorter than the 32-byte"):
        read_tipsy(tmp_path / "tiny.tipsy")
    (tmp_path / "magic.tipsy").write_bytes(b"\x00" * 12 + b"\x7f" * 20 + raw[32:])
    with pytest.raises(TipsyError, match="not a tipsy file"):
        read_tipsy(tmp_path / "magic.tipsy")
    counts = struct.pack(">diiiiii", 0.0, 9999, 3, 3000, 2, 9994 - 3000 - 2 + 3, 0)
    (tmp_path / "counts.tipsy").write_bytes(counts + raw[32:])
    with pytest.raises(TipsyError, match="header counts disagree"):
        read_tipsy(tmp_path / "counts.tipsy")
    promise = struct.pack(">diiiiii", 0.0, 4003, 3, 4000, 2, 1, 0)
    (tmp_path / "promise.tipsy").write_bytes(promise + raw[32:])
    with pytest.raises(TipsyError, match="promises 4000 gas"):
        read_tipsy(tmp_path / "promise.tipsy")
    with pytest.raises(TipsyError, match="no such file"):
        read_tipsy(tmp_path / "missing.tipsy")
