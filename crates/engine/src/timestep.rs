//! Time-step criteria and rungs (SPEC §6): each particle takes the largest
//! step Δ_0/2^r not exceeding any of its limits.

/// Acceleration limit η sqrt(ℓ/|a|), ℓ the softening (h for gas); infinite without acceleration.
pub fn acceleration_limit(eta: f64, length: f64, acceleration: [f64; 3]) -> f64 {
    let a = acceleration.iter().map(|c| c * c).sum::<f64>().sqrt();
    if a > 0.0 {
        eta * (length / a).sqrt()
    } else {
        f64::INFINITY
    }
}

/// Courant limit η_C h / (c + 0.6 (α c + β μ_max)) of a gas particle.
pub fn courant_limit(
    eta_courant: f64,
    h: f64,
    sound_speed: f64,
    alpha: f64,
    beta: f64,
    mu_max: f64,
) -> f64 {
    let signal = sound_speed + 0.6 * (alpha * sound_speed + beta * mu_max);
    if signal > 0.0 {
        eta_courant * h / signal
    } else {
        f64::INFINITY
    }
}

/// Energy limit 0.25 u/|du/dt| while the internal energy falls; infinite otherwise.
pub fn energy_limit(u: f64, du_dt: f64) -> f64 {
    if du_dt < 0.0 {
        0.25 * u / -du_dt
    } else {
        f64::INFINITY
    }
}

/// What set a particle's rung at an assignment (the histogram of SPEC §6's
/// criteria per rung that `Profile::rung_criteria` keeps, a column each in
/// the order of `ALL`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
pub enum Criterion {
    /// η_accel sqrt(ℓ/|a|).
    Acceleration,
    /// The Courant condition (gas).
    Courant,
    /// 0.25 u/|du/dt| (adiabatic gas).
    Energy,
    /// No criterion below the base step: rung 0.
    BaseStep,
    /// Kept within two rungs of its neighbours' deepest.
    NeighbourLimiter,
    /// Not yet synchronised with the shallower rung it asked for.
    Synchronisation,
    /// The star, on the deepest rung of the planets.
    Planets,
}

impl Criterion {
    /// Every criterion, in the order of `Profile::rung_criteria`'s columns.
    pub const ALL: [Criterion; 7] = [
        Criterion::Acceleration,
        Criterion::Courant,
        Criterion::Energy,
        Criterion::BaseStep,
        Criterion::NeighbourLimiter,
        Criterion::Synchronisation,
        Criterion::Planets,
    ];

    /// Its name in diagnostics.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Acceleration => "acceleration",
            Criterion::Courant => "courant",
            Criterion::Energy => "energy",
            Criterion::BaseStep => "base_step",
            Criterion::NeighbourLimiter => "neighbour_limiter",
            Criterion::Synchronisation => "synchronisation",
            Criterion::Planets => "planets",
        }
    }
}

/// The smallest of the candidate limits and the criterion it belongs to (the
/// first on a tie).
pub fn tightest(limits: &[(f64, Criterion)]) -> (f64, Criterion) {
    limits.iter().copied().fold((f64::INFINITY, Criterion::BaseStep), |best, c| {
        if c.0 < best.0 {
            c
        } else {
            best
        }
    })
}

/// Step of rung `rung` (code units).
#[inline]
pub fn rung_step(base_step: f64, rung: u8) -> f64 {
    base_step / (1u64 << rung) as f64
}

/// The shallowest rung whose step does not exceed `limit`, at most `max_rung`.
pub fn rung_for_limit(limit: f64, base_step: f64, max_rung: u8) -> u8 {
    // Halving is exact: `step` is `rung_step(base_step, rung)` without a division.
    let (mut rung, mut step) = (0, base_step);
    while rung < max_rung && step > limit {
        rung += 1;
        step *= 0.5;
    }
    rung
}

/// The shallowest rung synchronised at `tick` of a base step of `2^max_rung`
/// ticks: particles may move to it or any deeper rung there.
pub fn shallowest_synchronised(tick: u64, max_rung: u8) -> u8 {
    let ticks = 1u64 << max_rung;
    if tick.is_multiple_of(ticks) {
        0
    } else {
        max_rung - (tick.trailing_zeros() as u8).min(max_rung)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rungs_are_the_largest_steps_within_the_limit() {
        assert_eq!(rung_for_limit(16.0, 16.0, 10), 0);
        assert_eq!(rung_for_limit(15.9, 16.0, 10), 1);
        assert_eq!(rung_for_limit(1.0, 16.0, 10), 4);
        assert_eq!(rung_for_limit(0.99, 16.0, 10), 5);
        assert_eq!(rung_for_limit(1e-9, 16.0, 10), 10);
        assert_eq!(rung_for_limit(f64::INFINITY, 16.0, 10), 0);
    }

    #[test]
    fn synchronisation_follows_the_binary_hierarchy() {
        // 8 ticks: rung 3 steps are one tick, rung 0 the whole base step.
        let at: Vec<u8> = (0..=8).map(|t| shallowest_synchronised(t, 3)).collect();
        assert_eq!(at, vec![0, 3, 2, 3, 1, 3, 2, 3, 0]);
    }

    #[test]
    fn the_tightest_limit_names_its_criterion() {
        let limits = [
            (2.0, Criterion::BaseStep),
            (0.5, Criterion::Acceleration),
            (0.5, Criterion::Courant),
            (f64::INFINITY, Criterion::Energy),
        ];
        assert_eq!(tightest(&limits), (0.5, Criterion::Acceleration));
        assert_eq!(tightest(&limits[..1]), (2.0, Criterion::BaseStep));
    }

    #[test]
    fn limits_follow_spec_6() {
        assert!(
            (acceleration_limit(0.1, 0.04, [0.0, 3.0, 4.0]) - 0.1 * (0.04f64 / 5.0).sqrt()).abs()
                < 1e-15
        );
        let no_pair = courant_limit(0.4, 0.1, 0.05, 1.0, 2.0, 0.0);
        assert!((no_pair - 0.4 * 0.1 / (1.6 * 0.05)).abs() < 1e-15);
        assert_eq!(energy_limit(1.0, 0.5), f64::INFINITY);
        assert_eq!(energy_limit(1.0, -0.5), 0.5);
    }
}
