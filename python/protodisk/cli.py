"""The ``protodisk`` command: init, run, resume, analyze, render, movie, view, sweep."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from protodisk.run import Run


#: The built-in default run: the standard migration case at reduced resolution.
DEFAULT_PARTICLES = 20_000
#: Ten base steps of 16 code units: about 25 years, two orbits of the planet.
DEFAULT_END_YEARS = 10 * 16.0 / (2.0 * 3.141592653589793)
DEFAULT_RUN_DIR = "protodisk-default-run"
#: Exit status when the wall-time budget ends a run (EX_TEMPFAIL: run me again).
WALLTIME_REACHED = 75


def _init(args: argparse.Namespace) -> None:
    from protodisk import ic
    from protodisk.config import RunFile
    from protodisk.errors import UsageError
    from protodisk.io import file_format, write_tipsy

    if args.print_defaults:
        from protodisk.parameter_reference import default_run_file

        if args.config is not None:
            raise UsageError(f"--print-defaults takes no run file (got {args.config})")
        print(default_run_file(), end="")
        return
    if args.config is None:
        raise UsageError("a run file (.toml) or initial conditions to take, or --print-defaults")
    output_format = file_format(args.output, "-o/--output")
    if args.config.suffix != ".toml":
        # Initial conditions made elsewhere (Gasoline/ChaNGa tipsy, or HDF5) are taken as they are.
        file_format(args.config, "config (a .toml run file, or initial conditions)")
        args.source, args.target, args.native = args.config, args.output, False
        _convert(args)
        return
    if args.param is not None:
        raise UsageError(
            f"--param: {args.param} gives the units of tipsy initial conditions; "
            f"{args.config} is a run file (protodisk units)"
        )
    run = RunFile.load(args.config)
    choice = run.initial_conditions
    snapshot = ic.from_run_file(run)
    if output_format == "hdf5":
        snapshot.save(args.output)
    else:
        write_tipsy(snapshot, args.output)
    meta = snapshot.metadata
    q_planets = ", ".join(f"{q:.2f}" for q in meta["toomre_q_planets"]) or "none"
    print(
        f"Wrote {args.output}: {choice.n_particles} gas particles, disk "
        f"{meta['disk']['mass_msun']:.4g} Msun from {run.disk.r_in_au} to {run.disk.r_out_au} AU, "
        f"{len(run.planets)} planet(s); Toomre Q {meta['toomre_q_outer_edge']:.2f} at R_out, "
        f"at the planets: {q_planets}."
    )


def _run(args: argparse.Namespace) -> int:
    from protodisk.config import RunFile, describe
    from protodisk.errors import ConfigError, UsageError
    from protodisk.run import start_or_resume
    from protodisk.simulation import check_end_time, check_threads

    check_threads(args.threads)
    walltime_s = _walltime_seconds(args.walltime)
    if args.initial is not None and args.particles is not None:
        raise UsageError(
            f"--particles {args.particles} with --initial {args.initial}: the particles come "
            "from the initial file; give one or the other"
        )
    if args.t_end_years is not None:
        check_end_time(args.t_end_years)
    if args.config is None:
        run = RunFile.model_validate(
            {
                "initial_conditions": {"n_particles": DEFAULT_PARTICLES},
                "t_end_years": DEFAULT_END_YEARS,
                "output": {"run_dir": DEFAULT_RUN_DIR},
            }
        )
        what, text = "the built-in default (standard migration case)", None
    else:
        run = RunFile.load(args.config)
        what, text = str(args.config), args.config.read_text()
    updates: dict = {}
    if args.particles is not None:
        updates["initial_conditions"] = run.initial_conditions.model_dump() | {
            "n_particles": args.particles
        }
    if args.t_end_years is not None:
        updates["t_end_years"] = float(args.t_end_years)
    if args.run_dir is not None:
        updates["output"] = run.output.model_dump() | {"run_dir": str(args.run_dir)}
    try:
        run = RunFile.model_validate(run.model_dump() | updates)
    except ValueError as error:
        detail = describe(error, RunFile) if hasattr(error, "errors") else str(error)
        raise ConfigError(f"{what} with the command-line options: {detail}") from None
    snapshot, digest = (None, None)
    if args.initial is not None:
        snapshot = _load_any(args.initial, what="--initial")
        digest = _file_digest(args.initial)
    job, status = start_or_resume(
        run,
        threads=args.threads,
        overwrite=args.overwrite,
        allow_version_change=args.allow_version_change,
        initial=snapshot,
        initial_digest=digest,
        run_file_text=text,
    )
    with job:
        if status == "finished":
            return _report_finished(job)
        if not args.quiet:
            gas = job.simulation.state()["gas"]["id"].size
            verb = "starting" if status == "started" else f"resuming at {job.time_years:.4g} yr"
            print(
                f"protodisk run: {what}: {gas} gas particles, {verb}, to {run.t_end_years:g} yr "
                f"in {job.run_dir}/"
            )
        return _advance(job, run.t_end_years, args.quiet, walltime_s)


def _file_digest(path: Path) -> str:
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _walltime_seconds(text: str | None) -> float | None:
    """``--walltime HH:MM:SS`` (or MM:SS, or seconds) in seconds."""
    import re

    from protodisk.errors import UsageError

    if text is None:
        return None
    match = re.fullmatch(r"(?:(\d+):)?(?:(\d{1,2}):)?(\d+(?:\.\d*)?)", text.strip())
    if match is None:
        raise UsageError(f"--walltime {text!r}: expected HH:MM:SS (e.g. 11:50:00)")
    hours, minutes, seconds = match.groups()
    if minutes is None and hours is not None:
        hours, minutes = None, hours
    total = 3600 * int(hours or 0) + 60 * int(minutes or 0) + float(seconds)
    if not total > 0:
        raise UsageError(f"--walltime {text!r}: expected a budget > 0")
    return total


def _resume(args: argparse.Namespace) -> int:
    from protodisk.errors import RunDirectoryError, UsageError
    from protodisk.run import Run
    from protodisk.run_directory import RunDirectory
    from protodisk.simulation import check_end_time, check_threads

    check_threads(args.threads)
    walltime_s = _walltime_seconds(args.walltime)
    if args.t_end_years is not None:
        check_end_time(args.t_end_years)
    directory = RunDirectory(args.run)
    if not directory.holds_run():
        raise RunDirectoryError(f"{args.run}: no run to resume (expected run.json)")
    with directory.lock():  # held from the resume on, so no other process slips in
        t_end = args.t_end_years
        if t_end is None:
            t_end = directory.read_record().get("t_end_years")
            if t_end is None:
                raise UsageError(f"{args.run}: the run has no end time yet; give --t-end-years")
        job = Run.resume(
            directory, threads=args.threads, allow_version_change=args.allow_version_change
        )
        job.hold_lock()
    with job:
        if job.time_years >= t_end - 1e-9:
            return _report_finished(job)
        if not args.quiet:
            print(f"protodisk resume: {args.run} at {job.time_years:.4g} yr, to {t_end:g} yr")
        return _advance(job, t_end, args.quiet, walltime_s)


def _report_finished(job: Run) -> int:
    """Says that a run is finished, with its results; computes nothing."""
    import json

    from protodisk.analysis.report import RunReport

    print(
        f"{job.run_dir}: finished at t = {job.time_years:.4g} yr "
        f"({job.base_steps} base steps); nothing to do."
    )
    summary = job.directory.analysis / "summary.json"
    if not summary.is_file():  # the analysis after the run was cut short: make it now
        snapshots = list(job.directory.snapshots.glob("*.h5"))
        if len(snapshots) >= 3:
            from protodisk.analysis.report import analyze_run

            analyze_run(job.run_dir)
    if summary.is_file():
        try:
            print(RunReport(json.loads(summary.read_text()), summary.parent).sentence())
        except (KeyError, TypeError, ValueError):  # a summary of an older version
            print(
                f"Results in {summary.parent}/ (`protodisk analyze {job.run_dir}` "
                "brings them up to date)."
            )
    return 0


def _advance(job: Run, t_end_years: float, quiet: bool, walltime_s: float | None) -> int:
    """Runs to the end time, then reports: rates, figures and an image."""
    import numpy as np

    from protodisk.analysis.report import analyze_run
    from protodisk.progress import format_duration
    from protodisk.render import View, splatter

    stops_at = job.end_time_reached(t_end_years)
    if stops_at > t_end_years + 1e-9 and not quiet:
        print(
            f"protodisk: t_end {t_end_years:g} yr is not a whole number of base steps "
            f"({job.config.numerics.base_step_years:.4g} yr): the run stops at "
            f"{stops_at:.4g} yr",
            file=sys.stderr,
        )
    from protodisk.errors import RunFailedError
    from protodisk.run import parse_walltime

    budget = walltime_s
    if budget is None and job.config.output.walltime is not None:
        budget = parse_walltime(job.config.output.walltime)
    if budget is not None:
        # The budget counts from the start of the job (this process), not of the loop.
        budget -= time.monotonic() - _STARTED
        if budget <= 0:
            raise RunFailedError(
                "the wall-time budget was spent before the run's loop began (building the "
                "disk, reading the checkpoint): give a longer --walltime"
            )
    summary = job.run(t_end_years, progress=not quiet, walltime_s=budget)
    run_dir = job.run_dir
    if summary.interrupted:
        if summary.walltime_reached and summary.simulated_years == 0:
            # Exit 75 would have a job script resubmit it forever without progress.
            raise RunFailedError(
                f"the wall-time budget left ({budget:.0f} s) is shorter than one base step "
                f"and a checkpoint at {summary.time_years:.4g} yr: give a longer --walltime "
                "(nothing was lost: the checkpoint is as it was)"
            )
        if summary.walltime_reached:
            why, status = "the wall-time budget is nearly spent", WALLTIME_REACHED
        else:
            name = signal.Signals(summary.stop_signal).name
            why, status = f"{name} received", 128 + summary.stop_signal
        print(
            f"Stopped at {summary.time_years:.4g} yr ({why}); checkpoint written. "
            f"Continue with the same command, or: protodisk resume {run_dir}",
            file=sys.stderr,
        )
        return status
    print(
        f"Reached {summary.time_years:.4g} yr: {summary.base_steps} base steps, "
        f"{summary.snapshots_written} snapshots written, wall {format_duration(summary.wall_s)} "
        f"({summary.years_per_hour:.0f} yr per hour)."
    )
    last = job.snapshot()
    image = job.directory.images / "disk.png"
    width = 2.2 * float(np.max(np.hypot(*last.gas["pos"][:, :2].T)))
    splatter(last, View.face_on(width, 800), markers=True).save_png(
        image, scale_bar=True, colorbar=True, title=f"t = {last.time_years:.4g} yr"
    )
    snapshots = len(list(job.directory.snapshots.glob("*.h5")))
    if snapshots >= 3:
        report = analyze_run(run_dir)
        print(report.sentence())
        print(f"Figures and summary in {report.directory}/, image {image}.")
    else:
        print(f"Image {image} (the analysis needs at least 3 snapshots).")
    return 0


def _load_any(path: Path, param: Path | None = None, what: str = "snapshot"):
    """A Snapshot from an HDF5 snapshot or a tipsy file, by the name's extension
    (protodisk.io.formats); a tipsy file takes its units from ``param`` (or the
    parameter file matching it by name), and says which on stdout. The
    extension and ``param`` are checked before the file is read."""
    from protodisk.errors import UsageError
    from protodisk.io import file_format, read_tipsy
    from protodisk.snapshot import Snapshot

    if file_format(path, what) == "hdf5":
        if param is not None:
            raise UsageError(
                f"--param: {param} gives the units of tipsy files; {path} is an HDF5 snapshot"
            )
        return Snapshot.load(path)
    snapshot = read_tipsy(path, param)
    used = snapshot.metadata["param_file"]
    print(f"{path}: units from {used}" if used else f"{path}: no parameter file; protodisk units")
    return snapshot


def _convert(args: argparse.Namespace) -> None:
    from protodisk.io import file_format, write_tipsy

    target_format = file_format(args.target, "target")
    snapshot = _load_any(args.source, args.param, "source")
    if target_format == "hdf5":
        snapshot.save(args.target)
    else:
        write_tipsy(snapshot, args.target, big_endian=not args.native)
    print(
        f"Wrote {args.target}: {snapshot.count('gas')} gas, {snapshot.count('star')} star, "
        f"{snapshot.count('planets')} planet particles at t = {snapshot.time_years:.4g} yr."
    )


VIEWS = ("face-on", "edge-on", "follow-planet")


def _view_choice(args: argparse.Namespace):
    """The view of each snapshot, after the view options (--width-au, --pixels,
    --planet, --palette) are checked: UsageError or FormatLimitError naming the
    option, its value and what is allowed, before any snapshot is read."""
    import math

    from protodisk.errors import FormatLimitError, UsageError
    from protodisk.render import View, palette
    from protodisk.render.view import MAX_PIXEL_COUNT, MAX_PIXELS
    from protodisk.snapshot import Snapshot

    if not (math.isfinite(args.width_au) and args.width_au > 0):
        raise UsageError(f"--width-au: {args.width_au} AU; expected a finite width > 0")
    if not 1 <= args.pixels <= MAX_PIXELS:
        raise UsageError(f"--pixels: {args.pixels}; expected 1 to {MAX_PIXELS}")
    if args.pixels**2 > MAX_PIXEL_COUNT:
        raise FormatLimitError(
            f"--pixels: {args.pixels} × {args.pixels} = {args.pixels**2} pixels; an image "
            f"holds at most {MAX_PIXEL_COUNT} ({math.isqrt(MAX_PIXEL_COUNT)} across)"
        )
    if args.planet < 0:
        raise UsageError(f"--planet: {args.planet}; expected a planet index >= 0")
    palette(args.palette)
    if args.view == "face-on":
        return lambda snap: View.face_on(args.width_au, args.pixels)
    if args.view == "edge-on":
        return lambda snap: View.edge_on(args.width_au, args.pixels)

    def follow(snap: Snapshot) -> View:
        planets = snap.count("planets")
        if args.planet >= planets:
            present = f"planets 0 to {planets - 1}" if planets else "no planet"
            raise UsageError(f"--planet: {args.planet}, but the snapshot has {present}")
        return View.follow_planet(snap, args.planet, args.width_au, args.pixels)

    return follow


def _render(args: argparse.Namespace) -> None:
    from protodisk.errors import UsageError
    from protodisk.render import splatter, velocity_arrows

    if args.output.suffix.lower() != ".png":
        raise UsageError(
            f"-o/--output: {str(args.output)!r} has extension {args.output.suffix or '(none)'!r}; "
            "render writes PNG (.png)"
        )
    choice = _view_choice(args)
    snapshot = _load_any(args.snapshot, args.param)
    view = choice(snapshot)
    image = splatter(snapshot, view, args.quantity, scale=args.scale, markers=args.markers)
    if args.arrows or args.minus_keplerian:
        image.arrows = velocity_arrows(snapshot, view, minus_keplerian=args.minus_keplerian)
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
    from protodisk.render.movie import check_movie_options

    check_movie_options(args.output, args.fps, ("-o/--output", "--fps"))
    choice = _view_choice(args)
    frames = movie(
        snapshot_files(args.run),
        args.output,
        choice,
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


def _sweep(args: argparse.Namespace) -> int | None:
    from protodisk import sweep
    from protodisk.errors import RunFailedError, UsageError
    from protodisk.suite import load_suite

    if args.report and args.retry_failed:
        raise UsageError("--report and --retry-failed: choose one (--report computes nothing)")
    for option, value in (("--workers", args.workers), ("--threads-per-run", args.threads_per_run)):
        if value is not None and value < 1:
            raise UsageError(f"{option} {value}: expected a whole number >= 1")
    # A report reads this suite's runs only: the suites it reuses need not be there.
    suite = load_suite(args.suite, load_reused=not args.report)
    if args.report:
        table = sweep.read_table(suite)
        if table["status"].eq(sweep.NOT_RUN).all():
            raise UsageError(f"{args.suite}: no runs tried yet in {suite.directory} to report")
        figures = sweep.write_report(suite, table)
    else:
        if not args.quiet:
            runs = len(suite.runs)
            what = " (retrying the failed ones)" if args.retry_failed else ""
            print(f"protodisk sweep: {suite.spec.name}: {runs} runs in {suite.directory}/{what}")
        table = sweep.run_suite(
            suite,
            scheduler=args.scheduler,
            workers=args.workers,
            threads_per_run=args.threads_per_run,
            progress=not args.quiet,
            retry_failed=args.retry_failed,
        )
        figures = list(suite.directory.glob("*.png"))
    counts = ", ".join(f"{n} {status}" for status, n in table["status"].value_counts().items())
    print(
        f"{len(table)} runs ({counts}) in {suite.directory / 'table.parquet'} "
        f"(and table.csv); {len(figures)} figures."
    )
    failed = sweep.failed_runs(table)
    if len(failed):
        listed = "; ".join(
            f"{row['name']} ({row['error_type']}: {row['error']})" for _, row in failed.iterrows()
        )
        raise RunFailedError(
            f"{args.suite}: {len(failed)} of {len(table)} runs failed: {listed}. The table lists "
            f"every run; rerun the failed ones with: protodisk sweep --retry-failed {args.suite}"
        )
    stopped = table[table["status"] == sweep.STOPPED]
    if len(stopped) and not args.report:
        print(
            f"protodisk sweep: {len(stopped)} of {len(table)} runs stopped at their wall-time "
            f"budget (output.walltime), checkpoints written; go on with: "
            f"protodisk sweep {args.suite}",
            file=sys.stderr,
        )
        return WALLTIME_REACHED
    return None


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


def _add_job_options(parser: argparse.ArgumentParser) -> None:
    """Options that steer the job, not the run: they may change between reruns."""
    parser.add_argument("--threads", type=int, help="engine threads (default: all cores)")
    parser.add_argument(
        "--walltime",
        metavar="HH:MM:SS",
        help="wall-time budget: checkpoint and exit with 75 before it is spent "
        "(default: output.walltime of the run file)",
    )
    parser.add_argument(
        "--allow-version-change",
        action="store_true",
        help="continue a checkpoint of another code or format version (bits may differ)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="protodisk", description="Giant planets in self-gravitating protoplanetary disks."
    )
    from protodisk import __version__

    parser.add_argument("--version", action="version", version=f"protodisk {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    commands = parser.add_subparsers(dest="command", required=True)
    param_help = (
        "Gasoline/ChaNGa parameter file giving a tipsy file's units (dKpcUnit, dMsolUnit); "
        "default: the one named after the snapshot (its achOutName, or disk.param for "
        "disk.00100 or disk.tipsy), else protodisk units"
    )
    init = commands.add_parser(
        "init", help="build the initial disk of a run file, or take a tipsy/HDF5 one"
    )
    init.add_argument(
        "config", type=Path, nargs="?", help="run file (.toml), or initial conditions (tipsy)"
    )
    init.add_argument(
        "--print-defaults",
        action="store_true",
        help="print a run file of every parameter at its default, with its unit and bounds",
    )
    init.add_argument(
        "-o",
        "--output",
        type=Path,
        default=Path("ic.h5"),
        help="snapshot written, its format by extension: .h5/.hdf5 HDF5; .tipsy/.std/.bin or "
        "numeric (disk.00100) tipsy; others refused (default: ic.h5)",
    )
    init.add_argument("--param", type=Path, help=param_help)
    init.set_defaults(action=_init)
    convert = commands.add_parser(
        "convert",
        help="convert between HDF5 snapshots (.h5, .hdf5) and tipsy (.tipsy, .std, .bin, or a "
        "numeric extension such as disk.00100)",
    )
    convert.add_argument("source", type=Path)
    convert.add_argument("target", type=Path)
    convert.add_argument("--native", action="store_true", help="write native-endian tipsy")
    convert.add_argument("--param", type=Path, help=param_help)
    convert.set_defaults(action=_convert)
    render = commands.add_parser("render", help="render a snapshot (HDF5 or tipsy) as PNG")
    render.add_argument("snapshot", type=Path, help="HDF5 (.h5, .hdf5) or tipsy snapshot")
    render.add_argument("-o", "--output", type=Path, default=Path("disk.png"), help="PNG file")
    render.add_argument("--param", type=Path, help=param_help)
    _add_view_options(render, 60.0, 800)
    render.add_argument("--scale", choices=("log", "linear"), default="log")
    render.add_argument("--colorbar", action="store_true")
    render.add_argument("--scale-bar", action="store_true")
    render.add_argument("--markers", action="store_true", help="mark the star and the planets")
    render.add_argument(
        "--arrows",
        action="store_true",
        help="arrows of the density-weighted mean gas velocity in a coarse grid (key in km/s)",
    )
    render.add_argument(
        "--minus-keplerian",
        action="store_true",
        help="arrows of the velocity minus the Keplerian one about the star (implies --arrows)",
    )
    render.set_defaults(action=_render)
    movie = commands.add_parser("movie", help="a movie of a run's snapshots (MP4, or GIF)")
    movie.add_argument("run", type=Path, help="run directory, or a folder of snapshots")
    movie.add_argument(
        "-o", "--output", type=Path, default=Path("disk.mp4"), help="movie file: .mp4 or .gif"
    )
    _add_view_options(movie, 60.0, 512)
    movie.add_argument("--fps", type=float, default=10.0, help="frames per second (> 0)")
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
        "--overwrite",
        action="store_true",
        help="discard the run already in the run directory and start afresh "
        "(without it, the same run file continues the run there)",
    )
    _add_job_options(run)
    run.set_defaults(action=_run)
    resume = commands.add_parser("resume", help="continue a run from its latest checkpoint")
    resume.add_argument("run", type=Path, help="run directory")
    resume.add_argument("--t-end-years", type=float, help="new end time in years")
    _add_job_options(resume)
    resume.set_defaults(action=_resume)
    sweep = commands.add_parser("sweep", help="run a parameter suite on Dask, or report on it")
    sweep.add_argument("suite", type=Path, help="suite file (.toml)")
    sweep.add_argument("--scheduler", help="address of a Dask scheduler (default: a local cluster)")
    sweep.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    sweep.add_argument("--threads-per-run", type=int, help="engine threads of each run")
    sweep.add_argument("--report", action="store_true", help="rebuild the table and figures only")
    sweep.add_argument(
        "--retry-failed",
        action="store_true",
        help="run only the runs recorded as failed or stopped (and those never tried)",
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress lines")
    sweep.set_defaults(action=_sweep)
    view = commands.add_parser("view", help="the browser viewer of a run (a local web page)")
    view.add_argument("run", type=Path, help="run directory, or a folder of snapshots")
    view.add_argument("--port", type=int, default=8000)
    view.add_argument("--host", default="127.0.0.1", help="address to bind (default: local only)")
    view.add_argument("--open", action="store_true", help="open the page in a browser")
    view.set_defaults(action=_view)
    return parser


class _StopSignalError(Exception):
    """A stop signal outside the engine's loop (building the disk, analysing)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_stopped(signum: int, frame: object) -> None:
    raise _StopSignalError(signum)


