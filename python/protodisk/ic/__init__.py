"""Initial conditions: the equilibrium disk and its planets (SPEC §7)."""

from protodisk.ic.disk import disk, disk_mass_for_toomre_q, toomre_q
from protodisk.ic.grid import GridFileError, GridModel, from_grid
from protodisk.ic.models import Disk, Planet, Star

__all__ = [
    "Disk",
    "GridFileError",
    "GridModel",
    "Planet",
    "Star",
    "disk",
    "disk_mass_for_toomre_q",
    "from_grid",
    "toomre_q",
]
