"""Runs never lose work: reruns of a run file continue it, signals and the
wall-time budget checkpoint, one process at a time holds a run, files appear
whole or not at all, a bad checkpoint is set aside, a numerical breakdown
leaves the Simulation usable."""

import json
import os
import re
import signal
import stat
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from test_cli_init import protodisk

from protodisk import Run, atomic
from protodisk.config import SimulationConfig
from protodisk.errors import NumericalError, RunDirectoryError, RunLockedError
from protodisk.ic.disk import disk
from protodisk.ic.models import Disk, Planet, Star
from protodisk.run_directory import RunDirectory

RUN_FILE = """
t_end_years = {t_end}

[[planets]]
mass_mjup = 1.0
semi_major_axis_au = 5.2

[initial_conditions]
n_particles = 1500

[numerics]
base_step_years = 0.2

[output]
run_dir = "{run_dir}"
snapshot_every_years = 0.4
{output}
"""


def run_file(tmp_path, name="tiny", t_end=2.0, output="", file_name=None):
    path = tmp_path / (file_name or f"{name}.toml")
    path.write_text(RUN_FILE.format(t_end=t_end, run_dir=name, output=output))
    return path.name


def checkpoint_arrays(run_dir):
    with h5py.File(run_dir / "checkpoints" / "checkpoint.h5", "r") as f:
        return {f"{g}/{n}": d[()] for g in ("gas", "bodies") for n, d in f[g].items()}


def assert_same_bits(a, b):
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), f"{name} differs"


def listing(folder):
    return sorted(
        (str(p.relative_to(folder)), p.stat().st_mtime_ns, p.stat().st_size)
        for p in folder.rglob("*")
        if p.is_file() and p.name not in (".lock", "log.txt")  # the log is appended to
    )


def start(tmp_path, *args):
    command = [sys.executable, "-m", "protodisk.cli", *args]
    return subprocess.Popen(
        command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def wait_for(path, child, timeout=120):
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < deadline and child.poll() is None, "the run ended early"
        time.sleep(0.02)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The run to 2 yr never stopped: its final checkpoint's arrays."""
    folder = tmp_path_factory.mktemp("straight")
    result = protodisk("run", run_file(folder, "straight"), "--quiet", cwd=folder)
    assert result.returncode == 0, result.stderr
    return checkpoint_arrays(folder / "straight")


@pytest.mark.parametrize(("name", "status"), [("SIGTERM", 143), ("SIGUSR1", 138)])
def test_a_stop_signal_checkpoints_exits_128_plus_n_and_the_rerun_continues_bit_for_bit(
    tmp_path, uninterrupted, name, status
):
    child = start(tmp_path, "run", run_file(tmp_path), "--quiet")
    wait_for(tmp_path / "tiny" / "snapshots" / "snapshot_00001.h5", child)
    child.send_signal(getattr(signal, name))
    _, err = child.communicate(timeout=120)
    assert child.returncode == status, err
    assert name in err and "Traceback" not in err
    with h5py.File(tmp_path / "tiny" / "checkpoints" / "checkpoint.h5") as f:
        stopped_at = float(f.attrs["time_years"])
    assert 0.4 <= stopped_at < 2.0
    assert name in (tmp_path / "tiny" / "log.txt").read_text()
    # The requeued job runs the same command: it continues where the checkpoint left it.
    again = protodisk("run", "tiny.toml", "--quiet", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert_same_bits(uninterrupted, checkpoint_arrays(tmp_path / "tiny"))
    rows = (tmp_path / "tiny" / "diagnostics.csv").read_text().splitlines()
    assert len(rows) == 1 + 10  # the header and one row per base step, none twice


def test_the_rerun_of_a_finished_run_reports_it_and_computes_nothing(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.8), "--quiet", cwd=tmp_path).returncode == 0
    before = listing(tmp_path / "tiny")
    again = protodisk("run", "tiny.toml", "--quiet", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "finished at t = 0.8 yr" in again.stdout and "Migration" in again.stdout
    assert listing(tmp_path / "tiny") == before


def test_a_later_end_time_extends_the_run(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.4), "--quiet", cwd=tmp_path).returncode == 0
    run_file(tmp_path, t_end=0.8)
    longer = protodisk("run", "tiny.toml", "--quiet", cwd=tmp_path)
    assert longer.returncode == 0, longer.stderr
    assert Run.resume(tmp_path / "tiny").time_years == pytest.approx(0.8)


def test_a_changed_run_file_is_refused_naming_the_field_and_nothing_changes(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.4), "--quiet", cwd=tmp_path).returncode == 0
    before = listing(tmp_path / "tiny")
    text = (tmp_path / "tiny.toml").read_text().replace("n_particles = 1500", "n_particles = 1600")
    (tmp_path / "tiny.toml").write_text(text)
    refused = protodisk("run", "tiny.toml", cwd=tmp_path)
    assert refused.returncode == 2 and "Traceback" not in refused.stderr
    assert "initial_conditions.n_particles: 1500 → 1600" in refused.stderr
    assert listing(tmp_path / "tiny") == before


