//! Pointlike and splatter deposition of particles onto pixel grids (SPEC §9).
//!
//! Coordinates arrive in pixel units: (u, v) with pixel (i, j) covering
//! u ∈ [i, i+1), v ∈ [j, j+1) (j counted from the top row), and smoothing
//! lengths in pixels. Splatter weights are the line-of-sight integral of the
//! cubic spline, tabulated once and interpolated by a natural cubic spline;
//! each particle's weights are normalised over the pixels it touches, so its
//! whole mass lands on the grid whatever its size against a pixel. Images
//! are summed in bands of rows, each band by one thread in particle order:
//! the same bits for any thread count.

use std::sync::OnceLock;

use rayon::prelude::*;

use crate::ensure_argument;
use crate::error::Result;

/// Points of the projected-kernel table over q = r/h ∈ [0, 2].
const TABLE_POINTS: usize = 2049;

/// f(x) of SPEC §9, from which the projected kernel is built (f = 0 for x ≥ 1).
fn projection_part(x: f64) -> f64 {
    if x >= 1.0 {
        return 0.0;
    }
    if x == 0.0 {
        return 0.5;
    }
    let s = (1.0 - x * x).sqrt();
    (0.5 + 3.25 * x * x) * s - (3.0 + 0.75 * x * x) * x * x * ((1.0 + s) / x).ln()
}

/// The projected kernel π h² Σ(q h)/m: 4 f(q/2) − f(q) (the second term only for q < 1).
pub fn projected_kernel_exact(q: f64) -> f64 {
    if q >= 2.0 {
        0.0
    } else {
        4.0 * projection_part(0.5 * q) - projection_part(q)
    }
}

/// A natural cubic spline through equally spaced samples of the projected kernel.
pub struct ProjectedKernel {
    inv_step: f64,
    /// step²/6, the weight of the second derivatives.
    curvature: f64,
    values: Vec<f64>,
    second: Vec<f64>,
    /// The spline resampled on a fine grid in q² (points per unit q²), for
    /// the pixel loops: linear interpolation there needs no square root.
    per_q2: f64,
    by_q2: Vec<f64>,
}

/// Points of the table in q² over [0, 4].
const Q2_POINTS: usize = 16385;

impl ProjectedKernel {
    fn new() -> ProjectedKernel {
        let step = 2.0 / (TABLE_POINTS - 1) as f64;
        let values: Vec<f64> =
            (0..TABLE_POINTS).map(|i| projected_kernel_exact(i as f64 * step)).collect();
        // Second derivatives of the natural spline (tridiagonal system, Thomas algorithm).
        let n = TABLE_POINTS;
        let mut second = vec![0.0; n];
        let mut c_prime = vec![0.0; n];
        let mut d_prime = vec![0.0; n];
        for i in 1..n - 1 {
            let rhs = 6.0 * (values[i + 1] - 2.0 * values[i] + values[i - 1]) / (step * step);
            let denominator = 4.0 - c_prime[i - 1];
            c_prime[i] = 1.0 / denominator;
            d_prime[i] = (rhs - d_prime[i - 1]) / denominator;
        }
        for i in (1..n - 1).rev() {
            second[i] = d_prime[i] - c_prime[i] * second[i + 1];
        }
        let mut table = ProjectedKernel {
            inv_step: 1.0 / step,
            curvature: step * step / 6.0,
            values,
            second,
            per_q2: (Q2_POINTS - 1) as f64 / 4.0,
            by_q2: Vec::new(),
        };
        table.by_q2 = (0..Q2_POINTS).map(|i| table.at((i as f64 / table.per_q2).sqrt())).collect();
        table
    }

    /// π h² Σ/m at q² = (r/h)², linearly interpolated in q² (within 1e-5 of `at`).
    #[inline]
    pub fn at_q2(&self, q2: f64) -> f64 {
        if q2 >= 4.0 {
            return 0.0;
        }
        let x = q2 * self.per_q2;
        let i = (x as usize).min(Q2_POINTS - 2);
        let t = x - i as f64;
        self.by_q2[i] + t * (self.by_q2[i + 1] - self.by_q2[i])
    }

