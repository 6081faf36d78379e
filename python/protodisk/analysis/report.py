"""The analysis of a whole run as ``protodisk analyze`` writes it (SPEC §8):
history (CSV and HDF5), summary (JSON and text) and figures in RUN/analysis."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from protodisk import analysis, plots
from protodisk.snapshot import Snapshot


@dataclass(frozen=True)
class RunReport:
    """The results of ``analyze_run``: the summary and where it was written."""

    summary: dict
    directory: Path

    def sentence(self) -> str:
        """The rates, the linear-theory rate and the gap, in one sentence."""
        s = self.summary
        window = s["fit_window_years"]
        gap = f"gap opened at {s['gap_time_years']:.3g} yr" if s["gap_opened"] else "no gap"
        return (
            f"Migration {s['migration_rate_au_per_yr']:.3g} ± "
            f"{s['migration_rate_error_au_per_yr']:.2g} AU/yr (linear theory "
            f"{s['linear_theory_migration_rate_au_per_yr']:.3g}), accretion "
            f"{s['accretion_rate_msun_per_yr']:.3g} ± {s['accretion_rate_error_msun_per_yr']:.2g} "
            f"Msun/yr over {window[0]:.3g}–{window[1]:.3g} yr; {gap}."
        )


def analyze_run(
    run: str | Path,
    planet: int = 0,
    window_years: tuple[float, float] | None = None,
    clump_density: float | None = None,
) -> RunReport:
    """Analyses a run directory (or a folder of snapshots) and writes the results.

    Args:
        run: run directory, its snapshots/ folder, or a folder of *.h5.
        planet: index of the planet analysed.
        window_years: (start, end) of the rate fit in years; detected when None.
        clump_density: find and track clumps denser than this (Msun/AU³) when given.
    """
    from protodisk.render.movie import snapshot_files

    run = Path(run)
    files = snapshot_files(run)
    out = (run if run.is_dir() else run.parent) / "analysis"
    history = analysis.planet_history(run, planet=planet)
    window = tuple(window_years) if window_years else None
    rates = analysis.fit_rates(history, window)
    gap = analysis.gap_opening(history)
    first, last = Snapshot.load(files[0]), Snapshot.load(files[-1])
    theory = analysis.tanaka_migration_rate(
        float(first.gas["mass"].sum()), float(first.planets["mass"][planet])
    )
    history.to_csv(out / "history.csv", index=False)
    with h5py.File(out / "history.h5", "w") as f:
        for column in history.columns:
            f[column] = history[column].to_numpy()
    radius = np.hypot(*first.gas["pos"][:, :2].T)
    edges = np.geomspace(max(0.5, radius.min()), radius.max(), 40)
    profiles = [(s.time_years, *analysis.surface_density(s, edges)) for s in (first, last)]
    centres, q = analysis.toomre_q_profile(last, edges)
    modes = analysis.fourier_modes(last, edges)
    a_last = float(history["a_au"].iloc[-1])
    power = analysis.power_at_lindblad_resonances(modes, centres, a_last)
    exterior = 0
    if clump_density is not None:
        found = [
            (float(t), analysis.find_clumps(Snapshot.load(f), clump_density))
            for t, f in zip(history["time_years"], files, strict=True)
        ]
        tracks, _mergers = analysis.track_clumps(found)
        exterior = sum(1 for c in found[-1][1] if c.a_au > a_last)
        plots.clump_tracks_figure(tracks, out / "clumps.png")
    summary = {
        "snapshots": len(files),
        "time_years": [float(history["time_years"].iloc[0]), float(history["time_years"].iloc[-1])],
        "migration_rate_au_per_yr": rates.migration_au_per_yr.value,
        "migration_rate_error_au_per_yr": rates.migration_au_per_yr.error,
        "accretion_rate_msun_per_yr": rates.accretion_msun_per_yr.value,
        "accretion_rate_error_msun_per_yr": rates.accretion_msun_per_yr.error,
        "fit_window_years": list(rates.migration_au_per_yr.window),
        "linear_theory_migration_rate_au_per_yr": theory,
        "classification": analysis.classify(gap, exterior, 0),
        "clumps_exterior_to_planet": exterior if clump_density is not None else None,
        "gap_opened": gap.opened,
        "gap_time_years": gap.time_years,
        "final_a_au": a_last,
        "final_mass_mjup": float(history["mass_mjup"].iloc[-1]),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    width = max(len(k) for k in summary)
    (out / "summary.txt").write_text(
        "\n".join(f"{k:<{width}}  {v}" for k, v in summary.items()) + "\n"
    )
    plots.history_figure(history, rates, out / "history.png")
    plots.profiles_figure(profiles, out / "surface_density.png")
    plots.toomre_figure(centres, q, out / "toomre_q.png")
    plots.modes_figure(power, out / "modes.png")
    return RunReport(summary, out)