def test_the_default_run_into_an_existing_run_is_refused_not_replaced(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.4), "--quiet", cwd=tmp_path).returncode == 0
    before = listing(tmp_path / "tiny")
    refused = protodisk("run", "--run-dir", "tiny", "--quiet", cwd=tmp_path)
    assert refused.returncode == 2 and "changed" in refused.stderr
    assert listing(tmp_path / "tiny") == before


def test_only_overwrite_discards_a_run(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.4), "--quiet", cwd=tmp_path).returncode == 0
    (tmp_path / "tiny" / "notes.txt").write_text("mine")
    text = (tmp_path / "tiny.toml").read_text().replace("n_particles = 1500", "n_particles = 1600")
    (tmp_path / "tiny.toml").write_text(text)
    fresh = protodisk("run", "tiny.toml", "--overwrite", "--quiet", cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr
    assert Run.resume(tmp_path / "tiny").snapshot().count("gas") == 1600
    assert (tmp_path / "tiny" / "notes.txt").read_text() == "mine"  # not protodisk's to delete


def test_a_second_process_on_a_locked_run_is_refused_naming_the_holder(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.4), "--quiet", cwd=tmp_path).returncode == 0
    holder = start(tmp_path, "resume", "tiny", "--t-end-years", "30", "--quiet")
    wait_for(tmp_path / "tiny" / "snapshots" / "snapshot_00002.h5", holder)
    second = protodisk("resume", "tiny", "--t-end-years", "30", cwd=tmp_path)
    assert second.returncode == 2 and "Traceback" not in second.stderr
    assert f"in use by pid {holder.pid}" in second.stderr
    holder.send_signal(signal.SIGTERM)
    holder.communicate(timeout=120)
    assert holder.returncode == 143
    with pytest.raises(RunLockedError, match="this process"):
        with RunDirectory(tmp_path / "tiny").lock(), RunDirectory(tmp_path / "tiny").lock():
            pass


def test_a_stale_lock_is_detected_and_taken_over(tmp_path, caplog):
    folder = tmp_path / "run"
    folder.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    record = {"host": os.uname().nodename, "pid": dead.pid, "since": "2026-01-01 00:00:00"}
    (folder / ".lock").write_text(json.dumps(record))
    with caplog.at_level("WARNING"), RunDirectory(folder).lock() as directory:
        assert directory.holder()["pid"] == os.getpid()
    assert f"stale lock of pid {dead.pid}" in caplog.text


