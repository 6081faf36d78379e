"""Planet and disk analysis (SPEC §8)."""

from protodisk.analysis.clumps import Clump, Merger, Track, find_clumps, track_clumps
from protodisk.analysis.history import planet_history
from protodisk.analysis.orbit import Orbit, orbital_elements, planet_orbit
from protodisk.analysis.planet import Envelope, captured_envelope, hill_members, members_to_be
from protodisk.analysis.profiles import (
    fourier_modes,
    largest_relative_deviation,
    lindblad_radii,
    power_at_lindblad_resonances,
    surface_density,
    surface_density_map,
    toomre_q_profile,
)
from protodisk.analysis.rates import LineFit, Rate, Rates, fit_line, fit_rate, fit_rates
from protodisk.analysis.regimes import (
    GAP,
    TRIGGERED,
    TYPE_I,
    UNSTABLE,
    Gap,
    classify,
    effective_potential,
    gap_depth,
    gap_opening,
    jacobi_constant,
    l4_jacobi_constant,
)
from protodisk.analysis.spin import Spin, planet_spin, spin
from protodisk.analysis.theory import tanaka_migration_rate

__all__ = [
    "GAP",
    "TRIGGERED",
    "TYPE_I",
    "UNSTABLE",
    "Clump",
    "Envelope",
    "Gap",
    "Merger",
    "Track",
    "classify",
    "effective_potential",
    "find_clumps",
    "gap_depth",
    "gap_opening",
    "hill_members",
    "jacobi_constant",
    "l4_jacobi_constant",
    "members_to_be",
    "track_clumps",
    "Orbit",
    "LineFit",
    "Rate",
    "Rates",
    "Spin",
    "captured_envelope",
    "fit_line",
    "fit_rate",
    "fit_rates",
    "fourier_modes",
    "largest_relative_deviation",
    "lindblad_radii",
    "orbital_elements",
    "planet_history",
    "planet_orbit",
    "planet_spin",
    "power_at_lindblad_resonances",
    "spin",
    "surface_density",
    "surface_density_map",
    "tanaka_migration_rate",
    "toomre_q_profile",
]
