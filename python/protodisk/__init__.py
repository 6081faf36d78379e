"""protodisk: TreeSPH simulations of giant planets in self-gravitating disks.

Code units are AU, Msun and G = 1 (SPEC §1); public functions say their
units in argument names or docstrings.
"""

from protodisk import gravity, sph, units
from protodisk._engine import InvalidArgumentError

__version__ = "0.1.0"

__all__ = ["InvalidArgumentError", "gravity", "sph", "units", "__version__"]
