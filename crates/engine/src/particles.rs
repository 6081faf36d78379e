//! Borrowed particle arrays as the engine's entry points receive them, and
//! their validation (errors, never panics, for whatever a caller passes).

use crate::ensure_argument;
use crate::error::Result;

/// Gravitating point masses: positions (AU), masses (Msun) and softening
/// lengths ε (AU), one entry per particle.
#[derive(Clone, Copy)]
pub struct PointMasses<'a> {
    pub position: &'a [[f64; 3]],
    pub mass: &'a [f64],
    pub softening: &'a [f64],
}

impl<'a> PointMasses<'a> {
    /// Checks lengths and values: finite positions, masses ≥ 0, softening > 0.
    pub fn new(position: &'a [[f64; 3]], mass: &'a [f64], softening: &'a [f64]) -> Result<Self> {
        let n = position.len();
        ensure_argument!(n > 0, "pos", "no particles given (expected at least one)");
        ensure_argument!(
            mass.len() == n,
            "mass",
            "has {} entries but pos has {n} particles",
            mass.len()
        );
        ensure_argument!(
            softening.len() == n,
            "softening",
            "has {} entries but pos has {n} particles",
            softening.len()
        );
        if let Some(i) = position.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
            ensure_argument!(
                false,
                "pos",
                "particle {i} has a non-finite coordinate {:?}",
                position[i]
            );
        }
        if let Some(i) = mass.iter().position(|m| !(m.is_finite() && *m >= 0.0)) {
            ensure_argument!(
                false,
                "mass",
                "particle {i} has mass {} (expected finite and >= 0)",
                mass[i]
            );
        }
        if let Some(i) = softening.iter().position(|e| !(e.is_finite() && *e > 0.0)) {
            ensure_argument!(
                false,
                "softening",
                "particle {i} has softening {} (expected finite and > 0)",
                softening[i]
            );
        }
        Ok(Self { position, mass, softening })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there are no particles (never, for a validated set).
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}
