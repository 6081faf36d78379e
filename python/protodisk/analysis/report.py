"""The analysis of a whole run as ``protodisk analyze`` writes it (SPEC §8):
history (CSV and HDF5), summary (JSON and text) and figures in RUN/analysis.

Every input is checked before anything is written (``check_source``); every
output file is written atomically (whole or not at all)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from protodisk import analysis, plots, units
from protodisk.analysis.fragmentation import ClumpHistory, clump_history, default_clump_density
from protodisk.atomic import atomic_path, write_text
from protodisk.errors import InputFileError, UsageError
from protodisk.snapshot import Snapshot

#: Fewest snapshots a rate fit needs.
MIN_SNAPSHOTS = 3

#: Names of the fit windows in summary.json ("fit_window_kind") and the sentence.
WINDOW_GIVEN = "given window"
WINDOW_WHOLE_RUN = "whole run"
WINDOW_TRAILING = "automatic trailing window"

#: summary.json's "clump_density_kind" of a run without planets.
CLUMP_DENSITY_GIVEN = "given"
CLUMP_DENSITY_HILL = "Hill density at the disk's outer edge"

#: Width of the radial bins of the torque density dΓ/dR, AU.
TORQUE_DENSITY_BIN_AU = 0.1

#: summary.json keys of the fit-window means of history columns (SPEC §8.10).
TORQUE_SUMMARY = {
    "torque_total_msun_au2_per_yr2": "torque_total",
    "torque_total_excl_hill_msun_au2_per_yr2": "torque_total_excl_hill",
    "torque_inner_msun_au2_per_yr2": "torque_inner",
    "torque_outer_msun_au2_per_yr2": "torque_outer",
    "torque_indirect_msun_au2_per_yr2": "torque_indirect",
    "torque_envelope_msun_au2_per_yr2": "torque_envelope",
    "jdot_accreted_msun_au2_per_yr2": "jdot_accreted",
    "migration_rate_from_torque_au_per_yr": "dadt_torque",
    "migration_rate_from_budget_au_per_yr": "dadt_budget",
}


@dataclass(frozen=True)
class RunReport:
    """The results of ``analyze_run``: the summary and where it was written."""

    summary: dict
    directory: Path

    def sentence(self) -> str:
        """The rates, the fit window, the linear-theory rate and the gap, in one
        sentence; for a run without a planet, its clumps and Toomre Q."""
        s = self.summary
        if s["planet"] is None:
            return _disk_sentence(s)
        window = s["fit_window_years"]
        gap = f"gap opened at {s['gap_time_years']:.3g} yr" if s["gap_opened"] else "no gap"
        theory = s["linear_theory_migration_rate_au_per_yr"]
        theory = "n/a" if theory is None else f"{theory:.3g} AU/yr"
        kind = s["fit_window_kind"]
        if kind != WINDOW_WHOLE_RUN:
            kind += f"; whole run {s['migration_rate_whole_run_au_per_yr']:.3g} AU/yr"
        return (
            f"Migration {s['migration_rate_au_per_yr']:.3g} ± "
            f"{s['migration_rate_error_au_per_yr']:.2g} AU/yr over {window[0]:.3g}–"
            f"{window[1]:.3g} yr ({kind}; linear theory {theory}; from the torque "
            f"{_rate_text(s['migration_rate_from_torque_au_per_yr'])}, from the budget "
            f"{_rate_text(s['migration_rate_from_budget_au_per_yr'])}), accretion "
            f"{s['accretion_rate_msun_per_yr']:.3g} ± {s['accretion_rate_error_msun_per_yr']:.2g} "
            f"Msun/yr over {s['accretion_fit_window_years'][0]:.3g}–"
            f"{s['accretion_fit_window_years'][1]:.3g} yr ({s['accretion_fit_window_kind']}); "
            f"{gap}."
        )


def _disk_sentence(s: dict) -> str:
    first = s["first_clump_time_years"]
    formed = (
        f"{s['clumps_formed']} formed, the first at {first:.3g} yr"
        if first is not None
        else "none formed"
    )
    q = [_q_text(s[k]) for k in ("toomre_q_min_initial", "toomre_q_min_final")]
    return (
        f"No planet (a disk analysis, no rates): {s['clumps']} bound clump(s) at "
        f"t = {s['time_years'][1]:.4g} yr ({formed}), "
        f"peaks above {s['clump_density_msun_per_au3']:.3g} Msun/AU^3; Toomre Q_min {q[0]} at "
        f"t = {s['time_years'][0]:.4g} yr, {q[1]} at the end; {s['classification']}."
    )


def _q_text(q: float | None) -> str:
    return "n/a" if q is None else f"{q:.3g}"


def _rate_text(rate: float | None) -> str:
    return "n/a" if rate is None else f"{rate:.3g} AU/yr"


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def window_torque_density(
    files: list[Path], history: object, planet: int, window_years: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """dΓ/dR of the gas outside r_H (SPEC §8.10), Msun AU yr⁻², averaged over the
    snapshots inside the window (years), in bins of TORQUE_DENSITY_BIN_AU from
    the star out past the first snapshot's farthest gas; returns (R_au, dΓ/dR)
    at the bin centres. ``files`` and ``history`` rows are the same snapshots."""
    time = np.asarray(history["time_years"], dtype=float)
    chosen = np.flatnonzero((time >= window_years[0]) & (time <= window_years[1]))
    first = _load(files[0])
    reach = np.linalg.norm(first.gas["pos"][:, :2] - first.star["pos"][0, :2], axis=1).max()
    edges = np.arange(0.0, reach + 2 * TORQUE_DENSITY_BIN_AU, TORQUE_DENSITY_BIN_AU)
    densities = [
        analysis.planet_torques(
            _load(files[k]),
            planet,
            hill_radius_au=float(history["hill_radius_au"].iloc[k]),
            a_au=float(history["a_au"].iloc[k]),
        ).density(edges)
        for k in chosen
    ]
    return 0.5 * (edges[1:] + edges[:-1]), np.mean(densities, axis=0)


def _snapshot_time_years(path: Path) -> float:
    """A snapshot file's time in years, read from its header alone."""
    try:
        with h5py.File(path, "r") as f:
            return float(f["Header"].attrs["TimeYears"])
    except (OSError, KeyError, ValueError) as error:
        raise InputFileError(f"{path}: not a protodisk snapshot ({error})") from None


