"""Every validation script, one report each under validation/reports/.

python validation/run_all.py            # full sizes: hours on a workstation
python validation/run_all.py --quick    # small sizes: minutes

Exits 1 when any report has a figure outside its pass band.
"""

from __future__ import annotations

import sys
import time

import disk
import evrard
import migration
import shocks
import studies
import timestep
from common import Report, arguments

#: (script, extra arguments) in the order they run.
SCRIPTS = [
    (shocks, []),
    (evrard, []),
    (disk, []),
    (migration, ["--case", "standard"]),
    (migration, ["--case", "2d"]),
    (migration, ["--case", "gap"]),
    (studies, []),
    (timestep, []),
]


def main(argv: list[str] | None = None) -> list[Report]:
    args = arguments(__doc__.splitlines()[0], argv)
    common = ["--size", args.size, "--out", str(args.out)]
    if args.threads:
        common += ["--threads", str(args.threads)]
    reports = []
    for script, extra in SCRIPTS:
        start = time.monotonic()
        report = script.main(extra + common)
        verdict = "PASS" if report.passed else f"FAIL ({'; '.join(report.failures)})"
        print(f"{report.path} ({time.monotonic() - start:.0f} s): {verdict}", flush=True)
        reports.append(report)
    failed = [r.name for r in reports if not r.passed]
    print(
        f"{len(reports) - len(failed)} of {len(reports)} reports pass"
        + (f"; failing: {', '.join(failed)}" if failed else ""),
        flush=True,
    )
    return reports


if __name__ == "__main__":
    sys.exit(0 if all(report.passed for report in main(sys.argv[1:])) else 1)
