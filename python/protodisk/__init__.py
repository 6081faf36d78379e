"""protodisk: TreeSPH simulations of giant planets in self-gravitating disks.

Code units are AU, Msun and G = 1 (SPEC §1); public functions say their
units in argument names or docstrings.
"""

__version__ = "0.1.0"

from protodisk import gravity, sph, units  # noqa: E402
from protodisk._engine import InvalidArgumentError  # noqa: E402
from protodisk.simulation import Simulation  # noqa: E402
from protodisk.snapshot import Snapshot  # noqa: E402

__all__ = [
    "InvalidArgumentError",
    "Simulation",
    "Snapshot",
    "gravity",
    "sph",
    "units",
    "__version__",
]
