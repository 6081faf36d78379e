//! Tree topology: recursive midpoint splits of the longest side.

use super::{Node, PARALLEL_MIN_PARTICLES};

/// Beyond this depth cells are split at the median instead of the midpoint,
/// so that pathological clustering cannot make the tree arbitrarily deep.
const MAX_MIDPOINT_DEPTH: usize = 96;

pub(super) struct Topology {
    pub nodes: Vec<Node>,
    pub order: Vec<u32>,
}

/// Builds the node topology and the slot order for the given positions.
pub(super) fn tree_order(position: &[[f64; 3]], bucket_size: usize) -> Topology {
    let n = position.len();
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut nodes = Vec::with_capacity(2 * n / bucket_size + 1);
    subtree(&mut nodes, position, &mut order, 0, bucket_size, 0);
    Topology { nodes, order }
}

fn bounds(position: &[[f64; 3]], slots: &[u32]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in slots {
        let x = position[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(x[a]);
            hi[a] = hi[a].max(x[a]);
        }
    }
    (lo, hi)
}

/// Appends to `nodes`, in preorder, the node for `slots` (the slots from
/// `start` on) and its subtree, and orders `slots` to match; ids are indices
/// into `nodes`. The nodes and the order are the same whatever the threads.
fn subtree(
    nodes: &mut Vec<Node>,
    position: &[[f64; 3]],
    slots: &mut [u32],
    start: usize,
    bucket_size: usize,
    depth: usize,
) {
    let (id, count) = (nodes.len(), slots.len());
    nodes.push(Node { start: start as u32, end: (start + count) as u32, ..Node::default() });
    let Some(left_count) = split(position, slots, bucket_size, depth) else {
        return;
    };
    let (left_slots, right_slots) = slots.split_at_mut(left_count);
    let right_start = start + left_count;
    // Large subtrees build their halves on two threads, into node lists of
    // their own joined in the serial order.
    let right_id = if count >= PARALLEL_MIN_PARTICLES {
        let build = |slots: &mut [u32], start: usize| {
            let mut own = Vec::with_capacity(2 * slots.len() / bucket_size + 1);
            subtree(&mut own, position, slots, start, bucket_size, depth + 1);
            own
        };
        let (left, right) =
            rayon::join(|| build(left_slots, start), || build(right_slots, right_start));
        append_relocated(nodes, left);
        let right_id = nodes.len();
        append_relocated(nodes, right);
        right_id
    } else {
        subtree(nodes, position, left_slots, start, bucket_size, depth + 1);
        let right_id = nodes.len();
        subtree(nodes, position, right_slots, right_start, bucket_size, depth + 1);
        right_id
    };
    nodes[id].left = (id + 1) as u32;
    nodes[id].right = right_id as u32;
}

/// Appends a subtree built with ids from 0, its child ids shifted to match.
fn append_relocated(nodes: &mut Vec<Node>, subtree: Vec<Node>) {
    let offset = nodes.len() as u32;
    nodes.extend(subtree.into_iter().map(|mut node| {
        if !node.is_leaf() {
            node.left += offset;
            node.right += offset;
        }
        node
    }));
}

/// Orders `slots` into the two halves of their cell (the longest side split
/// at its midpoint, or at the median deep down or where the midpoint
/// separates nothing) and returns the size of the first; None for a bucket
/// or for particles that all coincide.
fn split(
    position: &[[f64; 3]],
    slots: &mut [u32],
    bucket_size: usize,
    depth: usize,
) -> Option<usize> {
    if slots.len() <= bucket_size {
        return None;
    }
    let (lo, hi) = bounds(position, slots);
    let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = (0..3).fold(0, |best, a| if extent[a] > extent[best] { a } else { best });
    if extent[axis] == 0.0 {
        // All particles coincide: nothing can separate them.
        return None;
    }
    let mid = 0.5 * (lo[axis] + hi[axis]);
    let mut left_count = partition(slots, |i| position[i as usize][axis] < mid);
    if left_count == 0 || left_count == slots.len() || depth >= MAX_MIDPOINT_DEPTH {
        left_count = slots.len() / 2;
        slots.select_nth_unstable_by(left_count, |&a, &b| {
            position[a as usize][axis].total_cmp(&position[b as usize][axis]).then(a.cmp(&b))
        });
    }
    Some(left_count)
}

/// In-place partition: slots satisfying `goes_left` first; returns their count.
fn partition(slots: &mut [u32], goes_left: impl Fn(u32) -> bool) -> usize {
    let mut next_left = 0;
    for k in 0..slots.len() {
        if goes_left(slots[k]) {
            slots.swap(next_left, k);
            next_left += 1;
        }
    }
    next_left
}
