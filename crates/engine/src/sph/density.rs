//! Density, velocity divergence and curl of a whole set of gas particles.

use rayon::prelude::*;

use super::pairs::{density_at, GasView};
use super::Neighbourhood;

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

/// The neighbourhood's particles as they are, with velocities in slot order.
pub(super) struct Still<'a> {
    pub neighbourhood: &'a Neighbourhood,
    pub velocity: Vec<[f64; 3]>,
}

impl GasView for Still<'_> {
    #[inline]
    fn position(&self, s: usize) -> [f64; 3] {
        self.neighbourhood.tree.position[s]
    }
    #[inline]
    fn velocity(&self, s: usize) -> [f64; 3] {
        self.velocity[s]
    }
    #[inline]
    fn mass(&self, s: usize) -> f64 {
        self.neighbourhood.tree.mass[s]
    }
    #[inline]
    fn h(&self, s: usize) -> f64 {
        self.neighbourhood.h[s]
    }
}

impl Neighbourhood {
    /// Density, ∇·v and |∇×v| of every particle (see `pairs::density_at`).
    pub fn density(&self, velocity: &[[f64; 3]]) -> Density {
        let view = Still { neighbourhood: self, velocity: self.to_slot_order(velocity) };
        let rows: Vec<[f64; 3]> = (0..self.tree.len())
            .into_par_iter()
            .map(|a| density_at(&view, a, self.neighbours(a)))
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
