"""matplotlib figures of histories, profiles and clumps (years, AU, Msun, M_Jup)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from protodisk import units  # noqa: E402


def _save(figure: plt.Figure, path: str | Path) -> Path:
    """Writes the figure atomically (whole or not at all), in the format of the suffix,
    laid out by matplotlib's constrained layout (one drawing, not two as for a tight box)."""
    from protodisk.atomic import atomic_path

    path = Path(path)
    try:
        figure.set_layout_engine("constrained")
        with atomic_path(path) as temporary:
            figure.savefig(temporary, format=path.suffix.lstrip(".") or "png", dpi=120)
    finally:
        plt.close(figure)
    return path


def history_figure(history: object, rates: object, path: str | Path) -> Path:
    """a(t) and M_p(t) with the fitted straight lines over their windows."""
    t = np.asarray(history["time_years"])
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.0))
    for axes, column, rate, scale, label, unit in (
        (top, "a_au", rates.migration_au_per_yr, 1.0, "a [AU]", "AU/yr"),
        (
            bottom,
            "mass_mjup",
            rates.accretion_msun_per_yr,
            1 / units.MJUP_MSUN,
            "M_p [M_Jup]",
            "Msun/yr",
        ),
    ):
        y = np.asarray(history[column])
        axes.plot(t, y, "o", markersize=3)
        low, high = rate.window
        inside = (t >= low) & (t <= high)
        offset = np.mean(y[inside]) - rate.value * scale * np.mean(t[inside])
        fit_t = np.array([low, high])
        axes.plot(
            fit_t,
            offset + rate.value * scale * fit_t,
            "-",
            label=f"{rate.value:.3g} ± {rate.error:.2g} {unit}",
        )
        axes.set_ylabel(label)
        axes.legend()
    bottom.set_xlabel("t [yr]")
    return _save(figure, path)


def rates_against_time_figure(
    migration: object, accretion: object, whole: object, path: str | Path
) -> Path:
    """da/dt (AU/yr) and dM_p/dt (M_Jup/yr) fitted in sliding windows, with
    bootstrap error bars against the window centres (years), and the
    whole-run fit as a band: a steady rate stays inside it."""
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.0))
    for axes, sliding, fit, scale, label in (
        (top, migration, whole.migration_au_per_yr, 1.0, "da/dt [AU/yr]"),
        (bottom, accretion, whole.accretion_msun_per_yr, 1 / units.MJUP_MSUN, "dM_p/dt [M_Jup/yr]"),
    ):
        axes.errorbar(
            sliding.centre_years,
            sliding.value * scale,
            yerr=sliding.error * scale,
            fmt="o",
            markersize=3,
            label=f"windows of {sliding.end_years[0] - sliding.start_years[0]:.3g} yr",
        )
        axes.axhspan(
            (fit.value - fit.error) * scale,
            (fit.value + fit.error) * scale,
            color="grey",
            alpha=0.3,
            label="whole run",
        )
        axes.set_ylabel(label)
        axes.legend(fontsize="small")
    bottom.set_xlabel("t [yr] (window centre)")
    return _save(figure, path)


def torque_history_figure(history: object, path: str | Path) -> Path:
    """The gas's torque on the planet against time (years): total, without the
    gas within r_H, and that torque's inner and outer parts (Msun AU² yr⁻²)."""
    t = np.asarray(history["time_years"])
    figure, axes = plt.subplots(figsize=(6.4, 4.5))
    for column, label in (
        ("torque_total", "total"),
        ("torque_total_excl_hill", "without the gas within r_H"),
        ("torque_inner", "inner disk (R < a)"),
        ("torque_outer", "outer disk (R > a)"),
    ):
        axes.plot(t, np.asarray(history[column]), "-o", markersize=3, label=label)
    axes.axhline(0.0, color="grey", linestyle=":")
    axes.set_xlabel("t [yr]")
    axes.set_ylabel("Γ [Msun AU² yr⁻²]")
    axes.legend(fontsize="small")
    return _save(figure, path)


def torque_density_figure(
    radius_au: np.ndarray, density: np.ndarray, a_au: float, window_years: tuple, path: str | Path
) -> Path:
    """The torque density dΓ/dR (Msun AU yr⁻²) against R (AU), averaged over a
    window (years), with the planet's semi-major axis marked."""
    figure, axes = plt.subplots(figsize=(6.4, 4.5))
    axes.plot(radius_au, density, "-")
    axes.axhline(0.0, color="grey", linestyle=":")
    axes.axvline(a_au, color="grey", linestyle="--", label=f"a = {a_au:.3g} AU")
    axes.set_xlabel("R [AU]")
    axes.set_ylabel("dΓ/dR [Msun AU yr⁻²]")
    axes.set_title(f"mean over {window_years[0]:.3g}–{window_years[1]:.3g} yr", fontsize="medium")
    axes.legend()
    return _save(figure, path)


