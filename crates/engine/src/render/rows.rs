//! The projected kernel along a row of pixels: the innermost loop of splatter.
//!
//! In single precision; on x86-64 processors with AVX2 eight pixels are
//! evaluated at a time, elsewhere one at a time. Both paths perform the same
//! operations in the same order, so they give the same bits.

use super::{ProjectedKernel, Q2_POINTS};

/// Pixels evaluated at a time on the vector path; rows handed to the
/// evaluations are padded to a multiple of it by `padded_length` (padding
/// beyond 2h gets 0; padding beyond the image's edge is never deposited).
pub(super) const LANES: usize = 8;

/// The length a row of `count` pixels is evaluated over.
#[inline(always)]
pub(super) fn padded_length(count: usize) -> usize {
    count.next_multiple_of(LANES)
}

/// The last index of the q² table, where the kernel is 0.
const LAST_INDEX: f32 = (Q2_POINTS - 1) as f32;

/// The kernel at `out.len()` consecutive pixels of a row (a `padded_length`),
/// each value also added to the partial sum `sums[k mod LANES]`: pixel k
/// lies du0 + k pixels across from the particle and √dv2 along the column;
/// `to_index` = per_q2 / h² (h in pixels).
#[inline(always)]
pub(super) fn along_row_any(
    table: &ProjectedKernel,
    out: &mut [f32],
    du0: f32,
    dv2: f32,
    to_index: f32,
    sums: &mut [f32; LANES],
) {
    for (k, w) in out.iter_mut().enumerate() {
        let du = du0 + k as f32;
        *w = table.at_index((du * du + dv2) * to_index);
        sums[k % LANES] += *w;
    }
}

/// `along_row_any` eight pixels at a time; `out.len()` is a `padded_length`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn along_row_avx2(
    table: &ProjectedKernel,
    out: &mut [f32],
    du0: f32,
    dv2: f32,
    to_index: f32,
    sums: &mut [f32; LANES],
) {
    use std::arch::x86_64::*;
    debug_assert_eq!(out.len() % LANES, 0);
    let pairs = table.by_q2.as_ptr() as *const i64;
    let c = _mm256_set1_ps;
    let lanes = _mm256_set_ps(7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0);
    // Lanes 0, 1, 4, 5 then 2, 3, 6, 7: after the two gathers of (value,
    // step) pairs, unpacking within 128-bit halves restores lanes 0 to 7.
    let halves = _mm256_set_epi32(7, 6, 3, 2, 5, 4, 1, 0);
    let (du0, dv2, to_index, last) = (c(du0), c(dv2), c(to_index), c(LAST_INDEX));
    // SAFETY: `sums` holds eight values.
    let mut sum = unsafe { _mm256_loadu_ps(sums.as_ptr()) };
    for (k, chunk) in out.chunks_exact_mut(LANES).enumerate() {
        let du = _mm256_add_ps(du0, _mm256_add_ps(c((k * LANES) as f32), lanes));
        let q2 = _mm256_add_ps(_mm256_mul_ps(du, du), dv2);
        let x = _mm256_min_ps(_mm256_mul_ps(q2, to_index), last);
        let i = _mm256_cvttps_epi32(x);
        let t = _mm256_sub_ps(x, _mm256_cvtepi32_ps(i));
        let i = _mm256_permutevar8x32_epi32(i, halves);
        // SAFETY: 0 ≤ i ≤ LAST_INDEX < Q2_POINTS, the table's length in
        // pairs, and `chunk` holds eight values.
        unsafe {
            let low =
                _mm256_castsi256_ps(_mm256_i32gather_epi64::<8>(pairs, _mm256_castsi256_si128(i)));
            let high = _mm256_castsi256_ps(_mm256_i32gather_epi64::<8>(
                pairs,
                _mm256_extracti128_si256::<1>(i),
            ));
            let value = _mm256_shuffle_ps::<0b10_00_10_00>(low, high);
            let step = _mm256_shuffle_ps::<0b11_01_11_01>(low, high);
            let w = _mm256_add_ps(value, _mm256_mul_ps(t, step));
            _mm256_storeu_ps(chunk.as_mut_ptr(), w);
            sum = _mm256_add_ps(sum, w);
        }
    }
    // SAFETY: as above.
    unsafe { _mm256_storeu_ps(sums.as_mut_ptr(), sum) };
}

/// The sum of the partial sums, in a fixed order, in double precision.
#[inline(always)]
pub(super) fn sum_of_lanes(lanes: [f32; LANES]) -> f64 {
    let pairs: [f64; 4] = std::array::from_fn(|k| f64::from(lanes[k]) + f64::from(lanes[k + 4]));
    (pairs[0] + pairs[1]) + (pairs[2] + pairs[3])
}