def test_a_write_cut_short_leaves_the_old_file_whole(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    atomic.write_text(target, '{"rate": 1}')

    def killed(source, destination):
        raise KeyboardInterrupt  # stands for a kill between the write and the rename

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        atomic.write_text(target, '{"rate": 2, "more": "...."}')
    monkeypatch.undo()
    assert target.read_text() == '{"rate": 1}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_a_torn_last_line_of_an_appended_table_is_ignored(tmp_path):
    path = tmp_path / "diagnostics.csv"
    atomic.append_line(path, "a,b")
    atomic.append_line(path, "1,2")
    with open(path, "a") as f:
        f.write("3,")  # a write torn by a kill
    assert atomic.read_lines(path) == ["a,b", "1,2"]


def test_files_get_the_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        atomic.write_text(tmp_path / "a.txt", "x")
        atomic.append_line(tmp_path / "b.txt", "x")
    finally:
        os.umask(old)
    for name in ("a.txt", "b.txt"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644


NUMERICS = {"base_step_years": 0.25}


def tiny_disk(n=1500, seed=2):
    return disk(Star(), Disk(), [Planet()], n_particles=n, seed=seed)


def config(run_dir):
    return SimulationConfig.model_validate(
        {"numerics": NUMERICS, "output": {"run_dir": str(run_dir), "snapshot_every_years": 0.25}}
    )


def test_an_unreadable_checkpoint_is_set_aside_and_the_previous_one_used(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run"))
    sim.run(t_end_years=0.25, progress=False)
    sim.run(t_end_years=0.5, progress=False)
    checkpoints = tmp_path / "run" / "checkpoints"
    with h5py.File(checkpoints / "checkpoint.prev.h5") as f:
        assert float(f.attrs["time_years"]) == pytest.approx(0.25)
    (checkpoints / "checkpoint.h5").write_bytes(b"not a checkpoint")
    resumed = Run.resume(tmp_path / "run")
    assert resumed.time_years == pytest.approx(0.25)
    aside = [p.name for p in checkpoints.iterdir() if ".unreadable-" in p.name]
    assert len(aside) == 1 and (checkpoints / aside[0]).read_bytes() == b"not a checkpoint"
    assert len(resumed.diagnostics()) == 1  # the row of the lost base step is redone
    resumed.run(t_end_years=0.5, progress=False)
    assert resumed.time_years == pytest.approx(0.5)


def test_a_checkpoint_of_another_version_is_refused_unless_allowed(tmp_path):
    Run.start(tiny_disk(), config(tmp_path / "run")).run(t_end_years=0.25, progress=False)
    with h5py.File(tmp_path / "run" / "checkpoints" / "checkpoint.h5", "r+") as f:
        f.attrs["code_version"] = "0.0.1"
    with pytest.raises(RunDirectoryError, match=r"code_version '0\.0\.1'.*allow-version-change"):
        Run.resume(tmp_path / "run")
    resumed = Run.resume(tmp_path / "run", allow_version_change=True)
    assert resumed.time_years == pytest.approx(0.25)
    assert "bits may differ" in (tmp_path / "run" / "log.txt").read_text()


def test_an_edited_run_record_is_refused(tmp_path):
    Run.start(tiny_disk(), config(tmp_path / "run"))
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    record["config"]["numerics"]["theta"] = 0.5
    (tmp_path / "run" / "run.json").write_text(json.dumps(record))
    with pytest.raises(RunDirectoryError, match="config_digest"):
        Run.resume(tmp_path / "run")


def test_a_numerical_error_names_the_particles_and_leaves_the_simulation_usable(tmp_path):
    snap = tiny_disk()
    snap.gas["vel"][17] = [1e100, 0.0, 0.0]  # finite at the start, overflowing after a few kicks
    sim = Run.start(snap, config(tmp_path / "run"))
    before = sim.state()
    with pytest.raises(NumericalError) as error:
        sim.run(t_end_years=0.5, progress=False)
    message = str(error.value)
    assert "at t = 0 yr, in base step 1" in message
    assert re.search(r"gas id \d+ \((acceleration|velocity|position)\) at \[.*\] AU, h = ", message)
    # The engine is back where the failing base step began, and can be looked at.
    assert sim.time_years == 0.0 and sim.base_steps == 0
    assert_same_bits(
        {k: v for k, v in before["gas"].items() if k in ("pos", "vel", "id")},
        {k: v for k, v in sim.state()["gas"].items() if k in ("pos", "vel", "id")},
    )
    assert sim.snapshot().count("gas") == 1500
    sim.rewind()
    assert sim.time_years == 0.0
    assert Run.resume(tmp_path / "run").base_steps == 0


def test_the_python_api_reports_a_sigterm_and_the_walltime(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run"))
    summary = sim.run(t_end_years=50.0, progress=False, walltime_s=1.0)
    assert summary.interrupted and summary.walltime_reached and summary.stop_signal is None
    assert 0.0 <= summary.time_years < 50.0 and summary.wall_s < 5.0
    with h5py.File(tmp_path / "run" / "checkpoints" / "checkpoint.h5") as f:
        assert float(f.attrs["time_years"]) == pytest.approx(summary.time_years)


def test_the_walltime_budget_exits_75_with_a_checkpoint_and_the_rerun_continues(tmp_path):
    # Budgets that outlast the start (imports, disk, checkpoint) on a loaded
    # machine, and an end no budget reaches.
    name = run_file(tmp_path, t_end=2000.0)
    result = protodisk("run", name, "--walltime", "00:00:12", cwd=tmp_path)
    assert result.returncode == 75, result.stderr
    assert "wall-time" in result.stderr and "Traceback" not in result.stderr
    reached = Run.resume(tmp_path / "tiny").time_years
    assert 0.0 < reached < 2000.0
    # Without a terminal the progress goes to stderr and log.txt as plain lines.
    assert "yr/h" in result.stderr and "ETA" in result.stderr
    again = protodisk("run", name, "--walltime", "00:00:12", "--quiet", cwd=tmp_path)
    assert again.returncode == 75
    assert Run.resume(tmp_path / "tiny").time_years > reached


def test_plain_progress_lines_go_to_the_log_without_a_terminal(tmp_path):
    name = run_file(tmp_path, t_end=1.0, output="progress_every_seconds = 0.05")
    result = protodisk("run", name, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stderr.splitlines() if "yr/h" in line]
    assert lines and all("of 1.00 yr" in line and "base steps" in line for line in lines)
    assert "yr/h" in (tmp_path / "tiny" / "log.txt").read_text()


def test_ctrl_c_while_the_disk_is_built_leaves_nothing_behind(tmp_path):
    name = run_file(tmp_path, t_end=1.0)
    text = (tmp_path / name).read_text().replace("n_particles = 1500", "n_particles = 2000000")
    (tmp_path / name).write_text(text)
    child = start(tmp_path, "run", name, "--quiet")
    time.sleep(3.0)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 130 and "Traceback" not in err
    assert not (tmp_path / "tiny").exists()


def test_a_run_made_before_a_field_was_added_still_continues(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.4), "--quiet", cwd=tmp_path).returncode == 0
    record_path = tmp_path / "tiny" / "run.json"
    record = json.loads(record_path.read_text())
    # As a run made by an earlier version would have it: no fields added since.
    del record["origin"]["run_file"]["output"]["torque_every_years"]
    del record["origin"]["run_file"]["planets"][0]["fixed_orbit"]
    record_path.write_text(json.dumps(record))
    run_file(tmp_path, t_end=0.6)
    again = protodisk("run", "tiny.toml", "--quiet", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert Run.resume(tmp_path / "tiny").time_years == pytest.approx(0.6)


def test_only_the_lock_holder_may_remove_an_empty_start(tmp_path):
    holder, other = RunDirectory(tmp_path / "run"), RunDirectory(tmp_path / "run")
    with holder.lock():
        (tmp_path / "run" / "snapshots").mkdir()
        with pytest.raises(RunDirectoryError):
            other.remove_empty_start()
        with pytest.raises(RunLockedError):
            other.acquire()
        assert (tmp_path / "run" / "snapshots").is_dir()
        holder.remove_empty_start()
    assert not (tmp_path / "run").exists()


def _damage_positions(path):
    with h5py.File(path, "r") as f:
        chunk = f["gas/pos"].id.get_chunk_info(0)  # checksummed datasets are chunked
        offset, size = chunk.byte_offset, chunk.size
    data = bytearray(path.read_bytes())
    data[offset + size // 2 : offset + size // 2 + 64] = b"\x7f" * 64
    path.write_bytes(bytes(data))


def test_damaged_checkpoint_data_is_caught_by_its_checksum(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run"))
    sim.run(t_end_years=0.25, progress=False)
    sim.run(t_end_years=0.5, progress=False)
    checkpoints = tmp_path / "run" / "checkpoints"
    _damage_positions(checkpoints / "checkpoint.h5")
    resumed = Run.resume(tmp_path / "run")
    assert resumed.time_years == pytest.approx(0.25)
    assert len([p for p in checkpoints.iterdir() if ".unreadable-" in p.name]) == 1


def test_a_checkpoint_of_an_older_format_is_refused_by_name_and_kept(tmp_path):
    Run.start(tiny_disk(), config(tmp_path / "run")).run(t_end_years=0.25, progress=False)
    for name in ("checkpoint.h5", "checkpoint.prev.h5"):
        with h5py.File(tmp_path / "run" / "checkpoints" / name, "r+") as f:
            f.attrs["format"] = 1
            del f.attrs["config_digest"]
    before = sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir())
    with pytest.raises(RunDirectoryError, match="format 1 .*expects 2"):
        Run.resume(tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir()) == before
    assert Run.resume(tmp_path / "run", allow_version_change=True).time_years == 0.25


class HangupDuringTheStep:
    """Stands in for the engine: sends this process SIGHUP as each base step begins."""

    def __init__(self, engine):
        self.engine = engine
        self.handlers = []

    def advance(self, *args):
        self.handlers.append(signal.getsignal(signal.SIGHUP))
        os.kill(os.getpid(), signal.SIGHUP)
        return self.engine.advance(*args)

    def __getattr__(self, name):
        return getattr(self.engine, name)


def test_an_ignored_signal_stays_ignored(tmp_path):
    sim = Run.start(tiny_disk(), config(tmp_path / "run"))
    engine = HangupDuringTheStep(sim.simulation._engine)
    sim.simulation._engine = engine
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    try:
        summary = sim.run(t_end_years=0.5, progress=False)
    finally:
        signal.signal(signal.SIGHUP, previous)
    assert engine.handlers == [signal.SIG_IGN, signal.SIG_IGN]
    assert not summary.interrupted and summary.time_years == pytest.approx(0.5)


def test_a_rerun_takes_the_new_steering_fields_and_the_same_place_given_another_way(tmp_path):
    assert protodisk("run", run_file(tmp_path, t_end=0.4), "--quiet", cwd=tmp_path).returncode == 0
    run_file(tmp_path, t_end=0.8, output="checkpoint_every_minutes = 5.0")
    absolute = str(tmp_path / "tiny")
    again = protodisk("run", "tiny.toml", "--run-dir", absolute, "--quiet", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    record = json.loads((tmp_path / "tiny" / "run.json").read_text())
    assert record["config"]["output"]["checkpoint_every_minutes"] == 5.0
    assert Run.resume(tmp_path / "tiny").time_years == pytest.approx(0.8)
