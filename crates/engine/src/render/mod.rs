//! Pointlike and splatter deposition of particles onto pixel grids (SPEC §9).
//!
//! Particles arrive in space with a `Camera` (the whole render in one call:
//! projection, selection, depth and the image's edges applied here, four
//! particles at a time in `project`) or
//! already in pixel units (`Projected`): (u, v) with pixel (i, j) covering
//! u ∈ [i, i+1), v ∈ [j, j+1) (j counted from the top row), and smoothing
//! lengths in pixels. Splatter weights are the line-of-sight integral of the
//! cubic spline, tabulated once and interpolated; each particle's weights
//! are normalised over the pixels it touches (or, from h = 2 pixels, by the
//! kernel's integral, which that sum then matches to 1.8e-4), so its whole
//! mass lands on the grid whatever its size against a pixel. Images are
//! summed in bands of rows (`bands`), each band by one thread in particle
//! order: the same bits for any thread count. The sums are in single
//! precision (a relative rounding of 6e-8 per particle added to a pixel,
//! far below what a picture shows), of weights scaled by a power of two so
//! that any range of them fits, and the image is returned in double.

mod bands;
mod project;
mod rows;

use std::cmp::Reverse;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

use bands::{prepare, Band, Prepared, Splat};

use rayon::prelude::*;

use crate::ensure_argument;
use crate::error::{EngineError, Result};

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
    pub(super) per_q2: f64,
    /// In single precision (ample for pictures; the pixel loops run eight
    /// pixels at a time in it): each point's value and the step to the next
    /// (0 at the end, where the kernel is 0), side by side so that the vector
    /// path fetches both in one 64-bit load.
    by_q2: Box<[[f32; 2]; Q2_POINTS]>,
}

/// Points of the table in q² over [0, 4].
const Q2_POINTS: usize = 2049;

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
            by_q2: Box::new([[0.0; 2]; Q2_POINTS]),
        };
        for i in 0..Q2_POINTS {
            table.by_q2[i][0] = table.at((i as f64 / table.per_q2).sqrt()) as f32;
        }
        for i in 0..Q2_POINTS - 1 {
            table.by_q2[i][1] = table.by_q2[i + 1][0] - table.by_q2[i][0];
        }
        table
    }

    /// π h² Σ/m at q² = (r/h)², linearly interpolated in q² (within 3e-5 of `at`).
    #[inline]
    pub fn at_q2(&self, q2: f64) -> f64 {
        f64::from(self.at_index((q2 * self.per_q2) as f32))
    }

    /// The q² table at fractional index `x` = q² × `per_q2` (x ≥ 0), zero
    /// from q = 2 on; the operations of the vector path in `rows`, in order.
    #[inline(always)]
    pub(super) fn at_index(&self, x: f32) -> f32 {
        let x = x.min((Q2_POINTS - 1) as f32);
        let i = x as usize;
        let t = x - i as f32;
        let [value, step] = self.by_q2[i];
        value + t * step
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

/// An orthographic view box (SPEC §9): local coordinates rotation · (x − centre)
/// are image right, image up and towards the viewer (AU); the image is
/// `width` × `height` square pixels of `pixel_au`, centred on the box.
pub struct Camera {
    pub rotation: [[f64; 3]; 3],
    pub centre: [f64; 3],
    pub pixel_au: f64,
    pub width: usize,
    pub height: usize,
    /// Half the box's depth along the line of sight, AU (infinite: all of it).
    pub half_depth_au: f64,
}

/// Particles in space, for a camera: positions and smoothing lengths (AU),
/// the weights to deposit, and which are shown (all when None).
pub struct Scene<'a> {
    pub position: &'a [[f64; 3]],
    pub h: &'a [f64],
    pub weight: &'a [f64],
    pub selected: Option<&'a [bool]>,
}

/// Particles per unit of parallel work when sorting into bands.
const CHUNK: usize = 1 << 15;

/// How the pixel loops see a particle.
enum Seen {
    Shown(Splat),
    Hidden,
    Invalid,
}

