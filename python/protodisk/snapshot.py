"""Snapshot: the one in-memory type that initial conditions, analysis and
rendering share (SPEC §2). Families `gas`, `star` and `planets`, each a dict
of numpy arrays in code units (AU, Msun, code time; temperatures in K).

Files are HDF5 in the GADGET/SWIFT layout (docs/formats.md): a ``Header``
group with the time and the counts, one group per particle type (gas in
``PartType0``, the star in ``PartType4``, planets in ``PartType5``) with the
standard dataset names and unit attributes, and protodisk's own fields
beside them. Writes are atomic: a temporary file, fsync, rename. Loads
check every array (lengths against the header's counts, dtypes, finite
values, the signs of masses, softenings and smoothing lengths) and name the
file, the array, the value and the particle of the first thing wrong.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from protodisk import units
from protodisk.atomic import atomic_path
from protodisk.errors import InputFileError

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
        """Reads a snapshot written by ``save`` (or by an older protodisk).

        Raises InputFileError naming the file, the group or array, the value
        and what was expected when the file is missing, not HDF5, or holds
        arrays that disagree with its header or with the physics (non-finite
        values, negative masses, softenings or smoothing lengths ≤ 0).
        """
        path = Path(path)
        if not path.is_file():
            raise InputFileError(f"{path}: no such snapshot file")
        # h5py reports a corrupt file as OSError, RuntimeError, KeyError, ... as it finds it.
        try:
            with h5py.File(path, "r") as f:
                return _read(f, path)
        except InputFileError:
            raise
        except (OSError, RuntimeError, KeyError, TypeError, ValueError) as error:
            raise InputFileError(f"{path}: not a protodisk snapshot ({error})") from None


def write_atomically(path: str | Path, write: Callable[[h5py.File], None]) -> None:
    """Writes an HDF5 file through ``atomic.atomic_path`` (a temporary file beside
    it, fsync, rename), so a crash never leaves a half-written file in place of a
    good one; the file gets the umask's permissions."""
    with atomic_path(path) as temporary, h5py.File(temporary, "w") as f:
        write(f)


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
    # Under the names yt's and pynbody's GADGET readers map (smoothing_length/smooth,
    # density/rho, gravitational_potential/phi); files before them used h, rho, potential.
    "h": ("SmoothingLength", units.AU_CM, "AU (kernel support 2h)", "U_L [cm]"),
    "rho": ("Density", units.MSUN_G / units.AU_CM**3, "Msun AU^-3", "U_M U_L^-3 [g cm^-3]"),
    "potential": (
        "Potential",
        units.VELOCITY_UNIT_CM_S**2,
        "(AU per code time)^2",
        "U_V^2 [cm^2 s^-2]",
    ),
}

#: The dataset derived from the gas temperature for adiabatic runs (the specific internal
#: energy u, code units), written for yt and pynbody and not read back.
INTERNAL_ENERGY = (
    "InternalEnergy",
    units.VELOCITY_UNIT_CM_S**2,
    "(AU per code time)^2",
    "U_V^2 [cm^2 s^-2]",
)
#: Attribute that marks a dataset derived from others (ignored by ``Snapshot.load``).
DERIVED_ATTRIBUTE = "protodisk_derived_from"


def internal_energy(snap: Snapshot) -> np.ndarray | None:
    """The gas's specific internal energy u = k_B T / ((γ − 1) μ m_H) in code units
    (AU²/code time²), as the engine integrates it, for a snapshot whose metadata names
    an adiabatic equation of state (``config.physics.eos``; γ from ``physics.gamma``, μ
    from ``physics.mu``, else the disk's ``mu``, else 2); None for isothermal runs and
    snapshots without a configuration (initial conditions), which carry only T."""
    metadata = snap.metadata if isinstance(snap.metadata, Mapping) else {}
    config = metadata.get("config")
    physics = config.get("physics") if isinstance(config, Mapping) else None
    if not isinstance(physics, Mapping) or not str(physics.get("eos", "")).startswith("adiabatic"):
        return None
    disk = metadata.get("disk")
    mu = physics.get("mu")
    if mu is None:
        mu = disk.get("mu", 2.0) if isinstance(disk, Mapping) else 2.0
    gamma = physics.get("gamma", 5.0 / 3.0)
    try:
        mu, gamma = float(mu), float(gamma)
    except (TypeError, ValueError):
        return None
    if not (mu > 0 and gamma > 1):
        return None
    kelvin = units.kelvin_per_code_specific_energy(mu)
    return np.asarray(snap.gas["temperature"], dtype=np.float64) / ((gamma - 1.0) * kelvin)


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
    header.attrs["UnitTime_in_s"] = units.TIME_UNIT_S
    header.attrs["UnitEnergy_in_cgs"] = units.MSUN_G * units.VELOCITY_UNIT_CM_S**2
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
            _write_dataset(group, name, values, *DATASETS.get(name, (name, 1.0, "", "")))
    u = internal_energy(snap)
    if u is not None:
        dataset = _write_dataset(f[PART_TYPES["gas"]], "u", u, *INTERNAL_ENERGY)
        dataset.attrs[DERIVED_ATTRIBUTE] = "temperature"


