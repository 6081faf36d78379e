"""The planet-free standard disk kept for 20 orbits at 5 AU: Σ(R) and Q(R)
before and after. The inner edge drifts (it is not in equilibrium with the
missing gas inside 1 AU); the bulk must hold.

    python validation/disk.py [--size tiny|quick|full] [--out DIR]
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from common import Report, arguments, plt

from protodisk import Simulation, analysis, ic
from protodisk.config import RunFile

#: (gas particles, orbits at 5 AU).
SIZES = {"tiny": (1500, 0.25), "quick": (20_000, 2.0), "full": (100_000, 20.0)}
BULK_AU = (4.0, 20.0)


def main(argv: list[str] | None = None) -> Path:
    args = arguments(__doc__.splitlines()[0], argv)
    n, orbits = SIZES[args.size]
    period_years = 5.0**1.5
    run = RunFile.model_validate(
        {
            "planets": [],
            "initial_conditions": {"n_particles": n},
            "t_end_years": orbits * period_years,
        }
    )
    report = Report("disk", "The planet-free standard disk", args.size, args.out)
    first = ic.from_run_file(run)
    with tempfile.TemporaryDirectory() as run_dir:
        sim = Simulation(
            first, run.simulation_config(), run_dir=Path(run_dir), threads=args.threads
        )
        sim.run(run.t_end_years, progress=False)
        last = sim.snapshot()
        table = sim.diagnostics()
    edges = np.geomspace(1.0, 25.0, 25)
    centres, sigma_0 = analysis.surface_density(first, edges)
    _, sigma_1 = analysis.surface_density(last, edges)
    _, q_0 = analysis.toomre_q_profile(first, edges)
    _, q_1 = analysis.toomre_q_profile(last, edges)
    bulk = (centres > BULK_AU[0]) & (centres < BULK_AU[1])
    change = sigma_1 / sigma_0 - 1
    report.text(
        f"{n} gas particles, 0.01 Msun from 1 to 25 AU, no planet, {orbits:g} orbits at 5 AU "
        f"({last.time_years:.1f} yr), isothermal profile, self-gravity, θ = 0.7."
    )
    report.number(
        f"rms change of Σ within {BULK_AU[0]:g}–{BULK_AU[1]:g} AU",
        np.sqrt(np.mean(change[bulk] ** 2)),
    )
    report.number("largest change of Σ in that range", np.max(np.abs(change[bulk])))
    report.number("change of Σ in the innermost ring", change[0])
    lz = table["angular_momentum_z"].to_numpy()
    report.number("relative change of the total angular momentum", lz[-1] / lz[0] - 1)
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.4))
    top.loglog(centres, sigma_0, label="t = 0")
    top.loglog(centres, sigma_1, label=f"t = {last.time_years:.1f} yr")
    top.set_ylabel("Σ [Msun/AU²]")
    top.legend()
    bottom.semilogx(centres, q_0, label="t = 0")
    bottom.semilogx(centres, q_1, label=f"t = {last.time_years:.1f} yr")
    bottom.set_ylabel("Toomre Q")
    bottom.set_xlabel("R [AU]")
    report.figure(figure, "profiles", "Σ(R) and Q(R) before and after")
    return report.write("python validation/disk.py")


if __name__ == "__main__":
    print(main())
