"""Suites in which runs fail: the others complete, every run is in the table with
its status, the command exits non-zero naming the failed runs, --retry-failed
reruns only those, and suites sharing a Dask client keep to their own tasks."""

import threading

import pandas as pd
import pytest
from distributed import Client, LocalCluster

from protodisk.cli import main
from protodisk.run import start_or_resume
from protodisk.suite import load_suite
from protodisk.sweep import read_table, run_suite, task_key

#: Tiny runs: 100 gas particles, two base steps, three snapshots (the fewest the
#: analysis takes). An explicit planet softening keeps a 1e150 M_Jup planet from
#: being softened away, so that run breaks down (NumericalError) in its first step.
BASE = """
t_end_years = 0.4
[[planets]]
mass_mjup = 1.0
softening_au = 0.3
[initial_conditions]
n_particles = 100
[numerics]
base_step_years = 0.2
[output]
snapshot_every_years = 0.2
checkpoint_every_minutes = 0.00001
"""

RUNS = 20
BAD = 6  # index of the run whose planet mass makes it break down
SEEDS = list(range(1, RUNS + 1))
MASSES = [1e150 if k == BAD else 1.0 for k in range(RUNS)]

SUITE = """
name = "{name}"
base = "base.toml"
combine = "zip"
[axes]
"initial_conditions.seed" = {seeds}
"planets[0].mass_mjup" = {masses}
"""

JUNK = b"not a checkpoint \x00\xff" * 64


def write_suite(folder, name="failing", seeds=SEEDS, masses=MASSES):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "base.toml").write_text(BASE)
    path = folder / "suite.toml"
    path.write_text(SUITE.format(name=name, seeds=seeds, masses=masses))
    return path


def listing(folder):
    """Every path under a folder with its size and mtime (the run directory's lock
    file aside: taking the lock to look at a run touches it)."""
    return sorted(
        (str(p.relative_to(folder)), p.stat().st_size, p.stat().st_mtime_ns)
        for p in folder.rglob("*")
        if p.name != ".lock"
    )


@pytest.fixture(scope="module")
def scheduler():
    """A two-worker cluster the CLI connects to (--scheduler), as to one on a head node."""
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as local:
        yield local.scheduler_address


