"""Why the planet migrates (issue 29): the studies of the standard case at full
resolution, read from the tables of finished suites (examples/suites/*.toml);
at the tiny and quick sizes the small forms of three of them made here: a few
runs of the standard case, and the resolution and fragmentation suites with
fewer particles and a short end time, made from their suite files.

Every run is held to what holds at any resolution: finite rates and the
angular-momentum budget identity of SPEC §8.10 (dadt_budget is the rate that
torque_total_excl_hill + torque_indirect + torque_envelope + jdot_accreted
imply, on the run's own numbers). At the full size each study adds its own
checks: Γ + Γ_ind + Γ_env + J̇_acc against the measured
da/dt, convergence with N, accretion against planet mass, migration linear in
disk mass, the seed scatter, 2D/3D and self-gravity, the fragmentation
threshold in Toomre Q. At the quick size the standard case's mean rate over
seeds is held to inwards and its torques to their signs (inner disk > 0,
outer disk < 0, net < 0).

    python validation/studies.py [--size tiny|quick|full] [--study NAME ...] [--suites DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from common import Report, arguments, plt, run
from migration import MINIMUM_ORBITS, accretion_floor, migration_band, orbits_at_planet

from protodisk import Run, analysis, ic, units
from protodisk.analysis.rates import fit_line
from protodisk.analysis.report import analyze_run
from protodisk.analysis.torque import dadt_torque, planet_torques
from protodisk.config import RunFile
from protodisk.snapshot import Snapshot
from protodisk.suite import SuiteRun, load_suite
from protodisk.sweep import COMPLETE, run_suite

#: The suite files of the full studies.
SUITES = Path(__file__).resolve().parent.parent / "examples" / "suites"
#: Study name → its suite file (in SUITES) and title.
STUDIES = {
    "standard": ("standard_full", "The standard case at 1e5 particles"),
    "long": ("long_run", "The standard case at 2e4 particles over 2000 yr"),
    "resolution": ("resolution", "Convergence with the number of particles"),
    "disk_mass": ("disk_mass", "Migration against disk mass"),
    "planet_mass": ("planet_mass", "Migration and accretion against planet mass"),
    "seeds": ("seeds", "Seed scatter of the standard case at 2e4"),
    "physics_modes": ("physics_modes", "2D against 3D, self-gravity off against on"),
    "fragmentation": ("fragmentation", "Fragmentation of the unstable disk against Toomre Q"),
    "fixed_orbit": ("fixed_orbit", "The torque on a fixed orbit against the free planet's"),
    "budget_cadence": ("budget_cadence", "The angular-momentum budget against the base step"),
}
#: Tiny and quick sizes: gas particles, end time (yr) and seeds of the standard case run here.
SIZES = {"tiny": (1500, 7.6, [1, 2]), "quick": (10_000, 51.0, [1, 2, 3])}

#: Relative round-off allowed between two evaluations of the budget formula.
ROUND_OFF = 1e-12
#: Pulls (difference over the combined standard error) allowed: 3σ, 99.7% for Gaussian errors.
PULL = 3.0
#: Exponents of Ṁ_p ∝ M_p^k: Hill-limited accretion (r_H² ∝ M_p^(2/3)) up to Bondi (∝ M_p²).
ACCRETION_EXPONENT = (0.0, 2.0)
#: The fragmentation threshold in Q_min: between Toomre's axisymmetric Q = 1 and
#: the Q ≈ 1.7 above which no non-axisymmetric mode grows in a local isothermal
#: disk (Durisen et al. 2007, PPV; Mayer et al. 2004 find fragmentation below ≈ 1.4).
FRAGMENTATION_Q = (1.0, 1.7)

G_YEARS = units.G * units.CODE_TIME_PER_YEAR**2  # AU³ Msun⁻¹ yr⁻²

FINITE_MIGRATION_WHY = (
    "finite and slower than a|Ω|/2π (a planet moving its own orbit's radius per orbit is "
    "no migration but a blow-up)"
)
FINITE_ACCRETION_WHY = (
    "finite, from one gas particle lost over the run (what a fit cannot tell from zero) "
    "to the whole disk accreted in the run"
)
BUDGET_WHY = (
    "dadt_budget is the SPEC §8.10 balance d/dt[M_p √(G(M_*+M_p)a(1−e²))] = "
    "Γ + Γ_ind + Γ_env + J̇_acc solved for ȧ; recomputed here from the run's own Γ "
    "(outside r_H), Γ_ind, Γ_env, J̇_acc, a, e, M_p: "
    f"equal to round-off ({ROUND_OFF:g} of the largest term)"
)
#: The signs of the disk's torques on the standard planet (SPEC §8.10): summary key,
#: label and band (Msun AU² yr⁻²).
TORQUE_SIGNS = (
    ("torque_total_excl_hill_msun_au2_per_yr2", "net Γ outside r_H", (-math.inf, 0.0)),
    ("torque_outer_msun_au2_per_yr2", "Γ of the outer disk", (-math.inf, 0.0)),
    ("torque_inner_msun_au2_per_yr2", "Γ of the inner disk", (0.0, math.inf)),
)
TORQUE_SIGN_WHY = (
    "the planet's wake: the inner disk's Lindblad torque pushes the planet forwards (> 0), "
    "the outer disk's pulls it back (< 0) and is the larger for Σ ∝ R^-3/2 (Ward 1997; "
    "Tanaka et al. 2002), so the net torque outside r_H is < 0"
)
#: Why the torques' signs are information at the tiny size, as measured.
TORQUE_SIGN_TINY = (
    "the signs are not robust at this size: at 1500 particles over 7.6 yr (seeds 1–5, "
    "measured 2026-12-23) the inner disk's torque was negative in 3 of 5 seeds, the outer's "
    "positive in 2 of 5 and the net positive in 2 of 5"
)
PULL_WHY = (
    "if the budget of SPEC §8.10 closes, the fitted da/dt and the mean rate from "
    "Γ + Γ_ind + Γ_env + J̇_acc "
    f"over the same window differ by noise: within {PULL:g} combined standard errors (99.7%)"
)


@dataclass(frozen=True, eq=False)
class RunData:
    """A finished, analysed run: its name, run file, summary, history and star mass."""

    name: str
    run: RunFile
    summary: dict
    history: pd.DataFrame
    star_mass_msun: float
    directory: Path


def load_run(name: str, run: RunFile, directory: Path) -> RunData:
    """A run directory's analysis (analysis/summary.json, history.csv) and its star's
    mass; a run without planets has no history (an empty table)."""
    summary = json.loads((directory / "analysis" / "summary.json").read_text())
    has_planet = summary["planet"] is not None
    history = pd.read_csv(directory / "analysis" / "history.csv") if has_planet else pd.DataFrame()
    first = Snapshot.load(sorted((directory / "snapshots").glob("*.h5"))[0])
    return RunData(name, run, summary, history, float(first.star["mass"][0]), directory)


# --- What every run is held to ------------------------------------------------------------


def budget_residual(history: pd.DataFrame, star_mass_msun: float) -> float:
    """The largest |ȧ_budget − dadt_budget| over the rows, relative to the largest
    term of the balance, where ȧ_budget is SPEC §8.10 solved for ȧ at fixed e and
    M_*: ȧ = 2a[(Γ + Γ_ind + Γ_env + J̇_acc)/L − Ṁ_p/M_p − Ṁ_p/(2(M_* + M_p))],
    L = M_p √(G(M_*+M_p)a(1−e²)), Γ the torque outside r_H and Ṁ_p over the
    interval since the previous row."""
    t = history["time_years"].to_numpy()
    a, e = history["a_au"].to_numpy(), history["e"].to_numpy()
    mass = units.mjup_to_msun(history["mass_mjup"].to_numpy())
    gain = (
        history["torque_total_excl_hill"].to_numpy()
        + history["torque_indirect"].to_numpy()
        + np.nan_to_num(history["torque_envelope"].to_numpy())
        + history["jdot_accreted"].to_numpy()
    )
    momentum = mass * np.sqrt(G_YEARS * (star_mass_msun + mass) * a * (1.0 - e**2))
    mass_rate = np.concatenate([[math.nan], np.diff(mass) / np.diff(t)])
    terms = np.stack(
        [
            2.0 * a * gain / momentum,
            -2.0 * a * mass_rate / mass,
            -a * mass_rate / (star_mass_msun + mass),
        ]
    )
    implied, scale = terms.sum(axis=0), np.abs(terms).sum(axis=0)
    recorded = history["dadt_budget"].to_numpy()
    rows = np.isfinite(implied) | np.isfinite(recorded)
    if not rows[1:].any():
        return math.nan
    with np.errstate(invalid="ignore", divide="ignore"):
        relative = np.abs(implied[rows] - recorded[rows]) / scale[rows]
    return float(np.max(np.where(implied[rows] == recorded[rows], 0.0, relative)))


def planet_period_years(run: RunFile) -> float:
    """The orbital period (yr) of a run's first planet at its initial orbit."""
    a0 = run.planets[0].semi_major_axis_au
    return a0**1.5 / math.sqrt(run.star.mass_msun)


