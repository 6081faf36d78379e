//! The integrator's particle store: one structure of arrays per family, in
//! storage order (the gas in the order of its latest tree), ids alongside.

use rayon::prelude::*;

use crate::ensure_argument;
use crate::error::Result;
use crate::slots::{for_each_active2, ActiveSlots};

/// Entry k of the result is `values[order[k]]` (a gather, on all threads).
fn reordered<T: Copy + Send + Sync>(values: &[T], order: &[u32]) -> Vec<T> {
    order.par_iter().map(|&i| values[i as usize]).collect()
}

/// Kinematics of one family: the same arrays for gas and for the bodies
/// (star and planets). Code units: AU, Msun, AU per code time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Motion {
    pub id: Vec<i64>,
    pub mass: Vec<f64>,
    pub softening: Vec<f64>,
    /// Position at `reference_time` (at a synchronisation, the position).
    pub position: Vec<[f64; 3]>,
    /// Velocity: between kicks the drift velocity, at a synchronisation v(t).
    pub velocity: Vec<[f64; 3]>,
    /// Acceleration and potential of the latest force evaluation.
    pub acceleration: Vec<[f64; 3]>,
    pub potential: Vec<f64>,
    pub rung: Vec<u8>,
    /// Within a base step: time of `position`, and start of the current step
    /// (code units since the base step began).
    pub reference_time: Vec<f64>,
    pub kick_time: Vec<f64>,
}

impl Motion {
    /// A family at rest in the integrator's sense: no force evaluated yet.
    pub fn new(
        id: Vec<i64>,
        mass: Vec<f64>,
        softening: Vec<f64>,
        position: Vec<[f64; 3]>,
        velocity: Vec<[f64; 3]>,
    ) -> Motion {
        let n = id.len();
        Motion {
            id,
            mass,
            softening,
            position,
            velocity,
            acceleration: vec![[0.0; 3]; n],
            potential: vec![0.0; n],
            rung: vec![0; n],
            reference_time: vec![0.0; n],
            kick_time: vec![0.0; n],
        }
    }

    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Checks lengths and values; `family` names the family in messages.
    pub fn check(&self, family: &'static str) -> Result<()> {
        let n = self.id.len();
        for (name, len) in [
            ("mass", self.mass.len()),
            ("softening", self.softening.len()),
            ("pos", self.position.len()),
            ("vel", self.velocity.len()),
            ("acc", self.acceleration.len()),
            ("potential", self.potential.len()),
            ("rung", self.rung.len()),
        ] {
            ensure_argument!(len == n, family, "{name} has {len} entries but id has {n}");
        }
        if let Some(i) = self.mass.iter().position(|m| !(m.is_finite() && *m > 0.0)) {
            ensure_argument!(
                false,
                family,
                "particle {} has mass {} (expected > 0)",
                self.id[i],
                self.mass[i]
            );
        }
        if let Some(i) = self.softening.iter().position(|e| !(e.is_finite() && *e > 0.0)) {
            ensure_argument!(
                false,
                family,
                "particle {} has softening {} (expected > 0)",
                self.id[i],
                self.softening[i]
            );
        }
        for (name, rows) in
            [("pos", &self.position), ("vel", &self.velocity), ("acc", &self.acceleration)]
        {
            if let Some(i) = rows.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
                ensure_argument!(
                    false,
                    family,
                    "particle {} has a non-finite {name} {:?}",
                    self.id[i],
                    rows[i]
                );
            }
        }
        Ok(())
    }

    /// Position at `time` (code units since the base step began).
    #[inline]
    pub fn position_at(&self, i: usize, time: f64) -> [f64; 3] {
        drifted(self.position[i], self.velocity[i], time - self.reference_time[i])
    }

    /// Moves every particle to its position at `time`, its new reference time.
    pub fn move_to_reference(&mut self, time: f64) {
        let velocity = &self.velocity;
        (&mut self.position, &mut self.reference_time).into_par_iter().zip(velocity).for_each(
            |((x, reference), &v)| {
                *x = drifted(*x, v, time - *reference);
                *reference = time;
            },
        );
    }

    /// Moves the particles in `slots` (strictly rising) to their positions at
    /// `time`, their new reference time.
    pub fn move_to_reference_in(&mut self, slots: &ActiveSlots, time: f64) {
        let velocity = &self.velocity;
        for_each_active2(&mut self.position, &mut self.reference_time, slots, |k, x, reference| {
            *x = drifted(*x, velocity[slots[k] as usize], time - *reference);
            *reference = time;
        });
    }

    /// Reorders every array: entry k becomes the old entry `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        fn take<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32]) {
            *v = reordered(v, order);
        }
        take(&mut self.id, order);
        take(&mut self.mass, order);
        take(&mut self.softening, order);
        take(&mut self.position, order);
        take(&mut self.velocity, order);
        take(&mut self.acceleration, order);
        take(&mut self.potential, order);
        take(&mut self.rung, order);
        take(&mut self.reference_time, order);
        take(&mut self.kick_time, order);
    }
}

