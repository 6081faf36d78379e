"""Snapshot: the one in-memory type that initial conditions, analysis and
rendering share (SPEC §2). Families `gas`, `star` and `planets`, each a dict
of numpy arrays in code units (AU, Msun, code time; temperatures in K).

HDF5 and tipsy files come with the file-format issue; this module holds the
arrays and their checks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from protodisk import units

#: Arrays every family carries, with their trailing shapes.
COMMON_FIELDS = {"id": (), "mass": (), "pos": (3,), "vel": (3,), "softening": ()}
#: Arrays only gas carries (beyond the common ones).
GAS_FIELDS = {"temperature": ()}
FAMILIES = ("gas", "star", "planets")


@dataclass
class Snapshot:
    """Particles by family at one time.

    Attributes:
        gas, star, planets: dicts of arrays: ``id`` (int64), ``mass`` (Msun),
            ``pos`` (AU, (n, 3)), ``vel`` (AU per code time, (n, 3)),
            ``softening`` (AU); gas adds ``temperature`` (K).
        time: simulated time in code units.
        metadata: free-form description (parameters of the builder, ...).
    """

    gas: dict[str, np.ndarray]
    star: dict[str, np.ndarray]
    planets: dict[str, np.ndarray]
    time: float = 0.0
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for family in FAMILIES:
            arrays = getattr(self, family)
            expected = COMMON_FIELDS | (GAS_FIELDS if family == "gas" else {})
            missing = sorted(set(expected) - set(arrays))
            if missing:
                raise ValueError(f"{family}: missing arrays {missing}")
            n = len(arrays["id"])
            for name, tail in expected.items():
                if arrays[name].shape != (n, *tail):
                    raise ValueError(
                        f"{family}.{name}: shape {arrays[name].shape}, expected {(n, *tail)}"
                    )

    @property
    def time_years(self) -> float:
        """Simulated time in years."""
        return units.code_to_years(self.time)

    def count(self, family: str) -> int:
        """Number of particles of a family."""
        return len(getattr(self, family)["id"])