def budget_pull(data: RunData) -> tuple[float, float, float]:
    """(pull, rate from the budget, its standard error): the fitted da/dt less
    the mean of dadt_budget over the fit window, over their combined standard
    errors (the fit's bootstrap error; the budget's from the scatter of its
    whole-orbit means, as ``settled_mean``: the indirect torque swings over
    the disk's lopsided modes and correlates rows over an orbit or more; from
    the rows' own scatter when the window holds fewer than two whole orbits)."""
    s, h = data.summary, data.history
    low, high = s["fit_window_years"]
    t, rate = h["time_years"].to_numpy(), h["dadt_budget"].to_numpy()
    inside = (t >= low) & (t <= high) & np.isfinite(rate)
    chosen = rate[inside]
    if len(chosen) < 2:
        return math.nan, math.nan, math.nan
    mean, error = settled_mean(h[inside], "dadt_budget", low, planet_period_years(data.run))
    if not math.isfinite(error):
        error = float(chosen.std(ddof=1) / math.sqrt(len(chosen)))
    combined = math.hypot(s["migration_rate_error_au_per_yr"], error)
    return (s["migration_rate_au_per_yr"] - mean) / combined, mean, error


def hold_run(report: Report, data: RunData, check_pull: bool) -> None:
    """The figures every run is held to: finite rates, the budget identity;
    Γ + Γ_ind + Γ_env + J̇_acc against the fitted da/dt (a check when ``check_pull``)."""
    s, r = data.summary, data.run
    a0 = r.planets[0].semi_major_axis_au if r.planets else 5.2
    speed = a0 / (a0**1.5 / math.sqrt(r.star.mass_msun))
    label = data.name
    report.check(
        f"{label}: migration rate",
        s["migration_rate_au_per_yr"],
        -speed,
        speed,
        "AU/yr",
        FINITE_MIGRATION_WHY,
    )
    n, t_end = r.initial_conditions.n_particles, r.t_end_years
    disk = disk_mass(r)
    report.check(
        f"{label}: accretion rate",
        s["accretion_rate_msun_per_yr"],
        accretion_floor(disk, n, t_end),
        disk / t_end,
        "Msun/yr",
        FINITE_ACCRETION_WHY,
    )
    report.check(
        f"{label}: budget identity, relative residual",
        budget_residual(data.history, data.star_mass_msun),
        0.0,
        ROUND_OFF,
        "",
        BUDGET_WHY,
    )
    pull, rate, error = budget_pull(data)
    report.number(
        f"{label}: da/dt from Γ + Γ_ind + Γ_env + J̇_acc over the fit window",
        rate,
        "AU/yr",
        f"± {error:.2g} (standard error); fitted da/dt {s['migration_rate_au_per_yr']:.3g} ± "
        f"{s['migration_rate_error_au_per_yr']:.2g}",
    )
    if check_pull:
        report.check(f"{label}: (fitted − budget)/σ", pull, -PULL, PULL, "", PULL_WHY)
    else:
        report.number(
            f"{label}: (fitted − budget)/σ",
            pull,
            "",
            "a small short run: its wake has not settled, so the torque is not yet steady",
        )


def disk_mass(run: RunFile) -> float:
    """The disk mass a run file builds (Msun): toomre_q_min, when given, sets it."""
    q_min = run.initial_conditions.toomre_q_min
    if q_min is None:
        return run.disk.mass_msun
    from protodisk.ic.disk import disk_mass_for_toomre_q

    return disk_mass_for_toomre_q(q_min, run.star, run.disk)


def hold_theory(report: Report, label: str, rate: float, theory: float | None, case: str) -> None:
    """A migration rate against linear theory (SPEC §8.9) as validation/migration.py holds it."""
    if theory is None or not math.isfinite(theory):
        report.number(label, rate, "AU/yr", "no linear theory for this disk")
        return
    low, high, why = migration_band(case, theory)
    report.check(label, rate, low, high, "AU/yr", f"linear theory {theory:.3g}; {why}")


def history_figure(report: Report, runs: list[RunData], stem: str, caption: str) -> None:
    """a(t), M_p(t) and the rate from Γ + Γ_ind + Γ_env + J̇_acc against time, one line per run."""
    figure, (top, middle, bottom) = plt.subplots(3, 1, sharex=True, figsize=(6.4, 7.6))
    for data in runs:
        h = data.history
        t = h["time_years"]
        (line,) = top.plot(t, h["a_au"], ".-", ms=3, label=data.name)
        colour = line.get_color()
        middle.plot(t, h["mass_mjup"], ".-", ms=3, color=colour)
        bottom.plot(t, h["dadt_budget"], ".-", ms=3, color=colour)
        bottom.axhline(data.summary["migration_rate_au_per_yr"], lw=0.8, ls="--", color=colour)
    top.set_ylabel("a [AU]")
    middle.set_ylabel("M_p [M_Jup]")
    bottom.set_ylabel("da/dt from Γ + Γ_ind + Γ_env + dJ_acc/dt [AU/yr]\n(dashed: fitted da/dt)")
    bottom.set_xlabel("t [yr]")
    if len(runs) <= 8:
        top.legend(fontsize=7)
    report.figure(figure, stem, caption)


# --- The studies ----------------------------------------------------------------------------


