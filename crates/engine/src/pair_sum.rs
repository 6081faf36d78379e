//! Sums of softened pair forces over runs of sources: the near field of the
//! tree walk and all of direct summation.
//!
//! Four independent partial sums ("lanes") are kept; on x86-64 processors
//! with AVX they are four SIMD lanes, elsewhere four scalars. Both paths
//! perform the same operations in the same order as `kernel::softened_pair`,
//! so the results are the same bits on every path, and every sum is added in
//! a fixed order whatever the number of threads.

use crate::kernel::softened_pair;

/// Number of partial sums.
pub const LANES: usize = 4;

/// A run of sources in structure-of-arrays form: positions (AU), masses
/// (Msun), softening lengths (AU).
#[derive(Clone, Copy)]
pub struct SourceSlice<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    pub mass: &'a [f64],
    pub softening: &'a [f64],
}

impl<'a> SourceSlice<'a> {
    /// Entries `a..b`.
    pub fn range(&self, a: usize, b: usize) -> SourceSlice<'a> {
        SourceSlice {
            x: &self.x[a..b],
            y: &self.y[a..b],
            z: &self.z[a..b],
            mass: &self.mass[a..b],
            softening: &self.softening[a..b],
        }
    }

    fn len(&self) -> usize {
        self.x.len()
    }
}

/// Running sums of acceleration (G = 1) and potential at one target.
#[derive(Default)]
pub struct PairSums {
    acc: [[f64; LANES]; 3],
    potential: [f64; LANES],
}

impl PairSums {
    /// Adds the pull of `sources` on a particle at `x` with softening `eps`
    /// (mutual softening (ε_a + ε_b)/2; no source may be the target itself).
    #[inline]
    pub fn add(&mut self, x: [f64; 3], eps: f64, sources: SourceSlice<'_>) {
        let whole = sources.len() / LANES * LANES;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the processor has just been found to support AVX.
            unsafe { self.add_avx(x, eps, sources.range(0, whole)) };
        } else {
            self.add_scalar(x, eps, sources.range(0, whole), 0);
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.add_scalar(x, eps, sources.range(0, whole), 0);
        self.add_scalar(x, eps, sources.range(whole, sources.len()), 0);
    }

    /// Entry j goes to lane (j + first_lane) mod LANES.
    fn add_scalar(&mut self, x: [f64; 3], eps: f64, s: SourceSlice<'_>, first_lane: usize) {
        for j in 0..s.len() {
            let l = (j + first_lane) % LANES;
            let d = [x[0] - s.x[j], x[1] - s.y[j], x[2] - s.z[j]];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let (k, phi) = softened_pair(r2, 0.5 * (eps + s.softening[j]));
            let mk = s.mass[j] * k;
            self.acc[0][l] -= mk * d[0];
            self.acc[1][l] -= mk * d[1];
            self.acc[2][l] -= mk * d[2];
            self.potential[l] += s.mass[j] * phi;
        }
    }

