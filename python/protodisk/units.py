"""Physical constants and unit conversions: the one place they live.

Code units (SPEC §1): length 1 AU, mass 1 Msun, G = 1, so the time unit is
1 yr / (2π) for a year defined by Kepler's law at 1 AU around 1 Msun.
Constants come from astropy (CODATA and IAU values).
"""

import math

from astropy import constants as _c
from astropy import units as _u

#: Gravitational constant in code units.
G = 1.0

#: One astronomical unit in cm.
AU_CM: float = _c.au.cgs.value
#: The solar mass in g.
MSUN_G: float = _c.M_sun.cgs.value
#: Jupiter's mass in solar masses, as SPEC §1 fixes it.
MJUP_MSUN = 9.547919e-4
#: Boltzmann's constant in erg/K.
K_BOLTZMANN_CGS: float = _c.k_B.cgs.value
#: Mass of a hydrogen atom in g.
M_HYDROGEN_G: float = (1.00782503207 * _u.u).cgs.value
#: Gravitational constant in cgs.
G_CGS: float = _c.G.cgs.value

#: One code time unit in seconds: sqrt(AU³/(G Msun)).
TIME_UNIT_S: float = math.sqrt(AU_CM**3 / (G_CGS * MSUN_G))
#: Code time units per year: 2π for Kepler's year (SPEC §1).
CODE_TIME_PER_YEAR = 2.0 * math.pi
#: Code velocity unit in cm/s.
VELOCITY_UNIT_CM_S: float = AU_CM / TIME_UNIT_S


def years_to_code(years: float) -> float:
    """Converts a time in years to code units (1 yr = 2π code units)."""
    return years * CODE_TIME_PER_YEAR


def code_to_years(time: float) -> float:
    """Converts a time in code units to years."""
    return time / CODE_TIME_PER_YEAR


def mjup_to_msun(mass_mjup: float) -> float:
    """Converts Jupiter masses to solar masses (code mass)."""
    return mass_mjup * MJUP_MSUN


def msun_to_mjup(mass_msun: float) -> float:
    """Converts solar masses (code mass) to Jupiter masses."""
    return mass_msun / MJUP_MSUN


def kelvin_per_code_specific_energy(mu: float) -> float:
    """Temperature in K of gas of mean molecular weight `mu` per unit k_B T/(μ m_H).

    Returns K such that T = K · c_iso², with c_iso² = k_B T/(μ m_H) in code
    units (AU²/code time²).
    """
    return mu * M_HYDROGEN_G * VELOCITY_UNIT_CM_S**2 / K_BOLTZMANN_CGS
