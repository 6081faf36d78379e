//! The SPH sums of one particle over its neighbour list, shared by full
//! evaluations and block sub-steps: each is a gather over a sorted list, so
//! the result does not depend on which thread computes it.

use super::SphParams;
use crate::kernel::SphKernel;

/// What the sums read of every gas particle (slot order): where it is, how it
/// moves, its mass and smoothing length.
pub trait GasView: Sync {
    fn position(&self, s: usize) -> [f64; 3];
    fn velocity(&self, s: usize) -> [f64; 3];
    fn mass(&self, s: usize) -> f64;
    fn h(&self, s: usize) -> f64;
}

/// The thermodynamic state of every gas particle (slot order) as the force
/// sum reads it: density, pressure, sound speed and Balsara factor.
#[derive(Clone, Copy)]
pub struct PairState<'a> {
    pub rho: &'a [f64],
    pub pressure: &'a [f64],
    pub sound_speed: &'a [f64],
    pub balsara: &'a [f64],
}

#[inline]
fn separation<V: GasView>(view: &V, xa: [f64; 3], b: usize) -> ([f64; 3], f64) {
    let xb = view.position(b);
    let d = [xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]];
    (d, d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
}

/// ρ_a = Σ_b m_b W̄_ab (self included), ∇·v_a = −(1/ρ_a) Σ_b m_b v_ab·∇_a W̄_ab and
/// |∇×v_a| with ∇×v_a = −(1/ρ_a) Σ_b m_b v_ab × ∇_a W̄_ab.
pub fn density_at<V: GasView>(view: &V, a: usize, neighbours: &[u32]) -> [f64; 3] {
    let (xa, va, kernel_a) = (view.position(a), view.velocity(a), SphKernel::new(view.h(a)));
    let (mut rho, mut div, mut curl) = (0.0, 0.0, [0.0f64; 3]);
    for &b in neighbours {
        let b = b as usize;
        let (d, r2) = separation(view, xa, b);
        let r = r2.sqrt();
        let m = view.mass(b);
        let (wa, slope_a) = kernel_a.value_and_slope(r);
        let (wb, slope_b) = SphKernel::new(view.h(b)).value_and_slope(r);
        rho += m * 0.5 * (wa + wb);
        if r == 0.0 {
            continue;
        }
        let dw = 0.5 * (slope_a + slope_b) / r;
        let grad = [dw * d[0], dw * d[1], dw * d[2]];
        let vb = view.velocity(b);
        let v = [va[0] - vb[0], va[1] - vb[1], va[2] - vb[2]];
        div -= m * (v[0] * grad[0] + v[1] * grad[1] + v[2] * grad[2]);
        curl[0] -= m * (v[1] * grad[2] - v[2] * grad[1]);
        curl[1] -= m * (v[2] * grad[0] - v[0] * grad[2]);
        curl[2] -= m * (v[0] * grad[1] - v[1] * grad[0]);
    }
    let curl_norm = (curl[0] * curl[0] + curl[1] * curl[1] + curl[2] * curl[2]).sqrt();
    [rho, div / rho, curl_norm / rho]
}

/// Hydrodynamic acceleration, du/dt (adiabatic; 0 otherwise) and μ_max of
/// particle `a`: dv_a/dt = −Σ_b m_b (P_a/ρ_a² + P_b/ρ_b² + Π_ab) ∇_a W̄_ab and
/// du_a/dt = Σ_b m_b (P_a/ρ_a² + Π_ab/2) v_ab·∇_a W̄_ab (SPEC §4).
pub fn force_on<V: GasView>(
    view: &V,
    a: usize,
    neighbours: &[u32],
    state: PairState<'_>,
    params: &SphParams,
    adiabatic: bool,
) -> ([f64; 3], f64, f64) {
    let PairState { rho, pressure: p, sound_speed: c, balsara } = state;
    let (xa, va, ha) = (view.position(a), view.velocity(a), view.h(a));
    let kernel_a = SphKernel::new(ha);
    let pressure_a = p[a] / (rho[a] * rho[a]);
    let mut acc = [0.0f64; 3];
    let (mut du, mut mu_max) = (0.0, 0.0f64);
    for &b in neighbours {
        let b = b as usize;
        if b == a {
            continue;
        }
        let (d, r2) = separation(view, xa, b);
        let r = r2.sqrt();
        let (vb, hb) = (view.velocity(b), view.h(b));
        let v = [va[0] - vb[0], va[1] - vb[1], va[2] - vb[2]];
        let v_dot_r = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
        let viscosity = if v_dot_r < 0.0 {
            let h_mean = 0.5 * (ha + hb);
            let mu = h_mean * v_dot_r / (r2 + params.eta * params.eta * h_mean * h_mean);
            mu_max = mu_max.max(-mu);
            let c_mean = 0.5 * (c[a] + c[b]);
            let rho_mean = 0.5 * (rho[a] + rho[b]);
            let switch = 0.5 * (balsara[a] + balsara[b]);
            switch * (-params.alpha * c_mean * mu + params.beta * mu * mu) / rho_mean
        } else {
            0.0
        };
        let dw = if r > 0.0 {
            let slope_b = SphKernel::new(hb).value_and_slope(r).1;
            0.5 * (kernel_a.value_and_slope(r).1 + slope_b) / r
        } else {
            0.0
        };
        let grad = [dw * d[0], dw * d[1], dw * d[2]];
        let m = view.mass(b);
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
}
