"""Fuzzing the file readers: generated HDF5 snapshots (a valid one with its
header attributes, counts, array shapes, dtypes and values mutated, NaN,
infinities and negatives among them, or its bytes cut or flipped) and
generated tipsy files (random header fields, bodies of the promised size or
not, auxiliary .iord and .param files): ``Snapshot.load`` and ``read_tipsy``
either succeed or raise one of protodisk's named errors, and never change a
file they read.

``PROTODISK_FUZZ_EXAMPLES`` sets the number of examples per surface (default 200).
"""

import os
import shutil
import struct
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from protodisk import ic
from protodisk.errors import ProtodiskError
from protodisk.io import read_tipsy
from protodisk.io.tipsy import AU_IN_KPC, DARK_FIELDS, GAS_FIELDS, STAR_FIELDS
from protodisk.snapshot import Snapshot

EXAMPLES = int(os.environ.get("PROTODISK_FUZZ_EXAMPLES", "200"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

#: Numbers that break readers: NaN, infinities, negatives, zeros, extremes.
SPECIAL = st.sampled_from(
    [np.nan, np.inf, -np.inf, -1.0, 0.0, -0.0, 1e308, -1e308, 5e-324, 2.0**31, -(2.0**63)]
)
NUMBERS = st.one_of(SPECIAL, st.floats(allow_nan=True, allow_infinity=True))
DTYPES = st.sampled_from(["f8", "f4", "f2", "i8", "i4", "u1", "u8", "?", "c16", "S4"])
#: Gas particles of the valid snapshot (with one star and two planets).
N_GAS = 100
#: Array lengths: the families' own and others.
LENGTHS = st.one_of(st.sampled_from([N_GAS, 1, 2]), st.integers(0, N_GAS + 2))
GROUPS = ("PartType0", "PartType4", "PartType5")
DATASETS = ("Coordinates", "Velocities", "Masses", "ParticleIDs", "Softening", "Temperature")


def contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def assert_named_error_or_success(read, folder: Path) -> None:
    before = contents(folder)
    try:
        read()
    except ProtodiskError:
        pass
    assert contents(folder) == before


# HDF5 snapshots ---------------------------------------------------------------


@pytest.fixture(scope="module")
def valid_snapshot(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz_h5") / "valid.h5"
    ic.disk(ic.Star(), ic.Disk(), [ic.Planet(), ic.Planet(semi_major_axis_au=9.0)], N_GAS).save(
        path
    )
    return path


def _array(draw, count: int) -> np.ndarray:
    shape = draw(
        st.sampled_from([(count,), (count, 3), (count + 1,), (max(count - 1, 0), 3), (), (2, 2, 2)])
    )
    dtype = np.dtype(draw(DTYPES))
    if dtype.kind == "S":
        return np.full(shape, b"junk", dtype=dtype)
    values = np.ones(shape) * draw(NUMBERS)
    with np.errstate(invalid="ignore", over="ignore"):
        return values.astype(dtype) if dtype.kind in "fc" else np.nan_to_num(values).astype(dtype)


@st.composite
def h5_mutations(draw):
    """Edits to apply (to an open h5py.File) in turn."""
    edits = []
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["attr", "element", "replace", "delete", "name", "bytes"]))
        group = draw(st.sampled_from(GROUPS))
        dataset = draw(st.sampled_from(DATASETS))
        if kind == "attr":
            key = draw(st.sampled_from(["Time", "NumPart_ThisFile", "metadata"]))
            value = draw(
                st.one_of(
                    NUMBERS,
                    st.lists(st.integers(-(2**40), 2**40), min_size=0, max_size=8).map(np.array),
                    st.text(max_size=12),
                    st.sampled_from(["{}", "[1]", "null", '{"a": 1}', "{"]),
                )
            )
            edits.append(("attr", key, value))
        elif kind == "element":
            edits.append(
                ("element", f"{group}/{dataset}", draw(st.integers(0, N_GAS)), draw(NUMBERS))
            )
        elif kind == "replace":
            edits.append(("replace", f"{group}/{dataset}", _array(draw, draw(LENGTHS))))
        elif kind == "delete":
            edits.append(("delete", draw(st.sampled_from([group, f"{group}/{dataset}", "Header"]))))
        elif kind == "name":
            name = draw(
                st.one_of(st.sampled_from(["pos", "mass", "id", "h", ""]), st.text(max_size=5))
            )
            edits.append(("name", f"{group}/{dataset}", name))
        else:
            edits.append(
                (
                    "bytes",
                    draw(st.integers(0, 10**6)),
                    draw(st.integers(0, 255)),
                    draw(st.booleans()),
                )
            )
    return edits


def _apply(path: Path, edit: tuple) -> None:
    kind = edit[0]
    if kind == "bytes":
        raw = bytearray(path.read_bytes())
        if not raw:  # cut to nothing by an earlier edit
            return
        offset, value, truncate = edit[1] % len(raw), edit[2], edit[3]
        path.write_bytes(
            bytes(raw[:offset])
            if truncate
            else bytes(raw[:offset] + bytes([value]) + raw[offset + 1 :])
        )
        return
    try:
        with h5py.File(path, "r+") as f:
            if kind == "attr":
                target = (
                    f["protodisk"]
                    if edit[1] == "metadata" and "protodisk" in f
                    else f.get("Header")
                )
                if target is not None:
                    target.attrs[edit[1]] = edit[2]
            elif kind == "element" and isinstance(f.get(edit[1]), h5py.Dataset):
                data = f[edit[1]][()]
                if data.ndim and data.dtype.kind in "fiu":
                    with np.errstate(invalid="ignore", over="ignore"):
                        data[edit[2] % len(data)] = edit[3] if data.dtype.kind == "f" else 0
                    f[edit[1]][...] = data
            elif kind == "replace" and edit[1] in f:
                del f[edit[1]]
                f[edit[1]] = edit[2]
            elif kind == "delete" and edit[1] in f:
                del f[edit[1]]
            elif kind == "name" and edit[1] in f:
                f[edit[1]].attrs["protodisk_name"] = edit[2]
    except (OSError, RuntimeError, KeyError, ValueError, TypeError):
        pass  # an earlier edit broke the file for h5py too: the reader gets it as it is


@FUZZ
@given(edits=h5_mutations())
def test_snapshot_load_succeeds_or_raises_a_named_error(valid_snapshot, edits):
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        path = folder / "s.h5"
        shutil.copy(valid_snapshot, path)
        for edit in edits:
            _apply(path, edit)
        assert_named_error_or_success(lambda: Snapshot.load(path), folder)


# tipsy --------------------------------------------------------------------------

#: Counts that no writer makes: negative, huge, or beyond the file.
ODD_COUNTS = st.one_of(st.integers(-3, 12), st.sampled_from([-(2**31), 2**30, 2**31 - 1]))


@st.composite
def tipsy_header(draw):
    """(n, ndim, n_gas, n_dark, n_star): three in four as a writer makes them."""
    if draw(st.sampled_from(["writer"] * 3 + ["odd"])) == "writer":
        n_gas, n_dark, n_star = (
            draw(st.integers(0, 12)),
            draw(st.integers(0, 5)),
            draw(st.integers(0, 1)),
        )
        return n_gas + n_dark + n_star, 3, n_gas, n_dark, n_star
    n_gas, n_dark, n_star = draw(ODD_COUNTS), draw(ODD_COUNTS), draw(ODD_COUNTS)
    n = draw(st.one_of(st.just(n_gas + n_dark + n_star), st.integers(-5, 40)))
    n = (n + 2**31) % 2**32 - 2**31  # an int32, as a writer would wrap it
    return n, draw(st.sampled_from([3, 2, 0, -1, 7])), n_gas, n_dark, n_star


def rarely(draw) -> bool:
    """True one time in four: each fault of a tipsy example, so that some are whole."""
    return draw(st.integers(0, 3)) == 0


@st.composite
def tipsy_files(draw):
    """(tipsy bytes, .iord bytes or None, .param text or None, pass the param by name)."""
    order = draw(st.sampled_from([">", "<"]))
    n, ndim, n_gas, n_dark, n_star = draw(tipsy_header())
    time = draw(NUMBERS) if rarely(draw) else draw(st.floats(0, 1e3))
    header = struct.pack(order + "diiiiii", time, n, ndim, n_gas, n_dark, n_star, 0)
    sizes = [(len(GAS_FIELDS), n_gas), (len(DARK_FIELDS), n_dark), (len(STAR_FIELDS), n_star)]
    floats = sum(fields * count for fields, count in sizes if 0 <= count <= 12)
    values = np.array(
        draw(st.lists(st.floats(0.125, 1e3, width=32), min_size=floats, max_size=floats))
    )
    if floats and rarely(draw):
        values[draw(st.integers(0, floats - 1))] = draw(NUMBERS)
    with np.errstate(over="ignore"):
        body = values.astype(f"{order}f4").tobytes()
    if rarely(draw):
        cut = draw(st.sampled_from(["half", "one byte more", "random"]))
        body = {
            "half": body[: len(body) // 2],
            "one byte more": body + b"\0",
            "random": draw(st.binary(max_size=600)),
        }[cut]
    listed = min(max(n, 0), 64)  # ids of every particle of a small file
    valid_ids = struct.pack(order + "i", listed) + np.arange(listed, dtype=f"{order}i4").tobytes()
    ids = {
        "none": None,
        "valid": valid_ids,
        "bytes": draw(st.binary(max_size=64)),
        "binary": struct.pack(order + "i", listed + 1) + valid_ids[4:],
        "text": "\n".join(
            map(str, [listed, *draw(st.lists(st.integers(-(2**70), 2**70)))])
        ).encode(),
    }[draw(st.sampled_from(["none", "valid"] * 3 + ["bytes", "binary", "text"]))]
    unit = st.one_of(
        st.floats(1e-12, 1e12).map(repr),
        NUMBERS.map(repr),
        st.sampled_from(["abc", "", "1e400", repr(AU_IN_KPC)]),
    )
    kind = draw(st.sampled_from(["none", "units"] * 3 + ["text", "one unit"]))
    param = {
        "none": lambda: None,
        "units": lambda: "dKpcUnit = {}\ndMsolUnit = {}\n".format(*draw(st.tuples(unit, unit))),
        "text": lambda: draw(st.text(max_size=40)),
        "one unit": lambda: f"achOutName = other\ndKpcUnit = {draw(unit)}\n",
    }[kind]()
    return header + body, ids, param, draw(st.booleans())


@FUZZ
@given(files=tipsy_files())
def test_read_tipsy_succeeds_or_raises_a_named_error(files):
    raw, ids, param, by_name = files
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        path = folder / "disk.00100"
        path.write_bytes(raw)
        if ids is not None:
            (folder / "disk.00100.iord").write_bytes(ids)
        if param is not None:
            (folder / "disk.param").write_text(param)
        named = folder / "disk.param" if by_name and param is not None else None
        assert_named_error_or_success(lambda: read_tipsy(path, param=named), folder)