impl Camera {
    fn check(&self, scene: &Scene<'_>) -> Result<()> {
        let n = scene.position.len();
        ensure_argument!(scene.h.len() == n, "h", "has {} entries but pos has {n}", scene.h.len());
        let weights = scene.weight.len();
        ensure_argument!(weights == n, "weight", "has {weights} entries but pos has {n}");
        if let Some(mask) = scene.selected {
            ensure_argument!(
                mask.len() == n,
                "selection",
                "has {} entries but pos has {n}",
                mask.len()
            );
        }
        ensure_argument!(
            self.pixel_au.is_finite() && self.pixel_au > 0.0,
            "pixel_au",
            "{} is not allowed (expected > 0)",
            self.pixel_au
        );
        check_size(self.width, self.height)?;
        Ok(())
    }

    /// Particle k as the deposition sees it: shown, or hidden when not
    /// selected, outside the box's depth or unable to reach the image. For
    /// splatter (`splatter` true) h must be positive, and particles of weight
    /// 0 are hidden too (they would add nothing); pointlike shows them.
    #[inline(always)]
    fn see(&self, scene: &Scene<'_>, k: usize, splatter: bool) -> Seen {
        let (x, h, weight) = (scene.position[k], scene.h[k], scene.weight[k]);
        let valid_h = !splatter || (h.is_finite() && h > 0.0);
        if !(x.iter().all(|c| c.is_finite()) && weight.is_finite() && valid_h) {
            return Seen::Invalid;
        }
        if scene.selected.is_some_and(|mask| !mask[k]) || (splatter && weight == 0.0) {
            return Seen::Hidden;
        }
        if self.local(x, 2).abs() > self.half_depth_au {
            return Seen::Hidden;
        }
        let splat @ [u, v, h, _] = self.project(scene, k);
        let (width, height, reach) = (self.width as f64, self.height as f64, 2.0 * h + 1.0);
        if u + reach >= 0.0 && u - reach <= width && v + reach >= 0.0 && v - reach <= height {
            Seen::Shown(splat)
        } else {
            Seen::Hidden
        }
    }

    /// Coordinate `axis` of the view's frame (right, up, towards the viewer; AU) of point x.
    #[inline(always)]
    fn local(&self, x: [f64; 3], axis: usize) -> f64 {
        let (row, c) = (&self.rotation[axis], self.centre);
        row[0] * (x[0] - c[0]) + row[1] * (x[1] - c[1]) + row[2] * (x[2] - c[2])
    }

    /// Particle k in the image: position and h in pixels, and its weight.
    #[inline(always)]
    fn project(&self, scene: &Scene<'_>, k: usize) -> Splat {
        let (x, per_au) = (scene.position[k], 1.0 / self.pixel_au);
        let u = self.local(x, 0) * per_au + 0.5 * self.width as f64;
        let v = 0.5 * self.height as f64 - self.local(x, 1) * per_au;
        [u, v, scene.h[k] * per_au, scene.weight[k]]
    }

    /// The error for the first invalid particle of `scene`.
    fn invalid(&self, scene: &Scene<'_>, k: usize) -> EngineError {
        let (x, h, weight) = (scene.position[k], scene.h[k], scene.weight[k]);
        let (argument, reason) = if !x.iter().all(|c| c.is_finite()) {
            ("pos", format!("particle {k} is at {x:?} (expected finite)"))
        } else if !weight.is_finite() {
            ("weight", format!("particle {k} has weight {weight} (expected finite)"))
        } else {
            ("h", format!("particle {k} has h = {h} AU (expected > 0)"))
        };
        EngineError::InvalidArgument { argument, reason }
    }

    /// Splatter (see `splatter`) of the particles of `scene` through the camera.
    pub fn splatter(&self, scene: &Scene<'_>) -> Result<Vec<f64>> {
        self.check(scene)?;
        let n = scene.position.len();
        let parts =
            sort_into_bands(n, self.height, |particles, part| self.place(scene, particles, part))
                .map_err(|k| self.invalid(scene, k))?;
        Ok(splatter_bands(parts, self.width, self.height))
    }

    /// Pointlike (see `pointlike`) of the particles of `scene` through the camera.
    pub fn pointlike(&self, scene: &Scene<'_>) -> Result<Vec<f64>> {
        self.check(scene)?;
        let mut image = vec![f64::NAN; self.width * self.height];
        for k in 0..scene.position.len() {
            match self.see(scene, k, false) {
                Seen::Shown([u, v, _, weight]) => {
                    deposit_pointlike(&mut image, self.width, self.height, [u, v, weight])
                }
                Seen::Hidden => {}
                Seen::Invalid => return Err(self.invalid(scene, k)),
            }
        }
        Ok(image)
    }
}

