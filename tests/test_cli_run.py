"""`protodisk run` and `resume`: the main job end to end, the run-directory
layout, Ctrl-C, and bad run files refused without tracebacks."""

import json
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from test_cli_init import EXAMPLE, protodisk

from protodisk.config import RunFile
from protodisk.ic import from_run_file

EXAMPLES = sorted(EXAMPLE.parent.glob("*.toml"))

TINY = """
t_end_years = 0.6

[[planets]]
mass_mjup = 1.0
semi_major_axis_au = 5.2

[initial_conditions]
n_particles = 1500

[numerics]
base_step_years = 0.2

[output]
run_dir = "tiny"
snapshot_every_years = 0.2
"""

LAYOUT = [
    "run.json",
    "run.toml",
    "diagnostics.csv",
    "checkpoints/checkpoint.h5",
    "snapshots/snapshot_00000.h5",
    "analysis/summary.json",
    "analysis/history.png",
    "images/disk.png",
]


def test_init_run_resume_analyze_end_to_end(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    init = protodisk("init", "tiny.toml", "-o", "ic.h5", cwd=tmp_path)
    assert init.returncode == 0, init.stderr
    run = protodisk(
        "run", "tiny.toml", "--initial", "ic.h5", "--t-end-years", "0.4", "--quiet", cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    assert "Reached 0.4 yr" in run.stdout and "AU/yr" in run.stdout
    resume = protodisk("resume", "tiny", "--t-end-years", "0.8", "--quiet", cwd=tmp_path)
    assert resume.returncode == 0, resume.stderr
    analyze = protodisk("analyze", "tiny", cwd=tmp_path)
    assert analyze.returncode == 0, analyze.stderr
    run_dir = tmp_path / "tiny"
    for name in LAYOUT:
        assert (run_dir / name).is_file(), f"{name} missing"
    snapshots = sorted((run_dir / "snapshots").glob("*.h5"))
    assert len(snapshots) == 5  # t = 0, 0.2, 0.4, 0.6, 0.8 yr
    diagnostics = pd.read_csv(run_dir / "diagnostics.csv")
    assert diagnostics["time_years"].to_numpy() == pytest.approx([0.2, 0.4, 0.6, 0.8])
    summary = json.loads((run_dir / "analysis" / "summary.json").read_text())
    assert summary["snapshots"] == 5
    assert json.loads((run_dir / "run.json").read_text())["t_end_years"] == 0.8
    # Run again without its initial file, it is another run: refused, naming the difference.
    other = protodisk("run", "tiny.toml", "--quiet", cwd=tmp_path)
    assert other.returncode == 2 and "initial conditions file" in other.stderr
    # The same command again: the run is finished (0.8 yr reached), nothing is recomputed.
    again = protodisk("run", "tiny.toml", "--initial", "ic.h5", cwd=tmp_path)
    assert again.returncode == 0 and "finished at t = 0.8 yr" in again.stdout
    assert sorted((run_dir / "snapshots").glob("*.h5")) == snapshots


def test_default_run_prints_the_rates_at_a_small_size(tmp_path):
    result = protodisk(
        "run", "--particles", "1500", "--t-end-years", "5", "--run-dir", "default", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert "built-in default" in result.stdout
    assert "Migration" in result.stdout and "AU/yr" in result.stdout
    assert "Msun/yr" in result.stdout and "±" in result.stdout
    assert (tmp_path / "default" / "images" / "disk.png").is_file()
    # Run again (with an earlier end time), the default is finished: exit 0, nothing redone.
    assert (
        protodisk(
            "run",
            "--particles",
            "1500",
            "--t-end-years",
            "2",
            "--run-dir",
            "default",
            "--quiet",
            cwd=tmp_path,
        ).returncode
        == 0
    )


def test_ctrl_c_checkpoints_and_exits_130(tmp_path):
    # Long enough that the run cannot end before the signal, however loaded the machine.
    (tmp_path / "tiny.toml").write_text(TINY.replace("t_end_years = 0.6", "t_end_years = 2000.0"))
    command = [sys.executable, "-m", "protodisk.cli", "run", "tiny.toml", "--quiet"]
    child = subprocess.Popen(
        command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120
        while not (tmp_path / "tiny" / "snapshots" / "snapshot_00001.h5").exists():
            assert time.monotonic() < deadline and child.poll() is None
            time.sleep(0.02)
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=120)
    finally:
        child.kill()  # a failed test leaves no 2000-yr run behind (no-op once it exited)
    assert child.returncode == 130
    assert "protodisk resume tiny" in err and "Traceback" not in err
    assert (tmp_path / "tiny" / "checkpoints" / "checkpoint.h5").is_file()


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("[numerics]\nthetta = 0.5\n", "did you mean 'theta'"),
        ('[numerics]\ntheta = "wide"\n', "numerics.theta"),
        ("[numerics]\neta_accel = -1.0\n", "numerics.eta_accel"),
        ("[output]\nsnapshot_every_years = 0\n", "output.snapshot_every_years"),
        ("t_end_years = -5.0\n", "t_end_years"),
    ],
)
def test_bad_run_files_exit_non_zero_naming_the_field(tmp_path, text, field):
    (tmp_path / "bad.toml").write_text(text)
    result = protodisk("run", "bad.toml", cwd=tmp_path)
    assert result.returncode == 2
    assert field in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_missing_run_file_is_named(tmp_path):
    result = protodisk("run", "nowhere.toml", cwd=tmp_path)
    assert result.returncode == 2 and "nowhere.toml" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_is_a_valid_run_file(path):
    run = RunFile.load(path)
    assert "protodisk run" in path.read_text()
    fewer = run.initial_conditions.model_copy(update={"n_particles": 500})
    small = run.model_copy(update={"initial_conditions": fewer})
    snapshot = from_run_file(small)
    assert snapshot.count("gas") == 500 and snapshot.count("planets") == len(run.planets)


def test_every_subcommand_has_help(tmp_path):
    for command in ("init", "run", "resume", "analyze", "render", "movie", "view", "sweep"):
        result = protodisk(command, "--help", cwd=tmp_path)
        assert result.returncode == 0 and "usage" in result.stdout