def _write_dataset(
    group: h5py.Group,
    name: str,
    values: np.ndarray,
    dataset_name: str,
    cgs: float,
    unit: str,
    description: str,
) -> h5py.Dataset:
    """One array with its protodisk name and the unit attributes SWIFT, EAGLE (pynbody) use."""
    dataset = group.create_dataset(dataset_name, data=values)
    dataset.attrs["protodisk_name"] = name
    dataset.attrs["units"] = unit
    dataset.attrs["Conversion factor to CGS (not including cosmological corrections)"] = cgs
    dataset.attrs["VarDescription"] = f"{name} {description}"
    dataset.attrs["CGSConversionFactor"] = cgs
    dataset.attrs["aexp-scale-exponent"] = 0.0
    dataset.attrs["h-scale-exponent"] = 0.0
    return dataset


#: Protodisk names of the datasets by their HDF5 names (for files without ``protodisk_name``);
#: the names before SmoothingLength, Density and Potential are protodisk's own.
NAMES_OF_DATASETS = {dataset: name for name, (dataset, *_) in DATASETS.items()}
#: Arrays whose values have a sign, beyond being finite: (test, what is expected).
VALUE_RANGES: dict[str, tuple[Callable[[np.ndarray], np.ndarray], str]] = {
    "mass": (lambda a: a >= 0, ">= 0 (Msun)"),
    "softening": (lambda a: a > 0, "> 0 (AU)"),
    "h": (lambda a: a > 0, "> 0 (AU)"),
}


def check_values(
    where: str, name: str, values: np.ndarray, error: type[InputFileError] = InputFileError
) -> None:
    """Raises ``error`` at the first non-finite value of an array, or the first
    outside its range (VALUE_RANGES); ``where`` names the file and array."""
    bad = ~np.isfinite(values) if values.dtype.kind == "f" else np.zeros(values.shape, bool)
    expected = "a finite number"
    if name in VALUE_RANGES and not bad.any():
        test, expected = VALUE_RANGES[name]
        bad = ~test(values)
    if bad.any():
        index = np.unravel_index(np.argmax(bad), bad.shape)
        component = f" (component {index[1]})" if len(index) > 1 else ""
        raise error(
            f"{where}: value {values[index].item()!r} at particle {index[0]}{component}; "
            f"expected {expected}"
        )


def _attribute(group: h5py.Group, name: str, path: Path) -> object:
    if name not in group.attrs:
        raise InputFileError(f"{path}: {group.name.lstrip('/')} has no attribute {name}")
    return group.attrs[name]


def _header(f: h5py.File, path: Path) -> tuple[float, np.ndarray]:
    """Time (code units) and the six counts of the Header."""
    header = f.get("Header")
    if not isinstance(header, h5py.Group):
        raise InputFileError(f"{path}: no Header group; not a protodisk snapshot")
    time = np.asarray(_attribute(header, "Time", path))
    if time.shape != () or time.dtype.kind not in "iuf" or not np.isfinite(time):
        raise InputFileError(f"{path}: Header/Time is {time.tolist()!r}; expected a finite number")
    counts = np.asarray(_attribute(header, "NumPart_ThisFile", path))
    if counts.shape != (6,) or counts.dtype.kind not in "iu" or np.any(counts < 0):
        raise InputFileError(
            f"{path}: Header/NumPart_ThisFile is {counts.tolist()!r}; expected 6 counts >= 0"
        )
    if counts[4] != 1:
        raise InputFileError(
            f"{path}: Header/NumPart_ThisFile gives {counts[4]} star particles (PartType4); "
            "expected exactly 1"
        )
    return float(time), counts.astype(np.int64)


