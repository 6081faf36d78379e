"""The protodisk command refuses every bad file or option it reads with exit
status 2 and one line naming the option or field, the value and what was
expected; no traceback, and the folder is left exactly as it was (no file
written, none changed)."""

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from test_cli_init import small_run_file

from protodisk import cli, ic
from protodisk.io import read_tipsy, write_tipsy
from protodisk.io.tipsy import AU_IN_KPC
from protodisk.render.view import MAX_PIXEL_COUNT
from protodisk.snapshot import Snapshot


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    """A one-planet snapshot (HDF5 and tipsy), a run of it, a run whose snapshot
    is garbage, snapshots with bad values, a parameter file and a run file."""
    folder = tmp_path_factory.mktemp("originals")
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=500, seed=1)
    snap.save(folder / "s.h5")
    snap.save(folder / "run" / "snapshots" / "snapshot_0000.h5")
    (folder / "garbage_run" / "snapshots").mkdir(parents=True)
    (folder / "garbage_run" / "snapshots" / "snapshot_0000.h5").write_bytes(b"not HDF5")
    write_tipsy(snap, folder / "s.tipsy")
    shutil.copy(folder / "s.h5", folder / "nan.h5")
    with h5py.File(folder / "nan.h5", "r+") as f:
        f["PartType0/Masses"][4] = np.nan
    snap.gas["id"][0] = 2**31
    snap.save(folder / "big_ids.h5")
    (folder / "short.tipsy").write_bytes((folder / "s.tipsy").read_bytes()[:-10])
    (folder / "p.param").write_text("dKpcUnit = 1e-8\ndMsolUnit = 1.0\n")
    small_run_file(folder)
    return folder


@pytest.fixture
def folder(originals, tmp_path):
    shutil.copytree(originals, tmp_path, dirs_exist_ok=True)
    return tmp_path


