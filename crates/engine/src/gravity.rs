//! Self-gravity (SPEC §3): the tree walk and direct summation, the reference.
//!
//! Pairs are softened with the spline kernel and the mutual softening
//! ε_ab = (ε_a + ε_b)/2. The walk runs once per target group (the largest
//! node of at most `TARGET_GROUP_SIZE` particles), called a bucket below. A
//! cell at distance d (centre of mass to the bucket's centre z) acts on the
//! whole bucket through one local expansion about z (see `multipole`) when
//!
//!   B_cell + ρ_bucket < sin(θ/2) d,
//!
//! with B_cell the cell's extent about its centre of mass and ρ_bucket the
//! bucket's about z: the cone from z that holds the cell and the bucket's
//! spread has a full opening angle below θ (radians). This is stricter than
//! Gasoline's r_open = (2/√3) B_max/θ at the same θ (so the accuracy at
//! θ = 0.7 is that of a much smaller θ there). It applies when every pair
//! the cell stands for lies beyond the
//! softening reach 2ε_ab (so the Newtonian expansion is exact in form), and
//! when it holds at least `MIN_CELL_PARTICLES`; otherwise it is opened, and
//! leaves reached that way are summed pair by pair.
//!
//! Every target's sum is gathered by one thread in a fixed order, so results
//! do not depend on the number of threads.

use rayon::prelude::*;

use crate::ensure_argument;
use crate::error::Result;
use crate::kernel::softened_pair;
use crate::multipole::{local_add_cell, local_field, Local, N_MOMENTS};
use crate::particles::PointMasses;
use crate::tree::{Node, Tree, DEFAULT_BUCKET_SIZE};

/// Cells with fewer particles are always summed particle by particle.
pub const MIN_CELL_PARTICLES: usize = 4;

/// Particles per target group of the walk: one walk and one local expansion
/// serve a whole group. On the 1e5-particle standard disk the walk took
/// 1.64 s, 1.11 s, 0.93 s for groups of 8, 16, 32 (2 threads); 32 loses the
/// θ = 0.7 accuracy target in its 99th percentile (1.2e-3), 16 keeps it.
pub const TARGET_GROUP_SIZE: usize = 16;

/// Default opening angle θ.
pub const DEFAULT_THETA: f64 = 0.7;

/// Accelerations (AU per code time², G = 1) and potentials (per unit mass) of each particle.
#[derive(Clone, Debug, PartialEq)]
pub struct GravityField {
    pub acceleration: Vec<[f64; 3]>,
    pub potential: Vec<f64>,
}

/// Checks an opening angle.
pub fn check_theta(theta: f64) -> Result<()> {
    ensure_argument!(
        theta.is_finite() && theta > 0.0,
        "theta",
        "opening angle {theta} is not allowed (expected a finite value > 0)"
    );
    Ok(())
}

/// A target bucket: its centre z, its extent ρ about z and its largest softening.
struct Bucket {
    centre: [f64; 3],
    radius: f64,
    softening_max: f64,
}

impl Bucket {
    fn of(tree: &Tree, leaf: &Node) -> Bucket {
        let centre = [
            0.5 * (leaf.lo[0] + leaf.hi[0]),
            0.5 * (leaf.lo[1] + leaf.hi[1]),
            0.5 * (leaf.lo[2] + leaf.hi[2]),
        ];
        let radius = tree.position[leaf.start as usize..leaf.end as usize]
            .iter()
            .map(|x| distance(*x, centre))
            .fold(0.0, f64::max);
        Bucket { centre, radius, softening_max: leaf.softening_max }
    }
}

#[inline]
fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// What one target bucket feels: the far field as a local expansion about
/// its centre, and the slot ranges it sums pair by pair.
struct Interactions {
    local: Local,
    ranges: Vec<(u32, u32)>,
    stack: Vec<u32>,
}

impl Default for Interactions {
    fn default() -> Self {
        Interactions { local: [0.0; N_MOMENTS], ranges: Vec::new(), stack: Vec::new() }
    }
}

