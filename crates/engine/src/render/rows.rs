//! The projected kernel along a row of pixels: the innermost loop of splatter.
//!
//! In single precision; on x86-64 processors with AVX2 eight pixels are
//! evaluated at a time, elsewhere one at a time. Both paths perform the same
//! operations in the same order, so they give the same bits.

use super::{ProjectedKernel, Q2_POINTS};

/// Pixels evaluated at a time on the vector path; rows handed to the
/// evaluations are padded to a multiple of it by `padded_length` (padding
/// beyond 2h gets 0; padding beyond the image's edge is never deposited).
const LANES: usize = 8;

/// The length a row of `count` pixels is evaluated over.
#[inline(always)]
pub(super) fn padded_length(count: usize) -> usize {
    count.next_multiple_of(LANES)
}

/// The last index of the q² table, where the kernel is 0.
const LAST_INDEX: f32 = (Q2_POINTS - 1) as f32;

/// The kernel at `out.len()` consecutive pixels of a row: pixel k lies
/// du0 + k pixels across from the particle and √dv2 along the column;
/// `to_index` = per_q2 / h² (h in pixels).
#[inline(always)]
pub(super) fn along_row_any(
    table: &ProjectedKernel,
    out: &mut [f32],
    du0: f32,
    dv2: f32,
    to_index: f32,
) {
    for (k, w) in out.iter_mut().enumerate() {
        let du = du0 + k as f32;
        *w = table.at_index((du * du + dv2) * to_index);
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
) {
    use std::arch::x86_64::*;
    debug_assert_eq!(out.len() % LANES, 0);
    let (values, steps) = (table.by_q2.as_ptr(), table.step_q2.as_ptr());
    let c = _mm256_set1_ps;
    let lanes = _mm256_set_ps(7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0);
    let (du0, dv2, to_index, last) = (c(du0), c(dv2), c(to_index), c(LAST_INDEX));
    for (k, chunk) in out.chunks_exact_mut(LANES).enumerate() {
        let du = _mm256_add_ps(du0, _mm256_add_ps(c((k * LANES) as f32), lanes));
        let q2 = _mm256_add_ps(_mm256_mul_ps(du, du), dv2);
        let x = _mm256_min_ps(_mm256_mul_ps(q2, to_index), last);
        let i = _mm256_cvttps_epi32(x);
        let t = _mm256_sub_ps(x, _mm256_cvtepi32_ps(i));
        // SAFETY: 0 ≤ i ≤ LAST_INDEX < Q2_POINTS, the length of both tables,
        // and `chunk` holds eight values.
        unsafe {
            let value = _mm256_i32gather_ps::<4>(values, i);
            let step = _mm256_i32gather_ps::<4>(steps, i);
            _mm256_storeu_ps(chunk.as_mut_ptr(), _mm256_add_ps(value, _mm256_mul_ps(t, step)));
        }
    }
}

/// Adds values (a multiple of four of them) to four partial sums in double
/// precision, value k to sum k mod 4.
#[inline(always)]
pub(super) fn add_to_lanes(lanes: &mut [f64; 4], values: &[f32]) {
    for chunk in values.chunks_exact(4) {
        for l in 0..4 {
            lanes[l] += f64::from(chunk[l]);
        }
    }
}

/// The sum of the partial sums, in a fixed order.
#[inline(always)]
pub(super) fn sum_of_lanes(lanes: [f64; 4]) -> f64 {
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
}
