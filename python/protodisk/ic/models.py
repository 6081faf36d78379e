"""The parameters of a disk model (SPEC §3, §5, §7), validated on creation."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

#: Every parameter model: unknown keys refused, values never coerced from
#: another type (a string where a number belongs), no NaN or infinity.
STRICT = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class _Model(BaseModel):
    model_config = STRICT


class Star(_Model):
    """The central star."""

    mass_msun: float = Field(1.0, gt=0, description="stellar mass, Msun")
    softening_au: float = Field(0.4, gt=0, description="gravitational softening, AU")


class Planet(_Model):
    """A planet, inserted on a circular orbit in the disk midplane by default."""

    mass_mjup: float = Field(1.0, gt=0, description="planet mass, M_Jup")
    semi_major_axis_au: float = Field(5.2, gt=0, description="initial semi-major axis, AU")
    eccentricity: float = Field(0.0, ge=0, lt=1, description="initial eccentricity")
    inclination_deg: float = Field(0.0, ge=0, le=180, description="inclination, degrees")
    phase_deg: float = Field(0.0, description="initial azimuth (true longitude), degrees")
    softening_au: float | None = Field(
        None, gt=0, description="softening, AU; default r_H/5 at the initial orbit"
    )
    allow_outside_disk: bool = Field(False, description="accept an orbit outside R_in..R_out")
    fixed_orbit: bool = Field(
        False,
        description="hold the planet on its initial circular orbit about the star: it feels "
        "no force, its orbit never changes, it still pulls the gas and the star (SPEC §8.11)",
    )

    @field_validator("fixed_orbit")
    @classmethod
    def _fixed_orbits_are_circular(cls, fixed: bool, info: ValidationInfo) -> bool:
        if fixed:
            for name in ("eccentricity", "inclination_deg"):
                value = info.data.get(name, 0.0)
                if value != 0.0:
                    raise ValueError(
                        f"a fixed orbit is circular and in the disk midplane, but {name} = "
                        f"{value} (expected 0 with fixed_orbit = true)"
                    )
        return fixed


class Disk(_Model):
    """The gas disk: ρ ∝ R^-5/2 exp(−z²/2H²), H = η_H R, T ∝ 1/R (SPEC §7)."""

    mass_msun: float = Field(0.01, gt=0, description="disk mass M_D, Msun")
    r_in_au: float = Field(1.0, gt=0, description="inner edge R_in, AU")
    r_out_au: float = Field(25.0, gt=0, description="outer edge R_out, AU")
    aspect_ratio: float = Field(0.05, gt=0, lt=1, description="η_H = H/R")
    mu: float = Field(2.0, gt=0, description="mean molecular weight")
    temperature_cap_k: float = Field(5000.0, gt=0, description="temperature cap inside 0.1 AU, K")
    temperature_floor_k: float = Field(17.0, gt=0, description="temperature floor, K")
    softening_density_msun_au3: float = Field(
        3.73e-5, gt=0, description="ρ_soft fixing the gas softening, Msun/AU³"
    )

    @model_validator(mode="after")
    def _edges_in_order(self) -> Disk:
        if self.r_in_au >= self.r_out_au:
            raise ValueError(
                f"r_in_au = {self.r_in_au} must be smaller than r_out_au = {self.r_out_au}"
            )
        return self
