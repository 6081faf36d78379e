//! Times tree construction and the walk on the test disk: `cargo run --release --example profile_gravity N`.
#[path = "../tests/common/mod.rs"]
mod common;

use engine::gravity::tree_field_by_slot;
use engine::particles::PointMasses;
use engine::tree::{Tree, DEFAULT_BUCKET_SIZE};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let d = common::disk(n, 1);
    let particles = PointMasses::new(&d.position, &d.mass, &d.softening).unwrap();
    let start = std::time::Instant::now();
    let tree = Tree::build(particles, DEFAULT_BUCKET_SIZE);
    println!("N = {n}: build {:?} ({} nodes)", start.elapsed(), tree.nodes.len());
    let start = std::time::Instant::now();
    let field = tree_field_by_slot(&tree, 0.7);
    println!("N = {n}: walk {:?} ({} particles)", start.elapsed(), field.len());
}