def _load(path: Path) -> Snapshot:
    try:
        return Snapshot.load(path)
    except (OSError, ValueError) as error:
        raise InputFileError(str(error)) from None


def check_source(
    run: str | Path,
    planet: int = 0,
    window_years: tuple[float, float] | None = None,
    clump_density: float | None = None,
) -> list[Path]:
    """The snapshot files of a run directory (or folder of snapshots) that
    ``analyze_run`` may analyse with these options; writes nothing.

    Raises:
        UsageError: ``run`` is not a directory (e.g. a lone snapshot file),
            ``planet`` is not one of the planets present (0 is the only index
            a run without planets takes), a window is given for a run without
            planets or is not two finite years start < end holding at least 3
            snapshots, or the clump density is not finite and > 0 (Msun/AU³).
        InputFileError: fewer than 3 snapshots, or a snapshot that cannot be read.
    """
    run = Path(run)
    expected = f"a run directory or a folder with at least {MIN_SNAPSHOTS} snapshots (*.h5)"
    if not run.exists():
        raise UsageError(f"{run}: no such file or directory (expected {expected})")
    if not run.is_dir():
        raise UsageError(f"{run}: a single file, not a run (expected {expected})")
    folder = run / "snapshots" if (run / "snapshots").is_dir() else run
    files = sorted(folder.glob("*.h5"))
    if len(files) < MIN_SNAPSHOTS:
        raise InputFileError(
            f"{run}: {len(files)} snapshot file(s) (*.h5) in {folder} (expected {expected})"
        )
    if isinstance(planet, bool) or not isinstance(planet, (int, np.integer)):
        raise UsageError(f"planet = {planet!r}: expected a whole number (the planet's index)")
    first = _load(files[0])
    count = first.count("planets")
    if count == 0 and planet != 0:
        raise UsageError(
            f"planet = {planet}: {files[0]} has no planets (a run without planets is "
            "analysed as a disk: leave the planet out)"
        )
    if count and not 0 <= planet < count:
        raise UsageError(
            f"planet = {planet}: {files[0]} has {count} planet(s) "
            f"(expected an index from 0 to {count - 1})"
        )
    if count == 0 and window_years is not None:
        raise UsageError(
            f"window = {tuple(window_years)!r}: {files[0]} has no planets, so no rates to fit"
        )
    if clump_density is not None and not (math.isfinite(clump_density) and clump_density > 0):
        raise UsageError(
            f"clump density = {clump_density!r}: expected a finite density > 0 (Msun/AU^3)"
        )
    if window_years is not None:
        if len(window_years) != 2:
            raise UsageError(f"window = {window_years!r}: expected (start, end) in years")
        start, end = (float(v) for v in window_years)
        if not (math.isfinite(start) and math.isfinite(end)) or start >= end:
            raise UsageError(
                f"window = ({start:g}, {end:g}) yr: expected finite years with start < end"
            )
        times = np.array([_snapshot_time_years(f) for f in files])
        inside = int(np.sum((times >= start) & (times <= end)))
        if inside < MIN_SNAPSHOTS:
            raise UsageError(
                f"window = ({start:g}, {end:g}) yr holds {inside} of the {len(files)} snapshots "
                f"({times[0]:.4g}–{times[-1]:.4g} yr; expected at least {MIN_SNAPSHOTS})"
            )
    return files


