//! Cartesian multipole and local expansions of the Newtonian potential.
//!
//! A cell of particles of masses m_b at y_b is described about its centre of
//! mass c by its moments M_k = Σ_b m_b (c − y_b)^k for every multi-index
//! k = (k_x, k_y, k_z) with |k| ≤ ORDER. With a_k(R) = ∂^k (1/|R|) / k!,
//!
//!   1/|x − y| = Σ_k a_k(x − c) (c − y)^k,
//!
//! so φ(x) = −G Σ_k a_k(x − c) M_k. A whole target bucket around a point z
//! takes this field as a local expansion φ(x) = Σ_l Λ_l (x − z)^l with
//!
//!   Λ_l = −Σ_k C(k + l, l) a_{k+l}(z − c) M_k,   |k| + |l| ≤ ORDER
//!
//! (C the multi-index binomial), which costs one set of coefficients a_n per
//! cell and bucket instead of one per particle. The coefficients follow from
//! the recurrence for 1/r of Duan & Krasny (2001, J. Comput. Chem. 22, 184):
//!
//!   |n| r² a_n + (2|n| − 1) Σ_i R_i a_{n−e_i} + (|n| − 1) Σ_i a_{n−2e_i} = 0.
//!
//! Raw (not trace-free) moments give the same field as trace-free ones, since
//! 1/r is harmonic; the dipole vanishes about the centre of mass. The
//! truncation error falls as ((B_cell + ρ_bucket)/|z − c|)^ORDER.

/// Highest order kept in moments, coefficients and local expansions
/// (4: hexadecapole, as the reference code behind SPEC §3).
pub const ORDER: usize = 4;

/// Number of multi-indices of degree at most `n` in three dimensions.
const fn count_up_to(n: usize) -> usize {
    (n + 1) * (n + 2) * (n + 3) / 6
}

/// Number of moments per cell, and of coefficients of a local expansion.
pub const N_MOMENTS: usize = count_up_to(ORDER);

/// Multi-index exponents, ordered by degree, then by descending x and y exponent.
const fn exponents() -> [[usize; 3]; N_MOMENTS] {
    let mut out = [[0usize; 3]; N_MOMENTS];
    let mut p = 0;
    let mut degree = 0;
    while p < N_MOMENTS {
        let mut x = degree + 1;
        while x > 0 {
            x -= 1;
            let mut y = degree - x + 1;
            while y > 0 {
                y -= 1;
                out[p] = [x, y, degree - x - y];
                p += 1;
            }
        }
        degree += 1;
    }
    out
}

const EXPONENTS: [[usize; 3]; N_MOMENTS] = exponents();

/// Position of a multi-index in `EXPONENTS`.
const fn index_of(k: [usize; 3]) -> usize {
    let degree = k[0] + k[1] + k[2];
    let before_degree = if degree == 0 { 0 } else { count_up_to(degree - 1) };
    // Within a degree, x descends: the indices with a larger x exponent come first.
    let x_from_top = degree - k[0];
    let with_larger_x = x_from_top * (x_from_top + 1) / 2;
    before_degree + with_larger_x + (degree - k[0] - k[1])
}

/// One step of the recurrence for a coefficient: the indices it reads.
#[derive(Clone, Copy)]
struct Recurrence {
    /// (2n − 1)/n and (n − 1)/n for degree n.
    first_weight: f64,
    second_weight: f64,
    /// Index of n − e_i, or `ZERO_SLOT` when n_i = 0.
    minus_one: [usize; 3],
    /// Index of n − 2e_i, or `ZERO_SLOT` when n_i < 2.
    minus_two: [usize; 3],
}

const fn recurrences() -> [Recurrence; N_MOMENTS] {
    let mut out = [Recurrence {
        first_weight: 0.0,
        second_weight: 0.0,
        minus_one: [ZERO_SLOT; 3],
        minus_two: [ZERO_SLOT; 3],
    }; N_MOMENTS];
    let mut p = 1;
    while p < N_MOMENTS {
        let k = EXPONENTS[p];
        let n = (k[0] + k[1] + k[2]) as f64;
        out[p].first_weight = (2.0 * n - 1.0) / n;
        out[p].second_weight = (n - 1.0) / n;
        let mut i = 0;
        while i < 3 {
            if k[i] >= 1 {
                let mut lower = k;
                lower[i] -= 1;
                out[p].minus_one[i] = index_of(lower);
            }
            if k[i] >= 2 {
                let mut lower = k;
                lower[i] -= 2;
                out[p].minus_two[i] = index_of(lower);
            }
            i += 1;
        }
        p += 1;
    }
    out
}