    /// The four-lane path; `s` holds a multiple of four entries.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn add_avx(&mut self, x: [f64; 3], eps: f64, s: SourceSlice<'_>) {
        use std::arch::x86_64::*;
        let c = _mm256_set1_pd;
        let (xv, yv, zv, epsv) = (c(x[0]), c(x[1]), c(x[2]), c(eps));
        let mut ax = _mm256_loadu_pd(self.acc[0].as_ptr());
        let mut ay = _mm256_loadu_pd(self.acc[1].as_ptr());
        let mut az = _mm256_loadu_pd(self.acc[2].as_ptr());
        let mut pot = _mm256_loadu_pd(self.potential.as_ptr());
        let one = c(1.0);
        let sign = c(-0.0);
        for j in (0..s.len()).step_by(LANES) {
            let dx = _mm256_sub_pd(xv, _mm256_loadu_pd(s.x.as_ptr().add(j)));
            let dy = _mm256_sub_pd(yv, _mm256_loadu_pd(s.y.as_ptr().add(j)));
            let dz = _mm256_sub_pd(zv, _mm256_loadu_pd(s.z.as_ptr().add(j)));
            let r2 = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                _mm256_mul_pd(dz, dz),
            );
            let r = _mm256_sqrt_pd(r2);
            let soft = _mm256_loadu_pd(s.softening.as_ptr().add(j));
            let pair_eps = _mm256_mul_pd(c(0.5), _mm256_add_pd(epsv, soft));
            // Newtonian branch.
            let inv_r = _mm256_div_pd(one, r);
            let k_newton = _mm256_mul_pd(_mm256_mul_pd(inv_r, inv_r), inv_r);
            let phi_newton = _mm256_xor_pd(inv_r, sign);
            let newtonian = _mm256_cmp_pd(r, _mm256_mul_pd(c(2.0), pair_eps), _CMP_GE_OQ);
            // Pairs all beyond the softening reach (most, far from a group)
            // skip the softened branches: the blend would discard them.
            let (k, phi) = if _mm256_movemask_pd(newtonian) == 0b1111 {
                (k_newton, phi_newton)
            } else {
                // Softened branches, as in kernel.rs term by term.
                let inv_eps = _mm256_div_pd(one, pair_eps);
                let u = _mm256_mul_pd(r, inv_eps);
                let inv_u = _mm256_mul_pd(pair_eps, inv_r);
                let u2 = _mm256_mul_pd(u, u);
                let u3 = _mm256_mul_pd(u2, u);
                let f_inner = _mm256_add_pd(
                    _mm256_sub_pd(c(4.0 / 3.0), _mm256_mul_pd(c(1.2), u2)),
                    _mm256_mul_pd(_mm256_mul_pd(c(0.5), u2), u),
                );
                let f_outer = _mm256_sub_pd(
                    _mm256_sub_pd(
                        _mm256_add_pd(
                            _mm256_sub_pd(c(8.0 / 3.0), _mm256_mul_pd(c(3.0), u)),
                            _mm256_mul_pd(c(1.2), u2),
                        ),
                        _mm256_mul_pd(u3, c(1.0 / 6.0)),
                    ),
                    _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(inv_u, inv_u), inv_u), c(1.0 / 15.0)),
                );
                let g_inner = _mm256_sub_pd(
                    _mm256_add_pd(
                        _mm256_sub_pd(
                            _mm256_mul_pd(c(2.0 / 3.0), u2),
                            _mm256_mul_pd(_mm256_mul_pd(c(0.3), u2), u2),
                        ),
                        _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(c(0.1), u2), u2), u),
                    ),
                    c(1.4),
                );
                let g_outer = _mm256_add_pd(
                    _mm256_sub_pd(
                        _mm256_sub_pd(
                            _mm256_add_pd(
                                _mm256_sub_pd(_mm256_mul_pd(c(4.0 / 3.0), u2), u3),
                                _mm256_mul_pd(_mm256_mul_pd(c(0.3), u2), u2),
                            ),
                            _mm256_mul_pd(_mm256_mul_pd(u3, u2), c(1.0 / 30.0)),
                        ),
                        c(1.6),
                    ),
                    _mm256_mul_pd(inv_u, c(1.0 / 15.0)),
                );
                let inner = _mm256_cmp_pd(u, one, _CMP_LT_OQ);
                let f = _mm256_blendv_pd(f_outer, f_inner, inner);
                let g = _mm256_blendv_pd(g_outer, g_inner, inner);
                let e3 = _mm256_mul_pd(_mm256_mul_pd(inv_eps, inv_eps), inv_eps);
                let k_soft = _mm256_mul_pd(e3, f);
                let phi_soft = _mm256_mul_pd(inv_eps, g);
                (
                    _mm256_blendv_pd(k_soft, k_newton, newtonian),
                    _mm256_blendv_pd(phi_soft, phi_newton, newtonian),
                )
            };
            let m = _mm256_loadu_pd(s.mass.as_ptr().add(j));
            let mk = _mm256_mul_pd(m, k);
            ax = _mm256_sub_pd(ax, _mm256_mul_pd(mk, dx));
            ay = _mm256_sub_pd(ay, _mm256_mul_pd(mk, dy));
            az = _mm256_sub_pd(az, _mm256_mul_pd(mk, dz));
            pot = _mm256_add_pd(pot, _mm256_mul_pd(m, phi));
        }
        _mm256_storeu_pd(self.acc[0].as_mut_ptr(), ax);
        _mm256_storeu_pd(self.acc[1].as_mut_ptr(), ay);
        _mm256_storeu_pd(self.acc[2].as_mut_ptr(), az);
        _mm256_storeu_pd(self.potential.as_mut_ptr(), pot);
    }

    /// The sums of the lanes, added in a fixed order.
    pub fn total(&self) -> ([f64; 3], f64) {
        let sum = |v: &[f64; LANES]| (v[0] + v[1]) + (v[2] + v[3]);
        ([sum(&self.acc[0]), sum(&self.acc[1]), sum(&self.acc[2])], sum(&self.potential))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_path_gives_the_same_bits() {
        // Separations on all three branches of the kernel, and r = 0.
        let x: Vec<f64> = (0..37).map(|j| 0.013 * j as f64).collect();
        let y: Vec<f64> = (0..37).map(|j| 0.3 - 0.007 * j as f64).collect();
        let z: Vec<f64> = (0..37).map(|j| (j as f64 * 0.7).sin() * 0.05).collect();
        let mass: Vec<f64> = (0..37).map(|j| 1.0 + 0.1 * j as f64).collect();
        let softening: Vec<f64> = (0..37).map(|j| 0.02 + 0.001 * j as f64).collect();
        let sources = SourceSlice { x: &x, y: &y, z: &z, mass: &mass, softening: &softening };
        let target = [0.1, 0.2, 0.0];
        let mut fast = PairSums::default();
        fast.add(target, 0.03, sources);
        let mut scalar = PairSums::default();
        scalar.add_scalar(target, 0.03, sources, 0);
        assert_eq!(fast.total(), scalar.total());
        let mut coincident = PairSums::default();
        coincident.add([x[3], y[3], z[3]], 0.03, sources);
        let (acc, potential) = coincident.total();
        assert!(acc.iter().all(|a| a.is_finite()) && potential.is_finite());
    }
}
