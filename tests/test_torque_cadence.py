"""Torques during the run (SPEC §8.10): every ``output.torque_every_years``
(at the base-step end nearest each multiple, as snapshots are) a row per
planet in RUN/analysis/torque_planet{N}.csv, equal to analysis.torque's
planet_torques on the snapshot of the same moment; rows written after the
checkpoint are dropped on resume, so a stopped-and-resumed run writes the
same table as an uninterrupted one."""

import re
import shutil

import h5py
import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from protodisk import Run, Snapshot, units
from protodisk.analysis.orbit import planet_orbit
from protodisk.analysis.torque import indirect_torque, planet_torques
from protodisk.cli import main
from protodisk.config import SimulationConfig
from protodisk.errors import ConfigError, RunDirectoryError
from protodisk.ic.disk import disk
from protodisk.ic.models import Disk, Planet, Star
from protodisk.run import TORQUE_COLUMNS

BASE_STEP_YEARS = 0.25


def tiny_disk(planets=None, n=1500, seed=2):
    planets = (
        [Planet(), Planet(semi_major_axis_au=10.0, mass_mjup=0.5)] if planets is None else planets
    )
    return disk(Star(), Disk(), planets, n_particles=n, seed=seed)


def config(run_dir, torque_every_years=BASE_STEP_YEARS):
    return SimulationConfig.model_validate(
        {
            "numerics": {"base_step_years": BASE_STEP_YEARS},
            "output": {
                "run_dir": str(run_dir),
                "snapshot_every_years": BASE_STEP_YEARS,
                "torque_every_years": torque_every_years,
            },
        }
    )


def torque_table(run_dir, planet):
    return pd.read_csv(run_dir / "analysis" / f"torque_planet{planet}.csv")


def test_one_row_per_base_step_equal_to_the_snapshot_torques(tmp_path):
    run_dir = tmp_path / "run"
    sim = Run.start(tiny_disk(), config(run_dir))
    sim.run(t_end_years=3 * BASE_STEP_YEARS, progress=False)
    for planet in (0, 1):
        table = torque_table(run_dir, planet)
        assert tuple(table.columns) == TORQUE_COLUMNS
        assert np.allclose(table["time_years"], [0.25, 0.5, 0.75], rtol=0, atol=1e-12)
        for k, row in table.iterrows():
            snap = Snapshot.load(run_dir / "snapshots" / f"snapshot_{k + 1:05d}.h5")
            assert snap.time_years == pytest.approx(row["time_years"], rel=1e-12)
            expected = planet_torques(snap, planet)
            for column, value in [
                ("torque_total", expected.total),
                ("torque_total_excl_hill", expected.total_excl_hill),
                ("torque_inner", expected.inner),
                ("torque_outer", expected.outer),
                ("a_au", planet_orbit(snap, planet).a_au),
                (
                    "torque_indirect",
                    indirect_torque(
                        snap.planets["pos"][planet],
                        snap.planets["mass"][planet],
                        snap.star["pos"][0],
                        snap.star["softening"][0],
                        snap.gas["pos"][expected.outside_hill],
                        snap.gas["mass"][expected.outside_hill],
                    ),
                ),
                ("mass_mjup", units.msun_to_mjup(snap.planets["mass"][planet])),
            ]:
                assert row[column] == pytest.approx(value, rel=1e-12, abs=0), (k, column)
            # The parts add up, and the Hill sphere's gas was left out of them.
            assert row["torque_inner"] + row["torque_outer"] == pytest.approx(
                row["torque_total_excl_hill"], rel=1e-12
            )
            assert row["torque_total"] != 0.0


def test_the_cadence_is_not_that_of_the_snapshots(tmp_path):
    run_dir = tmp_path / "run"
    sim = Run.start(tiny_disk([Planet()]), config(run_dir, torque_every_years=0.5))
    sim.run(t_end_years=1.0, progress=False)
    assert np.allclose(torque_table(run_dir, 0)["time_years"], [0.5, 1.0], rtol=0, atol=1e-12)
    assert len(list((run_dir / "snapshots").glob("*.h5"))) == 5
    assert not (run_dir / "analysis" / "torque_planet1.csv").exists()


def test_no_torque_table_without_the_option(tmp_path):
    run_dir = tmp_path / "run"
    Run.start(tiny_disk([Planet()]), config(run_dir, None)).run(0.5, progress=False)
    assert not list((run_dir / "analysis").glob("torque_planet*.csv"))


def csv_texts(run_dir):
    return {p.name: p.read_text() for p in sorted((run_dir / "analysis").glob("torque_*.csv"))}


