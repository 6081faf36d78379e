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
    "analyze": "the planet and disk analysis",
    "render": "the renderer",
    "movie": "the renderer",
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