def seed_scatter(report: Report, runs: list[RunData], full: bool) -> None:
    """Mean and standard deviation over seeds of both rates; at the full size the
    mean is held to linear theory, else its sign is information (or a check at quick)."""
    rates = np.array([d.summary["migration_rate_au_per_yr"] for d in runs])
    accretion = np.array([d.summary["accretion_rate_msun_per_yr"] for d in runs])
    theory = [d.summary["linear_theory_migration_rate_au_per_yr"] for d in runs]
    theory = float(np.mean([v for v in theory if v is not None])) if any(theory) else None
    mean, std = float(rates.mean()), float(rates.std(ddof=1)) if len(rates) > 1 else math.nan
    report.text(f"{len(runs)} seeds: {'; '.join(d.name for d in runs)}.")
    orbits = orbits_at_planet(runs[0].run.t_end_years)
    label = "migration rate, mean over seeds"
    if full and orbits >= MINIMUM_ORBITS:
        hold_theory(report, label, mean, theory, "standard")
    elif report.size == "quick":
        report.check(
            label,
            mean,
            -math.inf,
            0.0,
            "AU/yr",
            "inwards: the disk's outer Lindblad torque exceeds the inner one for a planet in "
            "a disk with Σ ∝ R^-3/2 (Ward 1997; Tanaka et al. 2002)",
        )
    else:
        report.number(
            label,
            mean,
            "AU/yr",
            f"the sign is not robust at this size: {orbits:.2f} orbits at N = "
            f"{runs[0].run.initial_conditions.n_particles}; 1 of 5 seeds migrated outwards "
            "at 1500 (7.6 yr) and at 3000 particles (15.3 yr) when this was measured",
        )
    report.number(
        "migration rate, std over seeds",
        std,
        "AU/yr",
        "what the study measures; physics gives it no band (the shot noise of the sampling)",
    )
    report.number("accretion rate, mean over seeds", float(accretion.mean()), "Msun/yr")
    report.number(
        "accretion rate, std over seeds",
        float(accretion.std(ddof=1)) if len(runs) > 1 else math.nan,
        "Msun/yr",
        "what the study measures",
    )
    if theory is not None:
        report.number("linear theory, mean over seeds", theory, "AU/yr", "SPEC §8.9")


def number_or_note(
    report: Report, label: str, value: float, unit: str, why: str, missing: str
) -> None:
    """A number (information), or where it does not exist (NaN) a sentence
    saying why, so that every figure of a report is a value."""
    if math.isfinite(value):
        report.number(label, value, unit, why)
    else:
        report.text(f"{label}: {missing}.")


def torque_signs(report: Report, runs: list[RunData], checked: bool) -> None:
    """The signs of the fit-window mean torques of the inner disk, the outer disk
    and their sum outside r_H: each run's as information, the mean over the
    runs (seeds) a check when ``checked`` (the quick size: one run's sign is
    seed noise, 1 of 3 seeds had Γ_inner < 0 at 1e4 over 51 yr when measured)."""
    unit = "Msun AU² yr⁻²"
    for key, label, (low, high) in TORQUE_SIGNS:
        values = [math.nan if d.summary[key] is None else d.summary[key] for d in runs]
        for data, value in zip(runs, values, strict=True):
            report.number(f"{data.name}: {label}", value, unit, "fit-window mean, one seed")
        mean = float(np.mean(values))
        if checked:
            report.check(f"{label}, mean over seeds", mean, low, high, unit, TORQUE_SIGN_WHY)
        else:
            report.number(f"{label}, mean over seeds", mean, unit, TORQUE_SIGN_TINY)


def study_standard(report: Report, runs: list[RunData]) -> None:
    for data in runs:
        hold_run(report, data, check_pull=True)
        s = data.summary
        hold_theory(
            report,
            f"{data.name}: migration rate against theory",
            s["migration_rate_au_per_yr"],
            s["linear_theory_migration_rate_au_per_yr"],
            "standard",
        )
        for key, label in (
            ("torque_total_excl_hill_msun_au2_per_yr2", "Γ outside r_H"),
            ("torque_inner_msun_au2_per_yr2", "Γ of the inner disk"),
            ("torque_outer_msun_au2_per_yr2", "Γ of the outer disk"),
            ("torque_indirect_msun_au2_per_yr2", "Γ_ind (the gas's pull on the star)"),
            (
                "torque_envelope_msun_au2_per_yr2",
                "Γ_env (on the envelope, and of the unbound gas within r_H)",
            ),
            ("jdot_accreted_msun_au2_per_yr2", "J̇_acc"),
        ):
            value = math.nan if s[key] is None else s[key]
            report.number(f"{data.name}: {label}", value, "Msun AU² yr⁻²", "fit-window mean")
    history_figure(report, runs, "standard", "The standard case at 1e5: a, M_p and the budget rate")


def study_long(report: Report, runs: list[RunData]) -> None:
    for data in runs:
        hold_run(report, data, check_pull=True)
        s = data.summary
        report.number(
            f"{data.name}: whole-run migration rate",
            s["migration_rate_whole_run_au_per_yr"],
            "AU/yr",
            "for comparison with the trailing window",
        )
        report.number(
            f"{data.name}: gap opened (1) or not (0)",
            float(bool(s["gap_opened"])),
            "",
            "the gap criterion (Crida et al. 2006) depends on the SPH viscosity, "
            "which α = 1, β = 2 give only to an order of magnitude",
        )
        if s["gap_opened"]:
            report.number(f"{data.name}: gap opening time", s["gap_time_years"], "yr", "SPEC §8.5")
    history_figure(report, runs, "long", "2000 yr at 2e4: a, M_p and the budget rate")


def per_decade_changes(n: np.ndarray, values: np.ndarray) -> np.ndarray:
    """|Δ value| per decade of N between successive resolutions: for an error
    ∝ N^-p (any p > 0) these fall with N, however unevenly N is spaced."""
    return np.abs(np.diff(values)) / np.diff(np.log10(n))


def study_resolution(report: Report, runs: list[RunData], full: bool = True) -> None:
    """Both rates against N (the suite's ladder of N and seeds): each run held to
    what holds at any resolution; at the full size the mean over seeds at each N
    held to linear theory and the change per decade of N to shrinking with N,
    at the small sizes (too short for a steady torque) both are information."""
    for data in runs:
        hold_run(report, data, check_pull=full)
    frame = pd.DataFrame(
        {
            "n": [d.run.initial_conditions.n_particles for d in runs],
            "migration": [d.summary["migration_rate_au_per_yr"] for d in runs],
            "accretion": [d.summary["accretion_rate_msun_per_yr"] for d in runs],
            "theory": [
                d.summary["linear_theory_migration_rate_au_per_yr"] or math.nan for d in runs
            ],
        }
    )
    stats = frame.groupby("n").agg(["mean", "std", "count"])
    n = stats.index.to_numpy(dtype=float)
    steady = full and orbits_at_planet(runs[0].run.t_end_years) >= MINIMUM_ORBITS
    for k, rate in enumerate(stats[("migration", "mean")]):
        theory = stats[("theory", "mean")].iloc[k]
        label = f"migration rate at N = {n[k]:.0f}, mean over seeds, against theory"
        if steady:
            hold_theory(report, label, rate, theory, "standard")
        else:
            report.number(label, rate, "AU/yr", f"a short run (linear theory {theory:.3g})")
    for column, unit in (("migration", "AU/yr"), ("accretion", "Msun/yr")):
        means = stats[(column, "mean")].to_numpy()
        for k, value in enumerate(means):
            count = stats[(column, "count")].iloc[k]
            report.number(
                f"{column} rate at N = {n[k]:.0f}, mean of {count}",
                value,
                unit,
                f"std {stats[(column, 'std')].iloc[k]:.3g}" if count > 1 else "one seed",
            )
        changes = per_decade_changes(n, means)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratios = changes[1:] / changes[:-1]  # NaN where the rate does not change (0/0)
        for k, ratio in enumerate(ratios):
            label = (
                f"{column} rate: change per decade of N, {n[k + 1]:.0f}–{n[k + 2]:.0f} over "
                f"{n[k]:.0f}–{n[k + 1]:.0f}"
            )
            why = "a converging method's error ∝ N^-p (p > 0) changes less per decade at larger N"
            if full:
                report.check(label, ratio, 0.0, 1.0, "", why)
            else:
                number_or_note(report, label, ratio, "", "short runs: seed noise", "no change")
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for axis, column, label in (
        (left, "migration", "migration rate [AU/yr]"),
        (right, "accretion", "accretion rate [Msun/yr]"),
    ):
        axis.errorbar(n, stats[(column, "mean")], yerr=stats[(column, "std")], fmt="o-", capsize=3)
        axis.plot(frame["n"], frame[column], "k.", ms=3)
        axis.set_xscale("log")
        axis.set_xlabel("N")
        axis.set_ylabel(label)
    report.figure(figure, "resolution", "Rates against N: each run, and the mean ± std over seeds")


