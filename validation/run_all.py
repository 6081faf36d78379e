"""Every validation script, one report each under validation/reports/.

python validation/run_all.py            # full sizes: hours on a workstation
python validation/run_all.py --quick    # small sizes: minutes
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import disk
import evrard
import migration
import resolution
import shocks
from common import arguments

#: (script, extra arguments) in the order they run.
SCRIPTS = [
    (shocks, []),
    (evrard, []),
    (disk, []),
    (migration, ["--case", "standard"]),
    (migration, ["--case", "2d"]),
    (migration, ["--case", "gap"]),
    (resolution, []),
]


def main(argv: list[str] | None = None) -> list[Path]:
    args = arguments(__doc__.splitlines()[0], argv)
    common = ["--size", args.size, "--out", str(args.out)]
    if args.threads:
        common += ["--threads", str(args.threads)]
    written = []
    for script, extra in SCRIPTS:
        start = time.monotonic()
        path = script.main(extra + common)
        print(f"{path} ({time.monotonic() - start:.0f} s)", flush=True)
        written.append(path)
    return written


if __name__ == "__main__":
    main(sys.argv[1:])
