"""tipsy files: round trips, pynbody in both directions, both byte orders, bad files."""

import os
import stat
import struct
import warnings

import numpy as np
import pytest

from protodisk import ic
from protodisk.errors import FormatLimitError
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


def gasoline_folder(folder, snap):
    """A Gasoline-like output folder: disk.00100 (and .iord) written by us, with our
    disk.param replaced by one of units 2 AU and 3 Msun, and an unrelated other.param."""
    write_tipsy(snap, folder / "disk.00100")
    (folder / "disk.param").write_text(
        f"achOutName = disk\ndKpcUnit = {2 * AU_IN_KPC!r}  # 2 AU\ndMsolUnit = 3.0\n"
    )
    (folder / "other.param").write_text(f"dKpcUnit = {5 * AU_IN_KPC!r}\ndMsolUnit = 7.0\n")
    return folder / "disk.00100"


def test_the_parameter_file_named_after_the_snapshot_gives_the_units(tmp_path, snap, caplog):
    path = gasoline_folder(tmp_path, snap)
    with caplog.at_level("INFO", logger="protodisk.io.tipsy"):
        back = read_tipsy(path)
    assert back.metadata["param_file"] == str(tmp_path / "disk.param")
    assert f"units from {tmp_path / 'disk.param'}" in caplog.text
    # The file's numbers are in units of 2 AU and 3 Msun: G = 1 velocities in sqrt(3/2).
    assert_float32_equal(back.gas["pos"][:, 0] / 2.0, snap.gas["pos"][:, 0])
    assert_float32_equal(back.gas["mass"] / 3.0, snap.gas["mass"])
    assert_float32_equal(back.gas["vel"][:, 1] / np.sqrt(1.5), snap.gas["vel"][:, 1])
    assert back.time == pytest.approx(snap.time * 2.0**1.5 / np.sqrt(3.0), rel=1e-15)
    named = read_tipsy(path, param=tmp_path / "other.param")
    assert named.metadata["param_file"] == str(tmp_path / "other.param")
    assert_float32_equal(named.gas["pos"][:, 0] / 5.0, snap.gas["pos"][:, 0])


def test_achoutname_matches_and_unrelated_parameter_files_are_not_used(tmp_path, snap):
    write_tipsy(snap, tmp_path / "disk.00100")
    (tmp_path / "disk.param").unlink()
    (tmp_path / "run.param").write_text(
        f"achOutName = disk\ndKpcUnit = {2 * AU_IN_KPC!r}\ndMsolUnit = 1.0\n"
    )
    assert read_tipsy(tmp_path / "disk.00100").metadata["param_file"] == str(tmp_path / "run.param")
    (tmp_path / "run.param").rename(tmp_path / "unrelated.param")
    (tmp_path / "unrelated.param").write_text(f"dKpcUnit = {2 * AU_IN_KPC!r}\ndMsolUnit = 9\n")
    plain = read_tipsy(tmp_path / "disk.00100")
    assert plain.metadata["param_file"] is None
    assert_float32_equal(plain.gas["mass"], snap.gas["mass"])


def test_bad_or_ambiguous_parameter_files_are_named(tmp_path, snap):
    path = gasoline_folder(tmp_path, snap)
    (tmp_path / "run.param").write_text("achOutName = disk\n")
    with pytest.raises(TipsyError, match="parameter files disk.param, run.param all belong"):
        read_tipsy(path)
    (tmp_path / "run.param").write_text(f"dKpcUnit = {AU_IN_KPC!r}\n")
    with pytest.raises(TipsyError, match=r"run.param: no dMsolUnit; expected both"):
        read_tipsy(path, param=tmp_path / "run.param")
    (tmp_path / "run.param").write_text("dKpcUnit = abc\ndMsolUnit = 1\n")
    with pytest.raises(TipsyError, match=r"run.param: dKpcUnit = 'abc'; expected a number > 0"):
        read_tipsy(path, param=tmp_path / "run.param")
    with pytest.raises(TipsyError, match="nothing.param: no such parameter file"):
        read_tipsy(path, param=tmp_path / "nothing.param")


def test_ids_that_do_not_fit_int32_are_refused_before_any_file_is_written(tmp_path, snap):
    snap.gas["id"][17] = 2**31
    try:
        with pytest.raises(FormatLimitError, match="gas id 2147483648 at particle 17 does not fit"):
            write_tipsy(snap, tmp_path / "disk.tipsy")
    finally:
        snap.gas["id"][17] = 17
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_the_umask_permissions(tmp_path, snap):
    previous = os.umask(0o022)
    try:
        write_tipsy(snap, tmp_path / "disk.tipsy")
    finally:
        os.umask(previous)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["disk.param", "disk.tipsy", "disk.tipsy.iord"]
    assert {stat.S_IMODE((tmp_path / n).stat().st_mode) for n in names} == {0o644}


def test_non_finite_values_and_times_are_named(tmp_path, snap):
    write_tipsy(snap, tmp_path / "disk.tipsy")
    raw = bytearray((tmp_path / "disk.tipsy").read_bytes())
    gas_bytes = 12 * 4
    # gas particle 5's eps (field 9) is NaN; then the header's time.
    raw[32 + 5 * gas_bytes + 9 * 4 : 32 + 5 * gas_bytes + 10 * 4] = struct.pack(">f", np.nan)
    (tmp_path / "nan.tipsy").write_bytes(bytes(raw))
    with pytest.raises(TipsyError, match="nan.tipsy: gas softening: value nan at particle 5"):
        read_tipsy(tmp_path / "nan.tipsy")
    raw[:8] = struct.pack(">d", np.inf)
    (tmp_path / "time.tipsy").write_bytes(bytes(raw))
    with pytest.raises(TipsyError, match="time.tipsy: header time inf; expected a finite"):
        read_tipsy(tmp_path / "time.tipsy")
