"""Parameter suites on Dask: a local suite, a killed worker, reruns, bad suite files."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
from distributed import Client, LocalCluster

import protodisk
from protodisk import Run, ic
from protodisk.config import ConfigError
from protodisk.reuse import remove_abandoned_copies, twins_of
from protodisk.suite import load_suite
from protodisk.sweep import read_table, run_suite

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

BASE = """
t_end_years = {t_end}
[[planets]]
mass_mjup = 1.0
[initial_conditions]
n_particles = 1000
[numerics]
base_step_years = 0.2
[output]
snapshot_every_years = 0.2
checkpoint_every_minutes = 0.00001
"""

SUITE = """
name = "tiny"
base = "base.toml"
combine = "{combine}"
[axes]
{axes}
"""

GRID = '"planets[0].mass_mjup" = [0.5, 1.0]\n"initial_conditions.seed" = [1, 2]'


def write_suite(folder, axes=GRID, combine="grid", t_end=0.4):
    (folder / "base.toml").write_text(BASE.format(t_end=t_end))
    path = folder / "suite.toml"
    path.write_text(SUITE.format(combine=combine, axes=axes))
    return path


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as local:
        with Client(local) as client:
            yield client


def test_a_four_run_suite_completes_with_its_parameters(tmp_path, cluster):
    table = run_suite(write_suite(tmp_path), client=cluster, progress=False)
    assert len(table) == 4
    mass, seed = table["planets[0].mass_mjup"], table["initial_conditions.seed"]
    pairs = sorted(zip(mass, seed, strict=True))
    assert pairs == [(0.5, 1), (0.5, 2), (1.0, 1), (1.0, 2)]
    assert set(table["status"]) == {"started"}
    stored = pd.read_parquet(tmp_path / "tiny" / "table.parquet")
    assert len(stored) == 4 and np.isfinite(stored["migration_rate_au_per_yr"]).all()
    # The torques and the rates they imply are in the table beside the fitted rates,
    # each the run's own summary.json figure.
    from protodisk.analysis.report import TORQUE_SUMMARY

    for _, row in stored.iterrows():
        summary = tmp_path / "tiny" / "runs" / row["name"] / "analysis" / "summary.json"
        figures = json.loads(summary.read_text())
        assert all(row[key] == figures[key] for key in TORQUE_SUMMARY)
    for _, row in stored.iterrows():
        record = json.loads((tmp_path / "tiny" / "runs" / row["name"] / "run.json").read_text())
        assert record["metadata"]["planets"][0]["mass_mjup"] == row["planets[0].mass_mjup"]
        assert record["metadata"]["seed"] == row["initial_conditions.seed"]
    assert (tmp_path / "tiny" / "classification.png").is_file()
    assert (tmp_path / "tiny" / "migration_vs_planets_0_mass_mjup.png").is_file()
    # Running the finished suite again recomputes nothing.
    files = sorted((tmp_path / "tiny" / "runs").rglob("*.h5"))
    stamps = [f.stat().st_mtime_ns for f in files]
    again = run_suite(tmp_path / "suite.toml", client=cluster, progress=False)
    assert set(again["status"]) == {"skipped"}
    assert [f.stat().st_mtime_ns for f in files] == stamps
    assert len(read_table(tmp_path / "suite.toml")) == 4
    # A run analysed again by hand (another fit window): the report shows the new figures.
    from protodisk.analysis.report import analyze_run

    first = tmp_path / "tiny" / "runs" / stored["name"][0]
    redone = analyze_run(first, window_years=(0.0, 0.4)).summary
    assert redone["fit_window_kind"] == "given window"
    row = read_table(tmp_path / "suite.toml").set_index("name").loc[stored["name"][0]]
    assert row["fit_window_kind"] == "given window"
    assert row["migration_rate_au_per_yr"] == redone["migration_rate_au_per_yr"]
    assert row["status"] == "skipped"


def test_a_killed_worker_resumes_its_run_from_the_checkpoint(tmp_path):
    path = write_suite(tmp_path, axes='"initial_conditions.seed" = [3]', t_end=1.6)
    suite = load_suite(path)
    run_dir = suite.runs[0].run_dir
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as local:
        with Client(local) as client:
            (pid,) = client.run(os.getpid).values()
            result = {}
            worker = threading.Thread(
                target=lambda: result.update(table=run_suite(suite, client=client, progress=False))
            )
            worker.start()
            deadline = time.monotonic() + 120
            while not (run_dir / "snapshots" / "snapshot_00002.h5").exists():
                assert time.monotonic() < deadline
                time.sleep(0.02)
            os.kill(pid, signal.SIGKILL)
            worker.join(timeout=300)
    assert len(result["table"]) == 1 and result["table"]["status"][0] == "resumed"
    log = (run_dir / "log.txt").read_text()
    resumed_at = [
        float(line.split("resumed at t = ")[1].split()[0])
        for line in log.splitlines()
        if "resumed at t = " in line
    ]
    assert resumed_at and resumed_at[0] > 0
    # The same run without interruption ends in the same bits.
    run = suite.runs[0].run
    straight = tmp_path / "straight"
    Run.start(ic.from_run_file(run), run.simulation_config(), run_dir=straight).run(
        run.t_end_years, progress=False
    )
    for family in ("gas", "bodies"):
        with (
            h5py.File(run_dir / "checkpoints" / "checkpoint.h5") as a,
            h5py.File(straight / "checkpoints" / "checkpoint.h5") as b,
        ):
            for name in a[family]:
                assert np.array_equal(a[family][name][()], b[family][name][()]), name


def reusing(path: Path, other: str) -> Path:
    """The suite file at ``path`` made to reuse the suite file ``other``."""
    path.write_text(path.read_text().replace("combine", f'reuse = ["{other}"]\ncombine'))
    return path


#: A pass's copy of a run, killed mid-way: copy_run stopped as it syncs the copied files.
COPIER = """
import sys, time
from protodisk import reuse
from protodisk.suite import load_suite

