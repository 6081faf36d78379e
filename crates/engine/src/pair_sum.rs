//! Sums of softened pair forces over runs of sources: in double precision
//! (`PairSums`) for direct summation and the pull of the bodies, in single
//! precision (`NearSums`) for the near field of the tree walk.
//!
//! Independent partial sums ("lanes") are kept: four f64 or eight f32, on
//! x86-64 processors with AVX one SIMD register, elsewhere scalars. Both
//! paths perform the same operations in the same order as
//! `kernel::softened_pair`, so the results are the same bits on every path,
//! and every sum is added in a fixed order whatever the number of threads.

use crate::kernel::{softened_pair, PairReal};

/// Number of partial sums.
pub const LANES: usize = 4;

/// A run of sources in structure-of-arrays form: positions (AU), masses
/// (Msun), softening lengths (AU).
pub struct SourceSlice<'a, T = f64> {
    pub x: &'a [T],
    pub y: &'a [T],
    pub z: &'a [T],
    pub mass: &'a [T],
    pub softening: &'a [T],
}

// Copy for every T (a derive would ask T: Copy of the slices' elements).
impl<T> Clone for SourceSlice<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SourceSlice<'_, T> {}

impl<'a, T> SourceSlice<'a, T> {
    /// Entries `a..b`.
    pub fn range(&self, a: usize, b: usize) -> SourceSlice<'a, T> {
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

/// The body of the AVX pair loop, for four f64 or eight f32 lanes: the same
/// operations whatever the precision, the intrinsics of that precision.
macro_rules! avx_pair_loop {
    ($sums:ident, $x:ident, $eps:ident, $s:ident, $real:ty, $lanes:expr, $all:expr,
     $set1:ident, $loadu:ident, $storeu:ident, $add:ident, $sub:ident, $mul:ident,
     $div:ident, $sqrt:ident, $xor:ident, $cmp:ident, $blendv:ident, $movemask:ident) => {{
        // Constants rounded from f64, as `PairReal::of` rounds them.
        #[allow(clippy::unnecessary_cast)]
        let c = |v: f64| $set1(v as $real);
        let (xv, yv, zv, epsv) = ($set1($x[0]), $set1($x[1]), $set1($x[2]), $set1($eps));
        let mut ax = $loadu($sums.acc[0].as_ptr());
        let mut ay = $loadu($sums.acc[1].as_ptr());
        let mut az = $loadu($sums.acc[2].as_ptr());
        let mut pot = $loadu($sums.potential.as_ptr());
        let one = c(1.0);
        let sign = c(-0.0);
        for j in (0..$s.len()).step_by($lanes) {
            let dx = $sub(xv, $loadu($s.x.as_ptr().add(j)));
            let dy = $sub(yv, $loadu($s.y.as_ptr().add(j)));
            let dz = $sub(zv, $loadu($s.z.as_ptr().add(j)));
            let r2 = $add($add($mul(dx, dx), $mul(dy, dy)), $mul(dz, dz));
            let r = $sqrt(r2);
            let soft = $loadu($s.softening.as_ptr().add(j));
            let pair_eps = $mul(c(0.5), $add(epsv, soft));
            // Newtonian branch.
            let inv_r = $div(one, r);
            let k_newton = $mul($mul(inv_r, inv_r), inv_r);
            let phi_newton = $xor(inv_r, sign);
            let newtonian = $cmp(r, $mul(c(2.0), pair_eps), _CMP_GE_OQ);
            // Pairs all beyond the softening reach (most, far from a group)
            // skip the softened branches: the blend would discard them.
            let (k, phi) = if $movemask(newtonian) == $all {
                (k_newton, phi_newton)
            } else {
                // Softened branches, as in kernel.rs term by term.
                let inv_eps = $div(one, pair_eps);
                let u = $mul(r, inv_eps);
                let inv_u = $mul(pair_eps, inv_r);
                let u2 = $mul(u, u);
                let u3 = $mul(u2, u);
                let f_inner = $add($sub(c(4.0 / 3.0), $mul(c(1.2), u2)), $mul($mul(c(0.5), u2), u));
                let f_outer = $sub(
                    $sub(
                        $add($sub(c(8.0 / 3.0), $mul(c(3.0), u)), $mul(c(1.2), u2)),
                        $mul(u3, c(1.0 / 6.0)),
                    ),
                    $mul($mul($mul(inv_u, inv_u), inv_u), c(1.0 / 15.0)),
                );
                let g_inner = $sub(
                    $add(
                        $sub($mul(c(2.0 / 3.0), u2), $mul($mul(c(0.3), u2), u2)),
                        $mul($mul($mul(c(0.1), u2), u2), u),
                    ),
                    c(1.4),
                );
                let g_outer = $add(
                    $sub(
                        $sub(
                            $add($sub($mul(c(4.0 / 3.0), u2), u3), $mul($mul(c(0.3), u2), u2)),
                            $mul($mul(u3, u2), c(1.0 / 30.0)),
                        ),
                        c(1.6),
                    ),
                    $mul(inv_u, c(1.0 / 15.0)),
                );
                let inner = $cmp(u, one, _CMP_LT_OQ);
                let f = $blendv(f_outer, f_inner, inner);
                let g = $blendv(g_outer, g_inner, inner);
                let e3 = $mul($mul(inv_eps, inv_eps), inv_eps);
                let k_soft = $mul(e3, f);
                let phi_soft = $mul(inv_eps, g);
                ($blendv(k_soft, k_newton, newtonian), $blendv(phi_soft, phi_newton, newtonian))
            };
            let m = $loadu($s.mass.as_ptr().add(j));
            let mk = $mul(m, k);
            ax = $sub(ax, $mul(mk, dx));
            ay = $sub(ay, $mul(mk, dy));
            az = $sub(az, $mul(mk, dz));
            pot = $add(pot, $mul(m, phi));
        }
        $storeu($sums.acc[0].as_mut_ptr(), ax);
        $storeu($sums.acc[1].as_mut_ptr(), ay);
        $storeu($sums.acc[2].as_mut_ptr(), az);
        $storeu($sums.potential.as_mut_ptr(), pot);
    }};
}

/// Running sums of acceleration (G = 1) and potential at one target, in
/// `L` lanes of `T`.
pub struct LaneSums<T, const L: usize> {
    acc: [[T; L]; 3],
    potential: [T; L],
}

impl<T: PairReal, const L: usize> Default for LaneSums<T, L> {
    fn default() -> Self {
        LaneSums { acc: [[T::of(0.0); L]; 3], potential: [T::of(0.0); L] }
    }
}

/// The vector path of a kind of lane sums (an AVX register of them).
trait VectorPath<T> {
    /// Adds the pull of `s`, a multiple of the lane count long.
    #[cfg(target_arch = "x86_64")]
    unsafe fn add_avx(&mut self, x: [T; 3], eps: T, s: SourceSlice<'_, T>);
}

// The bound only picks the vector path of the two kinds defined here.
#[allow(private_bounds)]
impl<T: PairReal, const L: usize> LaneSums<T, L>
where
    Self: VectorPath<T>,
{
    /// Adds the pull of `sources` on a particle at `x` with softening `eps`
    /// (mutual softening (ε_a + ε_b)/2; no source may be the target itself).
    #[inline]
    pub fn add(&mut self, x: [T; 3], eps: T, sources: SourceSlice<'_, T>) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            let whole = sources.len() / L * L;
            // SAFETY: the processor has just been found to support AVX.
            unsafe { self.add_avx(x, eps, sources.range(0, whole)) };
            if whole < sources.len() {
                self.add_tail_avx(x, eps, sources.range(whole, sources.len()));
            }
            return;
        }
        self.add_scalar(x, eps, sources);
    }