fn check_size(width: usize, height: usize) -> Result<()> {
    ensure_argument!(
        width > 0 && height > 0 && width * height <= 1 << 28,
        "pixels",
        "{width} x {height} is not allowed (expected 1 to 2^28 pixels)"
    );
    Ok(())
}

fn check(p: &Projected<'_>, width: usize, height: usize) -> Result<()> {
    let n = p.u.len();
    for (name, len) in [("v", p.v.len()), ("h", p.h.len()), ("weight", p.weight.len())] {
        ensure_argument!(len == n, name, "has {len} entries but u has {n}");
    }
    check_size(width, height)?;
    for (name, values) in [("u", p.u), ("v", p.v), ("weight", p.weight)] {
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            ensure_argument!(false, name, "particle {i} has a non-finite value {}", values[i]);
        }
    }
    Ok(())
}

/// Rows of the image each thread sums on its own.
const BAND: usize = 64;

/// The particles of one chunk (in order) that touch each band of rows.
struct ChunkBands {
    bands: Vec<Vec<Prepared>>,
    /// The largest |weight| among them (0 without any).
    largest_weight: f64,
}

impl ChunkBands {
    /// No particles yet in any of `bands` bands.
    fn new(bands: usize) -> ChunkBands {
        ChunkBands { bands: spare_bands(bands), largest_weight: 0.0 }
    }

    /// The chunk's particles touching band `band`, in particle order.
    fn band(&self, band: usize) -> &[Prepared] {
        &self.bands[band]
    }

    /// Adds a shown particle, whose rows reach bands `first` to `last`.
    #[inline(always)]
    fn push(&mut self, particle: Prepared, first: usize, last: usize) {
        self.largest_weight = self.largest_weight.max(particle.weight.abs());
        for band in &mut self.bands[first..=last] {
            band.push(particle);
        }
    }

    /// `push` of a particle given as the three words of its layout (see
    /// `bands::Prepared`), of weight `weight`, stored past the cache: the
    /// pixel loops read it only once every chunk is sorted, and each line
    /// read first for ownership would only cost memory bandwidth.
    ///
    /// # Safety
    /// The words must hold a `Prepared`, in its layout; the caller fences
    /// these stores (`_mm_sfence`) before other threads read the bands.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn push_words(
        &mut self,
        words: [std::arch::x86_64::__m128i; 3],
        weight: f64,
        first: usize,
        last: usize,
    ) {
        use std::arch::x86_64::_mm_stream_si128;
        self.largest_weight = self.largest_weight.max(weight.abs());
        for band in &mut self.bands[first..=last] {
            band.reserve(1);
            // SAFETY: `reserve` left room for one more; `Prepared`'s
            // alignment of 16 aligns every slot for the stores.
            unsafe {
                let slot = band.as_mut_ptr().add(band.len()).cast::<std::arch::x86_64::__m128i>();
                for (k, word) in words.into_iter().enumerate() {
                    _mm_stream_si128(slot.add(k), word);
                }
                band.set_len(band.len() + 1);
            }
        }
    }
}

/// The sorted particles' memory, kept from one image to the next: a view
/// drawn again and again (the viewer, a movie) then reuses it rather than
/// taking fresh pages from the system, which costs about a tenth of a
/// 500² image of 1e6 particles. At most `SPARE_BYTES` are kept, so that one
/// image of a huge snapshot does not hold its memory afterwards.
static SPARE_BANDS: Mutex<Vec<Vec<Prepared>>> = Mutex::new(Vec::new());

/// Most memory kept in `SPARE_BANDS`: the sorted particles of a few million.
const SPARE_BYTES: usize = 128 << 20;

/// `count` empty vectors, with the capacities of those kept from an earlier image if any.
fn spare_bands(count: usize) -> Vec<Vec<Prepared>> {
    let mut spare = SPARE_BANDS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    (0..count)
        .map(|_| {
            let mut band = spare.pop().unwrap_or_default();
            band.clear();
            band
        })
        .collect()
}

/// For each chunk of particles (in order), its particles sorted by band of
/// rows: each band then reads its particles from contiguous memory, in
/// particle order. `place(particles, part)` adds the shown particles of a
/// range to the bands they reach, in order (see `place_seen`); the first
/// invalid one is returned as Err.
fn sort_into_bands(
    n: usize,
    height: usize,
    place: impl Fn(Range<usize>, &mut ChunkBands) -> std::result::Result<(), usize> + Sync,
) -> std::result::Result<Vec<ChunkBands>, usize> {
    let bands = height.div_ceil(BAND);
    let parts: Vec<_> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|chunk| {
            let mut part = ChunkBands::new(bands);
            place(chunk * CHUNK..((chunk + 1) * CHUNK).min(n), &mut part)?;
            Ok(part)
        })
        .collect();
    parts.into_iter().collect()
}