#: Fewest distinct abscissae a straight-line fit with bootstrap errors is made on.
MIN_FIT_POINTS = 3


def too_few_for_a_line(report: Report, values: np.ndarray, what: str) -> bool:
    """True (and says so in the report) when ``values`` hold fewer than
    MIN_FIT_POINTS distinct values of ``what`` to fit a line against: a suite
    that has not finished yet."""
    distinct = len(np.unique(values))
    if distinct >= MIN_FIT_POINTS:
        return False
    report.text(
        f"No straight-line fit: it needs finished runs at {MIN_FIT_POINTS} or more {what}, "
        f"and {distinct} {'has' if distinct == 1 else 'have'} them."
    )
    return True


def seed_scatter_fraction() -> float | None:
    """The standard deviation of da/dt over the seeds suite's runs over the
    magnitude of their mean (the run-to-run scatter of one seed), or None
    until every run of that suite has finished."""
    suite = load_suite(SUITES / f"{STUDIES['seeds'][0]}.toml", load_reused=False)
    table = read_suite_table(suite.directory)
    if table is None or not table["status"].isin(COMPLETE).all() or len(table) < 3:
        return None
    rates = table["migration_rate_au_per_yr"].to_numpy(dtype=float)
    return float(rates.std(ddof=1) / abs(rates.mean()))


def study_disk_mass(report: Report, runs: list[RunData]) -> None:
    for data in runs:
        hold_run(report, data, check_pull=True)
    mass = np.array([disk_mass(d.run) for d in runs])
    if too_few_for_a_line(report, mass, "disk masses"):
        return
    rate = np.array([d.summary["migration_rate_au_per_yr"] for d in runs])
    error = np.array([d.summary["migration_rate_error_au_per_yr"] for d in runs])
    theory = np.array(
        [d.summary["linear_theory_migration_rate_au_per_yr"] or math.nan for d in runs]
    )
    line = fit_line(mass, rate)
    report.number("slope d(da/dt)/dM_D", line.slope, "AU/yr/Msun", f"± {line.slope_error:.2g}")
    report.number("intercept", line.intercept, "AU/yr", f"± {line.intercept_error:.2g}")
    accretion = fit_line(mass, np.array([d.summary["accretion_rate_msun_per_yr"] for d in runs]))
    report.number(
        "slope d(dM_p/dt)/dM_D",
        accretion.slope,
        "1/yr",
        f"± {accretion.slope_error:.2g} (bootstrap); intercept {accretion.intercept:.3g} ± "
        f"{accretion.intercept_error:.2g} Msun/yr; the accretion rate has no linear theory",
    )
    report.check(
        "intercept over its bootstrap error",
        line.intercept / line.intercept_error,
        -PULL,
        PULL,
        "",
        f"no disk, no torque: type-I da/dt ∝ Σ (Tanaka et al. 2002), so the line passes "
        f"through 0 within {PULL:g} bootstrap errors",
    )
    on_line = line.slope * mass + line.intercept
    scatter = seed_scatter_fraction()
    if scatter is None:
        report.number(
            "largest |residual| from the line over the run's own error",
            float(np.max(np.abs((rate - on_line) / error))),
            "",
            "a run's bootstrap error leaves out the run-to-run scatter (one seed per disk "
            "mass); with the seeds suite finished, the check below takes it in",
        )
    else:
        spread = np.hypot(error, scatter * np.abs(on_line))
        worst = int(np.argmax(np.abs(rate - on_line) / spread))
        report.check(
            "largest |residual| from the line over the run's error and the seed scatter",
            float((rate[worst] - on_line[worst]) / spread[worst]),
            -PULL,
            PULL,
            "",
            f"migration linear in M_D within the errors: one seed per disk mass, so each run "
            f"scatters about the line by its bootstrap error and by the seed-to-seed scatter "
            f"({scatter:.1%} of the rate: the standard deviation over the seeds suite's 5 seeds "
            f"at 0.01 Msun), within {PULL:g} of their sum in quadrature; worst at "
            f"M_D = {mass[worst]:g} Msun, where the planet ends at "
            f"{runs[worst].summary['final_mass_mjup']:.3g} M_Jup",
        )
    if np.isfinite(theory).sum() >= 2:
        slope_theory = fit_line(mass[np.isfinite(theory)], theory[np.isfinite(theory)]).slope
        report.check(
            "slope over the linear-theory slope",
            line.slope / slope_theory,
            0.5,
            2.0,
            "",
            f"linear theory's slope {slope_theory:.3g} AU/yr/Msun (SPEC §8.9) to a factor 2, "
            "as validation/migration.py: the planet is beyond the linear regime",
        )
    figure, axis = plt.subplots(figsize=(6.4, 4.4))
    axis.errorbar(mass, rate, yerr=error, fmt="o", capsize=3, label="runs")
    grid = np.linspace(0.0, mass.max() * 1.05, 50)
    axis.plot(grid, line.slope * grid + line.intercept, "-", label="straight-line fit")
    axis.plot(mass, theory, "k--", label="linear theory (SPEC §8.9)")
    axis.set_xlabel("M_D [Msun]")
    axis.set_ylabel("da/dt [AU/yr]")
    axis.legend()
    report.figure(figure, "disk_mass", "Migration rate against disk mass, with the fitted line")