fn walk(tree: &Tree, bucket: &Bucket, theta: f64, out: &mut Interactions) {
    out.local = [0.0; N_MOMENTS];
    out.ranges.clear();
    out.stack.clear();
    out.stack.push(0);
    let acceptance = (0.5 * theta).sin();
    while let Some(id) = out.stack.pop() {
        let node = &tree.nodes[id as usize];
        let d = distance(node.com, bucket.centre);
        let extent = node.b_max + bucket.radius;
        let far_enough =
            extent < acceptance * d && d > extent + node.softening_max + bucket.softening_max;
        if far_enough && node.count() >= MIN_CELL_PARTICLES {
            let r = [
                bucket.centre[0] - node.com[0],
                bucket.centre[1] - node.com[1],
                bucket.centre[2] - node.com[2],
            ];
            local_add_cell(&mut out.local, &tree.moments[id as usize], r);
        } else if node.is_leaf() {
            out.ranges.push((node.start, node.end));
        } else {
            // Right first so that the left child is visited first.
            out.stack.push(node.right);
            out.stack.push(node.left);
        }
    }
}

/// Field at slot `s` of the bucket the interactions were gathered for.
#[inline]
fn field_at_slot(tree: &Tree, s: usize, bucket: &Bucket, found: &Interactions) -> ([f64; 3], f64) {
    let x = tree.position[s];
    let offset = [x[0] - bucket.centre[0], x[1] - bucket.centre[1], x[2] - bucket.centre[2]];
    let (mut acc, mut potential) = local_field(&found.local, offset);
    let eps_s = tree.softening[s];
    for &(start, end) in &found.ranges {
        for j in start as usize..end as usize {
            if j == s {
                continue;
            }
            let y = tree.position[j];
            let d = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let (k, phi) = softened_pair(r2, 0.5 * (eps_s + tree.softening[j]));
            let m = tree.mass[j];
            acc[0] -= m * k * d[0];
            acc[1] -= m * k * d[1];
            acc[2] -= m * k * d[2];
            potential += m * phi;
        }
    }
    (acc, potential)
}

/// The largest nodes of at most `group_size` particles (or leaves), in slot order.
pub fn target_groups(tree: &Tree, group_size: usize) -> Vec<u32> {
    let mut groups = Vec::new();
    let mut stack = vec![0u32];
    while let Some(id) = stack.pop() {
        let node = &tree.nodes[id as usize];
        if node.is_leaf() || node.count() <= group_size {
            groups.push(id);
        } else {
            stack.push(node.right);
            stack.push(node.left);
        }
    }
    groups
}

/// Gravity of every particle of the tree from all the others, in tree-slot order.
pub fn tree_field_by_slot(tree: &Tree, theta: f64) -> Vec<([f64; 3], f64)> {
    target_groups(tree, TARGET_GROUP_SIZE)
        .par_iter()
        .map_init(Interactions::default, |found, &leaf| {
            let leaf = &tree.nodes[leaf as usize];
            let bucket = Bucket::of(tree, leaf);
            walk(tree, &bucket, theta, found);
            (leaf.start as usize..leaf.end as usize)
                .map(|s| field_at_slot(tree, s, &bucket, found))
                .collect::<Vec<_>>()
        })
        .flatten_iter()
        .collect()
}

/// Gravity of every particle from all the others by the tree, in the caller's order.
pub fn tree_field(particles: PointMasses<'_>, theta: f64) -> Result<GravityField> {
    check_theta(theta)?;
    let tree = Tree::build(particles, DEFAULT_BUCKET_SIZE);
    let by_slot = tree_field_by_slot(&tree, theta);
    let mut field = GravityField {
        acceleration: vec![[0.0; 3]; particles.len()],
        potential: vec![0.0; particles.len()],
    };
    for (&i, (a, p)) in tree.order.iter().zip(by_slot) {
        field.acceleration[i as usize] = a;
        field.potential[i as usize] = p;
    }
    Ok(field)
}

/// Gravity of every particle from all the others by summation over all pairs.
pub fn direct_field(particles: PointMasses<'_>) -> GravityField {
    let (pos, mass, eps) = (particles.position, particles.mass, particles.softening);
    let (acceleration, potential) = (0..particles.len())
        .into_par_iter()
        .map(|i| {
            let x = pos[i];
            let mut acc = [0.0f64; 3];
            let mut potential = 0.0;
            for j in 0..pos.len() {
                if j == i {
                    continue;
                }
                let d = [x[0] - pos[j][0], x[1] - pos[j][1], x[2] - pos[j][2]];
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                let (k, phi) = softened_pair(r2, 0.5 * (eps[i] + eps[j]));
                acc[0] -= mass[j] * k * d[0];
                acc[1] -= mass[j] * k * d[1];
                acc[2] -= mass[j] * k * d[2];
                potential += mass[j] * phi;
            }
            (acc, potential)
        })
        .unzip();
    GravityField { acceleration, potential }
}
