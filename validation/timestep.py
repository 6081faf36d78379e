"""The time-step study of SPEC §6 (issue 30): what the acceleration
criterion's η costs and what it changes.

At the full size it reads the finished suite examples/suites/timestep_eta.toml
(the standard case at 2e4 particles for 50 yr, seed 1, η = 0.1, 0.2, 0.25,
0.3) and reports, per η, the particle-updates per base step (the cost: wall
times on a shared machine are noisy, updates are not), the migration and
accretion rates against those at η = 0.1 and the drift of the angular
momentum (conserved through accretion, SPEC §8.10). Two measurements are made
here at every size: which criterion set each particle's rung, as a histogram
per rung (two base steps from the run's middle snapshot at the full size,
from the initial disk otherwise), and the energy error of an adiabatic,
planet-free disk (total energy is conserved only there: isothermal gas and
accretion both exchange energy with the outside).

    protodisk sweep examples/suites/timestep_eta.toml --workers 2
    python validation/timestep.py [--size tiny|quick|full] [--suites DIR]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
from common import Report, arguments, plt, run
from matplotlib.ticker import MaxNLocator

from protodisk import Snapshot, ic
from protodisk.config import SimulationConfig
from protodisk.simulation import TIMESTEP_CRITERIA, Simulation
from protodisk.suite import Suite, load_suite, run_is_complete

#: The suite files of the full studies.
SUITES = Path(__file__).resolve().parent.parent / "examples" / "suites"
#: The suite of the full study.
SUITE = "timestep_eta"
#: η of the reference runs (SPEC §6).
REFERENCE_ETA = 0.1
#: η of the control: one part in a thousand from the reference, which moves a
#: few particles to another rung and measures the chaotic scatter that any
#: change to the integration brings, however small.
CONTROL_ETA = 0.1001
#: The issue's tolerance on the rates: 3 % of the reference, or the combined
#: bootstrap errors where those are larger.
RATE_TOLERANCE = 0.03
#: Allowed growth of a conservation error over the reference's: a factor of 2
#: (errors of a chaotic many-body system scatter by tens of per cent between
#: runs that differ in round-off only).
ERROR_GROWTH = 2.0
#: Tiny, quick: η values and the gas particles of the histogram and energy runs.
SIZES = {"tiny": ([0.1, 0.3], 1500, 2), "quick": ([0.1, 0.2, 0.3], 5000, 4)}
#: Full size: the histogram and energy runs.
FULL = ([0.1, 0.15, 0.2, 0.25, 0.3], 10_000, 6)


def shown(path: Path) -> str:
    """``path`` relative to the repository when inside it (reports name no home folders)."""
    root, full = SUITES.parent.parent, path.resolve()
    return str(full.relative_to(root)) if full.is_relative_to(root) else str(path)


def criteria_histogram(
    snapshot: Snapshot, config: SimulationConfig, steps: int, threads: int | None
) -> tuple[np.ndarray, int]:
    """Rung assignments by criterion (rows, TIMESTEP_CRITERIA) and rung (columns)
    over ``steps`` base steps from ``snapshot``, and the updates they took."""
    sim = Simulation(snapshot, config, threads=threads)
    counts, updates = 0, 0
    for _ in range(steps):
        d = sim.step()
        counts = counts + np.array([d.rung_criteria[c] for c in TIMESTEP_CRITERIA])
        updates += int(d.profile["updates"])
    return counts, updates


def histogram_table(counts: np.ndarray) -> list[str]:
    """A markdown table of the histogram: a row per occupied rung, a column per criterion."""
    used = [c for c, row in enumerate(counts) if row.any()]
    header = "| rung | " + " | ".join(TIMESTEP_CRITERIA[c] for c in used) + " | share |"
    lines = [header, "|" + "---|" * (len(used) + 2)]
    total = counts.sum()
    for rung in range(counts.shape[1]):
        column = counts[:, rung]
        if column.any():
            cells = " | ".join(str(int(column[c])) for c in used)
            lines.append(f"| {rung} | {cells} | {100 * column.sum() / total:.1f} % |")
    return lines


def histogram_figure(report: Report, histograms: dict[float, np.ndarray], caption: str) -> None:
    """Stacked bars per rung, a panel per η."""
    figure, axes = plt.subplots(
        1, len(histograms), figsize=(3.6 * len(histograms), 3.2), sharey=True
    )
    for ax, (eta, counts) in zip(np.atleast_1d(axes), histograms.items(), strict=True):
        total = counts.sum()
        bottom = np.zeros(counts.shape[1])
        for c, name in enumerate(TIMESTEP_CRITERIA):
            if counts[c].any():
                share = counts[c] / total
                ax.bar(np.arange(counts.shape[1]), share, bottom=bottom, label=name)
                bottom += share
        ax.set_title(f"η = {eta:g}")
        ax.set_xlabel("rung")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    np.atleast_1d(axes)[0].set_ylabel("share of rung assignments")
    np.atleast_1d(axes)[-1].legend(fontsize=7)
    report.figure(figure, "criteria", caption)


def energy_error(eta: float, n: int, steps: int, threads: int | None) -> tuple[float, float]:
    """Largest |E − E_1|/|E_1| and |L_z − L_z1|/|L_z1| over ``steps`` base steps of
    an adiabatic, planet-free standard disk (no cooling: both are conserved),
    E_1 and L_z1 after the first base step (the engine reports totals at the
    end of a base step)."""
    snapshot = ic.disk(ic.Star(), ic.Disk(), [], n_particles=n, seed=1)
    config = SimulationConfig.model_validate(
        {"physics": {"eos": "adiabatic"}, "numerics": {"eta_accel": eta}}
    )
    sim = Simulation(snapshot, config, threads=threads)
    energies, momenta = [], []
    for _ in range(steps):
        d = sim.step()
        energies.append(d.total_energy)
        momenta.append(d.angular_momentum[2])
    e0, l0 = energies[0], momenta[0]
    return (
        float(np.max(np.abs(np.array(energies) - e0)) / abs(e0)),
        float(np.max(np.abs(np.array(momenta) - l0)) / abs(l0)),
    )


def suite_runs(suite: Suite) -> pd.DataFrame:
    """Per complete run of the suite: η, cost, rates with errors, angular-momentum drift."""
    rows = []
    for member in suite.runs:
        if not run_is_complete(member.run_dir, member.run.t_end_years):
            continue
        summary = json.loads((member.run_dir / "analysis" / "summary.json").read_text())
        diagnostics = pd.read_csv(member.run_dir / "diagnostics.csv")
        lz = diagnostics["angular_momentum_z"].to_numpy()
        rows.append(
            {
                "eta": member.run.numerics.eta_accel,
                "run_dir": member.run_dir,
                "updates_per_base_step": diagnostics["updates"].mean(),
                "wall_s": diagnostics["wall_s"].sum(),
                "dadt": summary["migration_rate_au_per_yr"],
                "dadt_error": summary["migration_rate_error_au_per_yr"],
                "mdot": summary["accretion_rate_msun_per_yr"],
                "mdot_error": summary["accretion_rate_error_msun_per_yr"],
                "lz_drift": float(np.max(np.abs(lz - lz[0])) / abs(lz[0])),
            }
        )
    return pd.DataFrame(rows).sort_values("eta").reset_index(drop=True)


def hold_rates(report: Report, runs: pd.DataFrame) -> None:
    """The rates and the angular-momentum drift of every η against the reference's."""
    reference = runs[runs["eta"] == REFERENCE_ETA]
    if reference.empty:
        report.text(f"No run at the reference η = {REFERENCE_ETA:g}: nothing to compare.")
        return
    ref = reference.iloc[0]
    lines = [
        "| η | updates / base step | cost vs η = 0.1 | da/dt (AU/yr) | Ṁ_p (Msun/yr) | "
        "max ΔL_z/L_z | wall (s, shared machine) |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, r in runs.iterrows():
        lines.append(
            f"| {r['eta']:g} | {r['updates_per_base_step']:.4g} | "
            f"{r['updates_per_base_step'] / ref['updates_per_base_step']:.3f} | "
            f"{r['dadt']:.4g} ± {r['dadt_error']:.2g} | {r['mdot']:.4g} ± {r['mdot_error']:.2g} | "
            f"{r['lz_drift']:.2g} | {r['wall_s']:.0f} |"
        )
    report.text("\n".join(lines))
    report.text(
        f"The control η = {CONTROL_ETA:g} differs from the reference by one part in a "
        "thousand: what separates its rates from the reference's is the chaotic scatter of "
        "single runs, which the bootstrap errors of a fit to one run do not contain."
    )
    for _, r in runs[runs["eta"] != REFERENCE_ETA].iterrows():
        control = " (the control)" if r["eta"] == CONTROL_ETA else ""
        for rate, label, unit in (
            ("dadt", "migration rate", "AU/yr"),
            ("mdot", "accretion rate", "Msun/yr"),
        ):
            combined = math.hypot(ref[f"{rate}_error"], r[f"{rate}_error"])
            band = max(RATE_TOLERANCE * abs(ref[rate]), combined)
            report.check(
                f"η = {r['eta']:g}{control}: {label} less that at η = {REFERENCE_ETA:g}",
                r[rate] - ref[rate],
                -band,
                band,
                unit,
                f"the issue's tolerance: {100 * RATE_TOLERANCE:g} % of the reference rate or the "
                "combined bootstrap errors, whichever is larger",
            )
        report.check(
            f"η = {r['eta']:g}{control}: max |ΔL_z|/L_z over the run",
            r["lz_drift"],
            0.0,
            ERROR_GROWTH * ref["lz_drift"],
            "",
            f"angular momentum is conserved through accretion (SPEC §8.10): at most "
            f"{ERROR_GROWTH:g}× the reference's drift",
        )


def hold_energy(
    report: Report, etas: list[float], n: int, steps: int, threads: int | None, check: bool
) -> None:
    """The energy and L_z errors of the adiabatic planet-free disk per η, held
    to the reference's when ``check`` (the study; at the small sizes they are
    numbers: a larger η is expected to give larger errors, which is what the
    study weighs)."""
    errors = {eta: energy_error(eta, n, steps, threads) for eta in etas}
    report.text(
        f"Adiabatic, planet-free standard disk, N = {n}, {steps} base steps: "
        "the largest relative errors of the total energy and of L_z."
    )
    lines = ["| η | max ΔE/E | max ΔL_z/L_z |", "|---|---|---|"]
    lines += [f"| {eta:g} | {e:.3g} | {lz:.3g} |" for eta, (e, lz) in errors.items()]
    report.text("\n".join(lines))
    if REFERENCE_ETA not in errors or not check:
        return
    ref_energy, ref_lz = errors[REFERENCE_ETA]
    for eta, (energy, lz) in errors.items():
        if eta == REFERENCE_ETA:
            continue
        # A second-order integrator's error scales as η², which is what a
        # larger η buys; the band is the "errors do not grow".
        report.check(
            f"η = {eta:g}: adiabatic disk max |ΔE|/E",
            energy,
            0.0,
            ERROR_GROWTH * ref_energy,
            "",
            f"no growth over the reference's error (η = {REFERENCE_ETA:g}) beyond a factor "
            f"{ERROR_GROWTH:g}",
        )
        report.check(
            f"η = {eta:g}: adiabatic disk max |ΔL_z|/L_z",
            lz,
            0.0,
            ERROR_GROWTH * ref_lz,
            "",
            f"no growth over the reference's error (η = {REFERENCE_ETA:g}) beyond a factor "
            f"{ERROR_GROWTH:g}",
        )


def hold_histograms(
    report: Report,
    start: dict[float, tuple[Snapshot, SimulationConfig]],
    steps: int,
    threads: int | None,
) -> None:
    """The criterion histogram per rung for each η; every update has one criterion."""
    histograms = {}
    for eta, (snapshot, config) in start.items():
        counts, updates = criteria_histogram(snapshot, config, steps, threads)
        histograms[eta] = counts
        report.text(f"### η = {eta:g}: {updates} updates in {steps} base steps")
        report.text("\n".join(histogram_table(counts)))
        report.check(
            f"η = {eta:g}: rung assignments less updates",
            counts.sum() - updates,
            0,
            0,
            "",
            "every update ends with one rung assignment, set by one criterion",
        )
        share = counts[TIMESTEP_CRITERIA.index("acceleration")].sum() / counts.sum()
        report.number(
            f"η = {eta:g}: share of assignments set by the acceleration criterion",
            share,
            why="what η scales",
        )
    histogram_figure(report, histograms, "Which criterion set the rung, per rung and η")


def main(argv: list[str] | None = None) -> Report:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--suites", type=Path, default=SUITES, help="folder of the suite files")
    known, rest = pre.parse_known_args(argv)
    args = arguments(__doc__.splitlines()[0], rest)
    report = Report("timestep", "The time-step criteria and η (SPEC §6)", args.size, args.out)
    if args.size == "full":
        etas, n, steps = FULL
        suite = load_suite(known.suites / f"{SUITE}.toml")
        runs = suite_runs(suite)
        report.text(
            f"## The standard case at 2e4 particles for 50 yr (suite {SUITE}.toml, "
            f"{len(runs)} of its {len(suite.runs)} runs complete in {shown(suite.directory)})"
        )
        hold_rates(report, runs)
        start = {}
        for _, r in runs.iterrows():
            snapshots = sorted((r["run_dir"] / "snapshots").glob("*.h5"))
            config = SimulationConfig.model_validate(
                json.loads((r["run_dir"] / "run.json").read_text())["config"]
            )
            start[r["eta"]] = (Snapshot.load(snapshots[len(snapshots) // 2]), config)
        report.text("## Which criterion sets the rung (two base steps from mid-run)")
        hold_histograms(report, start, 2, args.threads)
    else:
        etas, n, steps = SIZES[args.size]
        snapshot = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=n, seed=1)
        start = {
            eta: (snapshot, SimulationConfig.model_validate({"numerics": {"eta_accel": eta}}))
            for eta in etas
        }
        report.text(f"## Which criterion sets the rung (the standard disk at N = {n})")
        hold_histograms(report, start, 2, args.threads)
    report.text("## Energy conservation")
    hold_energy(report, etas, n, steps, args.threads, check=args.size == "full")
    report.write("python validation/timestep.py")
    return report


if __name__ == "__main__":
    run(main)