def test_failed_runs_are_recorded_the_others_finish_and_retry_reruns_only_them(
    tmp_path, capsys, scheduler
):
    path = write_suite(tmp_path)
    suite = load_suite(path)
    assert len(suite.runs) == RUNS
    bad, corrupt, users = suite.runs[BAD], suite.runs[2], suite.runs[4]
    assert bad.parameters["planets[0].mass_mjup"] == 1e150

    # A run stopped halfway whose newest checkpoint is then overwritten with junk.
    simulation, how = start_or_resume(corrupt.run, threads=1)
    with simulation:
        simulation.run(0.2, progress=False)
    newest = corrupt.run_dir / "checkpoints" / "checkpoint.h5"
    assert how == "started" and (corrupt.run_dir / "checkpoints" / "checkpoint.prev.h5").is_file()
    newest.write_bytes(JUNK)
    # A run of the user's own, made from another run file, where a suite run would go.
    own = users.run.model_copy(
        update={
            "initial_conditions": users.run.initial_conditions.model_copy(
                update={"n_particles": 120}
            )
        }
    )
    simulation, _ = start_or_resume(own, threads=1)
    with simulation:
        simulation.run(0.2, progress=False)
    users_files = listing(users.run_dir)

    capsys.readouterr()
    assert main(["sweep", str(path), "--scheduler", scheduler, "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "2 of 20 runs failed" in err
    assert f"{bad.name} (NumericalError:" in err and f"{users.name} (ConfigError:" in err
    assert f"protodisk sweep --retry-failed {path}" in err

    for table in (
        pd.read_parquet(suite.directory / "table.parquet"),
        pd.read_csv(suite.directory / "table.csv"),
    ):
        assert sorted(table["name"]) == sorted(r.name for r in suite.runs)
        status = dict(zip(table["name"], table["status"], strict=True))
        assert status[bad.name] == "failed" and status[users.name] == "failed"
        assert status[corrupt.name] == "resumed"
        others = {r.name for r in suite.runs} - {bad.name, users.name, corrupt.name}
        assert {status[name] for name in others} == {"started"}
        rows = table.set_index("name")
        assert rows.loc[bad.name, "error_type"] == "NumericalError"
        assert "non-finite" in rows.loc[bad.name, "error"]
        assert rows.loc[bad.name, "time_reached_years"] == 0.0
        assert rows.loc[users.name, "error_type"] == "ConfigError"
        assert "initial_conditions.n_particles" in rows.loc[users.name, "error"]
        assert rows.loc[users.name, "time_reached_years"] == pytest.approx(0.2)
        done = rows.drop(index=[bad.name, users.name])
        assert done["migration_rate_au_per_yr"].notna().all()
        assert done["error"].isna().all()
        assert rows.loc[corrupt.name, "time_reached_years"] == pytest.approx(0.4)
    # The user's run is untouched; the junk checkpoint was set aside, not deleted.
    assert listing(users.run_dir) == users_files
    kept = [p for p in (corrupt.run_dir / "checkpoints").iterdir() if p.read_bytes() == JUNK]
    assert kept and kept[0].name != "checkpoint.h5"
    assert (suite.directory / "migration_vs_initial_conditions_seed.png").is_file()
    assert not list(suite.directory.rglob(".*.tmp"))

    # The user moves their run away; --retry-failed reruns the two failed runs only.
    users.run_dir.rename(tmp_path / "my_own_run")
    done_files = {
        r.name: listing(r.run_dir) for r in suite.runs if r.name not in (bad.name, users.name)
    }
    bad_record = suite.directory / "status" / f"{bad.name}.json"
    bad_stamp = bad_record.stat().st_mtime_ns
    retry = ["sweep", str(path), "--retry-failed", "--scheduler", scheduler, "--quiet"]
    assert main(retry) == 1
    err = capsys.readouterr().err
    assert "1 of 20 runs failed" in err and bad.name in err and users.name not in err
    table = pd.read_parquet(suite.directory / "table.parquet").set_index("name")
    assert len(table) == RUNS
    assert table.loc[users.name, "status"] == "started"
    assert table.loc[bad.name, "status"] == "failed"
    assert bad_record.stat().st_mtime_ns > bad_stamp  # tried again
    assert table.loc[corrupt.name, "status"] == "resumed"  # its record, kept
    for name, files in done_files.items():
        assert listing(suite.runs[[r.name for r in suite.runs].index(name)].run_dir) == files
        assert table.loc[name, "status"] in ("started", "resumed")
    # Read back without running: the same statuses.
    again = read_table(path).set_index("name")
    assert again["status"].to_dict() == table["status"].to_dict()


def test_report_and_retry_together_are_refused_before_anything_is_written(tmp_path, capsys):
    path = write_suite(tmp_path, seeds=[1], masses=[1.0])
    before = listing(tmp_path)
    assert main(["sweep", str(path), "--report", "--retry-failed"]) == 2
    err = capsys.readouterr().err
    assert "--report and --retry-failed" in err and "Traceback" not in err
    assert main(["sweep", str(path), "--workers", "0"]) == 2
    assert "--workers 0: expected a whole number >= 1" in capsys.readouterr().err
    assert listing(tmp_path) == before


def test_task_keys_differ_between_suites_and_passes(tmp_path):
    one = load_suite(write_suite(tmp_path / "a", seeds=[1, 2], masses=[1.0, 1.0]))
    two = load_suite(write_suite(tmp_path / "b", seeds=[1, 2], masses=[1.0, 1.0]))
    assert [r.name for r in one.runs] == [r.name for r in two.runs]
    keys = {task_key(s, r, "t") for s in (one, two) for r in s.runs}
    assert len(keys) == 4
    assert task_key(one, one.runs[0], "t") != task_key(one, one.runs[0], "u")
    assert task_key(one, one.runs[0]).endswith(one.runs[0].name)


def test_two_suites_with_the_same_run_names_share_a_client(tmp_path, scheduler):
    # One run each, of the same name: under keys of the run name alone the second
    # suite would take the first one's result and never run.
    paths = [write_suite(tmp_path / folder, seeds=[1], masses=[1.0]) for folder in ("a", "b")]
    tables = {}
    with Client(scheduler) as client:
        threads = [
            threading.Thread(
                target=lambda p=p: tables.update({p: run_suite(p, client=client, progress=False)})
            )
            for p in paths
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=240)
        # A second pass of one suite in the same client computes nothing.
        again = run_suite(paths[0], client=client, progress=False)
    assert set(again["status"]) == {"skipped"}
    for path in paths:
        suite = load_suite(path)
        assert set(tables[path]["status"]) == {"started"}
        for r in suite.runs:
            assert r.run_dir.is_relative_to(path.parent)
            assert (r.run_dir / "analysis" / "summary.json").is_file()


def test_the_progress_of_the_runs_under_way_comes_from_their_diagnostics(tmp_path, capsys):
    from types import SimpleNamespace

    from protodisk.sweep import _diagnostics_tail, _SuiteProgress

    diagnostics = tmp_path / "run" / "diagnostics.csv"
    diagnostics.parent.mkdir()
    assert _diagnostics_tail(diagnostics) is None
    diagnostics.write_text("time_years,kinetic,wall_s\n")
    assert _diagnostics_tail(diagnostics) is None
    diagnostics.write_text("time_years,kinetic,wall_s\n2.5,1.0,60.0\n")
    assert _diagnostics_tail(diagnostics) == (2.5, None)  # one row: no rate yet
    # 2.5 yr a base step; the last steps took 60 s each, the first ones 600 s.
    rows = "".join(f"{2.5 * k},1.0,{600.0 if k < 1900 else 60.0}\n" for k in range(1, 2000))
    # Longer than the tail read, and the last row half-written.
    diagnostics.write_text("time_years,kinetic,wall_s\n" + rows + "5000.0,1")
    assert _diagnostics_tail(diagnostics) == (2.5 * 1999, pytest.approx(150.0, rel=1e-12))
    run = SimpleNamespace(
        name="seed-1", run_dir=diagnostics.parent, run=SimpleNamespace(t_end_years=6000.0)
    )
    tracker = _SuiteProgress(total=1, enabled=True, every_s=0.0)
    tracker.under_way([run])  # the first look: nothing to compare with yet
    assert capsys.readouterr().err == ""
    diagnostics.write_text("time_years,kinetic,wall_s\n" + rows + "5000.0,1,60.0\n")
    tracker.under_way([run])
    # The rate of the last base steps, whenever the sweep looked: 1000 yr left at 150 yr/h.
    line = capsys.readouterr().err
    assert line == "[under way] seed-1 5000.0/6000 yr (150 yr/h, ETA 6:40:00)\n", line
    tracker.under_way([run])  # not moved since: left out
    assert capsys.readouterr().err == ""


def test_the_sweep_gives_an_eta_only_from_runs_it_computed(capsys, monkeypatch):
    from protodisk import sweep

    clock = iter([0.0, 3600.0])
    monkeypatch.setattr(sweep.time, "monotonic", lambda: next(clock))
    tracker = sweep._SuiteProgress(total=4, enabled=True)
    tracker.done("seed-1", "skipped", running=2)  # finished before: says nothing of the rest
    assert capsys.readouterr().err == "[1/4 done] seed-1 skipped; 2 running, 1 queued\n"
    tracker.done("seed-2", "started", running=2)  # one computed run in 1 h: 2 left, 2 h
    assert capsys.readouterr().err.endswith("; 2 running, 0 queued, ETA 2:00:00\n")
