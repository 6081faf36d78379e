"""What the validation scripts share: sizes, the report writer, gas-only snapshots."""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from protodisk import Snapshot, __version__, units  # noqa: E402

#: Where reports go unless told otherwise.
REPORTS = Path(__file__).resolve().parent / "reports"
#: tiny: seconds (the test suite); quick: minutes (run_all --quick); full: hours.
SIZES = ("tiny", "quick", "full")


def arguments(description: str, argv: list[str] | None) -> argparse.Namespace:
    """--size and --out, the options every script takes."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--size", choices=SIZES, default="full")
    parser.add_argument("--quick", action="store_const", const="quick", dest="size")
    parser.add_argument("--out", type=Path, default=REPORTS, help="report folder")
    parser.add_argument("--threads", type=int, default=None)
    return parser.parse_args(argv)


class Report:
    """A markdown report with its figures, written to OUT/NAME.md and OUT/NAME/."""

    def __init__(self, name: str, title: str, size: str, out: Path) -> None:
        self.name, self.size, self.out = name, size, Path(out)
        self.lines = [f"# {title}", ""]
        self.start = time.monotonic()
        self.numbers: dict[str, float] = {}

    def text(self, paragraph: str) -> None:
        if self.lines[-1]:
            self.lines.append("")
        self.lines += [paragraph, ""]

    def number(self, label: str, value: float, unit: str = "", reference: str = "") -> None:
        """One measured number (and the reference it is held against)."""
        self.numbers[label] = float(value)
        parts = [f"- {label}: {value:.4g}", unit, f"(reference: {reference})" if reference else ""]
        self.lines.append(" ".join(p for p in parts if p))

    def figure(self, figure: plt.Figure, stem: str, caption: str) -> Path:
        path = self.picture(stem, caption)
        figure.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(figure)
        return path

    def picture(self, stem: str, caption: str) -> Path:
        """The path a picture made elsewhere (e.g. Image.save_png) goes to, linked in the report."""
        folder = self.out / self.name
        folder.mkdir(parents=True, exist_ok=True)
        self.lines += ["", f"![{caption}]({self.name}/{stem}.png)", "", f"*{caption}*", ""]
        return folder / f"{stem}.png"

    def write(self, command: str) -> Path:
        self.out.mkdir(parents=True, exist_ok=True)
        wall = time.monotonic() - self.start
        footer = [
            "",
            f"Measured by `{command} --size {self.size}` with protodisk {__version__} on "
            f"{platform.machine()} ({platform.system()}) in {wall:.0f} s, "
            f"{time.strftime('%Y-%m-%d')}.",
        ]
        path = self.out / f"{self.name}.md"
        path.write_text("\n".join(self.lines + footer) + "\n")
        return path


def gas_snapshot(
    pos: np.ndarray, mass: np.ndarray, u: np.ndarray, gamma: float, softening: float
) -> Snapshot:
    """Gas alone (no star, no planets) at rest with specific internal energy u (code units)."""
    kelvin = units.kelvin_per_code_specific_energy(2.0)
    n = len(pos)
    empty = {
        "id": np.zeros(0, dtype=np.int64),
        "mass": np.zeros(0),
        "pos": np.zeros((0, 3)),
        "vel": np.zeros((0, 3)),
        "softening": np.zeros(0),
    }
    gas = {
        "id": np.arange(n, dtype=np.int64),
        "mass": np.asarray(mass, dtype=float),
        "pos": np.asarray(pos, dtype=float),
        "vel": np.zeros((n, 3)),
        "softening": np.full(n, softening),
        "temperature": (gamma - 1.0) * np.asarray(u) * kelvin,
    }
    return Snapshot(gas=gas, star=dict(empty), planets=dict(empty))
