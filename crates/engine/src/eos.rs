//! Equations of state and cooling (SPEC §5).
//!
//! Temperatures are in K; `kelvin_per_c2` converts: T = kelvin_per_c2 · c_iso²
//! with c_iso² = k_B T/(μ m_H) in code units (the caller knows μ and the units).

use crate::ensure_argument;
use crate::error::Result;

/// How pressure and sound speed follow from density and the thermal variable.
#[derive(Clone, Debug, PartialEq)]
pub enum Eos {
    /// T from a table of (R, T) by linear interpolation in the cylindrical
    /// radius R from `centre` (clamped to the end values outside the table).
    IsothermalProfile { radius: Vec<f64>, temperature: Vec<f64>, centre: [f64; 3] },
    /// Each particle keeps its own temperature.
    IsothermalFixed,
    /// P = (γ − 1) ρ u.
    Adiabatic { gamma: f64 },
    /// Adiabatic with the temperature capped at `temperature_max` (K).
    AdiabaticCapped { gamma: f64, temperature_max: f64 },
}

/// Pressure, sound speed and temperature of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalState {
    pub pressure: f64,
    pub sound_speed: f64,
    pub temperature: f64,
}

impl Eos {
    /// Checks the parameters.
    pub fn check(&self) -> Result<()> {
        match self {
            Eos::IsothermalProfile { radius, temperature, .. } => {
                ensure_argument!(!radius.is_empty(), "profile_radius", "the table is empty");
                ensure_argument!(
                    radius.len() == temperature.len(),
                    "profile_temperature",
                    "has {} entries but profile_radius has {}",
                    temperature.len(),
                    radius.len()
                );
                if let Some(i) = radius.iter().position(|r| !(r.is_finite() && *r >= 0.0)) {
                    ensure_argument!(
                        false,
                        "profile_radius",
                        "entry {i} is {} (expected >= 0)",
                        radius[i]
                    );
                }
                if let Some(i) = radius.windows(2).position(|w| w[1] <= w[0]) {
                    ensure_argument!(
                        false,
                        "profile_radius",
                        "not strictly increasing at entry {}: {} then {}",
                        i + 1,
                        radius[i],
                        radius[i + 1]
                    );
                }
                if let Some(i) = temperature.iter().position(|t| !(t.is_finite() && *t > 0.0)) {
                    ensure_argument!(
                        false,
                        "profile_temperature",
                        "entry {i} is {} K (expected > 0)",
                        temperature[i]
                    );
                }
            }
            Eos::IsothermalFixed => {}
            Eos::Adiabatic { gamma } => check_gamma(*gamma)?,
            Eos::AdiabaticCapped { gamma, temperature_max } => {
                check_gamma(*gamma)?;
                ensure_argument!(
                    temperature_max.is_finite() && *temperature_max > 0.0,
                    "temperature_max",
                    "{temperature_max} K is not allowed (expected > 0)"
                );
            }
        }
        Ok(())
    }

    /// True when the thermal variable is the internal energy (evolved), false
    /// when it is the temperature (set by the EOS).
    pub fn is_adiabatic(&self) -> bool {
        matches!(self, Eos::Adiabatic { .. } | Eos::AdiabaticCapped { .. })
    }

    /// Largest specific internal energy allowed (code units), if any.
    pub fn internal_energy_max(&self, kelvin_per_c2: f64) -> Option<f64> {
        match self {
            Eos::AdiabaticCapped { gamma, temperature_max } => {
                Some(temperature_max / ((gamma - 1.0) * kelvin_per_c2))
            }
            _ => None,
        }
    }

