"""Standard tipsy binary files: read and write, big-endian (XDR) or native.

Layout: a 32-byte header (double time; int n, ndim, n_gas, n_dark, n_star;
int pad), then the gas, dark and star structs of float32 fields:

- gas:  mass, x, y, z, vx, vy, vz, rho, temp, eps, metals, phi
- dark: mass, x, y, z, vx, vy, vz, eps, phi
- star: mass, x, y, z, vx, vy, vz, metals, tform, eps, phi

protodisk writes the gas as gas, the star as the one star particle and the
planets as dark particles, in code units (AU, Msun, G = 1), with
``NAME.param`` beside the file (dKpcUnit, dMsolUnit) so that pynbody and
Gasoline know the units, and the ids as the binary auxiliary array
``NAME.iord``. Reading converts from the units (dKpcUnit, dMsolUnit) of the
parameter file given, else of the one in the same folder that belongs to the
snapshot by Gasoline/ChaNGa naming (its ``achOutName`` is the snapshot's name
less its numeric suffix, or its own name is: ``disk.00100`` and
``disk.tipsy`` belong to ``disk.param``), else takes the file to be in
protodisk's units; the snapshot's metadata say which (``param_file``). A
file whose star struct is empty takes its most massive dark particle as the
star.
"""

from __future__ import annotations

import logging
import math
import re
import struct
from pathlib import Path

import numpy as np
from astropy import units as u

from protodisk.atomic import write_bytes, write_text
from protodisk.errors import FormatLimitError, InputFileError
from protodisk.snapshot import Snapshot, check_values

log = logging.getLogger(__name__)

HEADER_BYTES = 32
GAS_FIELDS = ("mass", "x", "y", "z", "vx", "vy", "vz", "rho", "temp", "eps", "metals", "phi")
DARK_FIELDS = ("mass", "x", "y", "z", "vx", "vy", "vz", "eps", "phi")
STAR_FIELDS = ("mass", "x", "y", "z", "vx", "vy", "vz", "metals", "tform", "eps", "phi")

#: One AU in kpc, for the .param file.
AU_IN_KPC = float((1 * u.au).to_value(u.kpc))
#: The range of tipsy's int32 counts and ids (the .iord array).
INT32_RANGE = (-(2**31), 2**31 - 1)
#: Parameter-file keys of the units: kpc per length unit, Msun per mass unit.
UNIT_KEYS = ("dKpcUnit", "dMsolUnit")


class TipsyError(InputFileError):
    """A tipsy file that cannot be read; the message names the file and the problem."""


def _struct(fields: tuple[str, ...], byte_order: str) -> np.dtype:
    return np.dtype([(name, f"{byte_order}f4") for name in fields])


def _parse_header(raw: bytes, path: Path) -> tuple[float, int, int, int, str]:
    if len(raw) < HEADER_BYTES:
        raise TipsyError(f"{path}: {len(raw)} bytes, shorter than the 32-byte tipsy header")
    for order in (">", "<"):
        time, n, ndim, n_gas, n_dark, n_star, _ = struct.unpack(order + "diiiiii", raw[:32])
        if ndim in (2, 3) and min(n, n_gas, n_dark, n_star) >= 0:
            if n != n_gas + n_dark + n_star:
                raise TipsyError(
                    f"{path}: header counts disagree: {n} particles but {n_gas} gas + "
                    f"{n_dark} dark + {n_star} star"
                )
            if not math.isfinite(time):
                raise TipsyError(f"{path}: header time {time!r}; expected a finite number")
            return time, n_gas, n_dark, n_star, order
    raise TipsyError(f"{path}: not a tipsy file (no valid dimension count in either byte order)")


def _read_bytes(path: Path) -> bytes:
    """The bytes of a file, or TipsyError naming it when it cannot be read."""
    try:
        return path.read_bytes()
    except OSError as error:
        raise TipsyError(f"{path}: cannot be read ({error.strerror or error})") from None


def _param_values(param: Path) -> dict[str, str]:
    """The ``key = value`` lines of a Gasoline/ChaNGa parameter file (comments dropped)."""
    text = _read_bytes(param).decode(errors="replace")
    return {
        key: value.strip().strip("\"'")
        for key, value in re.findall(r"^\s*(\w+)\s*=\s*([^#\n]*)", text, re.M)
    }


def _run_names(path: Path) -> set[str]:
    """The names a snapshot's run may have: its name less its extension, then
    less each numeric suffix (``disk.00100.std`` → ``disk.00100``, ``disk``)."""
    name = path.stem
    names = {name}
    while Path(name).suffix[1:].isdigit():
        name = Path(name).stem
        names.add(name)
    return names


def _matching_param(path: Path) -> Path | None:
    """The parameter file beside a snapshot that belongs to it by Gasoline/ChaNGa
    naming: its achOutName, or its own name, is one of the snapshot's run names."""
    names = _run_names(path)
    matches = []
    for param in sorted(path.parent.glob("*.param")):
        out_name = Path(_param_values(param).get("achOutName", "")).name
        if param.stem in names or out_name in names:
            matches.append(param)
    if len(matches) > 1:
        raise TipsyError(
            f"{path}: parameter files {', '.join(p.name for p in matches)} all belong to the "
            "snapshot by name; name the one to use (param=, or --param)"
        )
    return matches[0] if matches else None