const RECURRENCES: [Recurrence; N_MOMENTS] = recurrences();

/// An extra coefficient slot that stays zero, so the recurrence needs no branches.
const ZERO_SLOT: usize = N_MOMENTS;

/// Binomial coefficient for small arguments.
const fn binomial(n: usize, k: usize) -> f64 {
    let mut result = 1.0;
    let mut i = 0;
    while i < k {
        result = result * (n - i) as f64 / (i + 1) as f64;
        i += 1;
    }
    result
}

/// Number of (k, j) pairs with j ≤ k componentwise, over all moments k.
const fn count_shift_terms() -> usize {
    let mut total = 0;
    let mut p = 0;
    while p < N_MOMENTS {
        let k = EXPONENTS[p];
        total += (k[0] + 1) * (k[1] + 1) * (k[2] + 1);
        p += 1;
    }
    total
}

const N_SHIFT_TERMS: usize = count_shift_terms();

/// Terms of the moment shift M_k(c') = Σ_{j ≤ k} C(k, j) (c' − c)^{k−j} M_j(c):
/// (index of k, index of j, index of k − j, multinomial binomial C(k, j)).
const fn shift_terms() -> [(usize, usize, usize, f64); N_SHIFT_TERMS] {
    let mut out = [(0usize, 0usize, 0usize, 0.0f64); N_SHIFT_TERMS];
    let mut t = 0;
    let mut p = 0;
    while p < N_MOMENTS {
        let k = EXPONENTS[p];
        let mut jx = 0;
        while jx <= k[0] {
            let mut jy = 0;
            while jy <= k[1] {
                let mut jz = 0;
                while jz <= k[2] {
                    let coefficient = binomial(k[0], jx) * binomial(k[1], jy) * binomial(k[2], jz);
                    out[t] = (
                        p,
                        index_of([jx, jy, jz]),
                        index_of([k[0] - jx, k[1] - jy, k[2] - jz]),
                        coefficient,
                    );
                    t += 1;
                    jz += 1;
                }
                jy += 1;
            }
            jx += 1;
        }
        p += 1;
    }
    out
}

const SHIFT_TERMS: [(usize, usize, usize, f64); N_SHIFT_TERMS] = shift_terms();

/// Moments of a cell about its centre of mass.
pub type Moments = [f64; N_MOMENTS];

/// Coefficients Λ_l of a local expansion of the potential about a point.
pub type Local = [f64; N_MOMENTS];

/// The monomials d^k for every |k| ≤ ORDER of a displacement d.
#[inline]
fn monomials(d: [f64; 3]) -> [f64; N_MOMENTS] {
    let mut powers = [[1.0f64; ORDER + 1]; 3];
    for (axis, row) in powers.iter_mut().enumerate() {
        for e in 1..=ORDER {
            row[e] = row[e - 1] * d[axis];
        }
    }
    let mut out = [0.0; N_MOMENTS];
    for (p, value) in out.iter_mut().enumerate() {
        let k = EXPONENTS[p];
        *value = powers[0][k[0]] * powers[1][k[1]] * powers[2][k[2]];
    }
    out
}

/// Adds particle b (mass `mass` at `position`) to moments about `centre`.
#[inline]
pub fn moments_add_particle(
    moments: &mut Moments,
    centre: [f64; 3],
    position: [f64; 3],
    mass: f64,
) {
    let d = [centre[0] - position[0], centre[1] - position[1], centre[2] - position[2]];
    let terms = monomials(d);
    for (moment, term) in moments.iter_mut().zip(terms.iter()) {
        *moment += mass * term;
    }
}

/// Adds moments known about `from` to moments about `to` (the M2M translation).
#[inline]
pub fn moments_add_shifted(moments: &mut Moments, to: [f64; 3], from: [f64; 3], source: &Moments) {
    let d = monomials([to[0] - from[0], to[1] - from[1], to[2] - from[2]]);
    for &(k, j, k_minus_j, coefficient) in SHIFT_TERMS.iter() {
        moments[k] += coefficient * d[k_minus_j] * source[j];
    }
}