def test_a_stopped_and_resumed_run_writes_the_same_table(tmp_path):
    end = 4 * BASE_STEP_YEARS
    Run.start(tiny_disk(), config(tmp_path / "a")).run(t_end_years=end, progress=False)
    run_dir = tmp_path / "b"
    Run.start(tiny_disk(), config(run_dir)).run(t_end_years=BASE_STEP_YEARS, progress=False)
    kept = tmp_path / "checkpoint_at_0.25.h5"
    shutil.copy(run_dir / "checkpoints" / "checkpoint.h5", kept)
    with h5py.File(kept, "r") as f:
        assert f.attrs["torque_rows"] == 1
    # Two more base steps, then the process dies before their checkpoint is
    # safe: the run continues from 0.25 yr with two torque rows too many.
    Run.resume(run_dir).run(t_end_years=3 * BASE_STEP_YEARS, progress=False)
    assert len(torque_table(run_dir, 0)) == 3
    for name in ("checkpoint.h5", "checkpoint.prev.h5"):
        shutil.copy(kept, run_dir / "checkpoints" / name)
    resumed = Run.resume(run_dir)
    assert len(torque_table(run_dir, 0)) == 1 and len(torque_table(run_dir, 1)) == 1
    resumed.run(t_end_years=end, progress=False)
    straight, again = csv_texts(tmp_path / "a"), csv_texts(run_dir)
    assert list(straight) == ["torque_planet0.csv", "torque_planet1.csv"]
    assert straight == again


def test_a_torque_table_begun_by_an_older_version_keeps_its_columns(tmp_path):
    # A table from before torque_indirect: the resumed run writes the columns its
    # header names, with the values a run never stopped writes in them.
    end = 2 * BASE_STEP_YEARS
    Run.start(tiny_disk([Planet()]), config(tmp_path / "a")).run(end, progress=False)
    run_dir = tmp_path / "b"
    Run.start(tiny_disk([Planet()]), config(run_dir)).run(BASE_STEP_YEARS, progress=False)
    path = run_dir / "analysis" / "torque_planet0.csv"
    older = [c for c in TORQUE_COLUMNS if c != "torque_indirect"]
    torque_table(run_dir, 0)[older].to_csv(path, index=False)
    Run.resume(run_dir).run(end, progress=False)
    resumed, straight = torque_table(run_dir, 0), torque_table(tmp_path / "a", 0)
    assert list(resumed.columns) == older
    assert resumed.to_numpy().tolist() == straight[older].to_numpy().tolist()
    # A column this version does not know (a newer version's file) is refused by
    # name on resuming, before any step.
    path.write_text("time_years,torque_future\n")
    with pytest.raises(RunDirectoryError, match="torque_future"):
        Run.resume(run_dir)


def test_a_checkpoint_from_before_torque_rows_and_fixed_orbits_resumes(tmp_path):
    # Older checkpoints lack the torque attributes and the orbit arrays: the
    # run resumes with every body free and no torque rows, with the same bits.
    end = 2 * BASE_STEP_YEARS
    Run.start(tiny_disk([Planet()]), config(tmp_path / "a", None)).run(end, progress=False)
    run_dir = tmp_path / "b"
    Run.start(tiny_disk([Planet()]), config(run_dir, None)).run(BASE_STEP_YEARS, progress=False)
    for name in ("checkpoint.h5", "checkpoint.prev.h5"):
        with h5py.File(run_dir / "checkpoints" / name, "r+") as f:
            del f.attrs["torque_rows"], f.attrs["next_torque_time"]
            for array in ("fixed_orbit", "orbit_radius", "orbit_angular_speed"):
                del f["bodies"][array]
            for array in ("orbit_phase", "orbit_epoch"):
                del f["bodies"][array]
    Run.resume(run_dir).run(end, progress=False)
    with (
        h5py.File(tmp_path / "a" / "checkpoints" / "checkpoint.h5", "r") as a,
        h5py.File(run_dir / "checkpoints" / "checkpoint.h5", "r") as b,
    ):
        for family in ("gas", "bodies"):
            assert set(a[family]) == set(b[family])
            for name in a[family]:
                assert np.array_equal(a[family][name][()], b[family][name][()]), name


@pytest.mark.parametrize("value", [0.0, -1.0, "1"])
def test_a_bad_torque_interval_is_refused(tmp_path, value):
    with pytest.raises(ValidationError, match="torque_every_years"):
        config(tmp_path / "run", value)


def test_torques_without_a_planet_are_refused_before_the_run(tmp_path):
    with pytest.raises(ConfigError, match=r"output.torque_every_years = 0.25: .*no planets"):
        Run.start(tiny_disk([]), config(tmp_path / "run"))
    assert not (tmp_path / "run" / "run.json").exists()


@pytest.mark.parametrize("name", ["torque_every_years", "snapshot_every_years"])
def test_an_interval_shorter_than_the_base_step_is_refused(tmp_path, monkeypatch, capsys, name):
    # Rows are written between base steps: a shorter interval cannot be kept,
    # and is refused by name, with both values, before anything runs.
    output = {"run_dir": str(tmp_path / "run"), name: 0.1}
    expected = rf"output.{name} = 0.1 yr is shorter than numerics.base_step_years = 0.25 yr"
    with pytest.raises(ValidationError, match=expected):
        SimulationConfig.model_validate(
            {"numerics": {"base_step_years": BASE_STEP_YEARS}, "output": output}
        )
    monkeypatch.chdir(tmp_path)
    run_file = tmp_path / "run.toml"
    run_file.write_text(f"[numerics]\nbase_step_years = 0.25\n[output]\n{name} = 0.1\n")
    assert main(["run", str(run_file)]) == 2
    assert re.search(expected, capsys.readouterr().err)
    assert not (tmp_path / "run").exists()
    # The base step itself is a whole interval.
    assert config(tmp_path / "run", BASE_STEP_YEARS).output.torque_every_years == BASE_STEP_YEARS