def _units(path: Path, param: Path | None) -> tuple[Path | None, float, float]:
    """(parameter file used, length unit in AU, mass unit in Msun) of a tipsy file.

    A parameter file named by the caller must give both units; one found by
    name beside the snapshot that gives neither is not a units file (skipped).
    """
    if param is not None and not param.is_file():
        raise TipsyError(f"{param}: no such parameter file (given for {path})")
    used = param if param is not None else _matching_param(path)
    values = {} if used is None else _param_values(used)
    given = [key for key in UNIT_KEYS if key in values]
    if used is None or (param is None and not given):
        if used is not None:
            log.info("%s: %s gives no units (dKpcUnit, dMsolUnit); not used", path, used)
        return None, 1.0, 1.0
    if len(given) < len(UNIT_KEYS):
        raise TipsyError(
            f"{used}: no {' or '.join(k for k in UNIT_KEYS if k not in values)}; expected "
            f"both {' and '.join(UNIT_KEYS)} (the units of {path.name})"
        )
    units = []
    for key in UNIT_KEYS:
        try:
            number = float(values[key])
        except ValueError:
            number = math.nan
        if not (math.isfinite(number) and number > 0):
            raise TipsyError(f"{used}: {key} = {values[key]!r}; expected a number > 0")
        units.append(number)
    return used, units[0] / AU_IN_KPC, units[1]


def _read_iord(path: Path, n: int, order: str) -> np.ndarray | None:
    """Ids from the auxiliary ``NAME.iord`` (binary or ASCII), or None without one."""
    aux = path.with_name(path.name + ".iord")
    if not aux.is_file():
        return None
    raw = _read_bytes(aux)
    if len(raw) == 4 * (n + 1) and struct.unpack(order + "i", raw[:4])[0] == n:
        return np.frombuffer(raw[4:], dtype=f"{order}i4").astype(np.int64)
    lines = raw.decode(errors="replace").split()
    if lines and lines[0] == str(n) and len(lines) == n + 1:
        try:
            return np.array([int(line) for line in lines[1:]], dtype=np.int64)
        except (ValueError, OverflowError):
            pass
    raise TipsyError(f"{aux}: not an auxiliary array of {n} integer entries")


def _converted(block: np.ndarray, length: float, mass: float) -> dict[str, np.ndarray]:
    """Mass (Msun), pos (AU), vel (AU per code time) and softening (AU) of a struct
    block in units of ``length`` AU and ``mass`` Msun (G = 1 in both)."""
    velocity = np.sqrt(np.float64(mass) / length)
    return {
        "mass": block["mass"].astype(np.float64) * mass,
        "pos": np.column_stack([block[c] for c in "xyz"]).astype(np.float64) * length,
        "vel": np.column_stack([block["v" + c] for c in "xyz"]).astype(np.float64) * velocity,
        "softening": block["eps"].astype(np.float64) * length,
    }


