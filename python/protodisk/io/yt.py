"""Opening protodisk snapshots in yt (https://yt-project.org) with our units and
our smoothing lengths, without yt writing into or beside the snapshot.

yt's GADGET-HDF5 frontend recognises our files but, left to itself, assumes
kpc and 1e10 Msun, makes the box periodic, and computes its own smoothing
lengths when it finds no ``SmoothingLength``, caching them in a sidecar that,
for a ``.h5`` name, is the snapshot itself. ``yt_load`` gives it:

- ``unit_base`` from the file's header (``UnitLength_in_cm`` = 1 AU,
  ``UnitMass_in_g`` = 1 Msun, ``UnitVelocity_in_cm_per_s`` = the code
  velocity, so the code time is 1 yr/2π);
- a bounding box around every particle and kernel, which also makes the
  domain non-periodic (free boundaries, as in the simulation);
- our kernel: the M4 cubic spline with support 2h. yt's kernels reach to
  their smoothing length, so yt's ``smoothing_length`` (used by projections,
  slices and particle selection) is 2h while ``("PartType0", "SmoothingLength")``
  stays the h stored in the file;
- its Morton index and kd-tree files in ``index_dir`` (by default a
  temporary folder of this process), never beside the snapshot.

h5py and yt are imported only when called. The snapshot is opened read-only:
its bytes and modification time are unchanged after a yt session
(tests/test_interop_yt.py).
"""

from __future__ import annotations

import atexit
import hashlib
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from protodisk.errors import InputFileError, UsageError

if TYPE_CHECKING:
    from protodisk.snapshot import Snapshot

#: Kernel support in units of h: protodisk's M4 spline reaches 2h, yt's kernels reach hsml.
KERNEL_SUPPORT_H = 2.0
#: Header attributes that give yt's unit_base (cgs).
UNIT_ATTRIBUTES = ("UnitLength_in_cm", "UnitMass_in_g", "UnitVelocity_in_cm_per_s")
#: yt's name for the dataset type (and the IO handler) of protodisk snapshots.
DATASET_TYPE = "protodisk_gadget_hdf5"

_index_root: Path | None = None
_io_handler: type | None = None


def _default_index_dir() -> Path:
    """A temporary folder of this process for yt's index files, removed at exit."""
    global _index_root
    if _index_root is None:
        _index_root = Path(tempfile.mkdtemp(prefix="protodisk-yt-"))
        atexit.register(shutil.rmtree, _index_root, True)
    return _index_root


def _register_io_handler() -> None:
    """Registers (once) yt's GADGET-HDF5 reader with the smoothing lengths scaled to
    yt's convention (2h) where yt uses them to select and index particles."""
    global _io_handler
    if _io_handler is not None:
        return
    from yt.frontends.gadget.io import IOHandlerGadgetHDF5

    class IOHandlerProtodisk(IOHandlerGadgetHDF5):
        _dataset_type = DATASET_TYPE

        def _get_smoothing_length(
            self, data_file: object, position_dtype: object, position_shape: object
        ) -> np.ndarray:
            hsml = super()._get_smoothing_length(data_file, position_dtype, position_shape)
            return KERNEL_SUPPORT_H * hsml

    _io_handler = IOHandlerProtodisk


def unit_base(path: str | Path) -> dict[str, float]:
    """yt's ``unit_base`` for a snapshot: the header's UnitLength_in_cm (1 AU in cm),
    UnitMass_in_g (1 Msun in g) and UnitVelocity_in_cm_per_s (the code velocity in
    cm/s). Raises InputFileError naming the file when the header lacks them, and when
    the gas has no ``SmoothingLength`` (snapshots written before protodisk wrote that
    name, for which yt would compute smoothing lengths and cache them in the file:
    re-save them with ``Snapshot.load(old).save(new)``)."""
    import h5py

    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            header = f.get("Header")
            attrs = dict(header.attrs) if isinstance(header, h5py.Group) else {}
            gas = f.get("PartType0")
            has_h = isinstance(gas, h5py.Group) and "SmoothingLength" in gas
    except OSError as error:
        raise InputFileError(f"{path}: not a protodisk snapshot ({error})") from None
    missing = [key for key in UNIT_ATTRIBUTES if key not in attrs]
    if missing:
        raise InputFileError(
            f"{path}: Header has no {', '.join(missing)}; not a protodisk snapshot"
        )
    if not has_h:
        raise InputFileError(
            f"{path}: PartType0 has no SmoothingLength (a snapshot from before protodisk "
            "wrote it); yt would compute and cache its own smoothing lengths in the file. "
            "Re-save it first: Snapshot.load(old).save(new)"
        )
    return {key: float(np.asarray(attrs[key])) for key in UNIT_ATTRIBUTES}


