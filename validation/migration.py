"""The planet cases of SPEC §10: the standard migration case, its 2D twin and
gap formation in a 0.1 Msun disk; a(t), M_p(t), the fitted rates against
linear theory, and an image of the last state.

    python validation/migration.py [--case standard|2d|gap] [--size tiny|quick|full]
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pandas as pd
from common import Report, arguments, plt

from protodisk import Simulation, ic
from protodisk.analysis.report import analyze_run
from protodisk.config import RunFile
from protodisk.render import View, splatter
from protodisk.snapshot import Snapshot

#: Gas particles and end time (yr) of each size; the full standard case runs both N.
SIZES = {"tiny": ([1500], 7.6), "quick": ([20_000], 51.0), "full": ([20_000, 100_000], 326.0)}
CASES = {
    "standard": ("The standard migration case", {}),
    "2d": ("The standard migration case in 2D mode", {"physics": {"two_d": True}}),
    "gap": ("Gap formation in a 0.1 Msun disk", {"disk": {"mass_msun": 0.1}}),
}


def one_run(report: Report, case: str, n: int, t_end: float, threads: int | None) -> None:
    title, changes = CASES[case]
    data = {"initial_conditions": {"n_particles": n}, "t_end_years": t_end, **changes}
    run = RunFile.model_validate(data)
    with tempfile.TemporaryDirectory() as folder:
        run_dir = Path(folder) / "run"
        sim = Simulation(
            ic.from_run_file(run), run.simulation_config(), run_dir=run_dir, threads=threads
        )
        summary = sim.run(run.t_end_years, progress=False)
        result = analyze_run(run_dir).summary
        history = pd.read_csv(run_dir / "analysis" / "history.csv")
        last = Snapshot.load(sorted((run_dir / "snapshots").glob("*.h5"))[-1])
    report.text(
        f"**N = {n}**: {last.time_years:.1f} yr in {summary.wall_s:.0f} s wall "
        f"({summary.years_per_hour:.0f} yr per hour)."
    )
    s = result
    report.number(
        f"N = {n}: migration rate",
        s["migration_rate_au_per_yr"],
        "AU/yr",
        f"linear theory {s['linear_theory_migration_rate_au_per_yr']:.3g}",
    )
    report.number(f"N = {n}: its bootstrap error", s["migration_rate_error_au_per_yr"], "AU/yr")
    report.number(f"N = {n}: accretion rate", s["accretion_rate_msun_per_yr"], "Msun/yr")
    report.number(f"N = {n}: its bootstrap error", s["accretion_rate_error_msun_per_yr"], "Msun/yr")
    report.number(f"N = {n}: final mass", s["final_mass_mjup"], "M_Jup")
    report.text(f"Classification: {s['classification']}; gap opened: {s['gap_opened']}.")
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.6))
    t = history["time_years"].to_numpy()
    top.plot(t, history["a_au"], "o-", ms=3)
    top.set_ylabel("a [AU]")
    bottom.plot(t, history["mass_mjup"], "o-", ms=3)
    bottom.set_ylabel("M_p [M_Jup]")
    bottom.set_xlabel("t [yr]")
    report.figure(figure, f"history_{n}", f"{title}, N = {n}: semi-major axis and mass")
    image = splatter(last, View.face_on(60.0, 600), markers=True)
    caption = f"{title}, N = {n}: surface density at t = {last.time_years:.1f} yr"
    image.save_png(report.picture(f"image_{n}", caption), colorbar=True, scale_bar=True)


def main(argv: list[str] | None = None) -> Path:
    import argparse

    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--case", choices=CASES, default="standard")
    known, rest = pre.parse_known_args(argv)
    args = arguments(__doc__.splitlines()[0], rest)
    sizes, t_end = SIZES[args.size]
    name = "migration" if known.case == "standard" else f"migration_{known.case}"
    report = Report(name, CASES[known.case][0], args.size, args.out)
    for n in sizes:
        one_run(report, known.case, n, t_end, args.threads)
    return report.write(f"python validation/migration.py --case {known.case}")


if __name__ == "__main__":
    print(main())
