//! Pressure forces, Monaghan viscosity with the Balsara switch, and du/dt.

use rayon::prelude::*;

use super::{Density, Neighbourhood, SphParams};
use crate::kernel::sph_kernel_dw_dr;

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

/// Balsara's factor f = |∇·v| / (|∇·v| + |∇×v| + 1e-4 c/h).
pub fn balsara_factor(div_v: f64, curl_v: f64, sound_speed: f64, h: f64) -> f64 {
    let div = div_v.abs();
    let denominator = div + curl_v + 1e-4 * sound_speed / h;
    if denominator > 0.0 {
        div / denominator
    } else {
        0.0
    }
}

impl Neighbourhood {
    /// dv_a/dt = −Σ_b m_b (P_a/ρ_a² + P_b/ρ_b² + Π_ab) ∇_a W̄_ab and
    /// du_a/dt = Σ_b m_b (P_a/ρ_a² + Π_ab/2) v_ab·∇_a W̄_ab (SPEC §4).
    pub fn forces(
        &self,
        velocity: &[[f64; 3]],
        density: &Density,
        pressure: &[f64],
        sound_speed: &[f64],
        params: &SphParams,
        adiabatic: bool,
    ) -> Forces {
        let tree = &self.tree;
        let vel = self.to_slot_order(velocity);
        let rho = self.to_slot_order(&density.rho);
        let p = self.to_slot_order(pressure);
        let c = self.to_slot_order(sound_speed);
        let balsara: Vec<f64> = if params.balsara {
            let div = self.to_slot_order(&density.div_v);
            let curl = self.to_slot_order(&density.curl_v);
            (0..tree.len()).map(|s| balsara_factor(div[s], curl[s], c[s], self.h[s])).collect()
        } else {
            vec![1.0; tree.len()]
        };
        let rows: Vec<([f64; 3], f64, f64)> = (0..tree.len())
            .into_par_iter()
            .map(|a| {
                let (xa, va, ha) = (tree.position[a], vel[a], self.h[a]);
                let pressure_a = p[a] / (rho[a] * rho[a]);
                let mut acc = [0.0f64; 3];
                let (mut du, mut mu_max) = (0.0, 0.0f64);
                for &b in self.neighbours(a) {
                    let b = b as usize;
                    if b == a {
                        continue;
                    }
                    let xb = tree.position[b];
                    let d = [xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]];
                    let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    let r = r2.sqrt();
                    let v = [va[0] - vel[b][0], va[1] - vel[b][1], va[2] - vel[b][2]];
                    let v_dot_r = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
                    let viscosity = if v_dot_r < 0.0 {
                        let h_mean = 0.5 * (ha + self.h[b]);
                        let mu =
                            h_mean * v_dot_r / (r2 + params.eta * params.eta * h_mean * h_mean);
                        mu_max = mu_max.max(-mu);
                        let c_mean = 0.5 * (c[a] + c[b]);
                        let rho_mean = 0.5 * (rho[a] + rho[b]);
                        let switch = 0.5 * (balsara[a] + balsara[b]);
                        switch * (-params.alpha * c_mean * mu + params.beta * mu * mu) / rho_mean
                    } else {
                        0.0
                    };
                    let dw = if r > 0.0 {
                        0.5 * (sph_kernel_dw_dr(r, ha) + sph_kernel_dw_dr(r, self.h[b])) / r
                    } else {
                        0.0
                    };
                    let grad = [dw * d[0], dw * d[1], dw * d[2]];
                    let m = tree.mass[b];
                    let bracket = pressure_a + p[b] / (rho[b] * rho[b]) + viscosity;
                    for i in 0..3 {
                        acc[i] -= m * bracket * grad[i];
                    }
                    if adiabatic {
                        du += m
                            * (pressure_a + 0.5 * viscosity)
                            * (v[0] * grad[0] + v[1] * grad[1] + v[2] * grad[2]);
                    }
                }
                if params.two_d {
                    acc[2] = 0.0;
                }
                (acc, du, mu_max)
            })
            .collect();
        Forces {
            acceleration: self.to_caller_order(&rows.iter().map(|r| r.0).collect::<Vec<_>>()),
            du_dt: self.to_caller_order(&rows.iter().map(|r| r.1).collect::<Vec<_>>()),
            balsara: self.to_caller_order(&balsara),
            mu_max: self.to_caller_order(&rows.iter().map(|r| r.2).collect::<Vec<_>>()),
        }
    }
}
