//! Which particles are active on a sub-step, marked on the tree so that walks
//! skip every cell without one, at O(active × depth) per sub-step.

use super::Tree;

/// Active slots and the nodes holding them, by generation stamp (never cleared).
#[derive(Clone, Debug)]
pub struct ActiveMarks {
    stamp: u32,
    node: Vec<u32>,
    slot: Vec<u32>,
}

impl ActiveMarks {
    /// No particle active.
    pub fn new(tree: &Tree) -> ActiveMarks {
        ActiveMarks { stamp: 0, node: vec![0; tree.nodes.len()], slot: vec![0; tree.len()] }
    }

    /// Makes exactly `slots` active.
    pub fn mark(&mut self, tree: &Tree, slots: &[u32]) {
        self.stamp += 1;
        for &s in slots {
            self.slot[s as usize] = self.stamp;
            for id in tree.ancestors(s as usize) {
                if self.node[id] == self.stamp {
                    break;
                }
                self.node[id] = self.stamp;
            }
        }
    }

    /// True when node `id` holds an active slot.
    #[inline]
    pub fn node_active(&self, id: usize) -> bool {
        self.node[id] == self.stamp
    }

    /// True when `slot` is active.
    #[inline]
    pub fn slot_active(&self, slot: usize) -> bool {
        self.slot[slot] == self.stamp
    }
}
