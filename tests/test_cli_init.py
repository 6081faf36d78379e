"""`protodisk init`: a run file in, the initial snapshot out; bad run files refused."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from protodisk import ic
from protodisk.snapshot import Snapshot

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "standard_migration.toml"


def protodisk(*args, cwd):
    command = [shutil.which("protodisk") or sys.executable, *args]
    if command[0] == sys.executable:
        command[1:1] = ["-m", "protodisk.cli"]
    return subprocess.run(command, capture_output=True, text=True, cwd=cwd)


def small_run_file(tmp_path, extra=""):
    text = EXAMPLE.read_text().replace("n_particles = 100000", "n_particles = 3000") + extra
    path = tmp_path / "run.toml"
    path.write_text(text)
    return path


def test_init_writes_the_disk_of_the_run_file(tmp_path):
    out = protodisk("init", str(small_run_file(tmp_path)), "-o", "ic.h5", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "Toomre Q" in out.stdout
    written = Snapshot.load(tmp_path / "ic.h5")
    expected = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=3000, seed=1)
    assert np.array_equal(written.gas["pos"], expected.gas["pos"])
    assert np.array_equal(written.planets["vel"], expected.planets["vel"])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("aspect_ratio", "aspect_ration"), "did you mean 'aspect_ratio'"),
        (lambda t: t.replace("mass_msun = 0.01", 'mass_msun = "heavy"'), "disk.mass_msun"),
        (lambda t: t.replace("r_in_au = 1.0", "r_in_au = 30.0"), "r_in_au"),
        (lambda t: t.replace("seed = 1", "seed = -4"), "initial_conditions.seed"),
        (
            lambda t: t.replace("semi_major_axis_au = 5.2", "semi_major_axis_au = 40"),
            "semi_major_axis_au",
        ),
    ],
)
def test_bad_run_files_fail_with_one_paragraph_naming_the_field(tmp_path, edit, message):
    path = small_run_file(tmp_path)
    path.write_text(edit(path.read_text()))
    out = protodisk("init", str(path), cwd=tmp_path)
    assert out.returncode != 0
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_missing_run_file_and_run_directory(tmp_path):
    out = protodisk("init", "nowhere.toml", cwd=tmp_path)
    assert out.returncode == 2 and "nowhere.toml: no such run file" in out.stderr
    out = protodisk("view", "somewhere", cwd=tmp_path)
    assert out.returncode == 2 and "somewhere" in out.stderr and "Traceback" not in out.stderr


def test_convert_both_ways(tmp_path):
    assert (
        protodisk("init", str(small_run_file(tmp_path)), "-o", "ic.h5", cwd=tmp_path).returncode
        == 0
    )
    out = protodisk("convert", "ic.h5", "ic.tipsy", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    out = protodisk("convert", "ic.tipsy", "back.h5", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    original, back = Snapshot.load(tmp_path / "ic.h5"), Snapshot.load(tmp_path / "back.h5")
    assert np.allclose(back.gas["pos"], original.gas["pos"], rtol=1e-6, atol=1e-6)
    assert np.array_equal(back.planets["id"], original.planets["id"])
    out = protodisk("init", "ic.tipsy", "-o", "from_tipsy.h5", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert Snapshot.load(tmp_path / "from_tipsy.h5").count("gas") == 3000
    out = protodisk("convert", "nothing.tipsy", "x.h5", cwd=tmp_path)
    assert out.returncode == 2 and "nothing.tipsy: no such file" in out.stderr


def test_the_output_extension_picks_the_format(tmp_path):
    from protodisk.io import read_tipsy

    run_file = small_run_file(tmp_path)
    out = protodisk("init", str(run_file), "-o", "ic.tipsy", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "ic.param",
        "ic.tipsy",
        "ic.tipsy.iord",
        "run.toml",
    ]
    written = read_tipsy(tmp_path / "ic.tipsy")
    expected = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=3000, seed=1)
    assert written.metadata["param_file"] == str(tmp_path / "ic.param")
    assert np.allclose(written.gas["pos"], expected.gas["pos"], rtol=1e-6, atol=1e-6)
    assert np.array_equal(written.gas["id"], expected.gas["id"])
