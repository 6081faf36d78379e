//! protodisk's engine: everything that touches every particle every step.
//!
//! Code units throughout: length AU, mass Msun, G = 1 (time unit 1 yr/2π).

// Numerical loops index several arrays (components, slots) by one index.
#![allow(clippy::needless_range_loop)]

pub mod eos;
pub mod error;
pub mod gravity;
pub mod integrator;
pub mod kernel;
pub mod multipole;
pub mod neighbours;
pub mod pair_sum;
pub mod particles;
pub mod render;
pub mod simd;
pub mod slots;
pub mod sph;
pub mod test_fixtures;
pub mod timestep;
pub mod tree;

pub use error::{EngineError, Result};