#: OSErrors that say the input named cannot be used (exit 2); others fail the run (exit 1).
INPUT_OS_ERRORS = (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)


#: When this process began (the wall-time budget counts from it).
_STARTED = time.monotonic()


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status: 0 done, 1 a failure during the work,
    2 invalid input (usage, run file, input file, run directory), 75 the
    wall-time budget reached (run again), 128 + N stopped by signal N (130
    SIGINT, 143 SIGTERM, 129 SIGHUP, 138 SIGUSR1) with a checkpoint written."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as done:  # usage errors (2), --help and --version (0)
        return int(done.code or 0)
    logging.basicConfig(level=logging.WARNING)
    import threading

    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {
            n: signal.signal(n, _raise_stopped)
            for n in OTHER_STOP_SIGNALS
            if signal.getsignal(n) is not signal.SIG_IGN  # nohup's SIGHUP stays ignored
        }
    try:
        return _act(args)
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


#: Stop signals besides SIGINT (which Python already turns into KeyboardInterrupt).
OTHER_STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP, signal.SIGUSR1)


def _act(args: argparse.Namespace) -> int:
    """Runs the command; turns protodisk's errors and stop signals into a message and status."""
    from protodisk.errors import ProtodiskError

    try:
        status = args.action(args)
    except (ProtodiskError, ValueError, OSError) as error:
        if args.debug:
            raise
        print(f"protodisk {args.command}: {error}", file=sys.stderr)
        if isinstance(error, ProtodiskError):
            return error.exit_status
        if isinstance(error, OSError) and not isinstance(error, INPUT_OS_ERRORS):
            return 1
        return 2
    except (_StopSignalError, KeyboardInterrupt) as stop:
        number = stop.signum if isinstance(stop, _StopSignalError) else int(signal.SIGINT)
        print(
            f"protodisk {args.command}: stopped by {signal.Signals(number).name} outside the "
            "time loop (any run's checkpoint is up to date)",
            file=sys.stderr,
        )
        return 128 + number
    return status or 0


if __name__ == "__main__":
    sys.exit(main())