    /// Adds fewer than L sources in one vector turn, entry i in lane i as
    /// `add_scalar` puts it: the lanes past the end hold massless sources
    /// one AU away on −x, whose terms (finite, times a zero mass) subtract
    /// +0 from the accelerations (the separations are +1, 0, 0) and add −0
    /// to the potential (negative everywhere): x − (+0) and x + (−0) are x,
    /// so no bit of any sum changes.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    fn add_tail_avx(&mut self, x: [T; 3], eps: T, tail: SourceSlice<'_, T>) {
        let n = tail.len();
        let padded = |column: &[T], beyond: T| -> [T; L] {
            std::array::from_fn(|i| if i < n { column[i] } else { beyond })
        };
        let (zero, one) = (T::of(0.0), T::of(1.0));
        let (px, py, pz) = (padded(tail.x, x[0] - one), padded(tail.y, x[1]), padded(tail.z, x[2]));
        let (mass, softening) = (padded(tail.mass, zero), padded(tail.softening, eps));
        let turn = SourceSlice { x: &px, y: &py, z: &pz, mass: &mass, softening: &softening };
        // SAFETY: called only where the processor supports AVX.
        unsafe { self.add_avx(x, eps, turn) };
    }

    /// Entry j goes to lane j mod L.
    fn add_scalar(&mut self, x: [T; 3], eps: T, s: SourceSlice<'_, T>) {
        for j in 0..s.len() {
            let l = j % L;
            let d = [x[0] - s.x[j], x[1] - s.y[j], x[2] - s.z[j]];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let (k, phi) = softened_pair(r2, T::of(0.5) * (eps + s.softening[j]));
            let mk = s.mass[j] * k;
            for (axis, acc) in self.acc.iter_mut().enumerate() {
                acc[l] = acc[l] - mk * d[axis];
            }
            self.potential[l] = self.potential[l] + s.mass[j] * phi;
        }
    }