def _protodisk_name(dataset: h5py.Dataset, path: Path) -> str:
    """The array's protodisk name: its ``protodisk_name`` attribute, else the
    standard one of its dataset name, else the dataset name itself."""
    dataset_name = dataset.name.rsplit("/", 1)[-1]
    name = dataset.attrs.get("protodisk_name", NAMES_OF_DATASETS.get(dataset_name, dataset_name))
    if isinstance(name, bytes):
        name = name.decode(errors="replace")
    if not isinstance(name, str) or not name:
        raise InputFileError(
            f"{path}: {dataset.name.lstrip('/')}: protodisk_name is {name!r}; expected a name"
        )
    return name


def _read_array(dataset: h5py.Dataset, name: str, count: int, path: Path) -> np.ndarray:
    """The values of one dataset, after its dtype, shape and stored size are checked."""
    where = f"{path}: {dataset.name.lstrip('/')} ({name})"
    kinds = "iu" if name == "id" else "iuf"
    if dataset.dtype.kind not in kinds:
        expected = "integers" if name == "id" else "numbers"
        raise InputFileError(f"{where}: dtype {dataset.dtype}; expected {expected}")
    tail = (COMMON_FIELDS | GAS_FIELDS).get(name)
    shape = dataset.shape
    if shape is None or not shape or shape[0] != count or (tail is not None and shape[1:] != tail):
        expected = f"({count}, ...)" if tail is None else str((count, *tail))
        raise InputFileError(
            f"{where}: shape {shape}; expected {expected} for the header's {count} particles"
        )
    stored = dataset.id.get_storage_size()
    if dataset.compression is None and stored < dataset.nbytes:
        raise InputFileError(
            f"{where}: {stored} bytes stored of its {dataset.nbytes}; the data were never written"
        )
    values = dataset[()]
    check_values(where, name, values)
    return values


def _read_family(f: h5py.File, family: str, count: int, path: Path) -> dict[str, np.ndarray]:
    group_name = PART_TYPES[family]
    group = f.get(group_name)
    if not isinstance(group, h5py.Group):
        raise InputFileError(f"{path}: no group {group_name} ({family}); not a protodisk snapshot")
    arrays: dict[str, np.ndarray] = {}
    for key in group:
        dataset = group.get(key)
        if not isinstance(dataset, h5py.Dataset):
            raise InputFileError(f"{path}: {group_name}/{key} is not a dataset; expected arrays")
        if DERIVED_ATTRIBUTE in dataset.attrs:
            continue  # written for other readers (InternalEnergy) from arrays read here
        name = _protodisk_name(dataset, path)
        if name in arrays:
            raise InputFileError(f"{path}: {group_name} holds two arrays named {name!r}")
        arrays[name] = _read_array(dataset, name, count, path)
    expected = COMMON_FIELDS | (GAS_FIELDS if family == "gas" else {})
    missing = sorted(set(expected) - set(arrays))
    if missing:
        datasets = [DATASETS[name][0] for name in missing]
        raise InputFileError(f"{path}: {group_name} ({family}) has no {', '.join(datasets)}")
    return arrays


def _metadata(f: h5py.File, path: Path) -> dict:
    """The builder's description (JSON in ``protodisk/metadata``); {} in files without it."""
    meta = f.get("protodisk")
    if meta is None or "metadata" not in meta.attrs:
        return {}
    text = meta.attrs["metadata"]
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    try:
        metadata = json.loads(text) if isinstance(text, str) else None
    except json.JSONDecodeError as error:
        raise InputFileError(f"{path}: protodisk/metadata is not JSON ({error})") from None
    if not isinstance(metadata, Mapping):
        raise InputFileError(f"{path}: protodisk/metadata is {text!r}; expected a JSON object")
    return dict(metadata)


def _read(f: h5py.File, path: Path) -> Snapshot:
    time, counts = _header(f, path)
    families = {
        family: _read_family(f, family, int(counts[int(group[-1])]), path)
        for family, group in PART_TYPES.items()
    }
    return Snapshot(**families, time=time, metadata=_metadata(f, path))