def study_planet_mass(report: Report, runs: list[RunData]) -> None:
    for data in runs:
        hold_run(report, data, check_pull=True)
    frame = pd.DataFrame(
        {
            "disk": [disk_mass(d.run) for d in runs],
            "planet": [d.run.planets[0].mass_mjup for d in runs],
            "migration": [d.summary["migration_rate_au_per_yr"] for d in runs],
            "accretion": [d.summary["accretion_rate_msun_per_yr"] for d in runs],
            "theory": [linear_theory(d) for d in runs],
            "thermal_masses": [thermal_masses(d) for d in runs],
        }
    )
    figure, (left, middle, right) = plt.subplots(1, 3, figsize=(15, 4))
    for disk, group in frame.groupby("disk"):
        means = group.groupby("planet")[["migration", "accretion", "theory", "thermal_masses"]]
        means = means.mean()
        planet = means.index.to_numpy(dtype=float)
        left.plot(planet, means["migration"], "o-", label=f"M_D = {disk:g}")
        middle.plot(planet, means["migration"] / means["theory"], "o-", label=f"M_D = {disk:g}")
        right.plot(planet, means["accretion"], "o-", label=f"M_D = {disk:g}")
        for mass, row in means.iterrows():
            report.number(
                f"M_D = {disk:g}, M_p = {mass:g} M_Jup: da/dt over linear theory",
                row["migration"] / row["theory"],
                "",
                f"mean over seeds, {row['migration']:.3g} against {row['theory']:.3g} AU/yr "
                f"(Tanaka et al. 2002 eq. 70, SPEC §8.9); q/h³ = {row['thermal_masses']:.2g} "
                "(linear theory needs q/h³ ≪ 1; a gap slows the planet)",
            )
        if too_few_for_a_line(report, planet, f"planet masses at M_D = {disk:g}"):
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            logs = np.log(means["accretion"].to_numpy())
        exponent = fit_line(np.log(planet), logs) if np.isfinite(logs).all() else None
        report.check(
            f"M_D = {disk:g}: exponent k of Ṁ_p ∝ M_p^k",
            exponent.slope if exponent else math.nan,
            *ACCRETION_EXPONENT,
            "",
            "accretion grows with the planet's mass, from Hill-limited (k = 2/3) to Bondi "
            "(k = 2) accretion (e.g. D'Angelo & Lubow 2008); NaN when a mean rate is ≤ 0",
        )
        if exponent:
            report.number(f"M_D = {disk:g}: its bootstrap error", exponent.slope_error)
        migration = fit_line(planet, means["migration"].to_numpy())
        report.number(
            f"M_D = {disk:g}: slope d(da/dt)/dM_p",
            migration.slope,
            "AU/yr/M_Jup",
            f"± {migration.slope_error:.2g} (bootstrap), intercept {migration.intercept:.3g} ± "
            f"{migration.intercept_error:.2g} AU/yr: type I gives da/dt ∝ M_p, a gap slows it",
        )
    labels = ("da/dt [AU/yr]", "da/dt / linear theory", "dM_p/dt [Msun/yr]")
    for axis, label in zip((left, middle, right), labels, strict=True):
        axis.set_xscale("log")
        axis.set_xlabel("M_p [M_Jup]")
        axis.set_ylabel(label)
        axis.legend()
    report.figure(figure, "planet_mass", "Rates against planet mass, mean over seeds")


def linear_theory(data: RunData) -> float:
    """The run's linear-theory migration rate (AU/yr, SPEC §8.9), NaN without one."""
    theory = data.summary.get("linear_theory_migration_rate_au_per_yr")
    return math.nan if theory is None else float(theory)


def thermal_masses(data: RunData) -> float:
    """The planet's mass in thermal masses, q/h³ (h = H/R at the planet, from the
    summary's linear theory): ≪ 1 is linear, ≳ 1 opens a gap (Lin & Papaloizou 1993)."""
    h = data.summary.get("linear_theory_aspect_ratio")
    if h is None:
        return math.nan
    q = units.mjup_to_msun(data.run.planets[0].mass_mjup) / data.run.star.mass_msun
    return q / float(h) ** 3


def study_seeds(report: Report, runs: list[RunData]) -> None:
    for data in runs:
        hold_run(report, data, check_pull=True)
    seed_scatter(report, runs, full=True)
    history_figure(report, runs, "seeds", f"{len(runs)} seeds at 2e4: a, M_p and the budget rate")


def study_physics_modes(report: Report, runs: list[RunData]) -> None:
    rates = {}
    for data in runs:
        hold_run(report, data, check_pull=True)
        s, physics = data.summary, data.run.physics
        case = "2d" if physics.two_d else "standard"
        hold_theory(
            report,
            f"{data.name}: migration rate against theory",
            s["migration_rate_au_per_yr"],
            s["linear_theory_migration_rate_au_per_yr"],
            case,
        )
        rates[(physics.two_d, physics.self_gravity)] = s["migration_rate_au_per_yr"]
    for two_d in (False, True):
        if (two_d, False) in rates and (two_d, True) in rates:
            report.number(
                f"{'2D' if two_d else '3D'}: da/dt with self-gravity over without",
                rates[(two_d, True)] / rates[(two_d, False)],
                "",
                "one seed each, and the disk's gravity shifts the Lindblad "
                "resonances by O(1/Q) (Baruteau & Masset 2008), below the seed scatter at 2e4",
            )
    if (True, True) in rates and (False, True) in rates:
        report.number(
            "2D over 3D, with self-gravity",
            rates[(True, True)] / rates[(False, True)],
            "",
            "held through each run's own theory band above",
        )
    history_figure(report, runs, "physics_modes", "2D/3D and self-gravity off/on at 2e4")


def fragmentation_threshold(q_values: np.ndarray, fragmented: np.ndarray) -> float:
    """The Q between the largest that fragmented and the smallest stable one
    above it (their midpoint); NaN unless the runs bracket it with every run
    below fragmenting and every run above stable."""
    order = np.argsort(q_values)
    q, broke = np.asarray(q_values, dtype=float)[order], np.asarray(fragmented, dtype=bool)[order]
    if not broke.any() or broke.all():
        return math.nan
    last = int(np.flatnonzero(broke)[-1])
    if not broke[: last + 1].all() or broke[last + 1 :].any():
        return math.nan
    return 0.5 * (q[last] + q[last + 1])


def study_fragmentation(report: Report, runs: list[RunData], full: bool = True) -> None:
    """Clumps against the disk's minimum Toomre Q, from each planet-free run's
    analysis (summary.json: its clumps, SPEC §8.6): the count in the last
    snapshot, when the first formed, and the Q below which the disk breaks up
    (a check at the full size; the small runs are far shorter than an orbit at
    R_out, too short to fragment)."""
    q_values, counts, first_times = [], [], []
    for data in runs:
        s, q = data.summary, data.run.initial_conditions.toomre_q_min
        q_values.append(q)
        counts.append(s["clumps"])
        first = s["first_clump_time_years"]
        first_times.append(math.nan if first is None else first)
        report.number(
            f"{data.name}: bound clumps at t = {s['time_years'][1]:.0f} yr",
            s["clumps"],
            "",
            f"SPEC §8.6, peak density above {s['clump_density_msun_per_au3']:.3g} Msun/AU³ "
            f"({s['clump_density_kind']}), ≥ 10 members; {s['clumps_formed']} formed in the run",
        )
        number_or_note(
            report,
            f"{data.name}: first clump formed",
            first_times[-1],
            "yr",
            "the first snapshot holding a bound clump",
            "none formed",
        )
        number_or_note(
            report,
            f"{data.name}: minimum Toomre Q of the initial disk",
            math.nan if s["toomre_q_min_initial"] is None else s["toomre_q_min_initial"],
            "",
            f"measured in rings (SPEC §8.4); the run file's Q_min (at R_out) is {q:g}",
            "no ring holds gas",
        )
    q, n = np.array(q_values, dtype=float), np.array(counts)
    threshold = fragmentation_threshold(q, n > 0)
    label = "fragmentation threshold Q_min"
    if full:
        report.check(
            label,
            threshold,
            *FRAGMENTATION_Q,
            "",
            "between Toomre's Q = 1 (axisymmetric collapse) and ≈ 1.7, above which a local "
            "isothermal disk grows no non-axisymmetric mode (Durisen et al. 2007; Mayer et al. "
            "2004: fragmentation below ≈ 1.4); NaN when the runs do not bracket one threshold",
        )
    else:
        period = runs[0].run.disk.r_out_au ** 1.5 / math.sqrt(runs[0].run.star.mass_msun)
        short = (
            f"{runs[0].run.t_end_years:g} yr is {runs[0].run.t_end_years / period:.2g} of an "
            f"orbit at R_out ({period:.0f} yr): too short to fragment"
        )
        number_or_note(report, label, threshold, "", short, f"none bracketed ({short})")
    order = np.argsort(q)
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.0))
    top.plot(q[order], n[order], "o-")
    top.set_ylabel("bound clumps in the last snapshot")
    bottom.plot(q[order], np.array(first_times)[order], "o-")
    bottom.set_ylabel("first clump formed [yr]")
    bottom.set_xlabel("Q_min (at R_out)")
    report.figure(figure, "fragmentation", "Clumps against the disk's minimum Toomre Q")


