"""`protodisk analyze` on a run whose planet migrates by construction."""

import json
import math
import os

import numpy as np
import pandas as pd
import pytest
from test_cli_init import protodisk

from protodisk import ic, units
from protodisk.cli import main


def write_run(run, noise_au=0.0):
    """12 snapshots 2.55 yr apart of a planet whose a falls by 0.01 AU each (plus noise)."""
    (run / "snapshots").mkdir(parents=True)
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=5000, seed=2)
    jitter = np.random.default_rng(6).normal(0.0, noise_au, 12)
    for k in range(12):
        a = 5.2 - 0.01 * k + jitter[k]
        snap.planets["pos"][0] = [a, 0.0, 0.0]
        snap.planets["vel"][0] = [0.0, np.sqrt((1 + units.MJUP_MSUN) / a), 0.0]
        snap.time = units.years_to_code(2.55 * k)
        snap.save(run / "snapshots" / f"snapshot_{k:04d}.h5")
    return run


@pytest.fixture(scope="module")
def migrating_run(tmp_path_factory):
    return write_run(tmp_path_factory.mktemp("run"))


def test_analyze_writes_history_summary_and_figures(migrating_run, tmp_path):
    out = protodisk(
        "analyze",
        str(migrating_run),
        "--window-years",
        "0",
        "30",
        "--clump-density",
        "0.01",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert "Migration" in out.stdout
    analysis_dir = migrating_run / "analysis"
    for name in (
        "history.csv",
        "history.h5",
        "summary.json",
        "summary.txt",
        "history.png",
        "surface_density.png",
        "toomre_q.png",
        "modes.png",
    ):
        assert (analysis_dir / name).is_file(), name
    summary = json.loads((analysis_dir / "summary.json").read_text())
    assert summary["snapshots"] == 12
    # The planet's heliocentric a follows the imposed 0.01 AU per 2.55 yr (plus the
    # envelope's small share of mass in the fitted μ).
    assert summary["migration_rate_au_per_yr"] == pytest.approx(-0.01 / 2.55, rel=0.02)
    assert summary["linear_theory_migration_rate_au_per_yr"] < 0
    assert summary["classification"] == "Type I migration"
    assert summary["clumps_exterior_to_planet"] == 0
    assert (analysis_dir / "clumps.png").is_file()
    # The rate in sliding windows (SPEC §8.3): the imposed drift is steady, so
    # every window finds it.
    sliding = pd.read_csv(analysis_dir / "rates.csv")
    assert len(sliding) == 12 - 4 and (analysis_dir / "rates.png").is_file()
    assert sliding["migration_rate_au_per_yr"].to_numpy() == pytest.approx(-0.01 / 2.55, rel=0.05)


def listing(folder):
    """Every path under a folder with its size and modification time."""
    return sorted(
        (str(p.relative_to(folder)), p.stat().st_size, p.stat().st_mtime_ns)
        for p in folder.rglob("*")
    )


def refused(capsys, folder, *argv):
    """Runs ``protodisk analyze ARGV`` in-process; returns (status, stderr) and checks
    that nothing under ``folder`` was created, changed or removed."""
    before = listing(folder)
    capsys.readouterr()
    status = main(["analyze", *argv])
    err = capsys.readouterr().err
    assert listing(folder) == before
    assert "Traceback" not in err
    return status, err


def test_analyze_refuses_an_empty_run(tmp_path, capsys):
    status, err = refused(capsys, tmp_path, str(tmp_path))
    assert status == 2
    assert str(tmp_path) in err and "0 snapshot file(s)" in err and "at least 3" in err


def test_analyze_refuses_a_lone_snapshot_file(migrating_run, capsys):
    lone = migrating_run / "snapshots" / "snapshot_0003.h5"
    status, err = refused(capsys, migrating_run, str(lone))
    assert status == 2
    assert f"protodisk analyze: {lone}: a single file" in err
    assert "run directory or a folder with at least 3 snapshots" in err
    assert not (lone.parent / "analysis").exists()


def test_analyze_refuses_a_folder_of_two_snapshots(migrating_run, tmp_path, capsys):
    for k in (0, 1):
        name = f"snapshot_{k:04d}.h5"
        os.link(migrating_run / "snapshots" / name, tmp_path / name)
    status, err = refused(capsys, tmp_path, str(tmp_path))
    assert status == 2 and "2 snapshot file(s)" in err and str(tmp_path) in err


def test_analyze_refuses_a_missing_path(tmp_path, capsys):
    status, err = refused(capsys, tmp_path, str(tmp_path / "nowhere"))
    assert status == 2 and "nowhere: no such file or directory" in err


@pytest.mark.parametrize("planet", ["1", "7", "-1"])
def test_analyze_refuses_a_planet_beyond_those_present(migrating_run, capsys, planet):
    status, err = refused(capsys, migrating_run, str(migrating_run), "--planet", planet)
    assert status == 2
    assert f"planet = {planet}" in err and "has 1 planet(s)" in err and "from 0 to 0" in err


@pytest.mark.parametrize(
    ("window", "expected"),
    [
        (("20", "10"), "window = (20, 10) yr: expected finite years with start < end"),
        (("5", "5"), "window = (5, 5) yr: expected finite years with start < end"),
        (("nan", "10"), "window = (nan, 10) yr: expected finite"),
        (("0", "inf"), "window = (0, inf) yr: expected finite"),
        (("1", "4"), "holds 1 of the 12 snapshots (0–28.05 yr; expected at least 3)"),
    ],
)
def test_analyze_refuses_a_bad_window(migrating_run, capsys, window, expected):
    status, err = refused(capsys, migrating_run, str(migrating_run), "--window-years", *window)
    assert status == 2 and expected in err


def test_analyze_refuses_a_bad_clump_density(migrating_run, capsys):
    status, err = refused(capsys, migrating_run, str(migrating_run), "--clump-density", "-1")
    assert status == 2 and "clump density = -1.0" in err


def test_analyze_names_its_fit_window_and_the_linear_theory_inputs(migrating_run, capsys):
    from protodisk.analysis.rates import linear_window

    capsys.readouterr()
    assert main(["analyze", str(migrating_run)]) == 0
    out = capsys.readouterr().out
    summary = json.loads((migrating_run / "analysis" / "summary.json").read_text())
    history = pd.read_csv(migrating_run / "analysis" / "history.csv")
    time, a = history["time_years"].to_numpy(), history["a_au"].to_numpy()
    # Noise-free, the slight curvature of the heliocentric a leaves the start out:
    # the automatic trailing window, named as such.
    window = linear_window(time, a)
    assert window[0] > 0
    assert summary["fit_window_years"] == pytest.approx(list(window))
    assert summary["fit_window_kind"] == "automatic trailing window"
    assert "(automatic trailing window;" in out
    assert f"whole run {summary['migration_rate_whole_run_au_per_yr']:.3g} AU/yr" in out
    assert summary["migration_rate_whole_run_au_per_yr"] == pytest.approx(-0.01 / 2.55, rel=0.02)
    # The linear theory is evaluated from the first snapshot's disk at the planet.
    assert summary["linear_theory_time_years"] == 0.0
    assert summary["linear_theory_a_au"] == pytest.approx(5.2, rel=3e-3)
    assert summary["linear_theory_aspect_ratio"] == pytest.approx(0.05, rel=1e-6)
    assert math.isfinite(summary["linear_theory_alpha_sigma"])
    assert summary["linear_theory_sigma_msun_per_au2"] > 0
    assert f"linear theory {summary['linear_theory_migration_rate_au_per_yr']:.3g} AU/yr" in out
    assert main(["analyze", str(migrating_run), "--window-years", "5", "30"]) == 0
    out = capsys.readouterr().out
    summary = json.loads((migrating_run / "analysis" / "summary.json").read_text())
    assert summary["fit_window_kind"] == "given window" and "(given window;" in out
    assert summary["fit_window_years"] == [5.0, 30.0]
    # No temporary files are left beside the outputs.
    assert not list((migrating_run / "analysis").glob(".*.tmp"))


def test_a_noisy_straight_line_is_fitted_over_the_whole_run(tmp_path, capsys):
    run = write_run(tmp_path / "noisy", noise_au=2e-3)
    assert main(["analyze", str(run)]) == 0
    out = capsys.readouterr().out
    summary = json.loads((run / "analysis" / "summary.json").read_text())
    assert summary["fit_window_kind"] == "whole run" and "(whole run;" in out
    assert summary["fit_window_years"] == pytest.approx([0.0, 2.55 * 11])
    assert summary["migration_rate_au_per_yr"] == summary["migration_rate_whole_run_au_per_yr"]
