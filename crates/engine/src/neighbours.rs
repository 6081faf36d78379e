//! Neighbour searches on the shared tree: k nearest neighbours and balls.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::tree::{Node, Tree};

/// Squared distance from `x` to the box of `node` (0 inside).
#[inline]
pub fn box_distance2(x: [f64; 3], node: &Node) -> f64 {
    let mut sum = 0.0;
    for a in 0..3 {
        let d = (node.lo[a] - x[a]).max(x[a] - node.hi[a]).max(0.0);
        sum += d * d;
    }
    sum
}

#[inline]
fn distance2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// A squared distance ordered by `total_cmp`, for the heap.
#[derive(PartialEq)]
struct Candidate(f64);

impl Eq for Candidate {}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// Distance from the particle in `slot` to its `k`-th nearest other particle.
///
/// The particle itself is not counted; `k` must be below the particle count.
pub fn kth_neighbour_distance(tree: &Tree, slot: usize, k: usize) -> f64 {
    let x = tree.position[slot];
    let mut nearest: BinaryHeap<Candidate> = BinaryHeap::with_capacity(k + 1);
    let mut stack = vec![0u32];
    while let Some(id) = stack.pop() {
        let node = &tree.nodes[id as usize];
        if nearest.len() == k
            && box_distance2(x, node) >= nearest.peek().map_or(f64::INFINITY, |c| c.0)
        {
            continue;
        }
        if node.is_leaf() {
            for j in node.start as usize..node.end as usize {
                if j == slot {
                    continue;
                }
                let d2 = distance2(x, tree.position[j]);
                if nearest.len() < k {
                    nearest.push(Candidate(d2));
                } else if d2 < nearest.peek().map_or(f64::INFINITY, |c| c.0) {
                    nearest.pop();
                    nearest.push(Candidate(d2));
                }
            }
        } else {
            // Nearer child last, so that it is searched first.
            let (l, r) = (&tree.nodes[node.left as usize], &tree.nodes[node.right as usize]);
            if box_distance2(x, l) <= box_distance2(x, r) {
                stack.push(node.right);
                stack.push(node.left);
            } else {
                stack.push(node.left);
                stack.push(node.right);
            }
        }
    }
    nearest.peek().map_or(0.0, |c| c.0.sqrt())
}

/// Slots of every particle b with |x_a − x_b| < max(radius_a, radius_b), in slot order.
///
/// `radius_by_slot` gives each particle's own reach, `radius_max` its
/// maximum per node (see `Tree::max_per_node`, in slot terms); the relation
/// is symmetric, so the pair lists of a and b agree.
pub fn mutual_ball(
    tree: &Tree,
    slot: usize,
    radius_by_slot: &[f64],
    radius_max: &[f64],
    out: &mut Vec<u32>,
) {
    out.clear();
    let x = tree.position[slot];
    let own = radius_by_slot[slot];
    let mut stack = vec![0u32];
    while let Some(id) = stack.pop() {
        let node = &tree.nodes[id as usize];
        let reach = own.max(radius_max[id as usize]);
        if box_distance2(x, node) >= reach * reach {
            continue;
        }
        if node.is_leaf() {
            for j in node.start as usize..node.end as usize {
                let r = own.max(radius_by_slot[j]);
                if distance2(x, tree.position[j]) < r * r {
                    out.push(j as u32);
                }
            }
        } else {
            stack.push(node.right);
            stack.push(node.left);
        }
    }
    out.sort_unstable();
}