def profiles_figure(
    profiles: Sequence[tuple[float, np.ndarray, np.ndarray]], path: str | Path
) -> Path:
    """Σ(R) at several times (time in years, bin centres in AU, Σ in Msun/AU²)."""
    figure, axes = plt.subplots(figsize=(6.4, 4.5))
    for time, centres, sigma in profiles:
        axes.loglog(centres, sigma, label=f"t = {time:.3g} yr")
    axes.set_xlabel("R [AU]")
    axes.set_ylabel("Σ [Msun/AU²]")
    axes.legend()
    return _save(figure, path)


def toomre_figure(centres: np.ndarray, q: np.ndarray, path: str | Path) -> Path:
    """Toomre Q(R)."""
    figure, axes = plt.subplots(figsize=(6.4, 4.5))
    axes.semilogy(centres, q)
    axes.axhline(1.0, color="grey", linestyle=":")
    axes.set_xlabel("R [AU]")
    axes.set_ylabel("Q")
    return _save(figure, path)


def modes_figure(power: Sequence[object], path: str | Path) -> Path:
    """Mode amplitude at the inner and outer Lindblad resonances against m."""
    figure, axes = plt.subplots(figsize=(6.4, 4.5))
    m = [p.m for p in power]
    axes.semilogy(m, [p.inner for p in power], "o-", label="inner Lindblad resonance")
    axes.semilogy(m, [p.outer for p in power], "s-", label="outer Lindblad resonance")
    axes.set_xlabel("m")
    axes.set_ylabel("|δΣ/Σ|_m")
    axes.legend()
    return _save(figure, path)


def clump_tracks_figure(tracks: Sequence[object], path: str | Path) -> Path:
    """Semi-major axis and mass of each clump over time."""
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.0))
    for k, track in enumerate(tracks):
        top.plot(track.times_years, track.a_au, "-o", markersize=3, label=f"clump {k}")
        bottom.plot(track.times_years, track.masses_mjup, "-o", markersize=3)
    top.set_ylabel("a [AU]")
    bottom.set_ylabel("M [M_Jup]")
    bottom.set_xlabel("t [yr]")
    if tracks:
        top.legend()
    return _save(figure, path)


def rate_against_axis_figure(
    table: object, axis: str, rate: str, label: str, path: str | Path
) -> Path:
    """A rate of every suite run against one axis, with its error bars and the
    straight-line fit (slope ± bootstrap error in the legend)."""
    from protodisk.analysis import fit_line

    x, y = np.asarray(table[axis], dtype=float), np.asarray(table[rate], dtype=float)
    error = np.asarray(table[rate.replace("_rate_", "_rate_error_")], dtype=float)
    figure, axes = plt.subplots(figsize=(6.4, 4.4))
    axes.errorbar(x, y, yerr=error, fmt="o", capsize=3, label="runs")
    finite = np.isfinite(x) & np.isfinite(y)
    if np.unique(x[finite]).size >= 2:
        line = fit_line(x[finite], y[finite])
        grid = np.linspace(x[finite].min(), x[finite].max(), 50)
        axes.plot(
            grid,
            line.slope * grid + line.intercept,
            label=f"slope {line.slope:.3g} ± {line.slope_error:.2g}, "
            f"intercept {line.intercept:.3g} ± {line.intercept_error:.2g}",
        )
    axes.set_xlabel(axis)
    axes.set_ylabel(label)
    axes.legend(fontsize="small")
    return _save(figure, path)


def _regime_colours() -> dict[str, str]:
    from protodisk.analysis.regimes import GAP, STABLE, TRIGGERED, TYPE_I, UNSTABLE

    return {
        TYPE_I: "tab:blue",
        GAP: "tab:green",
        TRIGGERED: "tab:orange",
        UNSTABLE: "tab:red",
        STABLE: "tab:purple",
    }


def classification_map_figure(table: object, x: str, y: str, path: str | Path) -> Path:
    """Every suite run as a point over two axes, coloured by its regime."""
    figure, axes = plt.subplots(figsize=(6.4, 4.8))
    regimes = np.asarray(table["classification"])
    colours = _regime_colours()
    for regime in dict.fromkeys(regimes):
        chosen = regimes == regime
        axes.scatter(
            np.asarray(table[x])[chosen],
            np.asarray(table[y])[chosen],
            color=colours.get(str(regime), "tab:gray"),
            label=str(regime),
            s=50,
        )
    axes.set_xlabel(x)
    axes.set_ylabel(y)
    axes.legend(title="regime")
    return _save(figure, path)
