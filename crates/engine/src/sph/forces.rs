//! Pressure forces, Monaghan viscosity with the Balsara switch, and du/dt of
//! a whole set of gas particles.

use rayon::prelude::*;

use super::density::Still;
use super::pairs::{force_on, PairState};
use super::{Density, Neighbourhood, SphParams};

/// Per-particle results of the force loop, in the caller's order.
#[derive(Clone, Debug, PartialEq)]
pub struct Forces {
    /// Hydrodynamic acceleration (AU per code time²).
    pub acceleration: Vec<[f64; 3]>,
    /// du/dt from compression and viscous heating (adiabatic EOS; 0 otherwise).
    pub du_dt: Vec<f64>,
    /// Balsara factor f_a in [0, 1] (1 everywhere when the switch is off).
    pub balsara: Vec<f64>,
    /// Largest viscosity μ_ab over approaching neighbours (0 if none), for the Courant limit.
    pub mu_max: Vec<f64>,
}

/// Balsara's factor f = |∇·v| / (|∇·v| + |∇×v| + 1e-4 c/h), or 1 with the switch off.
pub fn balsara_factor(
    params: &SphParams,
    div_v: f64,
    curl_v: f64,
    sound_speed: f64,
    h: f64,
) -> f64 {
    if !params.balsara {
        return 1.0;
    }
    let div = div_v.abs();
    let denominator = div + curl_v + 1e-4 * sound_speed / h;
    if denominator > 0.0 {
        div / denominator
    } else {
        0.0
    }
}

impl Neighbourhood {
    /// Hydrodynamic accelerations, du/dt and μ_max of every particle (see `pairs::force_on`).
    pub fn forces(
        &self,
        velocity: &[[f64; 3]],
        density: &Density,
        pressure: &[f64],
        sound_speed: &[f64],
        params: &SphParams,
        adiabatic: bool,
    ) -> Forces {
        let n = self.tree.len();
        let view = Still { neighbourhood: self, velocity: self.to_slot_order(velocity) };
        let rho = self.to_slot_order(&density.rho);
        let p = self.to_slot_order(pressure);
        let c = self.to_slot_order(sound_speed);
        let div = self.to_slot_order(&density.div_v);
        let curl = self.to_slot_order(&density.curl_v);
        let balsara: Vec<f64> =
            (0..n).map(|s| balsara_factor(params, div[s], curl[s], c[s], self.h[s])).collect();
        let state = PairState { rho: &rho, pressure: &p, sound_speed: &c, balsara: &balsara };
        let rows: Vec<([f64; 3], f64, f64)> = (0..n)
            .into_par_iter()
            .map(|a| force_on(&view, a, self.neighbours(a), state, params, adiabatic))
            .collect();
        Forces {
            acceleration: self.to_caller_order(&rows.iter().map(|r| r.0).collect::<Vec<_>>()),
            du_dt: self.to_caller_order(&rows.iter().map(|r| r.1).collect::<Vec<_>>()),
            balsara: self.to_caller_order(&balsara),
            mu_max: self.to_caller_order(&rows.iter().map(|r| r.2).collect::<Vec<_>>()),
        }
    }
}
