//! Tree topology: recursive midpoint splits of the longest side.

use super::Node;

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
    let mut topology = Topology {
        nodes: Vec::with_capacity(2 * n / bucket_size + 1),
        order: (0..n as u32).collect(),
    };
    split(&mut topology, position, 0, n, bucket_size, 0);
    topology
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

/// Creates the node for slots `start..end` and its subtree; returns its index.
fn split(
    topology: &mut Topology,
    position: &[[f64; 3]],
    start: usize,
    end: usize,
    bucket_size: usize,
    depth: usize,
) -> u32 {
    let id = topology.nodes.len();
    topology.nodes.push(Node { start: start as u32, end: end as u32, ..Node::default() });
    if end - start <= bucket_size {
        return id as u32;
    }
    let slots = &mut topology.order[start..end];
    let (lo, hi) = bounds(position, slots);
    let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = (0..3).fold(0, |best, a| if extent[a] > extent[best] { a } else { best });
    if extent[axis] == 0.0 {
        // All particles coincide: nothing can separate them.
        return id as u32;
    }
    let mid = 0.5 * (lo[axis] + hi[axis]);
    let mut left_count = partition(slots, |i| position[i as usize][axis] < mid);
    if left_count == 0 || left_count == slots.len() || depth >= MAX_MIDPOINT_DEPTH {
        left_count = slots.len() / 2;
        slots.select_nth_unstable_by(left_count, |&a, &b| {
            position[a as usize][axis].total_cmp(&position[b as usize][axis]).then(a.cmp(&b))
        });
    }
    let left = split(topology, position, start, start + left_count, bucket_size, depth + 1);
    let right = split(topology, position, start + left_count, end, bucket_size, depth + 1);
    topology.nodes[id].left = left;
    topology.nodes[id].right = right;
    id as u32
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
