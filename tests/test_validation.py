"""The validation harness cannot rot: every script runs at its tiny size and
writes a report whose every figure is a check against its pass band or a
number labelled as information; a figure outside its band fails the report."""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

VALIDATION = Path(__file__).resolve().parent.parent / "validation"
sys.path.insert(0, str(VALIDATION))

import common  # noqa: E402
import run_all  # noqa: E402

FIGURE = re.compile(r"^- .+: (-?[0-9.]+(?:e[-+]?\d+)?)", flags=re.M)
CHECKED = re.compile(r"^- .+ \(band \[[^\]]+\][^:]*: .+\) (PASS|\*\*FAIL\*\*)$", flags=re.M)
INFORMATION = re.compile(r"^- .+ \(information, no band.*\)$", flags=re.M)


@pytest.mark.parametrize(
    ("script", "extra"),
    run_all.SCRIPTS,
    ids=[" ".join([script.__name__, *extra]) for script, extra in run_all.SCRIPTS],
)
def test_every_script_runs_at_its_tiny_size(tmp_path, script, extra):
    report = script.main([*extra, "--size", "tiny", "--out", str(tmp_path)])
    text = report.path.read_text()
    figures = FIGURE.findall(text)
    assert len(figures) >= 3
    # Every figure states its band and verdict, or says it is information only.
    assert len(CHECKED.findall(text)) + len(INFORMATION.findall(text)) == len(figures)
    assert report.checks >= 1
    for figure in re.findall(r"\]\(([^)]+\.png)\)", text):
        assert (tmp_path / figure).stat().st_size > 1000
    assert "--size tiny" in text
    assert report.passed, report.failures
    assert "**Verdict: PASS**" in text


def test_a_figure_outside_its_band_fails_the_report_and_the_exit_status(tmp_path):
    report = common.Report("banded", "Bands", "tiny", tmp_path)
    assert report.check("inside", 0.5, 0.0, 1.0, why="a band that holds")
    assert not report.check("outside", 1.5, 0.0, 1.0, "AU", why="a band that does not")
    assert not report.check("not a number", float("nan"), -1.0, 1.0, why="NaN never passes")
    report.number("context", 2.0, why="no band")
    text = report.write("python banded.py").read_text()
    assert "- outside: 1.5 AU (band [0, 1] AU: a band that does not) **FAIL**" in text
    assert "- inside: 0.5 (band [0, 1]: a band that holds) PASS" in text
    assert "- context: 2 (information, no band: no band)" in text
    assert "**Verdict: FAIL**: 2 of 3 checked figures lie outside their bands" in text
    assert report.failures == ["outside", "not a number"] and report.exit_status == 1
    with pytest.raises(SystemExit) as exit_:
        common.run(lambda argv: report)
    assert exit_.value.code == 1


def test_a_report_whose_figures_all_pass_exits_zero(tmp_path):
    report = common.Report("banded", "Bands", "tiny", tmp_path)
    report.check("one-sided", 3.0, 0.0, float("inf"), why="only the sign is known")
    report.write("python banded.py")
    assert "(band [0, ∞]: only the sign is known) PASS" in report.path.read_text()
    with pytest.raises(SystemExit) as exit_:
        common.run(lambda argv: report)
    assert exit_.value.code == 0


def test_a_band_needs_its_justification(tmp_path):
    with pytest.raises(ValueError, match="justification"):
        common.Report("banded", "Bands", "tiny", tmp_path).check("x", 1.0, 0.0, 2.0)


def test_every_study_has_its_suite_file():
    import studies

    for stem, _title in studies.STUDIES.values():
        assert (studies.SUITES / f"{stem}.toml").is_file(), stem


def test_a_study_whose_suite_has_not_run_fails(tmp_path):
    import studies

    suites = tmp_path / "suites"
    suites.mkdir()
    (suites / "seeds.toml").write_text(
        (studies.SUITES / "seeds.toml").read_text().replace("../", str(studies.SUITES.parent) + "/")
    )
    report = studies.main(
        ["--size", "full", "--study", "seeds", "--suites", str(suites), "--out", str(tmp_path)]
    )
    assert not report.passed
    assert report.failures == ["seeds: runs complete, of 5"]
    assert "the suite has not been run" in report.path.read_text()
    # A report of chosen studies names them: the combined one is left as it was.
    assert report.path.name == "studies_full_seeds.md"