#: Relative departure of a fixed orbit's a allowed over a run: round-off (SPEC §8.11).
FIXED_ORBIT_ROUND_OFF = 1e-10
#: Orbits at the planet's initial a after which the torque is averaged: the wake of
#: a planet started in an unperturbed disk is set up within a few orbits.
SETTLING_ORBITS = 3.0


def torque_series(data: RunData) -> pd.DataFrame:
    """The torques on planet 0 (Msun AU² yr⁻²) against time: those written during
    the run (analysis/torque_planet0.csv) when it wrote them, else the history's,
    one row per snapshot."""
    path = data.directory / "analysis" / "torque_planet0.csv"
    return pd.read_csv(path) if path.is_file() else data.history


def settled_mean(
    series: pd.DataFrame, column: str, start_years: float, period_years: float
) -> tuple[float, float]:
    """(mean, standard error) of a torque column after ``start_years``: the error
    from the scatter of its means over whole orbits (successive rows are
    correlated over about an orbit, so the rows' own scatter would understate it)."""
    after = series[series["time_years"] >= start_years]
    if after.empty:
        return math.nan, math.nan
    orbit = np.floor((after["time_years"] - start_years) / period_years).astype(int)
    whole = orbit < math.floor((after["time_years"].max() - start_years) / period_years)
    means = after[whole].groupby(orbit[whole])[column].mean()
    if len(means) < 2:
        return float(after[column].mean()), math.nan
    return float(after[column].mean()), float(means.std(ddof=1) / math.sqrt(len(means)))


def implied_rate(
    history: pd.DataFrame, start_years: float, torque: float, star_mass_msun: float
) -> float:
    """da/dt (AU/yr) that a torque (Msun AU² yr⁻²) gives the planet of the
    history's rows after ``start_years`` at their mean a, e and mass."""
    after = history[history["time_years"] >= start_years]
    return float(
        dadt_torque(
            after["a_au"].mean(),
            after["e"].mean(),
            units.mjup_to_msun(after["mass_mjup"].mean()),
            star_mass_msun,
            torque,
        )
    )


#: Exclusion radii, in r_H, of the fixed planet's torque by distance from it.
EXCLUSION_FRACTIONS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0)


def torque_by_exclusion(data: RunData, start_years: float) -> list[tuple[float, float, float]]:
    """(f, mean, standard error over snapshots) of the torque of the gas beyond
    f r_H on planet 0, over the snapshots from ``start_years`` on (Msun AU² yr⁻²)."""
    snapshots = [Snapshot.load(p) for p in sorted((data.directory / "snapshots").glob("*.h5"))]
    settled = [s for s in snapshots if s.time_years >= start_years]
    if not settled:
        return []
    rows = []
    for fraction in EXCLUSION_FRACTIONS:
        values = np.array(
            [planet_torques(s, hill_fraction=fraction).total_excl_hill for s in settled]
        )
        error = values.std(ddof=1) / math.sqrt(len(values)) if len(values) > 1 else math.nan
        rows.append((fraction, float(values.mean()), float(error)))
    return rows


def plus_minus(error: float) -> str:
    """A settled mean's standard error as the report prints it."""
    return f"± {error:.2g}" if math.isfinite(error) else "no error: under two whole orbits"


def study_fixed_orbit(report: Report, runs: list[RunData], full: bool = True) -> None:
    """The standard planet held on its initial orbit (SPEC §8.11) and free: the
    held orbit to round-off (at every size), the torque's signs on the steady
    orbit and the rate that torque implies against linear theory (checks at the
    full size; at the small sizes, far shorter than the wake takes to settle,
    information over the run's second half), and the two torques compared over
    the same window (information: one seed each)."""
    fixed = [d for d in runs if d.run.planets[0].fixed_orbit]
    free = [d for d in runs if not d.run.planets[0].fixed_orbit]
    unit = "Msun AU² yr⁻²"
    first = runs[0].run
    a0 = first.planets[0].semi_major_axis_au
    period = planet_period_years(first)
    start = SETTLING_ORBITS * period if full else first.t_end_years / 2
    every = first.output.torque_every_years
    source = (
        f"written every {every:g} yr during the run"
        if every
        else f"of the snapshots, every {first.output.snapshot_every_years:g} yr"
    )
    report.text(
        f"Torques averaged from t = {start:.1f} yr ({start / period:.2g} orbits at {a0:g} AU) to "
        f"the end, {source}; standard errors from the scatter of the means over whole orbits."
    )
    settled: dict[str, dict[str, tuple[float, float]]] = {}
    for data in runs:
        kind = "fixed" if data.run.planets[0].fixed_orbit else "free"
        series = torque_series(data)
        settled[kind] = {
            column: settled_mean(series, column, start, period)
            for column in ("torque_total_excl_hill", "torque_inner", "torque_outer")
        }
    for column, (mean, error) in settled.get("free", {}).items():
        report.number(f"free planet: {column}, settled mean", mean, unit, plus_minus(error))
    for data in fixed:
        report.check(
            f"{data.name}: largest |a − a0|/a0",
            float(np.abs(data.history["a_au"] / a0 - 1.0).max()),
            0.0,
            FIXED_ORBIT_ROUND_OFF,
            "",
            "a fixed orbit keeps its initial circular orbit about the star (SPEC §8.11): round-off",
        )
        for column, label, (low, high) in (
            ("torque_total_excl_hill", "net Γ outside r_H", (-math.inf, 0.0)),
            ("torque_outer", "Γ of the outer disk", (-math.inf, 0.0)),
            ("torque_inner", "Γ of the inner disk", (0.0, math.inf)),
        ):
            mean, error = settled["fixed"][column]
            label = f"fixed planet: {label}, settled mean ({plus_minus(error)})"
            if full:
                report.check(label, mean, low, high, unit, TORQUE_SIGN_WHY)
            else:
                report.number(label, mean, unit, "a short run's sign")
        h = data.history
        rate = h.loc[h["time_years"] >= start, "dadt_torque"]
        for fraction, mean, error in torque_by_exclusion(data, start):
            report.number(
                f"fixed planet: Γ of the gas beyond {fraction:g} r_H, snapshots' mean",
                mean,
                unit,
                f"{plus_minus(error)} over the snapshots: where near the planet the torque "
                "comes from (within r_H the bound envelope's gas, which moves with the planet)",
            )
        label = "fixed planet: da/dt that its Γ outside r_H implies, settled mean"
        theory = data.summary["linear_theory_migration_rate_au_per_yr"]
        if full:
            hold_theory(report, f"{label}, against theory", float(rate.mean()), theory, "standard")
        else:
            report.number(label, float(rate.mean()), "AU/yr", f"linear theory {theory:.3g}")
        report.number(
            "fixed planet: da/dt that Γ + Γ_ind + Γ_env + J̇_acc would give, settled mean",
            float(h.loc[h["time_years"] >= start, "dadt_budget"].mean()),
            "AU/yr",
            "the gas the held planet captures brings its angular momentum too (SPEC §8.10)",
        )
        whole = h.assign(
            torque_on_envelope=h["torque_total_excl_hill"]
            + h["torque_indirect"]
            + h["torque_envelope"]
        )
        mean, error = settled_mean(whole, "torque_on_envelope", start, period)
        report.number(
            "fixed planet: Γ + Γ_ind + Γ_env, the torque on the planet with its envelope, "
            "settled mean",
            mean,
            unit,
            f"{plus_minus(error)}; the da/dt it implies at fixed mass: "
            f"{implied_rate(whole, start, mean, data.star_mass_msun):.3g} AU/yr",
        )
    for data in free:
        s = data.summary
        report.number(
            f"{data.name}: fitted da/dt",
            s["migration_rate_au_per_yr"],
            "AU/yr",
            f"± {s['migration_rate_error_au_per_yr']:.2g}, over {s['fit_window_years'][0]:.0f}–"
            f"{s['fit_window_years'][1]:.0f} yr; linear theory "
            f"{s['linear_theory_migration_rate_au_per_yr']:.3g}",
        )
    if "fixed" in settled and "free" in settled:
        (held, held_error), (moving, moving_error) = (
            settled[kind]["torque_total_excl_hill"] for kind in ("fixed", "free")
        )
        number_or_note(
            report,
            "net Γ outside r_H: (fixed − free)/σ",
            (held - moving) / math.hypot(held_error, moving_error),
            "",
            f"fixed over free {held / moving:.3g}; a migration this slow (a few % of a in the "
            "run) changes the Lindblad torque little, so a difference is the corotation torque's "
            "response to migration (Paardekooper 2014) or seed noise: one seed each",
            f"no error to compare with (fixed over free {held / moving:.3g})",
        )
    figure, axes = plt.subplots(3, 1, sharex=True, figsize=(6.4, 7.6))
    for data in runs:
        kind = "fixed" if data.run.planets[0].fixed_orbit else "free"
        series = torque_series(data)
        for axis, column in zip(
            axes, ("torque_total_excl_hill", "torque_inner", "torque_outer"), strict=True
        ):
            axis.plot(series["time_years"], series[column], lw=0.8, label=kind)
            axis.set_ylabel(f"{column}\n[Msun AU² yr⁻²]", fontsize=8)
    for axis in axes:
        axis.axvspan(start, first.t_end_years, color="0.9", zorder=0)
        axis.axhline(0.0, color="k", lw=0.5)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t [yr] (shaded: the settled window)")
    report.figure(figure, "fixed_orbit", "The disk's torques on the fixed and the free planet")