def _window_kind(window: tuple[float, float], given: bool, time: np.ndarray) -> str:
    if given:
        return WINDOW_GIVEN
    return WINDOW_WHOLE_RUN if window[0] <= float(time[0]) else WINDOW_TRAILING


def analyze_run(
    run: str | Path,
    planet: int = 0,
    window_years: tuple[float, float] | None = None,
    clump_density: float | None = None,
) -> RunReport:
    """Analyses a run directory (or a folder of snapshots) and writes the results.

    A run without planets is analysed as a disk (``_analyze_disk``): its clumps
    and Toomre Q, no planet and no rates (summary "planet" is null).

    Args:
        run: run directory, its snapshots/ folder, or a folder of *.h5 (at least 3).
        planet: index of the planet analysed.
        window_years: (start, end) of the rate fit in years; detected when None
            (the longest trailing straight stretch, possibly the whole run).
        clump_density: find and track clumps denser than this (Msun/AU³) when given
            (always for a run without planets: by default the Hill density at the
            disk's outer edge).

    Raises:
        UsageError, InputFileError: as ``check_source``, before anything is written.
    """
    files = check_source(run, planet, window_years, clump_density)
    run = Path(run)
    out = run / "analysis"
    first, last = _load(files[0]), _load(files[-1])
    if first.count("planets") == 0:
        return _analyze_disk(out, files, first, last, clump_density)
    history = analysis.planet_history(run, planet=planet)
    time = np.asarray(history["time_years"], dtype=float)
    window = tuple(float(v) for v in window_years) if window_years is not None else None
    rates = analysis.fit_rates(history, window)
    whole = analysis.fit_rates(history, (float(time[0]), float(time[-1])))
    gap = analysis.gap_opening(history)
    try:
        theory = analysis.linear_theory(first, planet).as_dict()
    except ValueError as error:  # too little gas around the planet to fit Σ and T
        theory = {"linear_theory_migration_rate_au_per_yr": None, "linear_theory_error": str(error)}
    with atomic_path(out / "history.csv") as temporary:
        history.to_csv(temporary, index=False)
    with atomic_path(out / "history.h5") as temporary:
        with h5py.File(temporary, "w") as f:
            for column in history.columns:
                f[column] = history[column].to_numpy()
    edges, profiles = _profiles(first, last)
    centres, q = analysis.toomre_q_profile(last, edges)
    modes = analysis.fourier_modes(last, edges)
    a_last = float(history["a_au"].iloc[-1])
    power = analysis.power_at_lindblad_resonances(modes, centres, a_last)
    exterior = 0
    if clump_density is not None:
        clumps = clump_history(files, clump_density, _load)
        exterior = sum(1 for c in clumps.found[-1][1] if c.a_au > a_last)
        _write_clumps(out, clumps)
    migration, accretion = rates.migration_au_per_yr, rates.accretion_msun_per_yr
    mass_msun = units.mjup_to_msun(np.asarray(history["mass_mjup"], dtype=float))
    sliding_migration = analysis.sliding_rates(time, np.asarray(history["a_au"], dtype=float))
    sliding_accretion = analysis.sliding_rates(time, mass_msun)
    with atomic_path(out / "rates.csv") as temporary:
        pd.DataFrame(
            {
                "window_start_years": sliding_migration.start_years,
                "window_end_years": sliding_migration.end_years,
                "migration_rate_au_per_yr": sliding_migration.value,
                "migration_rate_error_au_per_yr": sliding_migration.error,
                "accretion_rate_msun_per_yr": sliding_accretion.value,
                "accretion_rate_error_msun_per_yr": sliding_accretion.error,
            }
        ).to_csv(temporary, index=False)
    torque_radius, torque_density = window_torque_density(files, history, planet, migration.window)
    with atomic_path(out / f"torque_density_planet{planet}.csv") as temporary:
        pd.DataFrame({"R_au": torque_radius, "dgamma_dR": torque_density}).to_csv(
            temporary, index=False
        )
    summary = {
        "snapshots": len(files),
        "planet": planet,
        "time_years": [float(time[0]), float(time[-1])],
        "migration_rate_au_per_yr": migration.value,
        "migration_rate_error_au_per_yr": migration.error,
        **{
            key: _finite_or_none(analysis.window_mean(time, history[column], migration.window))
            for key, column in TORQUE_SUMMARY.items()
        },
        "accretion_rate_msun_per_yr": accretion.value,
        "accretion_rate_error_msun_per_yr": accretion.error,
        "fit_window_years": list(migration.window),
        "fit_window_kind": _window_kind(migration.window, window is not None, time),
        "accretion_fit_window_years": list(accretion.window),
        "accretion_fit_window_kind": _window_kind(accretion.window, window is not None, time),
        "migration_rate_whole_run_au_per_yr": whole.migration_au_per_yr.value,
        "migration_rate_whole_run_error_au_per_yr": whole.migration_au_per_yr.error,
        "accretion_rate_whole_run_msun_per_yr": whole.accretion_msun_per_yr.value,
        "accretion_rate_whole_run_error_msun_per_yr": whole.accretion_msun_per_yr.error,
        **theory,
        "classification": analysis.classify(gap, exterior, 0),
        "clumps_exterior_to_planet": exterior if clump_density is not None else None,
        "gap_opened": gap.opened,
        "gap_time_years": gap.time_years,
        "final_a_au": a_last,
        "final_mass_mjup": float(history["mass_mjup"].iloc[-1]),
    }
    _write_summary(out, summary)
    plots.history_figure(history, rates, out / "history.png")
    plots.profiles_figure(profiles, out / "surface_density.png")
    plots.toomre_figure(centres, q, out / "toomre_q.png")
    plots.modes_figure(power, out / "modes.png")
    plots.rates_against_time_figure(sliding_migration, sliding_accretion, whole, out / "rates.png")
    plots.torque_history_figure(history, out / "torque.png")
    plots.torque_density_figure(
        torque_radius, torque_density, a_last, migration.window, out / "torque_density.png"
    )
    return RunReport(summary, out)


