"""Initial conditions: the equilibrium disk and its planets (SPEC §7)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from protodisk.ic.disk import disk, disk_mass_for_toomre_q, toomre_q
from protodisk.ic.grid import GridFileError, GridModel, from_grid
from protodisk.ic.models import Disk, Planet, Star

if TYPE_CHECKING:
    from protodisk.config import RunFile
    from protodisk.snapshot import Snapshot


def from_run_file(run: RunFile) -> Snapshot:
    """The initial disk, star and planets a run file describes."""
    choice = run.initial_conditions
    return disk(
        run.star,
        run.disk,
        run.planets,
        n_particles=choice.n_particles,
        seed=choice.seed,
        toomre_q_min=choice.toomre_q_min,
    )


__all__ = [
    "Disk",
    "GridFileError",
    "GridModel",
    "Planet",
    "Star",
    "disk",
    "disk_mass_for_toomre_q",
    "from_grid",
    "from_run_file",
    "toomre_q",
]