@pytest.mark.parametrize("finished", [1, 2])
def test_a_disk_mass_study_with_too_few_runs_fits_no_line(tmp_path, monkeypatch, finished):
    """A suite still under way (runs at one or two disk masses) gets its runs held
    and a sentence in place of the fits, not a traceback."""
    import studies

    suite = studies.load_suite(studies.SUITES / "disk_mass.toml")
    held = []
    monkeypatch.setattr(studies, "hold_run", lambda report, data, check_pull: held.append(data))
    rates = {
        "migration_rate_au_per_yr": -8e-4,
        "migration_rate_error_au_per_yr": 5e-5,
        "linear_theory_migration_rate_au_per_yr": -1.9e-3,
        "accretion_rate_msun_per_yr": 2.5e-6,
    }
    runs = [
        studies.RunData(r.name, r.run, rates, pd.DataFrame(), 1.0, tmp_path)
        for r in suite.runs[:finished]
    ]
    report = common.Report("disk_mass", "Disk mass", "full", tmp_path)
    studies.study_disk_mass(report, runs)
    text = report.write("python studies.py").read_text()
    assert held == runs
    assert f"needs finished runs at 3 or more disk masses, and {finished} " in text
    assert "slope" not in text


def test_the_fragmentation_threshold_is_bracketed_or_nan():
    import studies

    q = np.array([2.0, 0.8, 1.2, 1.6])
    assert studies.fragmentation_threshold(q, q < 1.3) == pytest.approx(1.4)
    assert np.isnan(studies.fragmentation_threshold(q, q < 5.0))  # all fragment
    assert np.isnan(studies.fragmentation_threshold(q, q > 5.0))  # none does
    assert np.isnan(studies.fragmentation_threshold(q, (q < 1.0) | (q > 1.8)))  # not one threshold


