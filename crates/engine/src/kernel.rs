//! The kernels every other module uses (SPEC §3–4), in one place.
//!
//! * The SPH cubic spline (Monaghan & Lattanzio 1985) with support 2h:
//!   W(r, h) = 1/(π h³) (1 − 3/2 q² + 3/4 q³) for q = r/h < 1,
//!   1/(π h³) (2 − q)³/4 for 1 ≤ q < 2, zero beyond.
//! * Spline (kernel-mass) gravitational softening (Hernquist & Katz 1989):
//!   the force factor f(u) and the potential factor g(u) with u = r/ε, so that
//!   a = −G m r/ε³ f(u) and φ = G m/ε g(u); Newtonian beyond u = 2.

use std::f64::consts::FRAC_1_PI;

use crate::simd::Real;

/// The SPH cubic spline at one smoothing length, its factors (1/h, 1/(π h³))
/// computed once for the many separations of a neighbour sum.
#[derive(Clone, Copy, Debug)]
pub struct SphKernel {
    inv_h: f64,
    norm: f64,
}

impl SphKernel {
    /// The kernel for smoothing length `h`.
    #[inline]
    pub fn new(h: f64) -> SphKernel {
        let inv_h = 1.0 / h;
        SphKernel { inv_h, norm: inv_h * inv_h * inv_h * FRAC_1_PI }
    }

    /// W(r) in 1/length³ and dW/dr in 1/length⁴ (≤ 0 everywhere) at separation `r`.
    ///
    /// The gradient with respect to the first particle is ∇_a W = dW/dr · r_ab/|r_ab|.
    #[inline]
    pub fn value_and_slope(&self, r: f64) -> (f64, f64) {
        let q = r * self.inv_h;
        let slope_norm = self.norm * self.inv_h;
        // Both pieces are evaluated and one picked: within a neighbour sum q
        // falls on either side of 1 at random, and a branch would be
        // mispredicted on every other pair.
        let inner = (
            self.norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q),
            slope_norm * (-3.0 * q + 2.25 * q * q),
        );
        let t = 2.0 - q;
        let outer = (self.norm * 0.25 * t * t * t, slope_norm * (-0.75 * t * t));
        let (w, slope) = if q < 1.0 { inner } else { outer };
        let inside = q < 2.0;
        (if inside { w } else { 0.0 }, if inside { slope } else { 0.0 })
    }
}

/// SPH kernel W(r, h) in 1/length³; `r` the separation, `h` the smoothing length.
#[inline]
pub fn sph_kernel(r: f64, h: f64) -> f64 {
    SphKernel::new(h).value_and_slope(r).0
}

/// Radial derivative dW/dr of the SPH kernel, in 1/length⁴ (≤ 0 everywhere).
#[inline]
pub fn sph_kernel_dw_dr(r: f64, h: f64) -> f64 {
    SphKernel::new(h).value_and_slope(r).1
}

#[inline(always)]
fn force_factor_inner<T: Real>(u: T) -> T {
    let u2 = u * u;
    T::splat(4.0 / 3.0) - T::splat(1.2) * u2 + T::splat(0.5) * u2 * u
}

/// f(u) for 1 ≤ u < 2, given u and 1/u.
#[inline(always)]
fn force_factor_outer<T: Real>(u: T, inv_u: T) -> T {
    let u2 = u * u;
    let u3 = u2 * u;
    T::splat(8.0 / 3.0) - T::splat(3.0) * u + T::splat(1.2) * u2
        - u3 * T::splat(1.0 / 6.0)
        - inv_u * inv_u * inv_u * T::splat(1.0 / 15.0)
}

#[inline(always)]
fn potential_factor_inner<T: Real>(u: T) -> T {
    let u2 = u * u;
    T::splat(2.0 / 3.0) * u2 - T::splat(0.3) * u2 * u2 + T::splat(0.1) * u2 * u2 * u - T::splat(1.4)
}

/// g(u) for 1 ≤ u < 2, given u and 1/u.
#[inline(always)]
fn potential_factor_outer<T: Real>(u: T, inv_u: T) -> T {
    let u2 = u * u;
    let u3 = u2 * u;
    T::splat(4.0 / 3.0) * u2 - u3 + T::splat(0.3) * u2 * u2
        - u3 * u2 * T::splat(1.0 / 30.0)
        - T::splat(1.6)
        + inv_u * T::splat(1.0 / 15.0)
}

/// Softened force factor f(u), u = r/ε: the acceleration is −G m r_vec/ε³ · f(u).
#[inline]
pub fn softened_force_factor(u: f64) -> f64 {
    if u < 1.0 {
        force_factor_inner(u)
    } else if u < 2.0 {
        force_factor_outer(u, 1.0 / u)
    } else {
        1.0 / (u * u * u)
    }
}

