"""The ``protodisk`` command: init, run, resume, analyze, render, movie, view, sweep."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

#: Subcommands that exist in the command line but whose work has not landed.
NOT_YET = {
    "run": "the simulation (time integration, snapshots, checkpoints)",
    "resume": "the simulation (time integration, snapshots, checkpoints)",
    "view": "the browser viewer",
    "sweep": "parameter suites on Dask",
}


def _init(args: argparse.Namespace) -> None:
    from protodisk import ic
    from protodisk.config import RunFile

    if args.config.suffix != ".toml":
        # Initial conditions made elsewhere (Gasoline/ChaNGa tipsy, or HDF5) are taken as they are.
        args.source, args.target, args.native = args.config, args.output, False
        _convert(args)
        return
    run = RunFile.load(args.config)
    choice = run.initial_conditions
    snapshot = ic.disk(
        run.star,
        run.disk,
        run.planets,
        n_particles=choice.n_particles,
        seed=choice.seed,
        toomre_q_min=choice.toomre_q_min,
    )
    snapshot.save(args.output)
    meta = snapshot.metadata
    q_planets = ", ".join(f"{q:.2f}" for q in meta["toomre_q_planets"]) or "none"
    print(
        f"Wrote {args.output}: {choice.n_particles} gas particles, disk "
        f"{meta['disk']['mass_msun']:.4g} Msun from {run.disk.r_in_au} to {run.disk.r_out_au} AU, "
        f"{len(run.planets)} planet(s); Toomre Q {meta['toomre_q_outer_edge']:.2f} at R_out, "
        f"at the planets: {q_planets}."
    )


HDF5_SUFFIXES = (".h5", ".hdf5")


def _load_any(path: Path):
    """A Snapshot from an HDF5 snapshot or, for any other name, a tipsy file."""
    from protodisk.io import read_tipsy
    from protodisk.snapshot import Snapshot

    return Snapshot.load(path) if path.suffix in HDF5_SUFFIXES else read_tipsy(path)


def _convert(args: argparse.Namespace) -> None:
    from protodisk.io import write_tipsy

    snapshot = _load_any(args.source)
    if args.target.suffix in HDF5_SUFFIXES:
        snapshot.save(args.target)
    else:
        write_tipsy(snapshot, args.target, big_endian=not args.native)
    print(
        f"Wrote {args.target}: {snapshot.count('gas')} gas, {snapshot.count('star')} star, "
        f"{snapshot.count('planets')} planet particles at t = {snapshot.time_years:.4g} yr."
    )


VIEWS = ("face-on", "edge-on", "follow-planet")


def _view_choice(args: argparse.Namespace):
    from protodisk.render import View

    if args.view == "face-on":
        return lambda snap: View.face_on(args.width_au, args.pixels)
    if args.view == "edge-on":
        return lambda snap: View.edge_on(args.width_au, args.pixels)
    return lambda snap: View.follow_planet(snap, args.planet, args.width_au, args.pixels)


def _render(args: argparse.Namespace) -> None:
    from protodisk.render import splatter

    snapshot = _load_any(args.snapshot)
    image = splatter(
        snapshot,
        _view_choice(args)(snapshot),
        args.quantity,
        scale=args.scale,
        markers=args.markers,
    )
    image.save_png(
        args.output,
        palette=args.palette,
        colorbar=args.colorbar,
        scale_bar=args.scale_bar,
        title=f"t = {snapshot.time_years:.4g} yr",
    )
    print(f"Wrote {args.output} ({args.pixels} pixels across {args.width_au} AU).")


def _movie(args: argparse.Namespace) -> None:
    from protodisk.render import movie, snapshot_files

    frames = movie(
        snapshot_files(args.run),
        args.output,
        _view_choice(args),
        args.quantity,
        args.palette,
        fps=args.fps,
        progress=not args.quiet,
    )
    print(f"Wrote {args.output}: {frames} frames.")


def _analyze(args: argparse.Namespace) -> None:
    import json

    import h5py
    import numpy as np

    from protodisk import analysis, plots
    from protodisk.render.movie import snapshot_files
    from protodisk.snapshot import Snapshot

    files = snapshot_files(args.run)
    out = (args.run if args.run.is_dir() else args.run.parent) / "analysis"
    history = analysis.planet_history(args.run, planet=args.planet)
    window = tuple(args.window_years) if args.window_years else None
    rates = analysis.fit_rates(history, window)
    gap = analysis.gap_opening(history)
    first, last = Snapshot.load(files[0]), Snapshot.load(files[-1])
    theory = analysis.tanaka_migration_rate(
        float(first.gas["mass"].sum()), float(first.planets["mass"][args.planet])
    )
    history.to_csv(out / "history.csv", index=False)
    with h5py.File(out / "history.h5", "w") as f:
        for column in history.columns:
            f[column] = history[column].to_numpy()
    radius = np.hypot(*first.gas["pos"][:, :2].T)
    edges = np.geomspace(max(0.5, radius.min()), radius.max(), 40)
    profiles = [(s.time_years, *analysis.surface_density(s, edges)) for s in (first, last)]
    centres, q = analysis.toomre_q_profile(last, edges)
    modes = analysis.fourier_modes(last, edges)
    a_last = float(history["a_au"].iloc[-1])
    power = analysis.power_at_lindblad_resonances(modes, centres, a_last)
    exterior = 0
    if args.clump_density is not None:
        found = [
            (float(t), analysis.find_clumps(Snapshot.load(f), args.clump_density))
            for t, f in zip(history["time_years"], files, strict=True)
        ]
        tracks, mergers = analysis.track_clumps(found)
        exterior = sum(1 for c in found[-1][1] if c.a_au > a_last)
        plots.clump_tracks_figure(tracks, out / "clumps.png")
    summary = {
        "snapshots": len(files),
        "time_years": [float(history["time_years"].iloc[0]), float(history["time_years"].iloc[-1])],
        "migration_rate_au_per_yr": rates.migration_au_per_yr.value,
        "migration_rate_error_au_per_yr": rates.migration_au_per_yr.error,
        "accretion_rate_msun_per_yr": rates.accretion_msun_per_yr.value,
        "accretion_rate_error_msun_per_yr": rates.accretion_msun_per_yr.error,
        "fit_window_years": list(rates.migration_au_per_yr.window),
        "linear_theory_migration_rate_au_per_yr": theory,
        "classification": analysis.classify(gap, exterior, 0),
        "clumps_exterior_to_planet": exterior if args.clump_density is not None else None,
        "gap_opened": gap.opened,
        "gap_time_years": gap.time_years,
        "final_a_au": a_last,
        "final_mass_mjup": float(history["mass_mjup"].iloc[-1]),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    width = max(len(k) for k in summary)
    (out / "summary.txt").write_text(
        "\n".join(f"{k:<{width}}  {v}" for k, v in summary.items()) + "\n"
    )
    plots.history_figure(history, rates, out / "history.png")
    plots.profiles_figure(profiles, out / "surface_density.png")
    plots.toomre_figure(centres, q, out / "toomre_q.png")
    plots.modes_figure(power, out / "modes.png")
    m = rates.migration_au_per_yr
    acc = rates.accretion_msun_per_yr
    print(
        f"Migration {m.value:.3g} ± {m.error:.2g} AU/yr (linear theory {theory:.3g}), accretion "
        f"{acc.value:.3g} ± {acc.error:.2g} Msun/yr over {m.window[0]:.3g}–{m.window[1]:.3g} yr; "
        f"{'gap opened at ' + format(gap.time_years, '.3g') + ' yr' if gap.opened else 'no gap'}. "
        f"Wrote {out}."
    )


def _add_view_options(parser: argparse.ArgumentParser, width: float, pixels: int) -> None:
    parser.add_argument("--view", choices=VIEWS, default="face-on")
    parser.add_argument("--planet", type=int, default=0, help="planet followed by follow-planet")
    parser.add_argument("--width-au", type=float, default=width, help="width of the view, AU")
    parser.add_argument("--pixels", type=int, default=pixels, help="image width in pixels")
    parser.add_argument(
        "--quantity",
        default="surface_density",
        help="surface_density or a gas array (density-weighted average)",
    )
    parser.add_argument("--palette", default="wrbb", help="wrbb or a matplotlib colour map")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="protodisk", description="Giant planets in self-gravitating protoplanetary disks."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    commands = parser.add_subparsers(dest="command", required=True)
    init = commands.add_parser(
        "init", help="build the initial disk of a run file, or take a tipsy/HDF5 one"
    )
    init.add_argument("config", type=Path, help="run file (.toml), or initial conditions (tipsy)")
    init.add_argument("-o", "--output", type=Path, default=Path("ic.h5"), help="HDF5 snapshot")
    init.set_defaults(action=_init)
    convert = commands.add_parser(
        "convert", help="convert between HDF5 snapshots (.h5, .hdf5) and tipsy (any other name)"
    )
    convert.add_argument("source", type=Path)
    convert.add_argument("target", type=Path)
    convert.add_argument("--native", action="store_true", help="write native-endian tipsy")
    convert.set_defaults(action=_convert)
    render = commands.add_parser("render", help="render a snapshot (HDF5 or tipsy) as PNG")
    render.add_argument("snapshot", type=Path)
    render.add_argument("-o", "--output", type=Path, default=Path("disk.png"))
    _add_view_options(render, 60.0, 800)
    render.add_argument("--scale", choices=("log", "linear"), default="log")
    render.add_argument("--colorbar", action="store_true")
    render.add_argument("--scale-bar", action="store_true")
    render.add_argument("--markers", action="store_true", help="mark the star and the planets")
    render.add_argument("--arrows", action="store_true", help="draw gas velocity arrows")
    render.add_argument(
        "--minus-keplerian",
        action="store_true",
        help="arrows of the velocity minus the Keplerian one about the star",
    )
    render.set_defaults(action=_render)
    movie = commands.add_parser("movie", help="a movie of a run's snapshots (MP4, or GIF)")
    movie.add_argument("run", type=Path, help="run directory, or a folder of snapshots")
    movie.add_argument("-o", "--output", type=Path, default=Path("disk.mp4"))
    _add_view_options(movie, 60.0, 512)
    movie.add_argument("--fps", type=float, default=10.0)
    movie.add_argument("--quiet", action="store_true", help="no progress bar")
    movie.set_defaults(action=_movie)
    analyze = commands.add_parser("analyze", help="planet history, rates, profiles and figures")
    analyze.add_argument("run", type=Path, help="run directory, or a folder of snapshots")
    analyze.add_argument("--planet", type=int, default=0)
    analyze.add_argument(
        "--window-years",
        type=float,
        nargs=2,
        metavar=("START", "END"),
        help="fit window (default: detected)",
    )
    analyze.add_argument(
        "--clump-density",
        type=float,
        metavar="RHO",
        help="find and track clumps denser than RHO (Msun/AU^3)",
    )
    analyze.set_defaults(action=_analyze)
    for name, what in NOT_YET.items():
        sub = commands.add_parser(name, help=f"not available yet: needs {what}")
        sub.add_argument("arguments", nargs="*")
        sub.set_defaults(action=None, missing=what)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if args.action is None:
        print(
            f"protodisk {args.command}: not available yet; it needs {args.missing}, "
            "which has not landed in this version.",
            file=sys.stderr,
        )
        return 2
    try:
        args.action(args)
    except (ValueError, OSError) as error:
        if args.debug:
            raise
        print(f"protodisk {args.command}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