def test_changes_per_decade_fall_for_any_power_law_however_n_is_spaced():
    import studies

    n = np.array([1e4, 2e4, 5e4, 1e5])
    for p in (0.1, 1.0 / 3.0, 1.0):
        changes = studies.per_decade_changes(n, -2e-3 + 0.5 * n**-p)
        assert np.all(np.diff(changes) < 0), p


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One run of the standard case at the tiny size (its analysis, loaded; its
    directory kept for the module, for the studies that read its snapshots)."""
    import studies

    (data,) = studies.small_runs("tiny", tmp_path_factory.mktemp("tiny"), threads=1, seeds=[1])
    return data


def test_the_budget_identity_sees_a_wrong_budget_column(tiny_run):
    import studies

    data = tiny_run
    history = data.history
    assert studies.budget_residual(history, data.star_mass_msun) <= studies.ROUND_OFF
    wrong = history.assign(dadt_budget=history["dadt_budget"] * (1.0 + 1e-6))
    assert studies.budget_residual(wrong, data.star_mass_msun) > 1e-8


def test_a_study_reads_its_finished_suite(tmp_path):
    import studies

    from protodisk.sweep import run_suite

    suites = tmp_path / "suites"
    suites.mkdir()
    (suites / "base.toml").write_text(
        "t_end_years = 5.1\n[initial_conditions]\nn_particles = 1000\n"
    )
    (suites / "seeds.toml").write_text(
        'name = "seeds"\nbase = "base.toml"\n[axes]\n"initial_conditions.seed" = [1, 2]\n'
    )
    run_suite(suites / "seeds.toml", workers=1, progress=False)
    report = studies.main(
        ["--size", "full", "--study", "seeds", "--suites", str(suites), "--out", str(tmp_path)]
    )
    assert report.numbers["seeds: runs complete, of 2"] == 1.0
    for seed in (1, 2):
        name = f"seed-{seed}"
        assert report.numbers[f"{name}: budget identity, relative residual"] <= studies.ROUND_OFF
        assert math.isfinite(report.numbers[f"{name}: migration rate"])
    assert "migration rate, std over seeds" in report.numbers


def test_the_fragmentation_study_reads_its_planet_free_suite(tmp_path):
    import studies

    from protodisk.sweep import run_suite

    suites = tmp_path / "suites"
    suites.mkdir()
    (suites / "base.toml").write_text(
        "t_end_years = 5.1\nplanets = []\n[disk]\nmass_msun = 0.2\n"
        "[initial_conditions]\nn_particles = 1000\n"
    )
    (suites / "fragmentation.toml").write_text(
        'name = "fragmentation"\nbase = "base.toml"\n[axes]\n'
        '"initial_conditions.toomre_q_min" = [0.8, 2.0]\n'
    )
    table = run_suite(suites / "fragmentation.toml", workers=1, progress=False)
    # No planet: each run is analysed as a disk, and completes.
    assert set(table["status"]) == {"started"} and (table["time_reached_years"] >= 5.1).all()
    assert (table["clumps"] == 0).all() and table["first_clump_time_years"].isna().all()
    assert table["toomre_q_min_initial"].between(0.3, 2.5).all()
    # The planet's columns are empty (missing), not numbers.
    for column in ("migration_rate_au_per_yr", "toomre_q_planet", "final_a_au"):
        assert table[column].isna().all(), column
    saved = pd.read_csv(suites / "fragmentation" / "table.csv")
    assert saved["clumps"].tolist() == [0, 0] and saved["migration_rate_au_per_yr"].isna().all()
    report = studies.main(
        ["--size", "full", "--study", "fragmentation", "--suites", str(suites)]
        + ["--out", str(tmp_path)]
    )
    assert report.numbers["fragmentation: runs complete, of 2"] == 1.0
    name = "toomre_q_min-0.8"
    assert report.numbers[f"{name}: bound clumps at t = 8 yr"] == 0
    assert f"{name}: first clump formed: none formed." in report.path.read_text()
    assert 0.3 < report.numbers[f"{name}: minimum Toomre Q of the initial disk"] < 1.5
    # Five years are too few for clumps: no threshold is bracketed, and that fails.
    assert report.failures == ["fragmentation threshold Q_min"]


def test_the_quick_form_holds_the_signs_of_the_torques(tiny_run, tmp_path):
    """At the quick size the mean over seeds of the inner disk's torque is held
    to > 0 and the outer disk's and the net one outside r_H to < 0 (SPEC §8.10);
    at the tiny size, where the signs are seed noise, they are information."""
    import dataclasses

    import studies

    def seeds(inner, outer):
        summary = {
            **tiny_run.summary,
            "torque_inner_msun_au2_per_yr2": inner,
            "torque_outer_msun_au2_per_yr2": outer,
            "torque_total_excl_hill_msun_au2_per_yr2": inner + outer,
        }
        return [dataclasses.replace(tiny_run, name=f"s-{k}", summary=summary) for k in (1, 2)]

    labels = [f"{label}, mean over seeds" for _key, label, _band in studies.TORQUE_SIGNS]
    right = common.Report("signs", "signs", "quick", tmp_path)
    studies.torque_signs(right, seeds(2e-7, -1e-6), checked=True)
    assert right.passed and right.checks == 3
    assert right.numbers[labels[0]] == pytest.approx(-8e-7)
    wrong = common.Report("signs", "signs", "quick", tmp_path)
    studies.torque_signs(wrong, seeds(-2e-7, 1e-6), checked=True)
    assert wrong.failures == labels
    tiny = common.Report("signs", "signs", "tiny", tmp_path)
    studies.torque_signs(tiny, seeds(-2e-7, 1e-6), checked=False)
    assert tiny.passed and tiny.checks == 0 and set(labels) <= set(tiny.numbers)
    # The tiny run's own torques are finite: the figures the quick size checks exist.
    for key, _label, _band in studies.TORQUE_SIGNS:
        assert math.isfinite(tiny_run.summary[key]), key


def test_every_full_study_writes_its_figures_from_runs(tiny_run, tmp_path):
    """Each study's checks and figures on copies of one tiny run standing in for a
    suite's runs (the rates varied so the fits have something to fit)."""
    import dataclasses

    import studies

    from protodisk.config import RunFile

    data = tiny_run

    def copy(name, k, **fields):
        run = RunFile.model_validate(
            {"t_end_years": 326.0, "initial_conditions": {"n_particles": 20_000}, **fields}
        )
        summary = {**data.summary, "migration_rate_au_per_yr": -1e-3 * (1 + 0.1 * k)}
        summary["accretion_rate_msun_per_yr"] = 1e-6 * (1 + k)
        return dataclasses.replace(data, name=name, run=run, summary=summary)

    def planet_free(name, q, clumps, first_years):
        run = RunFile.model_validate(
            {
                "t_end_years": 500.0,
                "planets": [],
                "initial_conditions": {"n_particles": 20_000, "toomre_q_min": q},
            }
        )
        summary = {
            "planet": None,
            "time_years": [0.0, 500.0],
            "clumps": clumps,
            "clumps_formed": clumps,
            "first_clump_time_years": first_years,
            "clump_density_msun_per_au3": 4.6e-5,
            "clump_density_kind": "Hill density at the disk's outer edge",
            "toomre_q_min_initial": q,
        }
        no_history = pd.DataFrame()
        return dataclasses.replace(data, name=name, run=run, summary=summary, history=no_history)

    runs = {
        "fragmentation": [
            planet_free("q-0.8", 0.8, 3, 120.0),
            planet_free("q-1.4", 1.4, 1, 300.0),
            planet_free("q-2", 2.0, 0, None),
        ],
        "standard": [copy("standard", 0)],
        "long": [copy("long", 0)],
        "resolution": [
            copy(f"n-{n}-{s}", k, initial_conditions={"n_particles": n, "seed": s})
            for k, (n, s) in enumerate([(10_000, 1), (10_000, 2), (20_000, 1), (50_000, 1)])
        ],
        "disk_mass": [
            copy(f"m-{m}", k, disk={"mass_msun": m}) for k, m in enumerate([0.005, 0.01, 0.02])
        ],
        "planet_mass": [
            copy(f"p-{p}", k, planets=[{"mass_mjup": p}]) for k, p in enumerate([0.25, 0.5, 1.0])
        ],
        "seeds": [copy(f"s-{s}", s, initial_conditions={"seed": s}) for s in (1, 2, 3)],
        "physics_modes": [
            copy(f"{d}-{g}", k, physics={"two_d": d, "self_gravity": g})
            for k, (d, g) in enumerate([(False, False), (False, True), (True, False), (True, True)])
        ],
        "budget_cadence": [
            copy("half-step", 0, numerics={"base_step_years": 8.0 / (2.0 * math.pi)}),
            copy("default-step", 1),
        ],
    }
    for fixed in (True, False):
        held = copy(f"fixed-{fixed}", 0, planets=[{"fixed_orbit": fixed}])
        folder = tmp_path / f"fixed-{fixed}"
        (folder / "analysis").mkdir(parents=True)
        torque_table(np.arange(0.0, 102.0, 0.51), -3e-7).to_csv(
            folder / "analysis" / "torque_planet0.csv", index=False
        )
        runs.setdefault("fixed_orbit", []).append(dataclasses.replace(held, directory=folder))
    for study, function in studies.STUDY_FUNCTIONS.items():
        report = common.Report(study, study, "full", tmp_path)
        function(report, runs[study])
        text = report.write("python validation/studies.py").read_text()
        assert report.checks >= 1, study
        for figure in re.findall(r"\]\(([^)]+\.png)\)", text):
            assert (tmp_path / figure).stat().st_size > 1000, (study, figure)


