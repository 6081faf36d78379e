//! Per-node mass distribution: boxes, centres of mass, moments, bounds.
//! Leaves are computed from their particles, inner nodes from their
//! children, the two halves of large subtrees in parallel.

use rayon::prelude::*;

use super::{Node, Tree, PARALLEL_MIN_PARTICLES};
use crate::multipole::{moments_add_particle, moments_add_shifted, Moments, N_MOMENTS};

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Distance from `point` to the farthest corner of the box `lo..hi`.
fn farthest_corner(point: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let mut sum = 0.0;
    for a in 0..3 {
        let d = (point[a] - lo[a]).abs().max((hi[a] - point[a]).abs());
        sum += d * d;
    }
    sum.sqrt()
}

fn centre_of_mass(weighted: [f64; 3], mass: f64, lo: [f64; 3], hi: [f64; 3]) -> [f64; 3] {
    if mass > 0.0 {
        [weighted[0] / mass, weighted[1] / mass, weighted[2] / mass]
    } else {
        // Massless cell: any point inside works; the box centre is deterministic.
        [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])]
    }
}

fn leaf_properties(tree: &Tree, node: &Node) -> (Node, Moments) {
    let slots = node.start as usize..node.end as usize;
    let mut out = node.clone();
    out.lo = [f64::INFINITY; 3];
    out.hi = [f64::NEG_INFINITY; 3];
    let mut weighted = [0.0; 3];
    out.mass = 0.0;
    out.softening_max = 0.0;
    for s in slots.clone() {
        let x = tree.position[s];
        let m = tree.mass[s];
        for a in 0..3 {
            out.lo[a] = out.lo[a].min(x[a]);
            out.hi[a] = out.hi[a].max(x[a]);
            weighted[a] += m * x[a];
        }
        out.mass += m;
        out.softening_max = out.softening_max.max(tree.softening[s]);
    }
    out.com = centre_of_mass(weighted, out.mass, out.lo, out.hi);
    let mut moments = [0.0; N_MOMENTS];
    out.b_max = 0.0;
    out.radius = 0.0;
    let centre = out.centre();
    for s in slots {
        moments_add_particle(&mut moments, out.com, tree.position[s], tree.mass[s]);
        out.b_max = out.b_max.max(distance(out.com, tree.position[s]));
        out.radius = out.radius.max(distance(centre, tree.position[s]));
    }
    (out, moments)
}

pub(super) fn compute(tree: &mut Tree) {
    let mut nodes = std::mem::take(&mut tree.nodes);
    let mut moments = vec![[0.0; N_MOMENTS]; nodes.len()];
    if !nodes.is_empty() {
        subtree_properties(tree, &mut nodes, &mut moments, 0);
    }
    tree.nodes = nodes;
    tree.moments_single = moments.par_iter().map(|m| m.map(|x| x as f32)).collect();
    tree.moments = moments;
}

/// The properties of the subtree rooted at `nodes[0]` (node id `root_id`):
/// in preorder a subtree's nodes are contiguous, its left subtree first, so
/// the two halves are disjoint slices and can be filled side by side.
fn subtree_properties(tree: &Tree, nodes: &mut [Node], moments: &mut [Moments], root_id: usize) {
    if nodes[0].is_leaf() {
        (nodes[0], moments[0]) = leaf_properties(tree, &nodes[0]);
        return;
    }
    let right = nodes[0].right as usize - root_id;
    let parallel = nodes[0].count() >= PARALLEL_MIN_PARTICLES;
    let (root, children) = nodes.split_at_mut(1);
    let (root_moments, child_moments) = moments.split_at_mut(1);
    let (left_nodes, right_nodes) = children.split_at_mut(right - 1);
    let (left_moments, right_moments) = child_moments.split_at_mut(right - 1);
    if parallel {
        rayon::join(
            || subtree_properties(tree, left_nodes, left_moments, root_id + 1),
            || subtree_properties(tree, right_nodes, right_moments, root_id + right),
        );
    } else {
        subtree_properties(tree, left_nodes, left_moments, root_id + 1);
        subtree_properties(tree, right_nodes, right_moments, root_id + right);
    }
    let children = [(&left_nodes[0], &left_moments[0]), (&right_nodes[0], &right_moments[0])];
    (root[0], root_moments[0]) = inner_properties(&root[0], children);
}

/// A node's properties from its two children's (node and moments).
fn inner_properties(node: &Node, children: [(&Node, &Moments); 2]) -> (Node, Moments) {
    let [(left, left_moments), (right, right_moments)] = children;
    let mut node = node.clone();
    for a in 0..3 {
        node.lo[a] = left.lo[a].min(right.lo[a]);
        node.hi[a] = left.hi[a].max(right.hi[a]);
    }
    node.mass = left.mass + right.mass;
    let weighted = [
        left.mass * left.com[0] + right.mass * right.com[0],
        left.mass * left.com[1] + right.mass * right.com[1],
        left.mass * left.com[2] + right.mass * right.com[2],
    ];
    node.com = centre_of_mass(weighted, node.mass, node.lo, node.hi);
    node.softening_max = left.softening_max.max(right.softening_max);
    let through_children = (distance(node.com, left.com) + left.b_max)
        .max(distance(node.com, right.com) + right.b_max);
    node.b_max = through_children.min(farthest_corner(node.com, node.lo, node.hi));
    let centre = node.centre();
    let radius_through_children = (distance(centre, left.centre()) + left.radius)
        .max(distance(centre, right.centre()) + right.radius);
    node.radius = radius_through_children.min(farthest_corner(centre, node.lo, node.hi));
    let mut moments = [0.0; N_MOMENTS];
    moments_add_shifted(&mut moments, node.com, left.com, left_moments);
    moments_add_shifted(&mut moments, node.com, right.com, right_moments);
    (node, moments)
}
