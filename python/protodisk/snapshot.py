"""Snapshot: the one in-memory type that initial conditions, analysis and
rendering share (SPEC §2). Families `gas`, `star` and `planets`, each a dict
of numpy arrays in code units (AU, Msun, code time; temperatures in K).

Files are HDF5 in the GADGET/SWIFT layout (docs/formats.md): a ``Header``
group with the time and the counts, one group per particle type (gas in
``PartType0``, the star in ``PartType4``, planets in ``PartType5``) with the
standard dataset names and unit attributes, and protodisk's own fields
beside them. Writes are atomic: a temporary file, fsync, rename.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import h5py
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

    def save(self, path: str | Path) -> None:
        """Writes the snapshot to an HDF5 file, atomically."""
        write_atomically(path, lambda f: _write(f, self))

    @classmethod
    def load(cls, path: str | Path) -> Snapshot:
        """Reads a snapshot written by ``save``; errors name the file and what is wrong."""
        path = Path(path)
        try:
            with h5py.File(path, "r") as f:
                return _read(f)
        except FileNotFoundError:
            raise FileNotFoundError(f"{path}: no such snapshot file") from None
        except (OSError, KeyError, ValueError) as error:
            raise ValueError(f"{path}: not a protodisk snapshot ({error})") from None


def write_atomically(path: str | Path, write: Callable[[h5py.File], None]) -> None:
    """Writes an HDF5 file through a temporary file beside it, fsync and rename,
    so a crash never leaves a half-written file in place of a good one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    try:
        with h5py.File(temporary, "w") as f:
            write(f)
            f.flush()
        with open(temporary, "rb+") as raw:
            os.fsync(raw.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


#: HDF5 group of each family (GADGET particle types; pynbody: gas, star, bh).
PART_TYPES = {"gas": "PartType0", "star": "PartType4", "planets": "PartType5"}

#: Dataset name, cgs conversion factor, unit, and the unit in the EAGLE-style
#: description that pynbody parses (U_L, U_M, U_V: the header's units).
DATASETS = {
    "pos": ("Coordinates", units.AU_CM, "AU", "U_L [cm]"),
    "vel": ("Velocities", units.VELOCITY_UNIT_CM_S, "AU per code time (2π AU/yr)", "U_V [cm s^-1]"),
    "mass": ("Masses", units.MSUN_G, "Msun", "U_M [g]"),
    "id": ("ParticleIDs", 1.0, "", ""),
    "softening": ("Softening", units.AU_CM, "AU", "U_L [cm]"),
    "temperature": ("Temperature", 1.0, "K", "[K]"),
}


def _write(f: h5py.File, snap: Snapshot) -> None:
    from protodisk import __version__

    header = f.create_group("Header")
    counts = np.zeros(6, dtype=np.int64)
    for family, group in PART_TYPES.items():
        counts[int(group[-1])] = snap.count(family)
    header.attrs["NumPart_ThisFile"] = counts.astype(np.uint32)
    header.attrs["NumPart_Total"] = counts.astype(np.uint32)
    header.attrs["NumPart_Total_HighWord"] = np.zeros(6, dtype=np.uint32)
    header.attrs["MassTable"] = np.zeros(6)
    header.attrs["Time"] = snap.time
    header.attrs["Redshift"] = 0.0
    header.attrs["BoxSize"] = 0.0
    header.attrs["NumFilesPerSnapshot"] = 1
    header.attrs["Flag_DoublePrecision"] = 1
    header.attrs["UnitLength_in_cm"] = units.AU_CM
    header.attrs["UnitMass_in_g"] = units.MSUN_G
    header.attrs["UnitVelocity_in_cm_per_s"] = units.VELOCITY_UNIT_CM_S
    header.attrs["TimeYears"] = snap.time_years
    # pynbody takes the time from Time_GYR (in the code's years: 2π code units each).
    header.attrs["Time_GYR"] = snap.time_years / 1e9
    meta = f.create_group("protodisk")
    meta.attrs["code_version"] = __version__
    meta.attrs["metadata"] = json.dumps(snap.metadata)
    meta.attrs["families"] = json.dumps(PART_TYPES)
    for family, group_name in PART_TYPES.items():
        group = f.create_group(group_name)
        for name, values in getattr(snap, family).items():
            dataset_name, cgs, unit, description = DATASETS.get(name, (name, 1.0, "", ""))
            dataset = group.create_dataset(dataset_name, data=values)
            dataset.attrs["protodisk_name"] = name
            dataset.attrs["units"] = unit
            dataset.attrs["Conversion factor to CGS (not including cosmological corrections)"] = cgs
            dataset.attrs["VarDescription"] = f"{name} {description}"
            dataset.attrs["CGSConversionFactor"] = cgs
            dataset.attrs["aexp-scale-exponent"] = 0.0
            dataset.attrs["h-scale-exponent"] = 0.0


def _read(f: h5py.File) -> Snapshot:
    families = {}
    for family, group_name in PART_TYPES.items():
        group = f[group_name]
        families[family] = {
            str(dataset.attrs["protodisk_name"]): dataset[()] for dataset in group.values()
        }
    meta = f["protodisk"]
    return Snapshot(
        **families,
        time=float(f["Header"].attrs["Time"]),
        metadata=json.loads(meta.attrs["metadata"]),
    )
