//! Density, velocity divergence and curl, and the Balsara factor.

use rayon::prelude::*;

use super::Neighbourhood;
use crate::kernel::{sph_kernel, sph_kernel_dw_dr};

/// Per-particle results of the density loop, in the caller's order.
#[derive(Clone, Debug, PartialEq)]
pub struct Density {
    /// Smoothing length h (AU) and density ρ (Msun/AU³).
    pub h: Vec<f64>,
    pub rho: Vec<f64>,
    /// ∇·v and |∇×v| (per code time).
    pub div_v: Vec<f64>,
    pub curl_v: Vec<f64>,
}

impl Neighbourhood {
    /// Density ρ_a = Σ_b m_b W̄_ab (self included) and the SPH estimates
    /// ∇·v_a = −(1/ρ_a) Σ_b m_b v_ab·∇_a W̄_ab, ∇×v_a = −(1/ρ_a) Σ_b m_b v_ab × ∇_a W̄_ab.
    pub fn density(&self, velocity: &[[f64; 3]]) -> Density {
        let tree = &self.tree;
        let vel = self.to_slot_order(velocity);
        let rows: Vec<[f64; 3]> = (0..tree.len())
            .into_par_iter()
            .map(|a| {
                let (xa, va, ha) = (tree.position[a], vel[a], self.h[a]);
                let (mut rho, mut div, mut curl) = (0.0, 0.0, [0.0f64; 3]);
                for &b in self.neighbours(a) {
                    let b = b as usize;
                    let xb = tree.position[b];
                    let d = [xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]];
                    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    let m = tree.mass[b];
                    rho += m * 0.5 * (sph_kernel(r, ha) + sph_kernel(r, self.h[b]));
                    if r == 0.0 {
                        continue;
                    }
                    let dw = 0.5 * (sph_kernel_dw_dr(r, ha) + sph_kernel_dw_dr(r, self.h[b])) / r;
                    let grad = [dw * d[0], dw * d[1], dw * d[2]];
                    let v = [va[0] - vel[b][0], va[1] - vel[b][1], va[2] - vel[b][2]];
                    div -= m * (v[0] * grad[0] + v[1] * grad[1] + v[2] * grad[2]);
                    curl[0] -= m * (v[1] * grad[2] - v[2] * grad[1]);
                    curl[1] -= m * (v[2] * grad[0] - v[0] * grad[2]);
                    curl[2] -= m * (v[0] * grad[1] - v[1] * grad[0]);
                }
                let curl_norm = (curl[0] * curl[0] + curl[1] * curl[1] + curl[2] * curl[2]).sqrt();
                [rho, div / rho, curl_norm / rho]
            })
            .collect();
        let column =
            |k: usize| self.to_caller_order(&rows.iter().map(|r| r[k]).collect::<Vec<_>>());
        Density {
            h: self.to_caller_order(&self.h),
            rho: column(0),
            div_v: column(1),
            curl_v: column(2),
        }
    }
}