#: Snapshot strides of the budget-against-spacing study: every snapshot, every 2nd, 4th.
BUDGET_STRIDES = (1, 2, 4)


def budget_by_spacing(data: RunData) -> list[tuple[float, float, float]]:
    """(spacing [yr], budget da/dt, its standard error [AU/yr]) over the fit window,
    from every k-th snapshot for each k of BUDGET_STRIDES (errors as budget_pull's)."""
    low, high = data.summary["fit_window_years"]
    period = planet_period_years(data.run)
    rows = []
    for every in BUDGET_STRIDES:
        h = data.history if every == 1 else analysis.planet_history(data.directory, every=every)
        t = h["time_years"]
        inside = h[(t >= low) & (t <= high) & np.isfinite(h["dadt_budget"])]
        if len(inside) < 2:
            continue
        mean, error = settled_mean(inside, "dadt_budget", low, period)
        rows.append((float(inside["time_years"].diff().median()), mean, error))
    return rows


def study_budget_cadence(report: Report, runs: list[RunData]) -> None:
    """The budget at the base step of each run and from every 2nd and 4th snapshot.
    J̇_acc takes a joining particle's angular momentum at the snapshot before it
    joins, so its error is of first order in the spacing: halving the base step
    (and the snapshot spacing with it) shows whether the budget's deficit is that."""
    figure, axis = plt.subplots(figsize=(6.4, 4.0))
    for data in runs:
        hold_run(report, data, check_pull=True)
        fitted = data.summary["migration_rate_au_per_yr"]
        rows = budget_by_spacing(data)
        for spacing, mean, error in rows:
            report.number(
                f"{data.name}: budget da/dt from snapshots {spacing:.3g} yr apart",
                mean,
                "AU/yr",
                f"± {error:.2g} (whole-orbit means); fitted da/dt {fitted:.3g}",
            )
        if len(rows) >= 2:
            report.number(
                f"{data.name}: budget da/dt extrapolated to no spacing, 2B(Δ) − B(2Δ)",
                2.0 * rows[0][1] - rows[1][1],
                "AU/yr",
                "the first-order error of J̇_acc removed, if first order it is",
            )
        if not rows:
            continue
        spacing, mean, error = (np.array(column) for column in zip(*rows, strict=True))
        drawn = axis.errorbar(spacing, mean, error, fmt="o-", capsize=3, label=data.name)
        axis.axhline(fitted, ls="--", lw=0.8, color=drawn.lines[0].get_color())
    axis.set_xlabel("spacing of the snapshots the budget is taken from [yr]")
    axis.set_ylabel("da/dt from Γ + Γ_ind + Γ_env + J̇_acc [AU/yr]\n(dashed: fitted da/dt)")
    axis.legend(fontsize=7)
    report.figure(figure, "budget_cadence", "The budget's da/dt against the snapshot spacing")


STUDY_FUNCTIONS: dict[str, Callable[[Report, list[RunData]], None]] = {
    "standard": study_standard,
    "long": study_long,
    "resolution": study_resolution,
    "disk_mass": study_disk_mass,
    "planet_mass": study_planet_mass,
    "seeds": study_seeds,
    "physics_modes": study_physics_modes,
    "fragmentation": study_fragmentation,
    "fixed_orbit": study_fixed_orbit,
    "budget_cadence": study_budget_cadence,
}


# --- Reading the suites (full) and running the small cases (tiny, quick) ------------------


def read_suite_table(directory: Path) -> pd.DataFrame | None:
    """A suite's table (table.parquet, else table.csv), or None when it has none."""
    for name, reader in (("table.parquet", pd.read_parquet), ("table.csv", pd.read_csv)):
        if (directory / name).is_file():
            return reader(directory / name)
    return None


def full_study(report: Report, study: str, suites: Path, full: bool = True) -> None:
    """One study from its finished suite (``suites``/STEM.toml; at the small sizes
    the small form ``small_suite`` wrote): every run complete, then its checks."""
    stem, title = STUDIES[study]
    path = suites / f"{stem}.toml"
    suite = load_suite(path)
    report.text(f"## {title}")
    table = read_suite_table(suite.directory)
    command = f"protodisk sweep {path}"
    if table is None:
        report.text(f"No table in {suite.directory}: the suite has not been run (`{command}`).")
        table = pd.DataFrame({"name": [], "status": []})
    status = dict(zip(table["name"], table["status"], strict=True))
    done = [r for r in suite.runs if status.get(r.name) in COMPLETE]
    report.check(
        f"{study}: runs complete, of {len(suite.runs)}",
        len(done) / len(suite.runs),
        1.0,
        1.0,
        "",
        f"every run of the suite reaches its end for the study to mean anything ({command})",
    )
    if not done:
        return
    report.text(f"Suite {path.name}: {len(done)} runs read from {suite.directory}.")
    copied = table.get("reused_from", pd.Series(None, index=table.index)).notna()
    reused = table[table["name"].isin([r.name for r in done]) & copied]
    if len(reused):
        sources = (Path(row["reused_from"]) for _, row in reused.iterrows())
        copies = "; ".join(
            f"{name} from {Path(*source.parts[-3:])}"  # SUITE/runs/RUN
            for name, source in zip(reused["name"], sources, strict=True)
        )
        report.text(
            f"{len(reused)} of them copied from another suite's run made from the same run "
            f"file (the suite's `reuse`; same inputs and seed, same bits): {copies}."
        )
    runs = [load_run(r.name, r.run, r.run_dir) for r in done]
    if full:
        report.text(run_costs(runs))
    if full:
        STUDY_FUNCTIONS[study](report, runs)
    else:
        SMALL_FUNCTIONS[study](report, runs, full=False)


