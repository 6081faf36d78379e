//! The camera's projection of splatter's particles onto the image and their
//! preparation for the pixel loops, four particles at a time on x86-64
//! processors with AVX2 and one at a time elsewhere (`Camera::see`, then
//! `bands::prepare`). Both perform the same operations in the same order,
//! so they show and prepare the same particles with the same bits.

use std::ops::Range;

use super::bands::NORMALISED_BY_INTEGRAL_FROM_H;
use super::{place_seen, Camera, ChunkBands, ProjectedKernel, Scene};

impl Camera {
    /// Places the shown particles of `particles` for splatter, in order
    /// (see `sort_into_bands`); the first invalid one is returned as Err.
    pub(super) fn place(
        &self,
        scene: &Scene<'_>,
        particles: Range<usize>,
        part: &mut ChunkBands,
    ) -> std::result::Result<(), usize> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has just been found to support AVX2.
            return unsafe { self.place_avx2(scene, particles, part) };
        }
        place_seen(|k| self.see(scene, k, true), particles, (self.width, self.height), part)
    }

    /// `place` four particles at a time. A group of four with an invalid
    /// particle goes through `see` one by one, so the error names the first.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn place_avx2(
        &self,
        scene: &Scene<'_>,
        particles: Range<usize>,
        part: &mut ChunkBands,
    ) -> std::result::Result<(), usize> {
        use std::arch::x86_64::*;
        let c = _mm256_set1_pd;
        let zero = _mm256_setzero_pd();
        let per_au = c(1.0 / self.pixel_au);
        let (width, height) = (self.width as f64, self.height as f64);
        let rotation = self.rotation.map(|row| row.map(|x| c(x)));
        let centre = self.centre.map(|x| c(x));
        let per_q2 = c(ProjectedKernel::get().per_q2);
        let finite = |a: __m256d| _mm256_cmp_pd::<_CMP_EQ_OQ>(_mm256_sub_pd(a, a), zero);
        let all = |masks: &[__m256d]| masks.iter().fold(masks[0], |a, &b| _mm256_and_pd(a, b));
        let groups_end = particles.start + particles.len() / 4 * 4;
        for k in (particles.start..groups_end).step_by(4) {
            let x = &scene.position[k..k + 4];
            let position: [__m256d; 3] =
                std::array::from_fn(|a| _mm256_set_pd(x[3][a], x[2][a], x[1][a], x[0][a]));
            let (h, weight) = (&scene.h[k..k + 4], &scene.weight[k..k + 4]);
            // SAFETY: both slices hold four values.
            let (h, weight) =
                unsafe { (_mm256_loadu_pd(h.as_ptr()), _mm256_loadu_pd(weight.as_ptr())) };
            let valid = all(&[
                finite(position[0]),
                finite(position[1]),
                finite(position[2]),
                finite(weight),
                finite(h),
                _mm256_cmp_pd::<_CMP_GT_OQ>(h, zero),
            ]);
            if _mm256_movemask_pd(valid) != 0b1111 {
                place_seen(
                    |j| self.see(scene, j, true),
                    k..k + 4,
                    (self.width, self.height),
                    part,
                )?;
                continue;
            }
            let offset: [__m256d; 3] =
                std::array::from_fn(|a| _mm256_sub_pd(position[a], centre[a]));
            let local = |axis: usize| {
                let row = &rotation[axis];
                let xy = _mm256_add_pd(
                    _mm256_mul_pd(row[0], offset[0]),
                    _mm256_mul_pd(row[1], offset[1]),
                );
                _mm256_add_pd(xy, _mm256_mul_pd(row[2], offset[2]))
            };
            let depth = _mm256_andnot_pd(c(-0.0), local(2));
            let u = _mm256_add_pd(_mm256_mul_pd(local(0), per_au), c(0.5 * width));
            let v = _mm256_sub_pd(c(0.5 * height), _mm256_mul_pd(local(1), per_au));
            let h = _mm256_mul_pd(h, per_au);
            let reach = _mm256_add_pd(_mm256_mul_pd(c(2.0), h), c(1.0));
            // The rows of `rows_touched`.
            let row_reach = _mm256_max_pd(_mm256_mul_pd(c(2.0), h), c(0.5));
            let low = _mm256_max_pd(_mm256_sub_pd(_mm256_sub_pd(v, row_reach), c(0.5)), zero);
            let high =
                _mm256_min_pd(_mm256_sub_pd(_mm256_add_pd(v, row_reach), c(0.5)), c(height - 1.0));
            let (first_row, last_row) = (_mm256_ceil_pd(low), _mm256_floor_pd(high));
            let shown = all(&[
                _mm256_cmp_pd::<_CMP_NEQ_OQ>(weight, zero),
                _mm256_cmp_pd::<_CMP_LE_OQ>(depth, c(self.half_depth_au)),
                _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_add_pd(u, reach), zero),
                _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_sub_pd(u, reach), c(width)),
                _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_add_pd(v, reach), zero),
                _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_sub_pd(v, reach), c(height)),
                _mm256_cmp_pd::<_CMP_GE_OQ>(high, zero),
                _mm256_cmp_pd::<_CMP_LE_OQ>(low, high),
                _mm256_cmp_pd::<_CMP_LE_OQ>(first_row, last_row),
            ]);
            let shown = _mm256_movemask_pd(shown);
            if shown == 0 {
                continue;
            }
            // As `bands::prepare`, four at a time.
            let reach = _mm256_mul_pd(c(2.0), h);
            let within = |centre: __m256d| {
                let first = _mm256_sub_pd(_mm256_sub_pd(centre, reach), c(0.5));
                let last = _mm256_sub_pd(_mm256_add_pd(centre, reach), c(0.5));
                (_mm256_ceil_pd(first), _mm256_floor_pd(last))
            };
            let ((i0, i1), (j0, j1)) = (within(u), within(v));
            let by_integral = _mm256_cmp_pd::<_CMP_GE_OQ>(h, c(NORMALISED_BY_INTEGRAL_FROM_H));
            let clip =
                |index: __m256d, clipped: __m256d| _mm256_blendv_pd(index, clipped, by_integral);
            let i0 = clip(i0, _mm256_max_pd(i0, zero));
            let i1 = clip(i1, _mm256_min_pd(i1, c(width - 1.0)));
            let j0 = clip(j0, _mm256_max_pd(j0, zero));
            let j1 = clip(j1, _mm256_min_pd(j1, c(height - 1.0)));
            let empty = _mm256_or_pd(
                _mm256_cmp_pd::<_CMP_LT_OQ>(i1, i0),
                _mm256_cmp_pd::<_CMP_LT_OQ>(j1, j0),
            );
            let shown = shown & !_mm256_movemask_pd(_mm256_and_pd(by_integral, empty));
            if shown == 0 {
                continue;
            }
            let area = _mm256_mul_pd(_mm256_mul_pd(c(std::f64::consts::PI), h), h);
            let weight = clip(weight, _mm256_div_pd(weight, area));
            let du0 = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_add_pd(i0, c(0.5)), u));
            let to_index = _mm256_cvtpd_ps(_mm256_div_pd(per_q2, _mm256_mul_pd(h, h)));
            let own_column = _mm256_andnot_pd(by_integral, _mm256_floor_pd(u));
            let flag = _mm256_and_pd(by_integral, c(1.0));
            // Each lane's `Prepared`, as its three 16-byte words.
            let integers = |a: __m256d| _mm_castsi128_ps(_mm256_cvttpd_epi32(a));
            let singles = transpose([du0, to_index, integers(i0), integers(i1)]);
            let indices =
                transpose([integers(j0), integers(j1), integers(own_column), integers(flag)]);
            let (even, odd) = (_mm256_unpacklo_pd(v, weight), _mm256_unpackhi_pd(v, weight));
            let doubles = [
                _mm256_castpd256_pd128(even),
                _mm256_castpd256_pd128(odd),
                _mm256_extractf128_pd::<1>(even),
                _mm256_extractf128_pd::<1>(odd),
            ];
            let rows = |a: __m256d| {
                let mut values = [0.0; 4];
                // SAFETY: `values` holds four values.
                unsafe { _mm256_storeu_pd(values.as_mut_ptr(), a) };
                values
            };
            let (first_row, last_row) = (rows(first_row), rows(last_row));
            for lane in 0..4 {
                if shown >> lane & 1 == 1 && scene.selected.is_none_or(|mask| mask[k + lane]) {
                    // Rows in [0, height): exact conversions.
                    let bands = [first_row[lane], last_row[lane]].map(|row| row as u32 / BAND_U32);
                    let words = [
                        _mm_castpd_si128(doubles[lane]),
                        _mm_castps_si128(singles[lane]),
                        _mm_castps_si128(indices[lane]),
                    ];
                    let weight = _mm_cvtsd_f64(_mm_unpackhi_pd(doubles[lane], doubles[lane]));
                    // SAFETY: the words hold a `Prepared` in its layout, as checked in `bands`.
                    unsafe { part.push_words(words, weight, bands[0] as usize, bands[1] as usize) };
                }
            }
        }
        let placed = place_seen(
            |k| self.see(scene, k, true),
            groups_end..particles.end,
            (self.width, self.height),
            part,
        );
        // The words stored past the cache are seen by the threads that sum the bands.
        _mm_sfence();
        placed
    }
}

