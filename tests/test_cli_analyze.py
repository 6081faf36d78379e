"""`protodisk analyze` on a run whose planet migrates by construction."""

import json

import numpy as np
import pytest
from test_cli_init import protodisk

from protodisk import ic, units


@pytest.fixture(scope="module")
def migrating_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    (run / "snapshots").mkdir()
    snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=5000, seed=2)
    for k in range(12):
        a = 5.2 - 0.01 * k
        snap.planets["pos"][0] = [a, 0.0, 0.0]
        snap.planets["vel"][0] = [0.0, np.sqrt((1 + units.MJUP_MSUN) / a), 0.0]
        snap.time = units.years_to_code(2.55 * k)
        snap.save(run / "snapshots" / f"snapshot_{k:04d}.h5")
    return run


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


def test_analyze_refuses_an_empty_run(tmp_path):
    out = protodisk("analyze", str(tmp_path), cwd=tmp_path)
    assert out.returncode == 1 and "no snapshot files" in out.stderr
    assert "Traceback" not in out.stderr
