"""Which format a snapshot file is in, by its name: one rule for every file
the ``protodisk`` command reads or writes.

- ``.h5``, ``.hdf5``: protodisk's HDF5 snapshots (docs/formats.md);
- ``.tipsy``, ``.std``, ``.bin``, or a numeric extension (Gasoline and
  ChaNGa's outputs, ``disk.00100``): standard tipsy;
- anything else is refused (UsageError), so that a mistyped name never
  writes one format under another's name.
"""

from __future__ import annotations

from pathlib import Path

from protodisk.errors import UsageError

HDF5_SUFFIXES = (".h5", ".hdf5")
TIPSY_SUFFIXES = (".tipsy", ".std", ".bin")
#: The rule in a sentence, for the command's help.
RULE = (
    ".h5/.hdf5: HDF5; .tipsy/.std/.bin or a numeric extension (disk.00100): tipsy; "
    "other extensions are refused"
)


def file_format(path: str | Path, what: str) -> str:
    """ "hdf5" or "tipsy" for a snapshot file's name (see the module's rule);
    UsageError naming ``what`` (the option or argument), the name, its
    extension and the accepted ones otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix in HDF5_SUFFIXES:
        return "hdf5"
    if suffix in TIPSY_SUFFIXES or suffix[1:].isdigit():
        return "tipsy"
    raise UsageError(
        f"{what}: {str(path)!r} has extension {suffix or '(none)'!r}; expected "
        f"{' or '.join(HDF5_SUFFIXES)} (HDF5), or {', '.join(TIPSY_SUFFIXES)} or a numeric "
        "extension such as disk.00100 (tipsy)"
    )
