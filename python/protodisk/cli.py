"""The ``protodisk`` command: init, run, resume, analyze, render, movie, view, sweep."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from protodisk.simulation import Simulation


#: The built-in default run: the standard migration case at reduced resolution.
DEFAULT_PARTICLES = 20_000
#: Ten base steps of 16 code units: about 25 years, two orbits of the planet.
DEFAULT_END_YEARS = 10 * 16.0 / (2.0 * 3.141592653589793)
DEFAULT_RUN_DIR = "protodisk-default-run"
#: Exit status after Ctrl-C (128 + SIGINT).
INTERRUPTED = 130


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
    snapshot = ic.from_run_file(run)
    snapshot.save(args.output)
    meta = snapshot.metadata
    q_planets = ", ".join(f"{q:.2f}" for q in meta["toomre_q_planets"]) or "none"
    print(
        f"Wrote {args.output}: {choice.n_particles} gas particles, disk "
        f"{meta['disk']['mass_msun']:.4g} Msun from {run.disk.r_in_au} to {run.disk.r_out_au} AU, "
        f"{len(run.planets)} planet(s); Toomre Q {meta['toomre_q_outer_edge']:.2f} at R_out, "
        f"at the planets: {q_planets}."
    )


def _run(args: argparse.Namespace) -> int:
    from protodisk import Simulation, ic
    from protodisk.config import RunFile

    if args.config is None:
        run = RunFile.model_validate(
            {
                "initial_conditions": {"n_particles": DEFAULT_PARTICLES},
                "t_end_years": DEFAULT_END_YEARS,
                "output": {"run_dir": DEFAULT_RUN_DIR},
            }
        )
        what, overwrite = "the built-in default (standard migration case)", True
    else:
        run = RunFile.load(args.config)
        what, overwrite = str(args.config), args.overwrite
    updates: dict = {}
    if args.particles is not None:
        updates["initial_conditions"] = run.initial_conditions.model_copy(
            update={"n_particles": args.particles}
        )
    if args.t_end_years is not None:
        updates["t_end_years"] = args.t_end_years
    if args.run_dir is not None:
        updates["output"] = run.output.model_copy(update={"run_dir": str(args.run_dir)})
    run = RunFile.model_validate(run.model_dump() | updates)
    snapshot = _load_any(args.initial) if args.initial else ic.from_run_file(run)
    simulation = Simulation(
        snapshot, run.simulation_config(), threads=args.threads, overwrite=overwrite
    )
    if args.config is not None:
        (simulation.run_dir / "run.toml").write_text(args.config.read_text())
    if not args.quiet:
        print(
            f"protodisk run: {what}: {snapshot.count('gas')} gas particles, "
            f"{snapshot.count('planets')} planet(s), to {run.t_end_years:g} yr in "
            f"{simulation.run_dir}/"
        )
    return _advance(simulation, run.t_end_years, args.quiet)


def _resume(args: argparse.Namespace) -> int:
    from protodisk import Simulation

    simulation = Simulation.resume(args.run, threads=args.threads)
    t_end = args.t_end_years if args.t_end_years is not None else simulation.t_end_years
    if t_end is None:
        raise ValueError(f"{args.run}: the run has no end time yet; give --t-end-years")
    if not args.quiet:
        print(f"protodisk resume: {args.run} at {simulation.time_years:.4g} yr, to {t_end:g} yr")
    return _advance(simulation, t_end, args.quiet)


def _advance(simulation: Simulation, t_end_years: float, quiet: bool) -> int:
    """Runs to the end time, then reports: rates, figures and an image."""
    import numpy as np

    from protodisk.analysis.report import analyze_run
    from protodisk.progress import format_duration
    from protodisk.render import View, splatter

    summary = simulation.run(t_end_years, progress=not quiet)
    run_dir = simulation.run_dir
    if summary.interrupted:
        print(
            f"Interrupted at {summary.time_years:.4g} yr; checkpoint written. "
            f"Resume with: protodisk resume {run_dir}",
            file=sys.stderr,
        )
        return INTERRUPTED
    print(
        f"Reached {summary.time_years:.4g} yr: {summary.base_steps} base steps, "
        f"{summary.snapshots_written} snapshots written, wall {format_duration(summary.wall_s)} "
        f"({summary.years_per_hour:.0f} yr per hour)."
    )
    last = simulation.snapshot()
    image = run_dir / "images" / "disk.png"
    width = 2.2 * float(np.max(np.hypot(*last.gas["pos"][:, :2].T)))
    splatter(last, View.face_on(width, 800), markers=True).save_png(
        image, scale_bar=True, colorbar=True, title=f"t = {last.time_years:.4g} yr"
    )
    snapshots = len(list((run_dir / "snapshots").glob("*.h5")))
    if last.count("planets") and snapshots >= 3:
        report = analyze_run(run_dir)
        print(report.sentence())
        print(f"Figures and summary in {report.directory}/, image {image}.")
    else:
        print(f"Image {image} (rates need a planet and at least 3 snapshots).")
    return 0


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
    from protodisk.analysis.report import analyze_run

    report = analyze_run(args.run, args.planet, args.window_years, args.clump_density)
    print(f"{report.sentence()} Wrote {report.directory}.")


def _sweep(args: argparse.Namespace) -> None:
    from protodisk import sweep

    suite = sweep.load_suite(args.suite)
    if args.report:
        table = sweep.read_table(suite)
        if table.empty:
            raise ValueError(f"{args.suite}: no finished runs in {suite.directory} to report")
        figures = sweep.write_report(suite, table)
    else:
        if not args.quiet:
            runs = len(suite.runs)
            print(f"protodisk sweep: {suite.spec.name}: {runs} runs in {suite.directory}/")
        table = sweep.run_suite(
            suite,
            scheduler=args.scheduler,
            workers=args.workers,
            threads_per_run=args.threads_per_run,
            progress=not args.quiet,
        )
        figures = list(suite.directory.glob("*.png"))
    print(
        f"{len(table)} of {len(suite.runs)} runs in {suite.directory / 'table.parquet'} "
        f"(and table.csv); {len(figures)} figures."
    )


def _view(args: argparse.Namespace) -> None:
    from protodisk.viewer import serve

    serve(args.run, host=args.host, port=args.port, open_browser=args.open)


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
    run = commands.add_parser(
        "run",
        help="run a run file, or the built-in default (standard migration case, 2e4 particles)",
    )
    run.add_argument("config", type=Path, nargs="?", help="run file (.toml); default: built-in")
    run.add_argument(
        "--initial", type=Path, help="start from this snapshot (HDF5 or tipsy), e.g. from init"
    )
    run.add_argument("--particles", type=int, help="number of gas particles (overrides)")
    run.add_argument("--t-end-years", type=float, help="end time in years (overrides)")
    run.add_argument("--run-dir", type=Path, help="run directory (overrides output.run_dir)")
    run.add_argument(
        "--overwrite", action="store_true", help="replace a run already in the run directory"
    )
    run.add_argument("--threads", type=int, help="engine threads (default: all cores)")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.set_defaults(action=_run)
    resume = commands.add_parser("resume", help="continue a run from its latest checkpoint")
    resume.add_argument("run", type=Path, help="run directory")
    resume.add_argument("--t-end-years", type=float, help="new end time in years")
    resume.add_argument("--threads", type=int, help="engine threads (default: all cores)")
    resume.add_argument("--quiet", action="store_true", help="no progress line")
    resume.set_defaults(action=_resume)
    sweep = commands.add_parser("sweep", help="run a parameter suite on Dask, or report on it")
    sweep.add_argument("suite", type=Path, help="suite file (.toml)")
    sweep.add_argument("--scheduler", help="address of a Dask scheduler (default: a local cluster)")
    sweep.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    sweep.add_argument("--threads-per-run", type=int, help="engine threads of each run")
    sweep.add_argument("--report", action="store_true", help="rebuild the table and figures only")
    sweep.add_argument("--quiet", action="store_true", help="no progress lines")
    sweep.set_defaults(action=_sweep)
    view = commands.add_parser("view", help="the browser viewer of a run (a local web page)")
    view.add_argument("run", type=Path, help="run directory, or a folder of snapshots")
    view.add_argument("--port", type=int, default=8000)
    view.add_argument("--host", default="127.0.0.1", help="address to bind (default: local only)")
    view.add_argument("--open", action="store_true", help="open the page in a browser")
    view.set_defaults(action=_view)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    from protodisk.simulation import NumericalError, RunDirectoryError

    try:
        status = args.action(args)
    except (ValueError, OSError, RunDirectoryError, NumericalError) as error:
        if args.debug:
            raise
        print(f"protodisk {args.command}: {error}", file=sys.stderr)
        return 1
    return status or 0


if __name__ == "__main__":
    sys.exit(main())