/// Places the particles of a range as `see(k)` shows them in an image
/// `width` × `height` (see `place`).
fn place_seen(
    see: impl Fn(usize) -> Seen,
    particles: Range<usize>,
    (width, height): (usize, usize),
    part: &mut ChunkBands,
) -> std::result::Result<(), usize> {
    let per_q2 = ProjectedKernel::get().per_q2;
    for k in particles {
        match see(k) {
            Seen::Shown(splat) => place(splat, per_q2, (width, height), part),
            Seen::Hidden => {}
            Seen::Invalid => return Err(k),
        }
    }
    Ok(())
}

/// Adds a shown particle, prepared, to the bands its rows reach (a
/// particle without pixel centres in reach still fills its own pixel; one
/// whose rows miss the image is left out).
#[inline(always)]
fn place(splat: Splat, per_q2: f64, (width, height): (usize, usize), part: &mut ChunkBands) {
    if let Some((j0, j1)) = rows_touched(splat[1], (2.0 * splat[2]).max(0.5), height) {
        if let Some(particle) = prepare(splat, per_q2, width, height) {
            part.push(particle, j0 / BAND, j1 / BAND);
        }
    }
}

/// The rows of an image `height` tall with pixel centres within `reach` of
/// `v`, or None. (Rounding of values in [0, height) by conversion: f64::floor
/// and ceil are calls into libm on x86-64 processors without SSE4.1.)
#[inline]
fn rows_touched(v: f64, reach: f64, height: usize) -> Option<(usize, usize)> {
    let (low, high) = ((v - reach - 0.5).max(0.0), (v + reach - 0.5).min(height as f64 - 1.0));
    if !(high >= 0.0 && low <= high) {
        return None;
    }
    let (below, last) = (low as i32, high as i32);
    let first = below + i32::from(f64::from(below) < low);
    (first <= last).then_some((first as usize, last as usize))
}

/// A power of two within a factor of 2 of 1/x (1 for x = 0 or not finite):
/// multiplying by it changes no bits but the exponent.
fn power_of_two_near_inverse(x: f64) -> f64 {
    if x > 0.0 && x.is_finite() {
        2f64.powi(-(x.log2().floor() as i32).clamp(-1000, 1000))
    } else {
        1.0
    }
}

/// The image of the particles sorted into bands, each band summed by one
/// thread in particle order: the same bits for any number of threads.
fn splatter_bands(parts: Vec<ChunkBands>, width: usize, height: usize) -> Vec<f64> {
    let table = ProjectedKernel::get();
    let largest_weight = parts.iter().map(|part| part.largest_weight).fold(0.0, f64::max);
    let weight_scale = power_of_two_near_inverse(largest_weight);
    // A power of two too: multiplying by it is dividing by the scale.
    let unscale = 1.0 / weight_scale;
    let mut image = vec![0.0; width * height];
    let bands: Vec<Mutex<&mut [f64]>> = image.chunks_mut(BAND * width).map(Mutex::new).collect();
    // The bands with the most particles first, each taken by the next free
    // thread: a disk's central bands hold most of its particles, and a
    // fixed split of the bands between threads leaves one waiting.
    let mut order: Vec<usize> = (0..bands.len()).collect();
    order.sort_by_key(|&band| {
        Reverse(parts.iter().map(|part| part.band(band).len()).sum::<usize>())
    });
    let next = AtomicUsize::new(0);
    (0..rayon::current_num_threads()).into_par_iter().for_each(|_| {
        while let Some(&band) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
            let mut pixels = bands[band].lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            let first_row = (band * BAND) as i64;
            let last_row = first_row + (pixels.len() / width) as i64;
            let mut rows = vec![0.0; pixels.len()];
            let mut band = Band { rows: &mut rows, width, first_row, last_row, weight_scale };
            band.add_particles(table, &parts);
            for (pixel, sum) in pixels.iter_mut().zip(rows) {
                *pixel = f64::from(sum) * unscale;
            }
        }
    });
    drop(bands);
    let kept: usize = parts.iter().flat_map(|part| &part.bands).map(Vec::capacity).sum();
    if let Ok(mut spare) = SPARE_BANDS.lock() {
        spare.clear();
        if kept * std::mem::size_of::<Prepared>() <= SPARE_BYTES {
            spare.extend(parts.into_iter().flat_map(|part| part.bands));
        }
    }
    image
}

