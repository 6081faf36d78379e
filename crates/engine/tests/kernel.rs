//! The kernels of SPEC §3–4: normalisation, continuity, consistency.

use engine::kernel::{
    softened_force_factor, softened_potential_factor, sph_kernel, sph_kernel_dw_dr,
};

/// ∫ f(r) 4π r² dr over [0, 2] by composite Simpson with `n` intervals.
fn radial_integral(f: impl Fn(f64) -> f64, n: usize) -> f64 {
    let h = 2.0 / n as f64;
    let g = |r: f64| f(r) * 4.0 * std::f64::consts::PI * r * r;
    let mut sum = g(0.0) + g(2.0);
    for i in 1..n {
        sum += g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

#[test]
fn kernel_integrates_to_one() {
    for &h in &[0.3, 1.0] {
        let integral = radial_integral(|r| sph_kernel(r * h, h) * h * h * h, 2000);
        assert!((integral - 1.0).abs() < 1e-6, "∫W dV = {integral} for h = {h}");
    }
}

#[test]
fn kernel_pieces_are_continuous_at_q_1_and_2() {
    let below = |f: &dyn Fn(f64) -> f64, x: f64| f(x - 1e-12);
    let above = |f: &dyn Fn(f64) -> f64, x: f64| f(x + 1e-12);
    let w = |q: f64| sph_kernel(q, 1.0);
    let dw = |q: f64| sph_kernel_dw_dr(q, 1.0);
    let f = |u: f64| softened_force_factor(u);
    let g = |u: f64| softened_potential_factor(u);
    let fns: [&dyn Fn(f64) -> f64; 4] = [&w, &dw, &f, &g];
    for func in fns {
        for x in [1.0, 2.0] {
            assert!((below(func, x) - above(func, x)).abs() < 1e-9, "jump at {x}");
        }
    }
}

#[test]
fn softening_is_newtonian_beyond_two() {
    for &u in &[2.0, 2.5, 7.0] {
        assert!((softened_force_factor(u) - 1.0 / (u * u * u)).abs() < 1e-15);
        assert!((softened_potential_factor(u) + 1.0 / u).abs() < 1e-15);
    }
}

#[test]
fn force_is_minus_the_potential_gradient() {
    // φ(r) = g(r/ε)/ε and a(r) = −r f(r/ε)/ε³ for G m = 1, with ε = 1.
    for i in 1..400 {
        let r = 2.5 * i as f64 / 400.0;
        let dr = 1e-6;
        let dphi =
            (softened_potential_factor(r + dr) - softened_potential_factor(r - dr)) / (2.0 * dr);
        let force = -r * softened_force_factor(r);
        assert!((force + dphi).abs() < 1e-6, "at r = {r}: −dφ/dr = {} vs {}", -dphi, force);
    }
}

#[test]
fn kernel_derivative_matches_finite_differences() {
    for i in 1..400 {
        let r = 2.0 * i as f64 / 400.0;
        let dr = 1e-6;
        let numeric = (sph_kernel(r + dr, 1.0) - sph_kernel(r - dr, 1.0)) / (2.0 * dr);
        assert!((numeric - sph_kernel_dw_dr(r, 1.0)).abs() < 1e-6);
    }
}