/// Softened potential factor g(u), u = r/ε: the potential is G m/ε · g(u).
#[inline]
pub fn softened_potential_factor(u: f64) -> f64 {
    if u < 1.0 {
        potential_factor_inner(u)
    } else if u < 2.0 {
        potential_factor_outer(u, 1.0 / u)
    } else {
        -1.0 / u
    }
}

/// Acceleration factor and potential of one softened pair, for G m_b = 1.
///
/// Returns `(k, φ)` with the acceleration on a equal to −k · (x_a − x_b) and
/// φ the potential at a; `r2` is the squared separation and `eps` the pair's
/// softening length. One pair in f64, or the lanes of `simd` side by side
/// (the near field of the tree walk, `pair_sum`): the same operations on
/// each lane, so the same bits.
#[inline(always)]
pub fn softened_pair<T: Real>(r2: T, eps: T) -> (T, T) {
    let r = r2.sqrt();
    let one = T::splat(1.0);
    let newtonian = r.ge(T::splat(2.0) * eps);
    // Pairs all beyond the softening's reach (most, far from a group) skip
    // the polynomials; lanes on several branches compute them all and pick.
    if T::all(newtonian) {
        let inv_r = one / r;
        return (inv_r * inv_r * inv_r, -inv_r);
    }
    let inv_eps = one / eps;
    let u = r * inv_eps;
    let inner = u.lt(one);
    let softened = |f: T, g: T| (inv_eps * inv_eps * inv_eps * f, inv_eps * g);
    // Pairs all within ε need neither 1/r nor the outer piece: most pairs
    // of a planet's envelope late in a run, where the near field of the
    // tree walk takes over half of a base step.
    if T::all(inner) {
        return softened(force_factor_inner(u), potential_factor_inner(u));
    }
    let inv_r = one / r;
    let (k_newton, phi_newton) = (inv_r * inv_r * inv_r, -inv_r);
    let inv_u = eps * inv_r;
    let f = T::select(inner, force_factor_inner(u), force_factor_outer(u, inv_u));
    let g = T::select(inner, potential_factor_inner(u), potential_factor_outer(u, inv_u));
    let (k_soft, phi_soft) = softened(f, g);
    (T::select(newtonian, k_newton, k_soft), T::select(newtonian, phi_newton, phi_soft))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::Lanes;

    #[test]
    fn kernel_is_positive_and_decreasing() {
        let mut previous = f64::INFINITY;
        for i in 0..=400 {
            let r = 2.0 * i as f64 / 400.0;
            let w = sph_kernel(r, 1.0);
            assert!(w >= 0.0 && w <= previous, "W not monotone at r={r}");
            assert!(sph_kernel_dw_dr(r, 1.0) <= 0.0);
            previous = w;
        }
        assert_eq!(sph_kernel(2.0, 1.0), 0.0);
    }

    #[test]
    fn lanes_all_within_softening_give_the_bits_of_lanes_that_pick() {
        use crate::simd::F32x8;
        // Eight pairs all within ε = 0.1 (r from 0 to 0.091) take the short
        // path; beside one pair on the outer piece or beyond 2ε, the same
        // pairs go through the path that computes every piece and picks.
        let inner: [f32; 8] = std::array::from_fn(|i| (0.013 * i as f32).powi(2));
        let eps = F32x8::splat(0.1);
        let (k, phi) = softened_pair(Lanes(inner), eps);
        for other in [0.15f32, 0.25] {
            let mut mixed = inner;
            mixed[7] = other * other;
            let (k_mixed, phi_mixed) = softened_pair(Lanes(mixed), eps);
            for i in 0..7 {
                assert_eq!(k.0[i].to_bits(), k_mixed.0[i].to_bits(), "k of lane {i}");
                assert_eq!(phi.0[i].to_bits(), phi_mixed.0[i].to_bits(), "φ of lane {i}");
            }
            let (k_one, phi_one) = softened_pair(other * other, 0.1f32);
            assert_eq!((k_mixed.0[7], phi_mixed.0[7]), (k_one, phi_one));
        }
        for i in 0..8 {
            assert_eq!((k.0[i], phi.0[i]), softened_pair(inner[i], 0.1f32), "lane {i} as a scalar");
        }
    }

    #[test]
    fn softened_pair_matches_factors_on_both_branches() {
        for &r in &[0.3_f64, 1.5, 2.5] {
            let (k, phi) = softened_pair(r * r, 1.0);
            assert!((k - softened_force_factor(r)).abs() < 1e-14);
            assert!((phi - softened_potential_factor(r)).abs() < 1e-14);
        }
    }
}