    /// The sums of the lanes, in double precision, added pairwise in a
    /// fixed order: neighbours first, then neighbouring pairs, and so on
    /// (L is a power of two).
    pub fn total(&self) -> ([f64; 3], f64) {
        const { assert!(L.is_power_of_two()) };
        let sum = |lanes: &[T; L]| {
            let mut v = lanes.map(T::to_f64);
            let mut n = L;
            while n > 1 {
                n /= 2;
                for i in 0..n {
                    v[i] = v[2 * i] + v[2 * i + 1];
                }
            }
            v[0]
        };
        ([sum(&self.acc[0]), sum(&self.acc[1]), sum(&self.acc[2])], sum(&self.potential))
    }
}

/// Sums in double precision: direct summation and the bodies' pulls.
pub type PairSums = LaneSums<f64, LANES>;

impl VectorPath<f64> for PairSums {
    /// The four-lane path; `s` holds a multiple of four entries.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn add_avx(&mut self, x: [f64; 3], eps: f64, s: SourceSlice<'_>) {
        use std::arch::x86_64::*;
        avx_pair_loop!(
            self,
            x,
            eps,
            s,
            f64,
            LANES,
            0b1111,
            _mm256_set1_pd,
            _mm256_loadu_pd,
            _mm256_storeu_pd,
            _mm256_add_pd,
            _mm256_sub_pd,
            _mm256_mul_pd,
            _mm256_div_pd,
            _mm256_sqrt_pd,
            _mm256_xor_pd,
            _mm256_cmp_pd,
            _mm256_blendv_pd,
            _mm256_movemask_pd
        );
    }
}

/// Sources in single precision, positions relative to a common centre
/// (AU): the near field of the tree walk, where pairs are close and single
/// precision (relative error ~1e-7 per pair, ~1e-6 on a sum) lies far below
/// the tree's own errors.
pub type NearSlice<'a> = SourceSlice<'a, f32>;

/// Number of partial sums of `NearSums`: eight f32 fill one AVX register.
pub const NEAR_LANES: usize = 8;