/// Splatter: the image (height × width, row-major, top row first) of
/// Σ_particles weight × (normalised projected kernel) per pixel; each
/// particle's `weight` is spread over the grid so that its sum over the
/// (unbounded) grid is the weight (to single-precision rounding, or to
/// 1.8e-4 for particles of h ≥ 2 pixels), and only the part falling outside the
/// image is lost.
/// Particles whose 2h circle holds no pixel centre put their whole weight
/// into the pixel that contains them.
pub fn splatter(p: &Projected<'_>, width: usize, height: usize) -> Result<Vec<f64>> {
    check(p, width, height)?;
    if let Some(i) = p.h.iter().position(|h| !(h.is_finite() && *h > 0.0)) {
        ensure_argument!(false, "h", "particle {i} has h = {} (expected > 0)", p.h[i]);
    }
    let see = |k: usize| match p.weight[k] {
        0.0 => Seen::Hidden,
        weight => Seen::Shown([p.u[k], p.v[k], p.h[k], weight]),
    };
    let parts = sort_into_bands(p.u.len(), height, |particles, part| {
        place_seen(see, particles, (width, height), part)
    })
    .expect("check has validated every particle");
    Ok(splatter_bands(parts, width, height))
}

/// Pointlike: each particle's `weight` into the pixel containing it; the
/// largest value wins; pixels without particles are NaN.
pub fn pointlike(p: &Projected<'_>, width: usize, height: usize) -> Result<Vec<f64>> {
    check(p, width, height)?;
    let mut image = vec![f64::NAN; width * height];
    for k in 0..p.u.len() {
        deposit_pointlike(&mut image, width, height, [p.u[k], p.v[k], p.weight[k]]);
    }
    Ok(image)
}

/// The pointlike rule for one particle at (u, v) of weight w.
#[inline]
fn deposit_pointlike(image: &mut [f64], width: usize, height: usize, [u, v, weight]: [f64; 3]) {
    let (i, j) = (u.floor(), v.floor());
    if i >= 0.0 && j >= 0.0 && (i as usize) < width && (j as usize) < height {
        let pixel = &mut image[j as usize * width + i as usize];
        if pixel.is_nan() || weight > *pixel {
            *pixel = weight;
        }
    }
}

/// Reproducible numbers uniform in [0, 1) for the tests (xorshift64).
#[cfg(test)]
fn uniform_numbers(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::sph_kernel;

    #[test]
    fn weights_of_any_size_are_summed_alike() {
        // Single-precision bands would overflow at 1e39 and lose 1e-40 without the weight scale;
        // the images agree to single precision.
        let (u, v, h) = ([10.3, 11.0, 30.7], [12.2, 20.5, 8.9], [0.4, 2.0, 6.0]);
        let image = |scale: f64| {
            let weight = [1.0 * scale, 2.5 * scale, 0.7 * scale];
            let particles = Projected { u: &u, v: &v, h: &h, weight: &weight };
            splatter(&particles, 40, 30).unwrap()
        };
        let unit = image(1.0);
        for scale in [1e39, 1e-40, 1e300] {
            let scaled = image(scale);
            for (a, b) in unit.iter().zip(&scaled) {
                assert!((a * scale - b).abs() <= 1e-6 * b.abs(), "scale {scale}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn each_particle_deposits_its_weight() {
        // Normalised by the sum of its values below h = 2 pixels (single
        // precision), by the kernel's integral from there (the midpoint rule).
        let mut uniform = uniform_numbers(0x5851_f42d_4c95_7f2d);
        for step in 0..=80 {
            let h = 0.1 * 1.05f64.powi(step);
            let bound = if h < 2.0 { 1e-6 } else { 1.8e-4 };
            for _ in 0..20 {
                let (u, v) = ([50.0 + uniform()], [40.0 + uniform()]);
                let particle = Projected { u: &u, v: &v, h: &[h], weight: &[1.0] };
                let total: f64 = splatter(&particle, 100, 80).unwrap().iter().sum();
                assert!((total - 1.0).abs() < bound, "h = {h} at ({}, {}): {total}", u[0], v[0]);
            }
        }
    }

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