/// Taylor coefficients a_n(R) = ∂^n(1/|R|)/n! for |n| ≤ ORDER.
#[inline]
fn taylor_coefficients(r: [f64; 3]) -> [f64; N_MOMENTS + 1] {
    let inv_r2 = 1.0 / (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    let mut a = [0.0f64; N_MOMENTS + 1];
    a[0] = inv_r2.sqrt();
    for (p, rec) in RECURRENCES.iter().enumerate().skip(1) {
        let [i, j, k] = rec.minus_one;
        let first = r[0] * a[i] + r[1] * a[j] + r[2] * a[k];
        let [i, j, k] = rec.minus_two;
        let second = a[i] + a[j] + a[k];
        a[p] = -(rec.first_weight * first + rec.second_weight * second) * inv_r2;
    }
    a
}

/// Number of (l, k) pairs of the moment-to-local translation: |k| + |l| ≤ ORDER, |k| ≠ 1.
const fn count_translation_terms() -> usize {
    let mut total = 0;
    let mut l = 0;
    while l < N_MOMENTS {
        let mut k = 0;
        while k < N_MOMENTS {
            let (a, b) = (EXPONENTS[l], EXPONENTS[k]);
            let kd = b[0] + b[1] + b[2];
            if a[0] + a[1] + a[2] + kd <= ORDER && kd != 1 {
                total += 1;
            }
            k += 1;
        }
        l += 1;
    }
    total
}

const N_TRANSLATION_TERMS: usize = count_translation_terms();

/// Terms (l, k, k + l, C(k + l, l)) of the moment-to-local translation.
const fn translation_terms() -> [(u16, u16, u16, f64); N_TRANSLATION_TERMS] {
    let mut out = [(0u16, 0u16, 0u16, 0.0f64); N_TRANSLATION_TERMS];
    let mut t = 0;
    let mut l = 0;
    while l < N_MOMENTS {
        let mut k = 0;
        while k < N_MOMENTS {
            let (a, b) = (EXPONENTS[l], EXPONENTS[k]);
            let kd = b[0] + b[1] + b[2];
            if a[0] + a[1] + a[2] + kd <= ORDER && kd != 1 {
                let sum = [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
                let coefficient =
                    binomial(sum[0], a[0]) * binomial(sum[1], a[1]) * binomial(sum[2], a[2]);
                out[t] = (l as u16, k as u16, index_of(sum) as u16, coefficient);
                t += 1;
            }
            k += 1;
        }
        l += 1;
    }
    out
}

const TRANSLATION_TERMS: [(u16, u16, u16, f64); N_TRANSLATION_TERMS] = translation_terms();

/// Adds a cell's field to a local expansion about z; `r` = z − c (the M2L step).
#[inline]
pub fn local_add_cell(local: &mut Local, moments: &Moments, r: [f64; 3]) {
    let a = taylor_coefficients(r);
    for &(l, k, k_plus_l, coefficient) in TRANSLATION_TERMS.iter() {
        local[l as usize] -= coefficient * a[k_plus_l as usize] * moments[k as usize];
    }
}

/// Acceleration and potential (G = 1) at x = z + s from a local expansion about z.
#[inline]
pub fn local_field(local: &Local, s: [f64; 3]) -> ([f64; 3], f64) {
    let powers = monomials(s);
    let mut potential = 0.0;
    for (coefficient, power) in local.iter().zip(powers.iter()) {
        potential += coefficient * power;
    }
    let mut acc = [0.0f64; 3];
    for &(l, i, lower, exponent) in GRADIENT_TERMS.iter() {
        acc[i] -= exponent * local[l] * powers[lower];
    }
    (acc, potential)
}

/// Number of (l, i) with l_i ≥ 1: the terms of the gradient of a local expansion.
const fn count_gradient_terms() -> usize {
    let mut total = 0;
    let mut p = 0;
    while p < N_MOMENTS {
        let l = EXPONENTS[p];
        total += (l[0] > 0) as usize + (l[1] > 0) as usize + (l[2] > 0) as usize;
        p += 1;
    }
    total
}

const N_GRADIENT_TERMS: usize = count_gradient_terms();

/// Terms (l, axis i, index of l − e_i, l_i) of ∂_i Σ_l Λ_l s^l.
const fn gradient_terms() -> [(usize, usize, usize, f64); N_GRADIENT_TERMS] {
    let mut out = [(0usize, 0usize, 0usize, 0.0f64); N_GRADIENT_TERMS];
    let mut t = 0;
    let mut p = 0;
    while p < N_MOMENTS {
        let l = EXPONENTS[p];
        let mut i = 0;
        while i < 3 {
            if l[i] > 0 {
                let mut lower = l;
                lower[i] -= 1;
                out[t] = (p, i, index_of(lower), l[i] as f64);
                t += 1;
            }
            i += 1;
        }
        p += 1;
    }
    out
}

const GRADIENT_TERMS: [(usize, usize, usize, f64); N_GRADIENT_TERMS] = gradient_terms();

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_of_inverts_exponents() {
        for (p, k) in EXPONENTS.iter().enumerate() {
            assert_eq!(index_of(*k), p);
        }
    }

    fn sample_cell() -> (Vec<[f64; 3]>, Vec<f64>, [f64; 3]) {
        let pos = vec![[0.1, -0.2, 0.05], [-0.15, 0.1, -0.1], [0.2, 0.2, 0.0], [-0.05, -0.1, 0.15]];
        let mass = vec![1.0, 2.0, 0.5, 1.5];
        let total: f64 = mass.iter().sum();
        let mut com = [0.0; 3];
        for (x, m) in pos.iter().zip(&mass) {
            for i in 0..3 {
                com[i] += m * x[i] / total;
            }
        }
        (pos, mass, com)
    }

    #[test]
    fn expansion_converges_to_direct_sum() {
        let (pos, mass, com) = sample_cell();
        let mut moments = [0.0; N_MOMENTS];
        for (x, m) in pos.iter().zip(&mass) {
            moments_add_particle(&mut moments, com, *x, *m);
        }
        let target = [1.5, 0.7, -0.4];
        let (mut exact_acc, mut exact_phi) = ([0.0; 3], 0.0);
        for (x, m) in pos.iter().zip(&mass) {
            let d = [target[0] - x[0], target[1] - x[1], target[2] - x[2]];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            exact_phi -= m / r;
            for i in 0..3 {
                exact_acc[i] -= m * d[i] / (r * r * r);
            }
        }
        // Local expansion about a point near the target, evaluated at the target.
        let z = [1.45, 0.72, -0.38];
        let mut local = [0.0; N_MOMENTS];
        local_add_cell(&mut local, &moments, [z[0] - com[0], z[1] - com[1], z[2] - com[2]]);
        let (acc, phi) =
            local_field(&local, [target[0] - z[0], target[1] - z[1], target[2] - z[2]]);
        let norm = (exact_acc[0].powi(2) + exact_acc[1].powi(2) + exact_acc[2].powi(2)).sqrt();
        let err = ((acc[0] - exact_acc[0]).powi(2)
            + (acc[1] - exact_acc[1]).powi(2)
            + (acc[2] - exact_acc[2]).powi(2))
        .sqrt();
        let dist = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        let extent = pos.iter().map(|x| dist(*x, com)).fold(0.0, f64::max) + dist(target, z);
        let bound = (extent / dist(z, com)).powi(ORDER as i32);
        assert!(err / norm < bound, "relative force error {} above {bound}", err / norm);
        assert!(((phi - exact_phi) / exact_phi).abs() < bound);
    }

    #[test]
    fn shifted_moments_equal_direct_moments() {
        let (pos, mass, com) = sample_cell();
        let origin = [0.3, -0.1, 0.2];
        let mut about_origin = [0.0; N_MOMENTS];
        let mut about_com = [0.0; N_MOMENTS];
        for (x, m) in pos.iter().zip(&mass) {
            moments_add_particle(&mut about_origin, origin, *x, *m);
            moments_add_particle(&mut about_com, com, *x, *m);
        }
        let mut shifted = [0.0; N_MOMENTS];
        moments_add_shifted(&mut shifted, com, origin, &about_origin);
        for p in 0..N_MOMENTS {
            assert!((shifted[p] - about_com[p]).abs() < 1e-13, "moment {p}");
        }
    }
}
