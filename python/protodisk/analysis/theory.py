"""Linear theory for comparison (SPEC §8.9)."""


def tanaka_migration_rate(disk_mass_msun: float, planet_mass_msun: float) -> float:
    """Type I migration rate of Tanaka et al. (2002) for the disks of SPEC §7,
    da/dt = −217.5 (M_D/Msun)(M_p/Msun) AU/yr."""
    return -217.5 * disk_mass_msun * planet_mass_msun