def bounding_box(snapshot: Snapshot) -> np.ndarray:
    """A (3, 2) box in AU around every particle and every gas kernel (positions ± 2h;
    ± 0 without ``h``), widened by 1% of its size: the domain yt gets (non-periodic)."""
    gas = snapshot.gas
    support = KERNEL_SUPPORT_H * gas["h"] if "h" in gas else np.zeros(len(gas["id"]))
    low = [gas["pos"] - support[:, None]]
    high = [gas["pos"] + support[:, None]]
    for family in ("star", "planets"):
        low.append(getattr(snapshot, family)["pos"])
        high.append(getattr(snapshot, family)["pos"])
    low, high = np.concatenate(low).min(axis=0), np.concatenate(high).max(axis=0)
    margin = 0.01 * max(float(np.max(high - low)), 1e-3)
    return np.stack([low - margin, high + margin], axis=1)


def yt_load(
    path: str | Path,
    index_dir: str | Path | None = None,
    bounding_box_au: np.ndarray | None = None,
) -> object:
    """Opens a protodisk snapshot in yt with our units and smoothing lengths.

    Args:
        path: a snapshot written by ``Snapshot.save`` (with ``SmoothingLength``;
            re-save older ones first).
        index_dir: where yt may keep its Morton index and kd-tree files
            (``<name>-<hash>.ewah``, ``.kdtree``); default a temporary folder of this
            process. Never beside the snapshot.
        bounding_box_au: the domain, (3, 2) or (2, 3) in AU; default ``bounding_box``
            of the snapshot.

    Returns:
        A ``yt`` GadgetHDF5Dataset: ``code_length`` 1 AU, ``code_mass`` 1 Msun (astropy's
        value, 1.98841e33 g; yt's own ``Msun`` differs by 3e-6), ``code_velocity`` the
        protodisk velocity unit, ``code_time`` 1 yr/2π; gas in ``PartType0`` (also
        ``gas``), the star ``PartType4``, planets ``PartType5``; ``("gas",
        "smoothing_length")`` = 2h (yt's kernel support), ``("PartType0",
        "SmoothingLength")`` = h, ``("gas", "density")`` = our rho.

    Raises:
        UsageError if yt is not installed or the arguments cannot be used;
        InputFileError if the file is not a valid snapshot (``Snapshot.load``'s
        checks) with smoothing lengths and units.
    """
    try:
        from yt.frontends.gadget.api import GadgetHDF5Dataset
    except ImportError:
        raise UsageError("protodisk.io.yt_load needs yt: pip install yt") from None
    from protodisk.snapshot import Snapshot

    path = Path(path).resolve()
    snapshot = Snapshot.load(path)  # every array checked: a bad file is named here
    base = unit_base(path)
    box = bounding_box(snapshot) if bounding_box_au is None else np.asarray(bounding_box_au, float)
    if box.shape == (2, 3):
        box = box.T
    if box.shape != (3, 2) or not np.all(np.isfinite(box)) or not np.all(box[:, 1] > box[:, 0]):
        raise UsageError(f"bounding_box_au: {box.tolist()!r}; expected (3, 2) finite low < high")
    index_dir = _default_index_dir() if index_dir is None else Path(index_dir)
    index_dir.mkdir(parents=True, exist_ok=True)
    if index_dir.resolve() == path.parent:
        raise UsageError(
            f"index_dir: {index_dir} is the snapshot's folder; yt must not write beside it"
        )
    stem = f"{path.stem}-{hashlib.sha1(str(path).encode()).hexdigest()[:12]}"
    _register_io_handler()
    ds = GadgetHDF5Dataset(
        str(path),
        dataset_type=DATASET_TYPE,
        unit_base=dict(base),
        bounding_box=box,
        kernel_name="cubic",
        index_filename=str(index_dir / f"{stem}.ewah"),
    )
    ds.kdtree_filename = str(index_dir / f"{stem}.kdtree")

    def _smoothing_length(field: object, data: object) -> object:
        return KERNEL_SUPPORT_H * data["PartType0", "SmoothingLength"]

    ds.add_field(
        ("PartType0", "smoothing_length"),
        function=_smoothing_length,
        sampling_type="particle",
        units="code_length",
        force_override=True,
    )
    return ds