def torque_table(times_years, net, wobble=1e-7, period_years=5.2**1.5):
    """A torque series (the columns of torque_planet{N}.csv): the inner disk's
    +|net|, the outer disk's 2·net, each wobbling once an orbit by ``wobble``."""
    wave = wobble * np.sin(2.0 * np.pi * times_years / period_years)
    inner, outer = -net + wave, 2.0 * net + wave
    return pd.DataFrame(
        {
            "time_years": times_years,
            "torque_total": inner + outer,
            "torque_total_excl_hill": inner + outer,
            "torque_inner": inner,
            "torque_outer": outer,
            "a_au": 5.2,
            "mass_mjup": 1.0,
        }
    )


def test_a_settled_torque_is_averaged_over_whole_orbits():
    """A torque that wobbles once an orbit about a constant: its mean over whole
    orbits is the constant, their scatter (the standard error) zero to round-off;
    a step between orbits shows in the error as the orbits' means' scatter."""
    import studies

    period = 5.2**1.5
    times = np.arange(0.0, 102.0, period / 40)
    series = torque_table(times, -3e-7, period_years=period)
    mean, error = studies.settled_mean(series, "torque_inner", 3 * period, period)
    assert error < 1e-20
    # The partial last orbit is left out of the error, not of the mean.
    assert mean == pytest.approx(3e-7, rel=0.05)
    orbit = np.floor((times - 3 * period) / period)
    series["torque_inner"] = np.where(orbit % 2 == 0, 1e-7, 3e-7)
    _mean, error = studies.settled_mean(series, "torque_inner", 3 * period, period)
    whole = int((times[-1] - 3 * period) // period)  # whole orbits after the start
    means = np.where(np.arange(whole) % 2 == 0, 1e-7, 3e-7)
    assert error == pytest.approx(means.std(ddof=1) / np.sqrt(whole), rel=1e-9)