def read_tipsy(path: str | Path, param: str | Path | None = None) -> Snapshot:
    """Reads a tipsy file into a Snapshot in protodisk's units (AU, Msun, code time).

    The units are those of ``param`` (a Gasoline/ChaNGa parameter file with
    dKpcUnit and dMsolUnit) when given, else of the parameter file beside the
    snapshot that belongs to it by name (see the module's notes), else
    protodisk's own; the metadata name the file used (``param_file``, None
    for none) and the log says it. Sizes are checked against the header
    before any particle is read, and the values (finite, masses >= 0,
    softenings > 0) before the Snapshot is made; errors are TipsyError
    (an InputFileError) naming the file, the count or field and the value.
    """
    path = Path(path)
    if not path.is_file():
        raise TipsyError(f"{path}: no such file")
    raw = _read_bytes(path)
    time, n_gas, n_dark, n_star, order = _parse_header(raw, path)
    gas_t, dark_t, star_t = (_struct(f, order) for f in (GAS_FIELDS, DARK_FIELDS, STAR_FIELDS))
    expected = HEADER_BYTES + n_gas * gas_t.itemsize + n_dark * dark_t.itemsize
    expected += n_star * star_t.itemsize
    size = len(raw)
    if size != expected:
        state = "truncated" if size < expected else "longer than its header says"
        raise TipsyError(
            f"{path}: {state}: the header promises {n_gas} gas, {n_dark} dark and {n_star} star "
            f"particles ({expected} bytes) but the file has {size} bytes"
        )
    if n_star > 1:
        raise TipsyError(f"{path}: {n_star} star particles; protodisk runs have exactly one star")
    if n_star == 0 and n_dark == 0:
        raise TipsyError(f"{path}: no star and no dark particle to take as the star")
    used, length, mass = _units(path, None if param is None else Path(param))
    if used is None:
        log.info("%s: no parameter file given or matching; read in protodisk units", path)
    else:
        log.info("%s: units from %s: %.6g AU, %.6g Msun", path, used, length, mass)
    offset = HEADER_BYTES
    blocks = []
    for count, dtype in ((n_gas, gas_t), (n_dark, dark_t), (n_star, star_t)):
        blocks.append(np.frombuffer(raw, dtype=dtype, count=count, offset=offset))
        offset += count * dtype.itemsize
    gas, dark, stars = blocks
    ids = _read_iord(path, n_gas + n_dark + n_star, order)
    if ids is None:
        ids = np.arange(n_gas + n_dark + n_star, dtype=np.int64)

    def family(block: np.ndarray, id_slice: slice, kind: str) -> dict[str, np.ndarray]:
        with np.errstate(over="ignore"):  # extreme units: refused as non-finite just below
            arrays = {"id": ids[id_slice], **_converted(block, length, mass)}
        if kind == "gas":
            arrays["temperature"] = block["temp"].astype(np.float64)
        for name, values in arrays.items():
            check_values(f"{path}: {kind} {name}", name, values, TipsyError)
        return arrays

    gas_arrays = family(gas, slice(0, n_gas), "gas")
    dark_arrays = family(dark, slice(n_gas, n_gas + n_dark), "dark")
    if n_star == 1:
        star_arrays = family(stars, slice(n_gas + n_dark, None), "star")
        planet_arrays = dark_arrays
    else:
        heaviest = int(np.argmax(dark_arrays["mass"]))
        keep = np.arange(n_dark) != heaviest
        star_arrays = {k: v[[heaviest]] for k, v in dark_arrays.items()}
        planet_arrays = {k: v[keep] for k, v in dark_arrays.items()}
    with np.errstate(over="ignore"):  # extreme units: caught as non-finite below
        code_time = float(np.float64(time) * np.float64(length) ** 1.5 / math.sqrt(mass))
    if not math.isfinite(code_time):
        raise TipsyError(
            f"{path}: header time {time!r} in the units of {used} is {code_time!r} in code "
            "units; expected a finite number"
        )
    return Snapshot(
        gas=gas_arrays,
        star=star_arrays,
        planets=planet_arrays,
        time=code_time,
        metadata={
            "source": str(path),
            "format": "tipsy",
            "byte_order": "big" if order == ">" else "little",
            "param_file": None if used is None else str(used),
            "length_unit_au": length,
            "mass_unit_msun": mass,
        },
    )


def _check_int32(path: Path, snap: Snapshot) -> None:
    """Refuses counts and ids that tipsy's int32 fields cannot hold (FormatLimitError)."""
    low, high = INT32_RANGE
    total = sum(snap.count(family) for family in ("gas", "planets", "star"))
    if total > high:
        raise FormatLimitError(f"{path}: {total} particles; tipsy's int32 count holds {high}")
    for family in ("gas", "planets", "star"):
        ids = getattr(snap, family)["id"]
        outside = (ids < low) | (ids > high)
        if outside.any():
            k = int(np.argmax(outside))
            raise FormatLimitError(
                f"{path}: {family} id {int(ids[k])} at particle {k} does not fit tipsy's int32 "
                f"ids (NAME.iord holds {low} to {high})"
            )


def write_tipsy(snap: Snapshot, path: str | Path, big_endian: bool = True) -> None:
    """Writes a Snapshot as standard tipsy (XDR big-endian by default), with
    ``NAME.param`` (units: 1 AU, 1 Msun) and ``NAME.iord`` (ids) beside it.

    Each file is written atomically; ids or counts that do not fit tipsy's
    int32 raise FormatLimitError before any file is touched.
    """
    path = Path(path)
    _check_int32(path, snap)
    order = ">" if big_endian else "<"
    gas_t, dark_t, star_t = (_struct(f, order) for f in (GAS_FIELDS, DARK_FIELDS, STAR_FIELDS))
    n_gas, n_dark, n_star = snap.count("gas"), snap.count("planets"), snap.count("star")

    def fill(dtype: np.dtype, arrays: dict[str, np.ndarray]) -> np.ndarray:
        block = np.zeros(len(arrays["id"]), dtype=dtype)
        block["mass"] = arrays["mass"]
        for k, c in enumerate("xyz"):
            block[c] = arrays["pos"][:, k]
            block["v" + c] = arrays["vel"][:, k]
        block["eps"] = arrays["softening"]
        return block

    gas = fill(gas_t, snap.gas)
    gas["temp"] = snap.gas["temperature"]
    header = struct.pack(
        order + "diiiiii", snap.time, n_gas + n_dark + n_star, 3, n_gas, n_dark, n_star, 0
    )
    body = b"".join(
        block.tobytes() for block in (gas, fill(dark_t, snap.planets), fill(star_t, snap.star))
    )
    ids = np.concatenate([snap.gas["id"], snap.planets["id"], snap.star["id"]]).astype(f"{order}i4")
    write_bytes(path, header + body)
    write_bytes(
        path.with_name(path.name + ".iord"), struct.pack(order + "i", len(ids)) + ids.tobytes()
    )
    write_text(
        path.with_name(path.stem + ".param"),
        f"# protodisk code units: 1 AU, 1 Msun, G = 1\ndKpcUnit = {AU_IN_KPC!r}\ndMsolUnit = 1.0\n",
    )