def contents(folder: Path) -> dict[str, bytes]:
    """Every file under the folder (sorted relative names) with its bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


CASES = [
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--pixels", "0"],
        "--pixels: 0; expected 1 to 16384",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--pixels", "-5"],
        "--pixels: -5; expected 1 to 16384",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--pixels", "10000"],
        f"--pixels: 10000 × 10000 = 100000000 pixels; an image holds at most {MAX_PIXEL_COUNT}",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--width-au", "0"],
        "--width-au: 0.0 AU; expected a finite width > 0",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--width-au", "-3"],
        "--width-au: -3.0 AU; expected",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--width-au", "nan"],
        "--width-au: nan AU; expected",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--width-au", "inf"],
        "--width-au: inf AU; expected",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--view", "follow-planet", "--planet", "5"],
        "--planet: 5, but the snapshot has planets 0 to 0",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--view", "follow-planet", "--planet", "-1"],
        "--planet: -1; expected a planet index >= 0",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.jpg"],
        "-o/--output: '{d}/o.jpg' has extension '.jpg'; render writes PNG (.png)",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--param", "{d}/p.param"],
        "--param: {d}/p.param gives the units of tipsy files; {d}/s.h5 is an HDF5",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--palette", "nosuch"],
        "palette: unknown palette 'nosuch'",
    ),
    (
        ["render", "{d}/s.h5", "-o", "{d}/o.png", "--quantity", "entropy"],
        "quantity: 'entropy' is neither surface_density nor a gas array",
    ),
    (
        ["render", "{d}/s.dat", "-o", "{d}/o.png"],
        "snapshot: '{d}/s.dat' has extension '.dat'; expected .h5 or .hdf5 (HDF5)",
    ),
    (
        ["render", "{d}/nan.h5", "-o", "{d}/o.png"],
        "{d}/nan.h5: PartType0/Masses (mass): value nan at particle 4; expected a finite",
    ),
    # The options are checked before the (garbage) snapshots are read.
    (
        [
            "render",
            "{d}/garbage_run/snapshots/snapshot_0000.h5",
            "-o",
            "{d}/o.png",
            "--pixels",
            "0",
        ],
        "--pixels: 0; expected 1 to 16384",
    ),
    (
        ["movie", "{d}/garbage_run", "-o", "{d}/m.mp4", "--fps", "0"],
        "--fps: 0.0 frames per second; expected a finite number > 0",
    ),
    (
        ["movie", "{d}/garbage_run", "-o", "{d}/m.mp4", "--fps", "-1"],
        "--fps: -1.0 frames per second",
    ),
    (
        ["movie", "{d}/garbage_run", "-o", "{d}/m.mp4", "--fps", "nan"],
        "--fps: nan frames per second",
    ),
    (
        ["movie", "{d}/garbage_run", "-o", "{d}/m.avi"],
        "-o/--output: '{d}/m.avi' has extension '.avi'; expected one of .mp4, .gif",
    ),
    (
        ["movie", "{d}/garbage_run", "-o", "{d}/m.mp4", "--pixels", "0"],
        "--pixels: 0; expected 1 to",
    ),
    (
        ["movie", "{d}/garbage_run", "-o", "{d}/m.mp4", "--width-au", "-1"],
        "--width-au: -1.0 AU; expected a finite width > 0",
    ),
    (
        [
            "movie",
            "{d}/run",
            "-o",
            "{d}/m.mp4",
            "--quiet",
            "--view",
            "follow-planet",
            "--planet",
            "5",
        ],
        "--planet: 5, but the snapshot has planets 0 to 0",
    ),
    (
        ["movie", "{d}/garbage_run", "-o", "{d}/m.mp4", "--quiet"],
        "{d}/garbage_run/snapshots/snapshot_0000.h5: not a protodisk snapshot",
    ),
    (
        ["init", "{d}/run.toml", "-o", "{d}/ic.txt"],
        "-o/--output: '{d}/ic.txt' has extension '.txt'; expected .h5 or .hdf5 (HDF5), "
        "or .tipsy, .std, .bin or a numeric extension such as disk.00100 (tipsy)",
    ),
    (
        ["init", "{d}/s.h5", "-o", "{d}/ic.txt"],
        "-o/--output: '{d}/ic.txt' has extension '.txt'",
    ),
    (
        ["init", "{d}/ic.txt", "-o", "{d}/ic.h5"],
        "config (a .toml run file, or initial conditions): '{d}/ic.txt' has extension '.txt'",
    ),
    (
        ["init", "{d}/run.toml", "-o", "{d}/ic.h5", "--param", "{d}/p.param"],
        "--param: {d}/p.param gives",
    ),
    (["convert", "{d}/s.h5", "{d}/out.xyz"], "target: '{d}/out.xyz' has extension '.xyz'"),
    (
        ["convert", "{d}/s.h5", "{d}/out.tipsy", "--param", "{d}/p.param"],
        "--param: {d}/p.param gives",
    ),
    (
        ["convert", "{d}/big_ids.h5", "{d}/out.tipsy"],
        "{d}/out.tipsy: gas id 2147483648 at particle 0 does not fit tipsy's int32 ids",
    ),
    (
        ["convert", "{d}/short.tipsy", "{d}/out.h5"],
        "{d}/short.tipsy: truncated: the header promises",
    ),
    (
        ["convert", "{d}/s.tipsy", "{d}/out.h5", "--param", "{d}/missing.param"],
        "{d}/missing.param: no such parameter file",
    ),
]


@pytest.mark.parametrize(
    ("args", "message"),
    CASES,
    ids=[" ".join(a[:2]) + " " + " ".join(a[2:]).replace("{d}/", "") for a, _ in CASES],
)
def test_bad_input_exits_2_naming_it_and_leaves_the_folder_alone(folder, capsys, args, message):
    before = contents(folder)
    status = cli.main([arg.format(d=folder) for arg in args])
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.startswith(f"protodisk {args[0]}: ") and message.format(d=folder) in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert contents(folder) == before


def test_minus_keplerian_implies_arrows_and_the_units_file_is_said(folder, capsys):
    png = folder / "k.png"
    assert cli.main(["render", str(folder / "s.h5"), "-o", str(png), "--minus-keplerian"]) == 0
    assert png.stat().st_size > 0
    param, back = folder / "p.param", folder / "back.h5"
    assert cli.main(["convert", str(folder / "s.tipsy"), str(back), "--param", str(param)]) == 0
    assert f"{folder / 's.tipsy'}: units from {param}" in capsys.readouterr().out
    # p.param's length unit is 1e-8 kpc: the file's numbers (AU) are taken in it.
    plain = read_tipsy(folder / "s.tipsy")
    assert plain.metadata["param_file"] == str(folder / "s.param")
    np.testing.assert_allclose(
        Snapshot.load(back).gas["pos"], plain.gas["pos"] * 1e-8 / AU_IN_KPC, rtol=1e-12
    )