def run_costs(runs: list[RunData]) -> str:
    """What each run cost: the engine's wall time summed over its base steps
    (diagnostics.csv, whatever the sessions it ran in) and its updates per second."""
    parts = []
    for data in runs:
        diagnostics = pd.read_csv(data.directory / "diagnostics.csv")
        wall = float(diagnostics["wall_s"].sum())
        rate = float(diagnostics["updates"].sum()) / wall
        parts.append(
            f"{data.name}: {wall / 60:.0f} min for {data.summary['time_years'][1]:.0f} yr "
            f"({rate:.3g} updates/s)"
        )
    return "Engine wall time of each run (diagnostics.csv): " + "; ".join(parts) + "."


def one_per_n(runs: list[SuiteRun]) -> list[SuiteRun]:
    """The first run (seed) at each number of particles."""
    firsts: dict[int, SuiteRun] = {}
    for r in runs:
        firsts.setdefault(r.run.initial_conditions.n_particles, r)
    return list(firsts.values())


def the_ends(runs: list[SuiteRun]) -> list[SuiteRun]:
    """The first and the last run."""
    return [runs[0], runs[-1]]


def every_run(runs: list[SuiteRun]) -> list[SuiteRun]:
    return runs


#: The small forms of two studies, made from their suite files (the one source of
#: their ladders of N, seeds and Q): per size, the factor on each run's N, the end
#: time (yr) and which of the suite's runs are made.
SMALL_SUITES: dict[str, dict[str, tuple[float, float, Callable]]] = {
    "resolution": {"tiny": (1 / 40, 5.1, one_per_n), "quick": (1 / 10, 25.5, every_run)},
    "fragmentation": {"tiny": (1 / 20, 5.1, the_ends), "quick": (1 / 10, 25.5, every_run)},
    "fixed_orbit": {"tiny": (1 / 10, 5.1, every_run), "quick": (1 / 4, 25.5, every_run)},
}
#: The studies with a small form, and the function each small form's runs go to.
SMALL_FUNCTIONS = {
    "resolution": study_resolution,
    "fragmentation": study_fragmentation,
    "fixed_orbit": study_fixed_orbit,
}
SMALL_STUDIES = ("standard", *SMALL_SUITES)


def small_suite(study: str, size: str, source: Path, folder: Path) -> Path:
    """Writes the small form of a study's suite (source/STEM.toml) to folder/STEM.toml:
    the chosen runs of the suite, zipped, each with its N scaled and the size's
    end time; returns its path."""
    stem, _title = STUDIES[study]
    suite = load_suite(source / f"{stem}.toml")
    scale, t_end, choose = SMALL_SUITES[study][size]
    chosen = choose(suite.runs)
    axes = {axis: [r.parameters[axis] for r in chosen] for axis in suite.axes}
    axes["initial_conditions.n_particles"] = [
        round(r.run.initial_conditions.n_particles * scale) for r in chosen
    ]
    axes["t_end_years"] = [t_end] * len(chosen)
    base = (suite.path.parent / suite.spec.base).resolve()
    lines = [f"name = {json.dumps(suite.spec.name)}", f"base = {json.dumps(str(base))}"]
    lines += ['combine = "zip"', "[axes]"]
    lines += [f"{json.dumps(axis)} = {json.dumps(values)}" for axis, values in axes.items()]
    path = folder / f"{stem}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def small_runs(
    size: str, folder: Path, threads: int | None, seeds: list[int] | None = None
) -> list[RunData]:
    """The standard case at the tiny or quick size, one run per seed (by default
    the size's seeds), made here in ``folder``."""
    n, t_end, default_seeds = SIZES[size]
    runs = []
    for seed in seeds or default_seeds:
        data = {"initial_conditions": {"n_particles": n, "seed": seed}, "t_end_years": t_end}
        run_file = RunFile.model_validate(data)
        directory = folder / f"seed-{seed}"
        sim = Run.start(
            ic.from_run_file(run_file),
            run_file.simulation_config(),
            run_dir=directory,
            threads=threads,
        )
        sim.run(t_end, progress=False)
        analyze_run(directory)
        runs.append(load_run(f"N = {n}, seed {seed}", run_file, directory))
    return runs


def small_standard(report: Report, size: str, folder: Path, threads: int | None) -> None:
    """The standard case at a small size, run here, held to what holds at any resolution."""
    n, t_end, seeds = SIZES[size]
    report.text("## The standard case")
    report.text(
        f"The standard case at N = {n} for {t_end:g} yr ({orbits_at_planet(t_end):.2f} "
        f"orbits at 5.2 AU), seeds {seeds}, run here."
    )
    runs = small_runs(size, folder, threads)
    for data in runs:
        hold_run(report, data, check_pull=False)
    seed_scatter(report, runs, full=False)
    torque_signs(report, runs, checked=size == "quick")
    history_figure(
        report, runs, "small", f"The standard case at N = {n}: a, M_p and the budget rate"
    )


def main(argv: list[str] | None = None) -> Report:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--study", choices=STUDIES, nargs="+")
    pre.add_argument("--suites", type=Path, default=SUITES, help="folder of the suite files")
    known, rest = pre.parse_known_args(argv)
    args = arguments(__doc__.splitlines()[0], rest)
    # The full studies' report has its own name, so that the quick one committed
    # beside it is not overwritten by a report of whichever studies have finished;
    # a report of chosen studies names them, so that it overwrites neither.
    name = "studies_full" if args.size == "full" else "studies"
    if known.study:
        name += "_" + "_".join(known.study)
    report = Report(name, "Why the planet migrates: the studies of issue 29", args.size, args.out)
    if args.size == "full":
        for study in known.study or STUDIES:
            full_study(report, study, known.suites)
    else:
        report.text(
            f"The small ({args.size}) forms of the studies, run here: the standard case, "
            "and the resolution and fragmentation suites with fewer particles and a short end "
            "time; each held to what holds at any resolution. The studies themselves need the "
            "full size (finished suites, docs/validation.md)."
        )
        with tempfile.TemporaryDirectory() as folder:
            for study in known.study or SMALL_STUDIES:
                place = Path(folder) / study
                place.mkdir()
                if study == "standard":
                    small_standard(report, args.size, place, args.threads)
                elif study in SMALL_SUITES:
                    suite = small_suite(study, args.size, known.suites, place)
                    run_suite(suite, workers=2, threads_per_run=1, progress=False)
                    full_study(report, study, place, full=False)
                else:
                    report.text(f"## {STUDIES[study][1]}")
                    report.text(f"No small form: `--study {study}` needs `--size full`.")
    chosen = f" --study {' '.join(known.study)}" if known.study else ""
    report.write(f"python validation/studies.py{chosen}")
    return report


if __name__ == "__main__":
    run(main)