/// What only gas carries (SPEC §2), per particle in storage order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GasFields {
    /// T (K) for isothermal equations of state, u (code units) for adiabatic ones.
    pub thermal: Vec<f64>,
    pub h: Vec<f64>,
    pub rho: Vec<f64>,
    pub pressure: Vec<f64>,
    pub sound_speed: Vec<f64>,
    /// Temperature (K).
    pub temperature: Vec<f64>,
    pub du_dt: Vec<f64>,
    pub div_v: Vec<f64>,
    pub curl_v: Vec<f64>,
    pub balsara: Vec<f64>,
    pub mu_max: Vec<f64>,
}

impl GasFields {
    /// Fields of `n` particles with the given thermal variable and nothing evaluated yet.
    pub fn new(thermal: Vec<f64>) -> GasFields {
        let n = thermal.len();
        GasFields {
            thermal,
            h: vec![0.0; n],
            rho: vec![0.0; n],
            pressure: vec![0.0; n],
            sound_speed: vec![0.0; n],
            temperature: vec![0.0; n],
            du_dt: vec![0.0; n],
            div_v: vec![0.0; n],
            curl_v: vec![0.0; n],
            balsara: vec![1.0; n],
            mu_max: vec![0.0; n],
        }
    }

    /// Every array, by name, for checks and checkpoints.
    pub fn columns_mut(&mut self) -> [(&'static str, &mut Vec<f64>); 11] {
        [
            ("thermal", &mut self.thermal),
            ("h", &mut self.h),
            ("rho", &mut self.rho),
            ("pressure", &mut self.pressure),
            ("sound_speed", &mut self.sound_speed),
            ("temperature", &mut self.temperature),
            ("du_dt", &mut self.du_dt),
            ("div_v", &mut self.div_v),
            ("curl_v", &mut self.curl_v),
            ("balsara", &mut self.balsara),
            ("mu_max", &mut self.mu_max),
        ]
    }

    /// Reorders every array like `Motion::permute`.
    pub fn permute(&mut self, order: &[u32]) {
        for (_, column) in self.columns_mut() {
            *column = reordered(column, order);
        }
    }
}

/// A body held on a circular orbit about the star (SPEC §8.11): it feels no
/// force, and at every time its position and velocity relative to the
/// star's are those of this orbit, in the plane z = z_* through the star.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircularOrbit {
    /// Radius a (AU).
    pub radius: f64,
    /// Angular speed Ω = ±sqrt(G (M_* + M_p)/a³) (radians per code time;
    /// positive for motion counter-clockwise about +z).
    pub angular_speed: f64,
    /// Azimuth about the star (radians) at the simulated time `epoch` (code units).
    pub phase: f64,
    pub epoch: f64,
}

impl CircularOrbit {
    /// The orbit through `relative` (position relative to the star, AU) in
    /// the sense of `relative_velocity`, for the masses of star and body.
    /// Errors name the body (`id`) and what is not a circular orbit in the plane.
    pub fn through(
        id: i64,
        relative: [f64; 3],
        relative_velocity: [f64; 3],
        star_mass: f64,
        body_mass: f64,
        epoch: f64,
    ) -> Result<CircularOrbit> {
        let radius = relative[0].hypot(relative[1]);
        ensure_argument!(
            radius.is_finite() && radius > 0.0,
            "fixed_orbit",
            "body {id} is {radius} AU from the star in its plane (expected > 0)"
        );
        let in_plane = relative[2].abs() <= 1e-9 * radius;
        ensure_argument!(
            in_plane,
            "fixed_orbit",
            "body {id} is {} AU above the star's plane (expected 0: a fixed orbit is circular \
             in the plane z = z_star)",
            relative[2]
        );
        let spin = relative[0] * relative_velocity[1] - relative[1] * relative_velocity[0];
        ensure_argument!(
            spin.is_finite() && spin != 0.0,
            "fixed_orbit",
            "body {id} has no angular momentum about the star (expected a sense of rotation)"
        );
        let speed = ((star_mass + body_mass) / (radius * radius * radius)).sqrt();
        Ok(CircularOrbit {
            radius,
            angular_speed: if spin > 0.0 { speed } else { -speed },
            phase: relative[1].atan2(relative[0]),
            epoch,
        })
    }

    /// Checks a stored orbit (from a checkpoint); `id` names the body.
    pub fn check(&self, id: i64) -> Result<()> {
        let values = [self.radius, self.angular_speed, self.phase, self.epoch];
        ensure_argument!(
            values.iter().all(|v| v.is_finite()) && self.radius > 0.0 && self.angular_speed != 0.0,
            "fixed_orbit",
            "body {id} has orbit radius {}, angular speed {}, phase {}, epoch {} (expected \
             finite, radius > 0, angular speed != 0)",
            self.radius,
            self.angular_speed,
            self.phase,
            self.epoch
        );
        Ok(())
    }

    /// Position and velocity relative to the star at simulated time `time` (code units).
    #[inline]
    pub fn relative_state(&self, time: f64) -> ([f64; 3], [f64; 3]) {
        let (sin, cos) = (self.phase + self.angular_speed * (time - self.epoch)).sin_cos();
        let (a, speed) = (self.radius, self.radius * self.angular_speed);
        ([a * cos, a * sin, 0.0], [-speed * sin, speed * cos, 0.0])
    }
}

/// The position `x` drifted for `dt` at velocity `v`.
#[inline]
fn drifted(x: [f64; 3], v: [f64; 3], dt: f64) -> [f64; 3] {
    [x[0] + v[0] * dt, x[1] + v[1] * dt, x[2] + v[2] * dt]
}