def wait(folder):
    print("copied", flush=True)
    time.sleep(600)

reuse.fsync_directory = wait
twin, run = (load_suite(path).runs[0] for path in sys.argv[1:])
reuse.copy_run(twin, run)
"""


def test_a_copy_killed_mid_way_is_removed_by_the_next_pass_and_one_under_way_is_not(
    tmp_path, cluster
):
    one_seed = '"initial_conditions.seed" = [1]'
    first, second = tmp_path / "first", tmp_path / "second"
    for folder in (first, second):
        folder.mkdir()
    twin_suite = write_suite(first, axes=one_seed)
    run_suite(twin_suite, client=cluster, progress=False)
    path = reusing(write_suite(second, axes=one_seed), "../first/suite.toml")
    run = load_suite(path).runs[0]
    command = [sys.executable, "-c", COPIER, str(twin_suite), str(path)]
    copier = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    try:
        assert copier.stdout.readline() == "copied\n"
        (under_way,) = run.run_dir.parent.glob(".seed-1.copying-*")
        assert remove_abandoned_copies(run) == [] and (under_way / "run.json").is_file()
    finally:
        copier.kill()
        copier.wait()
    not_copies = [run.run_dir.parent / f".seed-1.copying-{tag}" for tag in ("mine", "0123456789")]
    for folder in not_copies:
        folder.mkdir()
    table = run_suite(path, client=cluster, progress=False).set_index("name")
    assert table.loc["seed-1", "status"] == "reused"
    assert not under_way.exists() and all(folder.is_dir() for folder in not_copies)
    assert not (run.run_dir / ".lock").exists()


def test_a_suite_copies_the_runs_another_suite_finished_from_the_same_run_file(
    tmp_path, cluster, monkeypatch
):
    seeds = '"initial_conditions.seed" = [{}, {}]'
    one_seed = '"initial_conditions.seed" = [2]'
    first, second, alone, later = (tmp_path / n for n in ("first", "second", "alone", "later"))
    for folder in (first, second, alone, later):
        folder.mkdir()
    run_suite(write_suite(first, axes=seeds.format(1, 2)), client=cluster, progress=False)
    path = reusing(write_suite(second, axes=seeds.format(2, 3)), "../first/suite.toml")
    table = run_suite(path, client=cluster, progress=False).set_index("name")
    assert table.loc["seed-2", "status"] == "reused" and table.loc["seed-3", "status"] == "started"
    assert table.loc["seed-2", "reused_from"] == str((first / "tiny" / "runs" / "seed-2").resolve())
    assert pd.isna(table.loc["seed-3", "reused_from"])
    # The copy holds the bits that computing the run gives.
    run_suite(write_suite(alone, axes=one_seed), client=cluster, progress=False)
    copied, computed = (f / "tiny" / "runs" / "seed-2" for f in (second, alone))
    computed = computed / "snapshots"
    snapshots = sorted(p.name for p in computed.glob("*.h5"))
    assert snapshots and snapshots == sorted(p.name for p in (copied / "snapshots").glob("*.h5"))
    for name in snapshots:
        with h5py.File(copied / "snapshots" / name) as a, h5py.File(computed / name) as b:
            for family in ("PartType0", "PartType5"):
                for field in a[family]:
                    assert np.array_equal(a[family][field][()], b[family][field][()]), field
    assert not (copied / ".lock").exists()  # the source's holder stays the source's
    assert not list(second.rglob("*.copying-*"))
    # The copy is the suite's own run from now on.
    again = run_suite(path, client=cluster, progress=False).set_index("name")
    assert set(again["status"]) == {"skipped"}
    assert again.loc["seed-2", "reused_from"] == table.loc["seed-2", "reused_from"]
    assert twins_of(load_suite(path).runs[0], [load_suite(first / "suite.toml")])
    # A longer run goes on from a copy of the shorter one, to the bits of a run made at once.
    longer = reusing(write_suite(later, axes=one_seed, t_end=0.8), "../first/suite.toml")
    table = run_suite(longer, client=cluster, progress=False).set_index("name")
    assert set(table["status"]) == {"resumed"}
    assert table.loc["seed-2", "reused_from"] == str((first / "tiny" / "runs" / "seed-2").resolve())
    straight = tmp_path / "straight"
    straight.mkdir()
    once = write_suite(straight, axes=one_seed, t_end=0.8)
    run_suite(once, client=cluster, progress=False)
    with (
        h5py.File(later / "tiny" / "runs" / "seed-2" / "checkpoints" / "checkpoint.h5") as a,
        h5py.File(straight / "tiny" / "runs" / "seed-2" / "checkpoints" / "checkpoint.h5") as b,
    ):
        assert a.attrs["time"] == b.attrs["time"] > 0.8 * 2 * np.pi - 1e-9
        for family in ("gas", "bodies"):
            for field in a[family]:
                assert np.array_equal(a[family][field][()], b[family][field][()]), field
    # A run that ended later is no twin of a shorter one.
    assert not twins_of(load_suite(first / "suite.toml").runs[1], [load_suite(once)])
    # Nor is a run of another code version: its bits need not be this code's.
    monkeypatch.setattr(protodisk, "__version__", "0.0.0-other")
    assert not twins_of(load_suite(longer).runs[0], [load_suite(once)])


@pytest.mark.parametrize(
    ("axes", "combine", "message"),
    [
        ('"planets[0].mass_mjupp" = [0.5]', "grid", "unknown field 'mass_mjupp'"),
        ('"disc.mass_msun" = [0.01]', "grid", "did you mean 'disk'"),
        ('"planets[0].mass_mjup" = []', "grid", "empty"),
        ('"planets[0].mass_mjup" = [0.5, 1]\n"disk.mass_msun" = [0.01]', "zip", "equal lengths"),
        ('"planets[0].mass_mjup" = [-1.0]', "grid", "mass_mjup"),
    ],
)
def test_bad_suite_files_fail_before_any_run(tmp_path, axes, combine, message):
    path = write_suite(tmp_path, axes=axes, combine=combine)
    with pytest.raises(ConfigError, match=message):
        run_suite(path, progress=False)
    assert not (tmp_path / "tiny").exists()


@pytest.mark.parametrize(
    ("reused", "message"),
    [
        (None, "other.toml: no such suite file"),
        ('"initial_conditions.seeed" = [1]', "unknown field 'seeed'"),
    ],
)
def test_a_suite_reusing_a_missing_or_bad_suite_fails_before_any_run(tmp_path, reused, message):
    path = reusing(write_suite(tmp_path), "other.toml")
    if reused is not None:
        (tmp_path / "other.toml").write_text(
            SUITE.format(combine="grid", axes=reused).replace("tiny", "other")
        )
    with pytest.raises(ConfigError, match=message):
        run_suite(path, progress=False)
    assert not (tmp_path / "tiny").exists()


@pytest.mark.parametrize("path", sorted((EXAMPLES / "suites").glob("*.toml")), ids=lambda p: p.stem)
def test_example_suites_expand(path):
    suite = load_suite(path)
    runs = {
        "standard_full": 1,
        "long_run": 1,
        "resolution": 11,
        "disk_mass": 6,
        "planet_mass": 24,
        "seeds": 5,
        "physics_modes": 4,
        "fragmentation": 7,
        "timestep_eta": 6,
        "fixed_orbit": 2,
        "budget_cadence": 2,
    }
    assert len(suite.runs) == runs[suite.spec.name]
    assert len({r.run_dir for r in suite.runs}) == len(suite.runs)
    # The header says what the suite measures, how to run it and how long it takes.
    header = path.read_text().split("\nname = ")[0]
    assert f"protodisk sweep examples/suites/{path.name}" in header
    assert "Expected machine time" in header