    /// The shared table.
    pub fn get() -> &'static ProjectedKernel {
        static TABLE: OnceLock<ProjectedKernel> = OnceLock::new();
        TABLE.get_or_init(ProjectedKernel::new)
    }

    /// π h² Σ(r)/m at q = r/h, interpolated.
    #[inline]
    pub fn at(&self, q: f64) -> f64 {
        if q >= 2.0 {
            return 0.0;
        }
        let x = q * self.inv_step;
        let i = (x as usize).min(TABLE_POINTS - 2);
        let t = x - i as f64;
        let (a, b) = (1.0 - t, t);
        a * self.values[i]
            + b * self.values[i + 1]
            + ((a * a * a - a) * self.second[i] + (b * b * b - b) * self.second[i + 1])
                * self.curvature
    }
}

/// Particles projected onto an image: positions and smoothing lengths in pixels.
pub struct Projected<'a> {
    pub u: &'a [f64],
    pub v: &'a [f64],
    pub h: &'a [f64],
    pub weight: &'a [f64],
}

fn check(p: &Projected<'_>, width: usize, height: usize) -> Result<()> {
    let n = p.u.len();
    for (name, len) in [("v", p.v.len()), ("h", p.h.len()), ("weight", p.weight.len())] {
        ensure_argument!(len == n, name, "has {len} entries but u has {n}");
    }
    ensure_argument!(
        width > 0 && height > 0 && width * height <= 1 << 28,
        "pixels",
        "{width} x {height} is not allowed (expected 1 to 2^28 pixels)"
    );
    if let Some(i) = p.h.iter().position(|h| !(h.is_finite() && *h > 0.0)) {
        ensure_argument!(false, "h", "particle {i} has h = {} (expected > 0)", p.h[i]);
    }
    for (name, values) in [("u", p.u), ("v", p.v), ("weight", p.weight)] {
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            ensure_argument!(false, name, "particle {i} has a non-finite value {}", values[i]);
        }
    }
    Ok(())
}

/// The pixel rows a particle of support `reach` around `v` touches, clipped.
#[inline]
fn rows(v: f64, reach: f64, height: usize) -> std::ops::Range<usize> {
    let lo = (v - reach - 0.5).ceil().max(0.0);
    let hi = (v + reach - 0.5).floor().min(height as f64 - 1.0);
    if hi < lo {
        0..0
    } else {
        lo as usize..hi as usize + 1
    }
}

/// Σ of a particle's kernel weights at all pixel centres within 2h, on the
/// unbounded grid (0 if none): the normalisation of its deposit.
fn weight_total(table: &ProjectedKernel, u: f64, v: f64, h: f64) -> f64 {
    let (reach, inv_h2) = (2.0 * h, 1.0 / (h * h));
    let span = |c: f64| (c - reach - 0.5).ceil() as i64..=(c + reach - 0.5).floor() as i64;
    let mut total = 0.0;
    for j in span(v) {
        let dv = j as f64 + 0.5 - v;
        for i in span(u) {
            let du = i as f64 + 0.5 - u;
            total += table.at_q2((du * du + dv * dv) * inv_h2);
        }
    }
    total
}

