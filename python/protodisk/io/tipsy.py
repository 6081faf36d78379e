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
``NAME.iord``. Reading converts from the units of a ``.param`` file in the
same folder when there is one (Gasoline's convention), else takes the file
to be in protodisk's units. A file whose star struct is empty takes its most
massive dark particle as the star.
"""

from __future__ import annotations

import math
import re
import struct
from pathlib import Path

import numpy as np
from astropy import units as u

from protodisk.snapshot import Snapshot

HEADER_BYTES = 32
GAS_FIELDS = ("mass", "x", "y", "z", "vx", "vy", "vz", "rho", "temp", "eps", "metals", "phi")
DARK_FIELDS = ("mass", "x", "y", "z", "vx", "vy", "vz", "eps", "phi")
STAR_FIELDS = ("mass", "x", "y", "z", "vx", "vy", "vz", "metals", "tform", "eps", "phi")

#: One AU in kpc, for the .param file.
AU_IN_KPC = float((1 * u.au).to_value(u.kpc))


class TipsyError(ValueError):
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
            return time, n_gas, n_dark, n_star, order
    raise TipsyError(f"{path}: not a tipsy file (no valid dimension count in either byte order)")


def _param_units(path: Path) -> tuple[float, float] | None:
    """(length in AU, mass in Msun) of the file's units from a .param file beside it."""
    for param in sorted(path.parent.glob("*.param")):
        text = param.read_text(errors="replace")
        found = {
            key: float(value)
            for key, value in re.findall(r"^\s*(dKpcUnit|dMsolUnit)\s*=\s*([^\s#]+)", text, re.M)
        }
        if "dKpcUnit" in found and "dMsolUnit" in found:
            return found["dKpcUnit"] / AU_IN_KPC, found["dMsolUnit"]
    return None


def _read_iord(path: Path, n: int, order: str) -> np.ndarray | None:
    aux = path.with_name(path.name + ".iord")
    if not aux.is_file():
        return None
    raw = aux.read_bytes()
    if len(raw) == 4 * (n + 1) and struct.unpack(order + "i", raw[:4])[0] == n:
        return np.frombuffer(raw[4:], dtype=f"{order}i4").astype(np.int64)
    lines = raw.decode(errors="replace").split()
    if lines and lines[0] == str(n) and len(lines) == n + 1:
        return np.array(lines[1:], dtype=np.int64)
    raise TipsyError(f"{aux}: not an auxiliary array of {n} entries")


def read_tipsy(path: str | Path) -> Snapshot:
    """Reads a tipsy file into a Snapshot in protodisk's units.

    Sizes are checked against the header before any particle is read.
    """
    path = Path(path)
    if not path.is_file():
        raise TipsyError(f"{path}: no such file")
    raw = path.read_bytes()
    time, n_gas, n_dark, n_star, order = _parse_header(raw, path)
    gas_t, dark_t, star_t = (_struct(f, order) for f in (GAS_FIELDS, DARK_FIELDS, STAR_FIELDS))
    expected = HEADER_BYTES + n_gas * gas_t.itemsize + n_dark * dark_t.itemsize
    expected += n_star * star_t.itemsize
    if len(raw) != expected:
        state = "truncated" if len(raw) < expected else "longer than its header says"
        raise TipsyError(
            f"{path}: {state}: the header promises {n_gas} gas, {n_dark} dark and {n_star} star "
            f"particles ({expected} bytes) but the file has {len(raw)} bytes"
        )
    offset = HEADER_BYTES
    blocks = []
    for count, dtype in ((n_gas, gas_t), (n_dark, dark_t), (n_star, star_t)):
        blocks.append(np.frombuffer(raw, dtype=dtype, count=count, offset=offset))
        offset += count * dtype.itemsize
    gas, dark, stars = blocks
    if n_star > 1:
        raise TipsyError(f"{path}: {n_star} star particles; protodisk runs have exactly one star")
    if n_star == 0 and n_dark == 0:
        raise TipsyError(f"{path}: no star and no dark particle to take as the star")
    length, mass = _param_units(path) or (1.0, 1.0)
    velocity = math.sqrt(mass / length)
    ids = _read_iord(path, n_gas + n_dark + n_star, order)
    if ids is None:
        ids = np.arange(n_gas + n_dark + n_star, dtype=np.int64)

    def family(block: np.ndarray, id_slice: slice) -> dict[str, np.ndarray]:
        return {
            "id": ids[id_slice],
            "mass": block["mass"].astype(np.float64) * mass,
            "pos": np.column_stack([block[c] for c in "xyz"]).astype(np.float64) * length,
            "vel": np.column_stack([block["v" + c] for c in "xyz"]).astype(np.float64) * velocity,
            "softening": block["eps"].astype(np.float64) * length,
        }

    gas_arrays = family(gas, slice(0, n_gas)) | {"temperature": gas["temp"].astype(np.float64)}
    dark_arrays = family(dark, slice(n_gas, n_gas + n_dark))
    if n_star == 1:
        star_arrays = family(stars, slice(n_gas + n_dark, None))
        planet_arrays = dark_arrays
    else:
        heaviest = int(np.argmax(dark_arrays["mass"]))
        keep = np.arange(n_dark) != heaviest
        star_arrays = {k: v[[heaviest]] for k, v in dark_arrays.items()}
        planet_arrays = {k: v[keep] for k, v in dark_arrays.items()}
    return Snapshot(
        gas=gas_arrays,
        star=star_arrays,
        planets=planet_arrays,
        time=time * length**1.5 / math.sqrt(mass),
        metadata={
            "source": str(path),
            "format": "tipsy",
            "byte_order": "big" if order == ">" else "little",
        },
    )


def write_tipsy(snap: Snapshot, path: str | Path, big_endian: bool = True) -> None:
    """Writes a Snapshot as standard tipsy (XDR big-endian by default), with
    ``NAME.param`` (units) and ``NAME.iord`` (ids) beside it."""
    path = Path(path)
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
    with open(path, "wb") as f:
        f.write(header)
        for block in (gas, fill(dark_t, snap.planets), fill(star_t, snap.star)):
            f.write(block.tobytes())
    ids = np.concatenate([snap.gas["id"], snap.planets["id"], snap.star["id"]]).astype(f"{order}i4")
    with open(path.with_name(path.name + ".iord"), "wb") as f:
        f.write(struct.pack(order + "i", len(ids)))
        f.write(ids.tobytes())
    path.with_name(path.stem + ".param").write_text(
        f"# protodisk code units: 1 AU, 1 Msun, G = 1\ndKpcUnit = {AU_IN_KPC!r}\ndMsolUnit = 1.0\n"
    )
