"""A sweep stopped by a signal (a batch system's SIGTERM to the whole job, one to
the sweep alone, Ctrl-C in the terminal): every run under way writes its
checkpoint at the base step it had reached, a run not begun stays untouched,
the sweep exits 128 + N, and the same command goes on to the bits of a sweep
never stopped."""

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from protodisk import Run, ic
from protodisk.suite import load_suite

BASE = """
t_end_years = 10.0
[[planets]]
mass_mjup = 1.0
[initial_conditions]
n_particles = 1000
[numerics]
base_step_years = 0.2
[output]
snapshot_every_years = 0.2
checkpoint_every_minutes = 600
"""

SUITE = """
name = "stopped"
base = "base.toml"
[axes]
"initial_conditions.seed" = [{seeds}]
"""


def write_suite(folder, seeds):
    (folder / "base.toml").write_text(BASE)
    (folder / "suite.toml").write_text(SUITE.format(seeds=", ".join(map(str, seeds))))
    return load_suite(folder / "suite.toml")


def start_sweep(folder):
    command = [sys.executable, "-m", "protodisk.cli", "sweep", "suite.toml", "--workers", "2"]
    # A session of its own, as a batch job's: its process group is the sweep and its workers.
    return subprocess.Popen(
        command,
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def wait_until_under_way(runs, child, timeout=180):
    deadline = time.monotonic() + timeout
    while not all((r.run_dir / "snapshots" / "snapshot_00002.h5").exists() for r in runs):
        assert time.monotonic() < deadline and child.poll() is None, "the sweep ended early"
        time.sleep(0.02)


def checkpoint_time(run_dir):
    with h5py.File(run_dir / "checkpoints" / "checkpoint.h5", "r") as f:
        return float(f.attrs["time_years"])


def last_base_step_time(run_dir):
    """The simulated time [yr] at the end of the last base step the run finished."""
    rows = (run_dir / "diagnostics.csv").read_text().splitlines()
    header = rows[0].split(",")
    return float(rows[-1].split(",")[header.index("time_years")])


def status(suite, run):
    return json.loads((suite.directory / "status" / f"{run.name}.json").read_text())


@pytest.mark.parametrize(
    ("signum", "whom"),
    [
        (signal.SIGTERM, "the job"),  # Slurm, PBS, HTCondor: every process of the job
        (signal.SIGTERM, "the sweep"),  # kill PID of the sweep alone
        (signal.SIGINT, "the job"),  # Ctrl-C: the terminal's foreground process group
    ],
)
def test_a_stopped_sweep_checkpoints_each_run_under_way_and_exits_128_plus_n(
    tmp_path, signum, whom
):
    suite = write_suite(tmp_path, seeds=[1, 2])
    child = start_sweep(tmp_path)
    wait_until_under_way(suite.runs, child)
    if whom == "the job":
        os.killpg(child.pid, signum)
    else:
        child.send_signal(signum)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 128 + signum, err
    name = signal.Signals(signum).name
    assert f"stopped by {name}" in err and "go on with: protodisk sweep" in err, err
    # Each run's own line names the sweep too, not `protodisk resume` of its directory.
    assert "resume with: the suite's protodisk sweep command" in err, err
    assert "protodisk resume" not in err, err
    assert "Traceback" not in err, err
    for run in suite.runs:
        # The checkpoint is at the end of the last base step done: no work lost.
        stopped_at = checkpoint_time(run.run_dir)
        assert stopped_at >= 0.4
        assert stopped_at == pytest.approx(last_base_step_time(run.run_dir), abs=1e-9)
        assert f"stopped by {name}" in (run.run_dir / "log.txt").read_text()
        record = status(suite, run)
        assert record["status"] == "stopped"
        assert record["time_reached_years"] == pytest.approx(stopped_at, abs=1e-9)
    table = (suite.directory / "table.csv").read_text()
    assert table.count(",stopped,") == len(suite.runs)


def test_a_stopped_sweep_leaves_runs_not_begun_and_goes_on_to_the_same_bits(tmp_path):
    suite = write_suite(tmp_path, seeds=[1, 2, 3])
    child = start_sweep(tmp_path)
    # Two workers: seeds 1 and 2 under way, seed 3 waiting in the queue.
    wait_until_under_way(suite.runs[:2], child)
    os.killpg(child.pid, signal.SIGTERM)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 143, err
    waiting = suite.runs[2]
    assert not waiting.run_dir.exists()
    assert "before it began" in status(suite, waiting)["error"]
    # Each run's line says where it stopped; no ETA once the sweep is stopping.
    after_stop = err[err.index("each run under way writes its checkpoint") :]
    assert f"{waiting.name} not begun" in after_stop, err
    assert f"{suite.runs[0].name} stopped at " in after_stop, err
    assert "ETA" not in after_stop, err
    stopped_at = checkpoint_time(suite.runs[0].run_dir)
    # The same command again: the stopped runs resume, the one not begun starts.
    again = subprocess.run(
        [sys.executable, "-m", "protodisk.cli", "sweep", "suite.toml", "--workers", "2"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert again.returncode == 0, again.stderr
    assert [status(suite, r)["status"] for r in suite.runs] == ["resumed", "resumed", "started"]
    log = (suite.runs[0].run_dir / "log.txt").read_text()
    assert f"resumed at t = {stopped_at:.6g}" in log
    # The run stopped and resumed ends in the bits of the run never stopped.
    run = suite.runs[0].run
    straight = tmp_path / "straight"
    Run.start(ic.from_run_file(run), run.simulation_config(), run_dir=straight).run(
        run.t_end_years, progress=False
    )
    with (
        h5py.File(suite.runs[0].run_dir / "checkpoints" / "checkpoint.h5") as a,
        h5py.File(straight / "checkpoints" / "checkpoint.h5") as b,
    ):
        for family in ("gas", "bodies"):
            for field in a[family]:
                assert np.array_equal(a[family][field][()], b[family][field][()]), field


def test_runs_stopped_by_their_wall_time_budget_exit_75_with_their_checkpoints(tmp_path):
    suite = write_suite(tmp_path, seeds=[1])
    base = (tmp_path / "base.toml").read_text()
    base = base.replace("t_end_years = 10.0", "t_end_years = 2000.0")
    (tmp_path / "base.toml").write_text(base + 'walltime = "00:00:12"\n')
    suite = load_suite(tmp_path / "suite.toml")
    command = [sys.executable, "-m", "protodisk.cli", "sweep", "suite.toml", "--workers", "1"]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 75, done.stderr
    assert "stopped at their wall-time budget" in done.stderr and "Traceback" not in done.stderr
    record = status(suite, suite.runs[0])
    assert record["status"] == "stopped" and "the wall-time budget" in record["error"]
    stopped_at = checkpoint_time(suite.runs[0].run_dir)
    assert 0 < stopped_at < 2000.0
    assert stopped_at == pytest.approx(last_base_step_time(suite.runs[0].run_dir), abs=1e-9)
    assert record["time_reached_years"] == pytest.approx(stopped_at, abs=1e-9)
