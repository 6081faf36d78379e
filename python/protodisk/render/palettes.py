"""Palettes: the WRBB ramp of SPEC §9 and matplotlib's colour maps, as (n, 3) RGB in [0, 1]."""

from __future__ import annotations

import numpy as np

from protodisk.errors import UsageError

#: The WRBB corners: black → blue → purple → red → yellow → white.
WRBB_CORNERS = np.array(
    [[0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 0, 0], [1, 1, 0], [1, 1, 1]], dtype=float
)


def wrbb(n: int = 256) -> np.ndarray:
    """The WRBB palette with n entries: five one-channel linear ramps over five
    nearly equal parts, the corners exact at entries round(k (n − 1)/5)."""
    if n < 6:
        raise UsageError(f"n: {n} entries cannot hold the six WRBB corners (expected >= 6)")
    corners = np.round(np.arange(6) * (n - 1) / 5.0)
    index = np.arange(n)
    return np.column_stack([np.interp(index, corners, WRBB_CORNERS[:, c]) for c in range(3)])


def palette(name: str = "wrbb", n: int = 256) -> np.ndarray:
    """A palette by name: "wrbb" or any matplotlib colour map."""
    if name == "wrbb":
        return wrbb(n)
    import matplotlib

    try:
        cmap = matplotlib.colormaps[name]
    except KeyError:
        raise UsageError(f"palette: unknown palette {name!r} (wrbb or a matplotlib map)") from None
    return cmap(np.linspace(0.0, 1.0, n))[:, :3]