def _profiles(first: Snapshot, last: Snapshot) -> tuple[np.ndarray, list[tuple]]:
    """Radial bin edges (AU) over the first snapshot's gas, and Σ(R) of the first
    and last snapshots as ``plots.profiles_figure`` takes them."""
    radius = np.hypot(*first.gas["pos"][:, :2].T)
    edges = np.geomspace(max(0.5, radius.min()), radius.max(), 40)
    return edges, [(s.time_years, *analysis.surface_density(s, edges)) for s in (first, last)]


def _minimum(values: np.ndarray) -> float | None:
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(finite.min()) if finite.size else None


def _analyze_disk(
    out: Path, files: list[Path], first: Snapshot, last: Snapshot, clump_density: float | None
) -> RunReport:
    """The analysis of a run without planets (SPEC §8.4, §8.6, §8.8): its clumps
    in every snapshot (above ``clump_density``, by default the Hill density at
    the disk's outer edge), Σ(R) and the minimum of Toomre Q(R) at the start and
    the end; no planet, so no rates (the planet's keys are left out)."""
    density = clump_density if clump_density is not None else default_clump_density(first)
    clumps = clump_history(files, density, _load)
    edges, profiles = _profiles(first, last)
    centres, q_first = analysis.toomre_q_profile(first, edges)
    _, q_last = analysis.toomre_q_profile(last, edges)
    summary = {
        "snapshots": len(files),
        "planet": None,
        "time_years": [float(first.time_years), float(last.time_years)],
        "disk_mass_msun": float(first.gas["mass"].sum()),
        "toomre_q_min_initial": _minimum(q_first),
        "toomre_q_min_final": _minimum(q_last),
        "clump_density_msun_per_au3": float(density),
        "clump_density_kind": CLUMP_DENSITY_GIVEN
        if clump_density is not None
        else CLUMP_DENSITY_HILL,
        "clumps": clumps.final_count,
        "clumps_formed": len(clumps.tracks),
        "clump_mergers": len(clumps.mergers),
        "first_clump_time_years": clumps.first_clump_years,
        "classification": analysis.classify_disk(len(clumps.tracks)),
    }
    _write_summary(out, summary)
    plots.profiles_figure(profiles, out / "surface_density.png")
    plots.toomre_figure(centres, q_last, out / "toomre_q.png")
    _write_clumps(out, clumps)
    return RunReport(summary, out)


def _write_clumps(out: Path, clumps: ClumpHistory) -> None:
    """clumps.csv, one row per clump per snapshot, and the figure of their tracks."""
    with atomic_path(out / "clumps.csv") as temporary:
        clumps.table().to_csv(temporary, index=False)
    plots.clump_tracks_figure(clumps.tracks, out / "clumps.png")


def _write_summary(out: Path, summary: dict) -> None:
    width = max(len(k) for k in summary)
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    write_text(
        out / "summary.txt", "\n".join(f"{k:<{width}}  {v}" for k, v in summary.items()) + "\n"
    )
