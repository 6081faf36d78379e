//! Splatter's pixel loops: the particles of one band of image rows, each
//! spread by its projected kernel (SPEC §9).
//!
//! The loops are compiled twice, for processors with AVX2 and for any;
//! Rust never fuses multiplies and adds, and both evaluate the kernel with
//! the same operations in the same order (`rows`), so both give the same
//! bits.

use super::rows;
use super::{ChunkBands, ProjectedKernel, BAND};

/// A particle in the image: u, v, h (pixels) and its weight.
pub(super) type Splat = [f64; 4];

/// A shown particle as the pixel loops read it, with what does not depend on
/// the band worked out once (`prepare`; four at a time in `project`): its
/// pixel centres within 2h along each axis are columns `first_column` to
/// `last_column` and rows `first_row` to `last_row` (for a particle
/// normalised by the integral, only those in the image).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub(super) struct Prepared {
    pub v: f64,
    /// Its weight, or for a particle normalised by the integral, weight/(π h²).
    pub weight: f64,
    /// Pixel `first_column` against the particle, along the row (pixels).
    pub du0: f32,
    /// `per_q2` / h² (h in pixels), as `rows` takes it.
    pub to_index: f32,
    pub first_column: i32,
    pub last_column: i32,
    pub first_row: i32,
    pub last_row: i32,
    /// The column of the pixel holding it (0 for a particle normalised by the integral).
    pub own_column: i32,
    pub by_integral: bool,
}

/// `Prepared` as three 16-byte words, as `project` writes it: v and
/// weight; du0, to_index, first and last column; first and last row, own
/// column and by_integral (the 32-bit 0 or 1 whose first byte is the bool).
#[cfg(target_arch = "x86_64")]
const _: () = {
    use std::mem::{align_of, offset_of, size_of};
    assert!(size_of::<Prepared>() == 48 && align_of::<Prepared>() == 16);
    assert!(offset_of!(Prepared, weight) == 8 && offset_of!(Prepared, du0) == 16);
    assert!(offset_of!(Prepared, to_index) == 20 && offset_of!(Prepared, first_column) == 24);
    assert!(offset_of!(Prepared, last_column) == 28 && offset_of!(Prepared, first_row) == 32);
    assert!(offset_of!(Prepared, last_row) == 36 && offset_of!(Prepared, own_column) == 40);
    assert!(offset_of!(Prepared, by_integral) == 44);
};

/// The first and last pixel indices whose centres (index + ½) lie within
/// `reach` of `centre`, as whole numbers.
#[inline(always)]
fn centres_within(centre: f64, reach: f64) -> (f64, f64) {
    ((centre - reach - 0.5).ceil(), (centre + reach - 0.5).floor())
}

/// `splat` prepared for the pixel loops of a `width` × `height` image
/// (`per_q2` of the kernel's table), or None for a particle normalised by
/// the integral without pixel centres in the image. A camera's particles
/// reach the image, so their pixel indices (or those of a particle
/// normalised by the integral, clipped to the image) convert exactly, as
/// the vector path in `project` needs; indices of pixels far beyond the
/// image (given in pixels) saturate, and nothing is deposited there either.
#[inline(always)]
pub(super) fn prepare(splat: Splat, per_q2: f64, width: usize, height: usize) -> Option<Prepared> {
    let [u, v, h, weight] = splat;
    let reach = 2.0 * h;
    let ((mut i0, mut i1), (mut j0, mut j1)) = (centres_within(u, reach), centres_within(v, reach));
    let by_integral = h >= NORMALISED_BY_INTEGRAL_FROM_H;
    if by_integral {
        (i0, i1) = (i0.max(0.0), i1.min(width as f64 - 1.0));
        (j0, j1) = (j0.max(0.0), j1.min(height as f64 - 1.0));
        if i1 < i0 || j1 < j0 {
            return None;
        }
    }
    Some(Prepared {
        v,
        weight: if by_integral { weight / (std::f64::consts::PI * h * h) } else { weight },
        du0: (i0 + 0.5 - u) as f32,
        to_index: (per_q2 / (h * h)) as f32,
        first_column: i0 as i32,
        last_column: i1 as i32,
        first_row: j0 as i32,
        last_row: j1 as i32,
        own_column: if by_integral { 0 } else { u.floor() as i32 },
        by_integral,
    })
}

/// Smoothing lengths (pixels) from which a particle's deposit is normalised
/// by the kernel's integral π h² instead of the sum of its pixel weights:
/// from h = 2 pixels the sum over pixel centres matches the integral to
/// 1.8e-4 at any sub-pixel offset (the midpoint rule on a smooth kernel; at
/// most 1.75e-4, near h = 2.3, and below 4e-5 from h = 3), so such a
/// particle is deposited in one pass, without storing its weights.
pub(super) const NORMALISED_BY_INTEGRAL_FROM_H: f64 = 2.0;

