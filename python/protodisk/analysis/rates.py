"""Migration and accretion rates by least squares with bootstrap errors (SPEC §8.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: Bootstrap resamplings for the rate errors.
BOOTSTRAP_SAMPLES = 2000


@dataclass(frozen=True)
class Rate:
    """A fitted slope and its bootstrap standard error, with the window used."""

    value: float
    error: float
    window: tuple[float, float]


def linear_window(time: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """The longest trailing window over which ``values`` are a straight line.

    The noise σ is estimated from second differences (var(Δ²y) = 6σ² for
    white noise on a line); the earliest start (in steps of 5% of the run)
    whose straight-line residuals have an rms within 1.5σ is chosen, so an
    initial transient is left out.
    """
    if len(time) < 5:
        return float(time[0]), float(time[-1])
    sigma = np.std(np.diff(values, 2)) / np.sqrt(6.0)
    for fraction in np.arange(0.0, 0.55, 0.05):
        start = int(fraction * len(time))
        t, y = time[start:], values[start:]
        residual = y - np.polyval(np.polyfit(t, y, 1), t)
        if np.sqrt(np.mean(residual**2)) <= 1.5 * sigma + 1e-300:
            return float(t[0]), float(t[-1])
    return float(time[len(time) // 2]), float(time[-1])


def fit_rate(
    time: ArrayLike,
    values: ArrayLike,
    window: tuple[float, float] | None = None,
    seed: int = 0,
) -> Rate:
    """Slope of ``values`` against ``time`` over a window (automatic when None),
    with the standard deviation of bootstrap-resampled slopes as its error."""
    t, y = np.asarray(time, dtype=float), np.asarray(values, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or len(t) < 3:
        raise ValueError(
            f"time, values: need equal 1D arrays of >= 3 points, got {t.shape}, {y.shape}"
        )
    if window is None:
        window = linear_window(t, y)
    low, high = window
    inside = (t >= low) & (t <= high)
    if inside.sum() < 3:
        raise ValueError(
            f"window: ({low}, {high}) holds {inside.sum()} of the points from {t[0]} to {t[-1]} "
            "(expected at least 3)"
        )
    t, y = t[inside], y[inside]
    slope = float(np.polyfit(t, y, 1)[0])
    slopes, _ = _bootstrap_lines(t, y, seed)
    return Rate(slope, float(np.nanstd(slopes)), (float(low), float(high)))


def _bootstrap_lines(x: np.ndarray, y: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Slopes and intercepts of least-squares lines through bootstrap resamplings."""
    rng = np.random.Generator(np.random.MT19937(seed))
    picks = rng.integers(0, len(x), size=(BOOTSTRAP_SAMPLES, len(x)))
    xb, yb = x[picks], y[picks]
    xm, ym = xb.mean(axis=1, keepdims=True), yb.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        slopes = ((xb - xm) * (yb - ym)).sum(axis=1) / ((xb - xm) ** 2).sum(axis=1)
    return slopes, ym[:, 0] - slopes * xm[:, 0]


@dataclass(frozen=True)
class SlidingRates:
    """Rates fitted in windows of one width slid along the run (SPEC §8.3), so a
    reader sees whether the rate is steady: window centres and edges (years),
    slopes and their bootstrap errors (units of ``values`` per year)."""

    centre_years: np.ndarray
    start_years: np.ndarray
    end_years: np.ndarray
    value: np.ndarray
    error: np.ndarray


#: Snapshots in a sliding window when its width is not given.
SLIDING_WINDOW_POINTS = 5


def sliding_rates(
    time: ArrayLike,
    values: ArrayLike,
    width_years: float | None = None,
    seed: int = 0,
) -> SlidingRates:
    """Slopes of ``values`` against ``time`` in windows of ``width_years``
    (default: the span of ``SLIDING_WINDOW_POINTS`` consecutive points, or the
    whole run when it has fewer) starting at every point whose window ends
    inside the run and holds at least 3 points; errors by bootstrap."""
    t, y = np.asarray(time, dtype=float), np.asarray(values, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or len(t) < 3:
        raise ValueError(
            f"time, values: need equal 1D arrays of >= 3 points, got {t.shape}, {y.shape}"
        )
    if width_years is None:
        points = min(SLIDING_WINDOW_POINTS, len(t))
        width_years = float(t[points - 1] - t[0])
    if not (np.isfinite(width_years) and width_years > 0):
        raise ValueError(f"width_years = {width_years!r}: expected a finite width > 0")
    slack = 1e-9 * width_years  # so that a window of k spacings holds its k+1 points
    rows = []
    for start in t:
        end = start + width_years
        if end > t[-1] + slack:
            break
        if np.count_nonzero((t >= start) & (t <= end + slack)) >= 3:
            rate = fit_rate(t, y, (float(start), float(end + slack)), seed)
            rows.append((start + 0.5 * width_years, start, end, rate.value, rate.error))
    if not rows:  # the window is wider than the run: one fit over all of it
        rate = fit_rate(t, y, (float(t[0]), float(t[-1])), seed)
        rows.append((0.5 * (t[0] + t[-1]), t[0], t[-1], rate.value, rate.error))
    return SlidingRates(*np.array(rows, dtype=float).T)


@dataclass(frozen=True)
class Rates:
    """Migration rate (AU/yr) and accretion rate (Msun/yr)."""

    migration_au_per_yr: Rate
    accretion_msun_per_yr: Rate


def fit_rates(history: object, window_years: tuple[float, float] | None = None) -> Rates:
    """da/dt and dM_p/dt from a planet history (columns time_years, a_au, mass_mjup)."""
    from protodisk import units

    time = np.asarray(history["time_years"], dtype=float)
    return Rates(
        fit_rate(time, np.asarray(history["a_au"], dtype=float), window_years),
        fit_rate(
            time, units.mjup_to_msun(np.asarray(history["mass_mjup"], dtype=float)), window_years
        ),
    )


@dataclass(frozen=True)
class LineFit:
    """y = slope·x + intercept by least squares, with bootstrap standard errors."""

    slope: float
    slope_error: float
    intercept: float
    intercept_error: float


def fit_line(x: ArrayLike, y: ArrayLike, seed: int = 0) -> LineFit:
    """A straight line through points (e.g. a rate against a suite axis), with
    the standard deviations of bootstrap-resampled slopes and intercepts."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or len(x) < 2:
        raise ValueError(f"x, y: need equal 1D arrays of >= 2 points, got {x.shape}, {y.shape}")
    slope, intercept = (float(v) for v in np.polyfit(x, y, 1))
    slopes, intercepts = _bootstrap_lines(x, y, seed)
    return LineFit(slope, float(np.nanstd(slopes)), intercept, float(np.nanstd(intercepts)))
