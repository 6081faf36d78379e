"""Rendered images: float data, 8-bit values, and PNG files with a palette."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from protodisk import units
from protodisk.atomic import atomic_path
from protodisk.errors import UsageError
from protodisk.render.palettes import palette as palette_by_name
from protodisk.render.view import View

SCALES = ("log", "linear")
#: km/s per code velocity unit (AU per code time, 2π AU/yr).
KM_S_PER_CODE_VELOCITY = units.VELOCITY_UNIT_CM_S / 1e5
#: Length of the key's arrow as a fraction of the view's width.
ARROW_KEY_WIDTH = 0.05


class Image:
    """A rendered quantity on a view's pixels.

    Attributes:
        data: (height, width) floats in ``unit`` (NaN where nothing was drawn).
        view: the view it was rendered through.
        quantity, unit: what the data are.
        scale: "log" or "linear" mapping to 8-bit values.
        limits: (low, high) of the mapping; automatic when None (computed
            when first needed, so a render that only wants the floats does
            not pay for them).
        markers: named points (AU) to mark, e.g. the star and the planets.
        arrows: rows (x_au, y_au, v_right, v_up) to draw as velocity arrows:
            positions in AU from the view's centre, velocities in AU per code
            time, drawn with a key in km/s (see ``render.velocity_arrows``).
    """

    def __init__(
        self,
        data: np.ndarray,
        view: View,
        quantity: str,
        unit: str,
        scale: str = "log",
        limits: tuple[float, float] | None = None,
        markers: dict[str, np.ndarray] | None = None,
        arrows: np.ndarray | None = None,
    ) -> None:
        if scale not in SCALES:
            raise UsageError(f"scale: unknown scale {scale!r} (expected log or linear)")
        if limits is not None:
            low, high = limits
            if not high > low or (scale == "log" and not low > 0):
                raise UsageError(f"limits: {limits} do not suit a {scale} scale")
        self.data, self.view, self.quantity, self.unit = data, view, quantity, unit
        self.scale = scale
        self._limits = None if limits is None else (float(limits[0]), float(limits[1]))
        self.markers = {} if markers is None else markers
        self.arrows = arrows

    @property
    def limits(self) -> tuple[float, float]:
        """(low, high) of the 8-bit mapping, in ``unit``."""
        if self._limits is None:
            self._limits = self.automatic_limits()
        return self._limits

    def automatic_limits(self) -> tuple[float, float]:
        """Linear: min to max; log: the max and the 1st percentile of positive
        values, at most four decades below it."""
        if self.scale == "log":
            finite = self.data[(self.data > 0) & (self.data < np.inf)]
        else:
            finite = self.data[np.isfinite(self.data)]
        if finite.size == 0:
            return (1.0, 10.0) if self.scale == "log" else (0.0, 1.0)
        high = float(finite.max())
        if self.scale == "log":
            low = max(float(np.percentile(finite, 1)), high * 1e-4)
        else:
            low = float(finite.min())
        if not high > low:
            low = high / 10 if self.scale == "log" else high - 1.0
        return low, high

    @property
    def values(self) -> np.ndarray:
        """The 8-bit image: 0 at or below the low limit (and where empty), 255 at the high."""
        low, high = self.limits
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.scale == "log":
                t = (np.log(self.data) - np.log(low)) / (np.log(high) - np.log(low))
            else:
                t = (self.data - low) / (high - low)
        t = np.where(np.isfinite(t), t, 0.0)
        return np.round(np.clip(t, 0.0, 1.0) * 255).astype(np.uint8)

    def rgb(self, palette: str = "wrbb") -> np.ndarray:
        """(height, width, 3) colours in [0, 1] of the 8-bit values through a palette."""
        return palette_by_name(palette, 256)[self.values]

    def save_png(
        self,
        path: str | Path,
        palette: str = "wrbb",
        colorbar: bool = False,
        scale_bar: bool = False,
        title: str | None = None,
    ) -> None:
        """Writes the image as PNG, atomically: pixel for pixel, or as a figure
        with a colour bar, a scale bar in AU, markers, velocity arrows (with an
        arrow-length key in km/s) and a title when asked."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        rgb = self.rgb(palette)
        with atomic_path(path) as temporary:
            if not (colorbar or scale_bar or title or self.markers or self.arrows is not None):
                plt.imsave(temporary, rgb, format="png")
                return
            figure = self._figure(rgb, palette, colorbar, scale_bar, title)
            try:
                figure.savefig(temporary, format="png", dpi=150, bbox_inches="tight")
            finally:
                plt.close(figure)

    def _figure(
        self, rgb: np.ndarray, palette: str, colorbar: bool, scale_bar: bool, title: str | None
    ) -> object:
        """The matplotlib figure of ``save_png``."""
        import matplotlib.pyplot as plt
        from matplotlib.colors import ListedColormap, LogNorm, Normalize

        view = self.view
        extent = (-view.width_au / 2, view.width_au / 2, -view.height_au / 2, view.height_au / 2)
        figure, axes = plt.subplots(figsize=(6.4, 6.4 * view.height_px / view.width_px + 0.6))
        axes.imshow(rgb, extent=extent, interpolation="nearest")
        axes.set_xlabel("x [AU]")
        axes.set_ylabel("y [AU]")
        for name, point in self.markers.items():
            u, v, _ = view.project(np.atleast_2d(point))
            x, y = (
                u[0] * view.pixel_au - view.width_au / 2,
                view.height_au / 2 - v[0] * view.pixel_au,
            )
            axes.plot(
                x,
                y,
                marker="*" if name == "star" else "o",
                color="cyan",
                markersize=8,
                markerfacecolor="none",
            )
            axes.annotate(name, (x, y), textcoords="offset points", xytext=(6, 6), color="cyan")
        if self.arrows is not None:
            self._draw_arrows(axes)
        if scale_bar:
            length = _round_length(view.width_au / 5)
            x0, y0 = extent[0] + 0.05 * view.width_au, extent[2] + 0.05 * view.height_au
            axes.plot([x0, x0 + length], [y0, y0], color="white", linewidth=3)
            axes.text(
                x0 + length / 2,
                y0 + 0.02 * view.height_au,
                f"{length:g} AU",
                color="white",
                ha="center",
                va="bottom",
            )
        if colorbar:
            norm = (LogNorm if self.scale == "log" else Normalize)(*self.limits)
            mappable = plt.cm.ScalarMappable(
                norm=norm, cmap=ListedColormap(palette_by_name(palette))
            )
            figure.colorbar(mappable, ax=axes, label=f"{self.quantity} [{self.unit}]")
        if title:
            axes.set_title(title)
        return figure

    def _draw_arrows(self, axes: object) -> None:
        """The arrows in km/s, scaled so that the key's speed (1, 2 or 5 times a
        power of ten, at most the fastest arrow) spans ARROW_KEY_WIDTH of the view."""
        x, y, v_right, v_up = self.arrows.T
        v_right, v_up = v_right * KM_S_PER_CODE_VELOCITY, v_up * KM_S_PER_CODE_VELOCITY
        fastest = float(np.max(np.hypot(v_right, v_up), initial=0.0))
        if not fastest > 0:
            return
        key = _round_length(fastest)
        arrows = axes.quiver(
            x,
            y,
            v_right,
            v_up,
            color="white",
            angles="xy",
            scale_units="xy",
            scale=key / (ARROW_KEY_WIDTH * self.view.width_au),
            pivot="middle",
            width=0.003,
        )
        axes.quiverkey(
            arrows, 0.8, 1.03, key, f"{key:g} km/s", labelpos="E", coordinates="axes", color="black"
        )


def _round_length(length: float) -> float:
    """1, 2 or 5 times a power of ten, at most `length`."""
    power = 10 ** np.floor(np.log10(length))
    return float(max(m for m in (1, 2, 5) if m * power <= length) * power)