/// Splatter: the image (height × width, row-major, top row first) of
/// Σ_particles weight × (normalised projected kernel) per pixel; each
/// particle's `weight` is spread exactly over the grid (or lost where it
/// falls outside the image). Particles whose 2h circle holds no pixel centre
/// put their whole weight into the pixel that contains them.
pub fn splatter(p: &Projected<'_>, width: usize, height: usize) -> Result<Vec<f64>> {
    check(p, width, height)?;
    let table = ProjectedKernel::get();
    let n = p.u.len();
    const BAND: usize = 64;
    let bands = height.div_ceil(BAND);
    // Which particles touch each band, in particle order.
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for k in 0..n {
        let r = rows(p.v[k], (2.0 * p.h[k]).max(0.5), height);
        if r.is_empty() {
            continue;
        }
        for band in r.start / BAND..=(r.end - 1) / BAND {
            members[band].push(k as u32);
        }
    }
    // Particles across a band boundary get their normalisation once, here;
    // the others compute it in their band from the weights they deposit.
    let spans_bands = |k: usize| {
        let r = rows(p.v[k], 2.0 * p.h[k], height);
        !r.is_empty() && r.start / BAND != (r.end - 1) / BAND
    };
    let shared_totals: Vec<f64> = (0..n)
        .into_par_iter()
        .map(
            |k| if spans_bands(k) { weight_total(table, p.u[k], p.v[k], p.h[k]) } else { f64::NAN },
        )
        .collect();
    let mut image = vec![0.0; width * height];
    image.par_chunks_mut(BAND * width).enumerate().for_each(|(band, chunk)| {
        let first_row = (band * BAND) as i64;
        let last_row = first_row + (chunk.len() / width) as i64;
        let mut weights = Vec::new();
        for &k in &members[band] {
            let k = k as usize;
            let (u, v, h) = (p.u[k], p.v[k], p.h[k]);
            // The particle's weights on the unbounded grid: the normalisation.
            let (reach, inv_h2) = (2.0 * h, 1.0 / (h * h));
            let (i0, i1) = ((u - reach - 0.5).ceil() as i64, (u + reach - 0.5).floor() as i64);
            let (j0, j1) = ((v - reach - 0.5).ceil() as i64, (v + reach - 0.5).floor() as i64);
            weights.clear();
            let shared = shared_totals[k];
            // Rows to evaluate: all of them when the normalisation is made here.
            let (e0, e1) =
                if shared.is_nan() { (j0, j1) } else { (j0.max(first_row), j1.min(last_row - 1)) };
            let mut total = 0.0;
            for j in e0..=e1 {
                let dv = j as f64 + 0.5 - v;
                for i in i0..=i1 {
                    let du = i as f64 + 0.5 - u;
                    let w = table.at_q2((du * du + dv * dv) * inv_h2);
                    weights.push(w);
                    total += w;
                }
            }
            if !shared.is_nan() {
                total = shared;
            }
            if total <= 0.0 {
                // No pixel centre within 2h: the whole weight to the pixel holding it.
                let (i, j) = (u.floor() as i64, v.floor() as i64);
                if (0..width as i64).contains(&i) && (first_row..last_row).contains(&j) {
                    chunk[(j - first_row) as usize * width + i as usize] += p.weight[k];
                }
                continue;
            }
            let scale = p.weight[k] / total;
            let columns = (i1 - i0 + 1).max(0) as usize;
            for j in j0.max(first_row)..=j1.min(last_row - 1) {
                let row = &mut chunk[(j - first_row) as usize * width..][..width];
                let offset = (j - e0) as usize * columns;
                for i in i0.max(0)..=i1.min(width as i64 - 1) {
                    row[i as usize] += scale * weights[offset + (i - i0) as usize];
                }
            }
        }
    });
    Ok(image)
}

/// Pointlike: each particle's `weight` into the pixel containing it; the
/// largest value wins; pixels without particles are NaN.
pub fn pointlike(p: &Projected<'_>, width: usize, height: usize) -> Result<Vec<f64>> {
    check(p, width, height)?;
    let mut image = vec![f64::NAN; width * height];
    for k in 0..p.u.len() {
        let (i, j) = (p.u[k].floor(), p.v[k].floor());
        if i >= 0.0 && j >= 0.0 && (i as usize) < width && (j as usize) < height {
            let pixel = &mut image[j as usize * width + i as usize];
            if pixel.is_nan() || p.weight[k] > *pixel {
                *pixel = p.weight[k];
            }
        }
    }
    Ok(image)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::sph_kernel;

    #[test]
    fn table_matches_the_line_of_sight_integral() {
        let table = ProjectedKernel::get();
        for i in 0..190 {
            let q = i as f64 * 0.01;
            // Simpson over z ∈ [0, 2]: Σ = 2 ∫ W(sqrt(q² + z²), 1) dz, times π for π h² Σ/m.
            let n = 20_000;
            let dz = 2.0 / n as f64;
            let mut integral = 0.0;
            for k in 0..=n {
                let z = k as f64 * dz;
                let w = sph_kernel((q * q + z * z).sqrt(), 1.0);
                integral += w * if k == 0 || k == n {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
            }
            let numeric = 2.0 * integral * dz / 3.0 * std::f64::consts::PI;
            let relative = (table.at(q) - numeric).abs() / numeric;
            assert!(relative < 1e-4, "q = {q}: table {} vs {numeric}", table.at(q));
            let fine = (table.at_q2(q * q) - numeric).abs() / numeric;
            assert!(fine < 1e-4, "q = {q}: q² table {} vs {numeric}", table.at_q2(q * q));
        }
    }
}
