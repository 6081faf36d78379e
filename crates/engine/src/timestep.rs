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