    /// Temperature (K) the profile gives at position `x`.
    pub fn profile_temperature(
        radius: &[f64],
        temperature: &[f64],
        centre: [f64; 3],
        x: [f64; 3],
    ) -> f64 {
        let r = ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2)).sqrt();
        let above = radius.partition_point(|&table_r| table_r <= r);
        if above == 0 {
            temperature[0]
        } else if above == radius.len() {
            temperature[radius.len() - 1]
        } else {
            let (r0, r1) = (radius[above - 1], radius[above]);
            let w = (r - r0) / (r1 - r0);
            temperature[above - 1] * (1.0 - w) + temperature[above] * w
        }
    }

    /// Thermal state of a particle at `x` of density `rho` with thermal
    /// variable `thermal` (T in K for isothermal EOS, u for adiabatic ones).
    pub fn state(&self, x: [f64; 3], rho: f64, thermal: f64, kelvin_per_c2: f64) -> ThermalState {
        let isothermal = |temperature: f64| {
            let c2 = temperature / kelvin_per_c2;
            ThermalState { pressure: rho * c2, sound_speed: c2.sqrt(), temperature }
        };
        match self {
            Eos::IsothermalProfile { radius, temperature, centre } => {
                isothermal(Eos::profile_temperature(radius, temperature, *centre, x))
            }
            Eos::IsothermalFixed => isothermal(thermal),
            Eos::Adiabatic { gamma } | Eos::AdiabaticCapped { gamma, .. } => {
                let u = self.internal_energy_max(kelvin_per_c2).map_or(thermal, |m| thermal.min(m));
                let pressure = (gamma - 1.0) * rho * u;
                ThermalState {
                    pressure,
                    sound_speed: (gamma * pressure / rho).sqrt(),
                    temperature: (gamma - 1.0) * u * kelvin_per_c2,
                }
            }
        }
    }
}

fn check_gamma(gamma: f64) -> Result<()> {
    ensure_argument!(
        gamma.is_finite() && gamma > 1.0,
        "gamma",
        "{gamma} is not allowed (expected > 1)"
    );
    Ok(())
}

/// Radiative cooling Λ = u/τ of adiabatic gas.
#[derive(Clone, Debug, PartialEq)]
pub enum Cooling {
    None,
    /// A constant cooling time τ (code units).
    Constant {
        time: f64,
    },
    /// τ = β/Ω(R), Ω the Keplerian frequency about a star of `star_mass` at `centre`.
    Beta {
        beta: f64,
        star_mass: f64,
        centre: [f64; 3],
    },
}

impl Cooling {
    /// Checks the parameters.
    pub fn check(&self) -> Result<()> {
        match self {
            Cooling::None => {}
            Cooling::Constant { time } => ensure_argument!(
                time.is_finite() && *time > 0.0,
                "cooling_time",
                "{time} is not allowed (expected > 0)"
            ),
            Cooling::Beta { beta, star_mass, .. } => {
                ensure_argument!(
                    beta.is_finite() && *beta > 0.0,
                    "cooling_beta",
                    "{beta} is not allowed (expected > 0)"
                );
                ensure_argument!(
                    star_mass.is_finite() && *star_mass > 0.0,
                    "star_mass",
                    "{star_mass} is not allowed (expected > 0)"
                );
            }
        }
        Ok(())
    }

    /// Cooling time at `x` (code units); infinite without cooling.
    pub fn time_at(&self, x: [f64; 3]) -> f64 {
        match self {
            Cooling::None => f64::INFINITY,
            Cooling::Constant { time } => *time,
            Cooling::Beta { beta, star_mass, centre } => {
                let r2 = (x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2);
                let omega = (star_mass / (r2 * r2.sqrt())).sqrt();
                beta / omega
            }
        }
    }

    /// Internal energy after cooling alone for `dt`: the exact solution
    /// u exp(−dt/τ), kept above `floor` (e.g. the profile temperature's u).
    pub fn cooled(&self, x: [f64; 3], u: f64, dt: f64, floor: f64) -> f64 {
        (u * (-dt / self.time_at(x)).exp()).max(floor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_interpolates_linearly_and_clamps() {
        let (r, t) = (vec![1.0, 2.0, 4.0], vec![400.0, 200.0, 100.0]);
        let at = |x: f64| Eos::profile_temperature(&r, &t, [0.0; 3], [x, 0.0, 0.3]);
        assert_eq!(at(2.0), 200.0);
        assert_eq!(at(3.0), 150.0);
        assert_eq!(at(0.5), 400.0);
        assert_eq!(at(10.0), 100.0);
    }
}