/// One band of rows, `first_row` onwards, of an image `width` wide.
pub(super) struct Band<'a> {
    pub rows: &'a mut [f32],
    pub width: usize,
    pub first_row: i64,
    pub last_row: i64,
    /// A power of two every weight is multiplied by before it is summed in
    /// single precision, so that any range of weights fits its exponents.
    pub weight_scale: f64,
}

impl Band<'_> {
    /// Adds the band's particles of every chunk (see `sort_into_bands`), in order.
    pub(super) fn add_particles(&mut self, table: &ProjectedKernel, parts: &[ChunkBands]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has just been found to support AVX2.
            return unsafe { avx2::add_particles(self, table, parts) };
        }
        any::add_particles(self, table, parts);
    }
}

/// The pixel loops, with the kernel evaluated along rows by `$along_row`
/// (values kept), `$add_rows` (deposited as evaluated) and
/// `$deposit_small` (a small particle in registers), compiled with the
/// target features listed.
macro_rules! pixel_loops {
    ($along_row:path, $add_rows:path, $deposit_small:path $(, $feature:literal)?) => {
        use super::*;

        $(#[target_feature(enable = $feature)])?
        pub(super) fn add_particles(band: &mut Band, table: &ProjectedKernel, parts: &[ChunkBands]) {
            let mut scratch: Vec<f32> = Vec::new();
            let index = band.first_row as usize / BAND;
            for part in parts {
                for particle in part.band(index) {
                    add_particle(band, table, particle, &mut scratch);
                }
            }
        }

        /// Adds a particle's weight spread by its kernel values at the pixel
        /// centres within 2h, normalised by their sum over the whole
        /// (unbounded) grid, or for h ≥ 2 pixels by the kernel's integral.
        /// The values are computed on the rectangle of pixel centres within
        /// 2h along each axis (zero beyond 2h), its rows padded for the
        /// vector path, so that the loops have few branches. A particle of
        /// at most `LANES` columns and `SMALL_ROWS` rows is kept in
        /// registers (`deposit_small`), one normalised by the integral and
        /// inside the image is deposited row by row as it is evaluated; the
        /// others go through `scratch`.
        $(#[target_feature(enable = $feature)])?
        #[inline]
        fn add_particle(band: &mut Band, table: &ProjectedKernel, particle: &Prepared, scratch: &mut Vec<f32>) {
            let Prepared { v, du0, to_index, by_integral, .. } = *particle;
            let weight = particle.weight * band.weight_scale;
            let (i0, i1) = (i64::from(particle.first_column), i64::from(particle.last_column));
            let (mut j0, mut j1) = (i64::from(particle.first_row), i64::from(particle.last_row));
            if by_integral {
                // The integral needs only the band's rows (a view zoomed into
                // the disk has particles far larger than the image).
                (j0, j1) = (j0.max(band.first_row), j1.min(band.last_row - 1));
                if j1 < j0 {
                    return;
                }
            } else if i1 < i0 || j1 < j0 {
                add_to_own_pixel(band, particle, weight);
                return;
            }
            let count = (i1 - i0 + 1) as usize;
            let (columns, row_count) = (rows::padded_length(count), (j1 - j0 + 1) as usize);
            let within_columns = i0 >= 0 && i0 + columns as i64 <= band.width as i64;
            if within_columns && !by_integral && columns == rows::LANES && row_count <= rows::SMALL_ROWS {
                let small = rows::Small { du0, first_row: j0, first_column: i0 as usize, v, row_count, to_index };
                if !$deposit_small(table, band, small, weight) {
                    add_to_own_pixel(band, particle, weight);
                }
                return;
            }
            let inside = within_columns && j0 >= band.first_row && j0 + row_count as i64 <= band.last_row;
            if by_integral && inside {
                // Whole padded rows in the image: deposited as they are evaluated.
                let start = (j0 - band.first_row) as usize * band.width + i0 as usize;
                let mut dv2 = [0.0; BAND];
                for (r, dv2) in dv2[..row_count].iter_mut().enumerate() {
                    let dv = rows::row_offset(j0 + r as i64, v);
                    *dv2 = dv * dv;
                }
                let columns = rows::half_padded_length(count);
                let (pixels, dv2) = (&mut band.rows[start..], &dv2[..row_count]);
                $add_rows(table, pixels, band.width, columns, dv2, du0, to_index, weight as f32);
                return;
            }
            if scratch.len() < columns * row_count {
                scratch.resize(columns * row_count, 0.0);
            }
            let values = &mut scratch[..columns * row_count];
            let mut sums = [0.0; rows::LANES];
            for (r, row_values) in values.chunks_exact_mut(columns).enumerate() {
                let dv = rows::row_offset(j0 + r as i64, v);
                $along_row(table, row_values, du0, dv * dv, to_index, &mut sums);
            }
            let scale = if by_integral {
                weight as f32
            } else {
                let total = rows::sum_of_lanes(sums);
                if total <= 0.0 {
                    add_to_own_pixel(band, particle, weight);
                    return;
                }
                (weight / total) as f32
            };
            if inside {
                // The common case, without clipping: whole padded rows (the
                // padding adds zeros).
                let start = (j0 - band.first_row) as usize * band.width + i0 as usize;
                for (r, row_values) in values.chunks_exact(columns).enumerate() {
                    let pixels = &mut band.rows[start + r * band.width..][..columns];
                    for (pixel, w) in pixels.iter_mut().zip(row_values) {
                        *pixel += scale * *w;
                    }
                }
                return;
            }
            for (r, row_values) in values.chunks_exact(columns).enumerate() {
                add_row(band, j0 + r as i64, i0, row_values, scale);
            }
        }

        /// A particle without pixel centres within 2h: its whole (scaled)
        /// weight to the pixel holding it.
        $(#[target_feature(enable = $feature)])?
        #[inline]
        fn add_to_own_pixel(band: &mut Band, particle: &Prepared, weight: f64) {
            let (row, column) = (particle.v.floor() as i64, i64::from(particle.own_column));
            add_row(band, row, column, &[1.0], weight as f32);
        }

        /// Adds `scale` × `values` to the pixels of `row` from `first_column`
        /// on that lie in the band (values beyond 2h are 0 and add nothing).
        $(#[target_feature(enable = $feature)])?
        #[inline]
        fn add_row(band: &mut Band, row: i64, first_column: i64, values: &[f32], scale: f32) {
            if !(band.first_row..band.last_row).contains(&row) {
                return;
            }
            let (width, count) = (band.width as i64, values.len() as i64);
            let first = first_column.max(0);
            let last = (first_column + count - 1).min(width - 1);
            if last < first {
                return;
            }
            let start = (row - band.first_row) as usize * band.width;
            let pixels = &mut band.rows[start + first as usize..=start + last as usize];
            let values = &values[(first - first_column) as usize..];
            for (pixel, w) in pixels.iter_mut().zip(values) {
                *pixel += scale * *w;
            }
        }
    };
}

mod any {
    pixel_loops!(rows::along_row_any, rows::add_rows_any, rows::deposit_small_any);
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    pixel_loops!(rows::along_row_avx2, rows::add_rows_avx2, rows::deposit_small_avx2, "avx2");
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::render::{place_seen, sort_into_bands, Seen, BAND};

    /// Particles of every size against a pixel, some across the image's edges.
    fn particles(n: usize) -> Vec<Splat> {
        let mut uniform = crate::render::uniform_numbers(0x2545_f491_4f6c_dd1d_u64);
        (0..n)
            .map(|_| {
                let h = 0.05 * (600.0f64).powf(uniform());
                [uniform() * 140.0 - 10.0, uniform() * 140.0 - 10.0, h, uniform() + 0.1]
            })
            .collect()
    }

    #[test]
    fn vector_and_portable_loops_give_the_same_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this processor: only the portable loops exist here");
            return;
        }
        let (width, height) = (120, 130);
        let splats = particles(4000);
        let parts = sort_into_bands(splats.len(), height, |particles, part| {
            place_seen(|k| Seen::Shown(splats[k]), particles, (width, height), part)
        })
        .unwrap();
        let table = ProjectedKernel::get();
        let image = |vector: bool| {
            let mut image = vec![0.0; width * height];
            for (index, rows) in image.chunks_mut(BAND * width).enumerate() {
                let first_row = (index * BAND) as i64;
                let last_row = first_row + (rows.len() / width) as i64;
                let mut band = Band { rows, width, first_row, last_row, weight_scale: 1.0 };
                if vector {
                    // SAFETY: AVX2 was detected above.
                    unsafe { avx2::add_particles(&mut band, table, &parts) };
                } else {
                    any::add_particles(&mut band, table, &parts);
                }
            }
            image
        };
        let (vector, portable) = (image(true), image(false));
        assert!(vector.iter().any(|&x| x > 0.0));
        let same = vector.iter().zip(&portable).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "the AVX2 and portable pixel loops differ");
    }
}