/// The four vectors of four 32-bit values each, transposed: lane k of the
/// result holds lane k of each, in order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn transpose([a, b, c, d]: [std::arch::x86_64::__m128; 4]) -> [std::arch::x86_64::__m128; 4] {
    use std::arch::x86_64::*;
    let (ab_low, cd_low) = (_mm_unpacklo_ps(a, b), _mm_unpacklo_ps(c, d));
    let (ab_high, cd_high) = (_mm_unpackhi_ps(a, b), _mm_unpackhi_ps(c, d));
    [
        _mm_movelh_ps(ab_low, cd_low),
        _mm_movehl_ps(cd_low, ab_low),
        _mm_movelh_ps(ab_high, cd_high),
        _mm_movehl_ps(cd_high, ab_high),
    ]
}

/// `BAND` as the band index arithmetic above uses it (in u32: a row converts
/// from f64 to u32 in one instruction, to usize it does not).
const BAND_U32: u32 = super::BAND as u32;

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::render::BAND;

    /// Particles' arrays, as a `Scene` borrows them.
    struct Particles {
        position: Vec<[f64; 3]>,
        h: Vec<f64>,
        weight: Vec<f64>,
        selected: Vec<bool>,
    }

    /// A rotated camera with a finite depth, and particles in and around
    /// its box: some unselected, of weight 0, across the image's edges.
    fn camera_and_particles(n: usize) -> (Camera, Particles) {
        let mut uniform = crate::render::uniform_numbers(0x9e37_79b9_7f4a_7c15_u64);
        let (a, b) = (0.7f64, 0.3f64);
        let rotation = [
            [a.cos(), a.sin(), 0.0],
            [-a.sin() * b.cos(), a.cos() * b.cos(), b.sin()],
            [a.sin() * b.sin(), -a.cos() * b.sin(), b.cos()],
        ];
        let camera = Camera {
            rotation,
            centre: [1.5, -2.0, 0.3],
            pixel_au: 0.05,
            width: 130,
            height: 97,
            half_depth_au: 2.5,
        };
        let position = (0..n).map(|_| [0.0; 3].map(|_| 10.0 * uniform() - 5.0)).collect();
        let h = (0..n).map(|_| 0.002 * (500.0f64).powf(uniform())).collect();
        let weight = (0..n).map(|k| if k % 11 == 0 { 0.0 } else { uniform() }).collect();
        let selected = (0..n).map(|k| k % 5 != 0).collect();
        (camera, Particles { position, h, weight, selected })
    }

    #[test]
    fn vector_and_one_by_one_projections_place_the_same_particles() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this processor: only the one-by-one projection exists here");
            return;
        }
        let (camera, Particles { position, h, weight, selected }) = camera_and_particles(10_003);
        for selected in [None, Some(&selected[..])] {
            let scene = Scene { position: &position, h: &h, weight: &weight, selected };
            let bands = camera.height.div_ceil(BAND);
            let (mut vector, mut one_by_one) = (ChunkBands::new(bands), ChunkBands::new(bands));
            // SAFETY: AVX2 was detected above.
            unsafe { camera.place_avx2(&scene, 0..position.len(), &mut vector) }.unwrap();
            let see = |k| camera.see(&scene, k, true);
            place_seen(see, 0..position.len(), (camera.width, camera.height), &mut one_by_one)
                .unwrap();
            // Debug writes each float as its shortest round trip: the same
            // text is the same bits.
            let printed = |part: &ChunkBands| -> Vec<Vec<_>> {
                (0..bands)
                    .map(|b| part.band(b).iter().map(|p| format!("{p:?}")).collect())
                    .collect()
            };
            let entries: Vec<_> = (0..bands).flat_map(|b| vector.band(b)).collect();
            let by_integral = entries.iter().filter(|p| p.by_integral).count();
            assert!((0..bands).all(|b| vector.band(b).len() > 300));
            assert!(entries.len() < position.len() / 2 && by_integral > 100);
            assert!(entries.len() - by_integral > 500);
            assert_eq!(vector.largest_weight.to_bits(), one_by_one.largest_weight.to_bits());
            assert_eq!(printed(&vector), printed(&one_by_one));
        }
    }

    #[test]
    fn the_first_invalid_particle_is_reported() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let (camera, Particles { mut position, mut h, weight, .. }) = camera_and_particles(100);
        position[57][1] = f64::NAN;
        h[62] = 0.0;
        h[90] = f64::INFINITY;
        let scene = Scene { position: &position, h: &h, weight: &weight, selected: None };
        // SAFETY: AVX2 was detected above.
        let result = unsafe { camera.place_avx2(&scene, 0..100, &mut ChunkBands::new(2)) };
        assert_eq!(result, Err(57));
        let result = unsafe { camera.place_avx2(&scene, 58..100, &mut ChunkBands::new(2)) };
        assert_eq!(result, Err(62));
        let result = unsafe { camera.place_avx2(&scene, 63..100, &mut ChunkBands::new(2)) };
        assert_eq!(result, Err(90));
    }
}
