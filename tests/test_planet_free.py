"""A run without planets is analysed as a disk (SPEC §8.4, §8.6, §8.8): its
clumps, the time the first formed and Toomre Q, and no planet and no rates;
`protodisk analyze` says so, and a suite of such runs completes."""

import json
import re

import numpy as np
import pandas as pd
import pytest
from test_analysis import disk_with_blobs

from protodisk import Run, analysis, ic, units
from protodisk.analysis.fragmentation import CLUMP_COLUMNS
from protodisk.analysis.planet import hill_members
from protodisk.cli import main
from protodisk.config import SimulationConfig
from protodisk.ic.disk import disk
from protodisk.ic.models import Disk, Star

BASE_STEP_YEARS = 0.25
#: The planet's keys of summary.json, none of which a disk's summary has.
PLANET_KEYS = (
    "migration_rate_au_per_yr",
    "accretion_rate_msun_per_yr",
    "torque_total_msun_au2_per_yr2",
    "fit_window_years",
    "final_a_au",
    "gap_opened",
)


@pytest.fixture(scope="module")
def planet_free_run(tmp_path_factory):
    """Three base steps of a tiny unstable disk (0.2 Msun) without planets."""
    run_dir = tmp_path_factory.mktemp("planet-free") / "run"
    config = SimulationConfig.model_validate(
        {
            "numerics": {"base_step_years": BASE_STEP_YEARS},
            "output": {"run_dir": str(run_dir), "snapshot_every_years": BASE_STEP_YEARS},
        }
    )
    initial = disk(Star(), Disk(mass_msun=0.2), [], n_particles=1000, seed=3)
    Run.start(initial, config, threads=1).run(t_end_years=3 * BASE_STEP_YEARS, progress=False)
    return run_dir


def test_analyze_of_a_planet_free_run_says_there_is_no_planet(planet_free_run, capsys):
    assert main(["analyze", str(planet_free_run)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("No planet (a disk analysis, no rates)")
    folder = planet_free_run / "analysis"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["planet"] is None and summary["snapshots"] == 4
    assert not [key for key in PLANET_KEYS if key in summary]
    assert summary["time_years"] == pytest.approx([0.0, 3 * BASE_STEP_YEARS])
    assert summary["disk_mass_msun"] == pytest.approx(0.2)
    # The Toomre Q of a 0.2 Msun disk: well below the standard disk's, finite.
    for key in ("toomre_q_min_initial", "toomre_q_min_final"):
        assert 0.3 < summary[key] < 1.5, (key, summary[key])
    star_mass, r_out = 1.0, 25.0
    expected = 9.0 * star_mass / (4.0 * np.pi * r_out**3)
    assert summary["clump_density_msun_per_au3"] == pytest.approx(expected, rel=1e-12)
    assert summary["clump_density_kind"] == "Hill density at the disk's outer edge"
    assert summary["clumps"] == summary["clumps_formed"] == summary["clump_mergers"] == 0
    assert summary["first_clump_time_years"] is None
    assert summary["classification"] == analysis.STABLE
    for name in ("summary.txt", "surface_density.png", "toomre_q.png", "clumps.png"):
        assert (folder / name).stat().st_size > 0, name
    assert pd.read_csv(folder / "clumps.csv").empty
    assert not (folder / "history.csv").exists()
    assert f"{summary['clumps']} bound clump(s) at t = 0.75 yr (none formed)" in out


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--planet", "1"], "planet = 1: .* has no planets"),
        (["--window-years", "0", "0.5"], r"window = \(0.0, 0.5\): .* no rates to fit"),
    ],
)
def test_a_planet_or_a_window_is_refused_without_planets(planet_free_run, capsys, argv, expected):
    assert main(["analyze", str(planet_free_run), *argv]) == 2
    assert re.search(expected, capsys.readouterr().err)


def test_clumps_of_a_planet_free_run_and_when_the_first_formed(tmp_path, capsys):
    # A smooth disk, then the same disk with a dense blob (SPEC §8.6), twice.
    folder = tmp_path / "snapshots"
    folder.mkdir()
    smooth = ic.disk(ic.Star(), ic.Disk(), [], n_particles=20_000, seed=6)
    smooth.save(folder / "snapshot_0000.h5")
    blob, particle_mass = disk_with_blobs([(10.0, 0.0, 0.0)])
    for k, years in ((1, 2.5), (2, 5.0)):
        blob.time = units.years_to_code(years)
        blob.save(folder / f"snapshot_{k:04d}.h5")
    assert main(["analyze", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "analysis" / "summary.json").read_text())
    assert summary["clumps"] == summary["clumps_formed"] == 1
    assert summary["first_clump_time_years"] == pytest.approx(2.5)
    assert summary["classification"] == analysis.UNSTABLE
    assert "1 formed, the first at 2.5 yr" in capsys.readouterr().out
    # Its track in clumps.csv: one row per snapshot it is in, its mass the blob's.
    table = pd.read_csv(tmp_path / "analysis" / "clumps.csv")
    assert list(table.columns) == list(CLUMP_COLUMNS)
    assert table["clump"].tolist() == [0, 0]
    assert table["time_years"].tolist() == pytest.approx([2.5, 5.0])
    assert (table["formed_years"] == summary["first_clump_time_years"]).all()
    assert (table["merged_into"] == -1).all()
    blob_mjup = units.msun_to_mjup(300 * particle_mass)
    assert table["mass_mjup"].tolist() == pytest.approx([blob_mjup] * 2, rel=0.05)
    assert table["a_au"].tolist() == pytest.approx([10.0] * 2, rel=0.1)


def plain_find_clumps(snapshot, density_threshold, min_members=10):
    """SPEC §8.6 without the k-d tree: a full Hill iteration from every particle
    above the threshold, densest first, gas already taken excluded."""
    gas = snapshot.gas
    rho = analysis.planet.gas_density(snapshot)
    taken = np.zeros(len(rho), dtype=bool)
    clumps = []
    for k in np.lexsort((gas["id"], -rho)):
        if rho[k] <= density_threshold:
            break
        if taken[k]:
            continue
        envelope = hill_members(
            snapshot, gas["mass"][k], gas["pos"][k], gas["vel"][k], rho, exclude=taken
        )
        taken |= np.isin(gas["id"], envelope.member_ids)
        taken[k] = True
        if len(envelope.member_ids) >= min_members:
            clumps.append(envelope)
    return clumps


def test_clumps_found_through_the_tree_are_those_of_the_plain_iteration():
    snap, _m = disk_with_blobs([(10.0, 0.0, 0.0), (-6.0, 6.0, 0.0), (10.0, 0.1, 0.0)])
    # A threshold that most of the inner disk exceeds: many lone seeds, three clumps.
    fast = analysis.find_clumps(snap, density_threshold=1e-3)
    plain = plain_find_clumps(snap, density_threshold=1e-3)
    assert len(fast) == len(plain) >= 2
    for clump, envelope in zip(fast, plain, strict=True):
        assert np.array_equal(clump.envelope.member_ids, envelope.member_ids)
        assert clump.envelope.mass_msun == envelope.mass_msun
        assert np.array_equal(clump.envelope.centre_au, envelope.centre_au)
        assert np.array_equal(clump.envelope.velocity, envelope.velocity)
        assert clump.envelope.iterations == envelope.iterations