/// Sums in single precision, for the near field of the tree walk (see
/// `NearSlice`): as `PairSums`, twice the lanes, and the square roots and
/// divisions (which bound the pair loop) at twice the rate.
pub type NearSums = LaneSums<f32, NEAR_LANES>;

impl VectorPath<f32> for NearSums {
    /// The eight-lane path; `s` holds a multiple of eight entries. The
    /// operations of `PairSums::add_avx`, in single precision.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn add_avx(&mut self, x: [f32; 3], eps: f32, s: NearSlice<'_>) {
        use std::arch::x86_64::*;
        avx_pair_loop!(
            self,
            x,
            eps,
            s,
            f32,
            NEAR_LANES,
            0xff,
            _mm256_set1_ps,
            _mm256_loadu_ps,
            _mm256_storeu_ps,
            _mm256_add_ps,
            _mm256_sub_ps,
            _mm256_mul_ps,
            _mm256_div_ps,
            _mm256_sqrt_ps,
            _mm256_xor_ps,
            _mm256_cmp_ps,
            _mm256_blendv_ps,
            _mm256_movemask_ps
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Positions, masses and softenings of 37 sources at separations from a
    /// target at (0.1, 0.2, 0) on all three branches of the kernel.
    fn columns() -> [Vec<f64>; 5] {
        [
            (0..37).map(|j| 0.013 * j as f64).collect(),
            (0..37).map(|j| 0.3 - 0.007 * j as f64).collect(),
            (0..37).map(|j| (j as f64 * 0.7).sin() * 0.05).collect(),
            (0..37).map(|j| 1.0 + 0.1 * j as f64).collect(),
            (0..37).map(|j| 0.02 + 0.001 * j as f64).collect(),
        ]
    }

    #[test]
    fn every_path_gives_the_same_bits() {
        // Separations on all three branches of the kernel, and r = 0.
        let [x, y, z, mass, softening] = columns();
        let sources = SourceSlice { x: &x, y: &y, z: &z, mass: &mass, softening: &softening };
        let target = [0.1, 0.2, 0.0];
        let mut fast = PairSums::default();
        fast.add(target, 0.03, sources);
        let mut scalar = PairSums::default();
        scalar.add_scalar(target, 0.03, sources);
        assert_eq!(fast.total(), scalar.total());
        let mut coincident = PairSums::default();
        coincident.add([x[3], y[3], z[3]], 0.03, sources);
        let (acc, potential) = coincident.total();
        assert!(acc.iter().all(|a| a.is_finite()) && potential.is_finite());
    }

    #[test]
    fn single_precision_sums_agree_with_double_and_across_paths() {
        let [x, y, z, mass, softening] = columns();
        let sources = SourceSlice { x: &x, y: &y, z: &z, mass: &mass, softening: &softening };
        let mut double = PairSums::default();
        double.add([0.1, 0.2, 0.0], 0.03, sources);
        let [xs, ys, zs, ms, es] =
            columns().map(|c| c.iter().map(|&a| a as f32).collect::<Vec<f32>>());
        let near_sources = SourceSlice { x: &xs, y: &ys, z: &zs, mass: &ms, softening: &es };
        let mut near = NearSums::default();
        near.add([0.1, 0.2, 0.0], 0.03, near_sources);
        let mut near_scalar = NearSums::default();
        near_scalar.add_scalar([0.1, 0.2, 0.0], 0.03, near_sources);
        assert_eq!(near.total(), near_scalar.total());
        let (exact, near) = (double.total(), near.total());
        let size = exact.0.iter().map(|a| a * a).sum::<f64>().sqrt();
        for c in 0..3 {
            assert!((near.0[c] - exact.0[c]).abs() < 1e-6 * size, "axis {c}");
        }
        assert!((near.1 - exact.1).abs() < 1e-6 * exact.1.abs());
        let mut coincident = NearSums::default();
        coincident.add([xs[3], ys[3], zs[3]], 0.03, near_sources);
        let (acc, potential) = coincident.total();
        assert!(acc.iter().all(|a| a.is_finite()) && potential.is_finite());
    }
}
