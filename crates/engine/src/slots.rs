//! Per-particle updates of a sub-step's active particles, spread over the
//! threads: each active slot is written by one thread, so the results are
//! the same bits whatever the number of threads.
//!
//! The write-backs after each phase (density, forces, kicks, drifts) touch
//! only the active slots; done by one thread, they were the larger part of
//! what kept two threads from twice the speed of one.

use std::marker::PhantomData;

use rayon::prelude::*;

/// Fewest active particles handed to one thread at a time: below, the
/// update is too short to pay for the hand-over.
pub const MIN_PARALLEL_SLOTS: usize = 1024;

/// Columns of particle data written at distinct slots from several threads.
struct DistinctSlots<'a, T> {
    start: *mut T,
    len: usize,
    _column: PhantomData<&'a mut [T]>,
}

// SAFETY: `for_each_active2` hands each slot to one closure call only (the
// slots of an `ActiveSlots` are checked to be distinct when it is made), so
// no element is reached from two threads; the column itself is borrowed
// mutably for the whole update.
unsafe impl<T: Send> Sync for DistinctSlots<'_, T> {}

impl<'a, T> DistinctSlots<'a, T> {
    fn new(column: &'a mut [T]) -> Self {
        DistinctSlots { start: column.as_mut_ptr(), len: column.len(), _column: PhantomData }
    }

    /// The element at `slot`.
    ///
    /// # Safety
    /// No other reference to that element may be live (each slot is handed out once).
    #[allow(clippy::mut_from_ref)]
    unsafe fn element(&self, slot: usize) -> &mut T {
        assert!(slot < self.len, "slot {slot} beyond a column of {}", self.len);
        &mut *self.start.add(slot)
    }
}

/// The slots of a sub-step's active particles, rising strictly (so distinct):
/// checked once, when made, for every update that hands them to threads.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ActiveSlots(Vec<u32>);

impl ActiveSlots {
    /// The slots, which must rise strictly.
    pub fn new(slots: Vec<u32>) -> ActiveSlots {
        let rising =
            slots.par_windows(2).with_min_len(MIN_PARALLEL_SLOTS).all(|pair| pair[0] < pair[1]);
        assert!(rising, "active slots must rise strictly");
        ActiveSlots(slots)
    }

    /// Every slot of `count` particles.
    pub fn all(count: usize) -> ActiveSlots {
        let count = u32::try_from(count).expect("at most u32::MAX particles");
        ActiveSlots((0..count).collect())
    }
}

impl std::ops::Deref for ActiveSlots {
    type Target = [u32];

    fn deref(&self) -> &[u32] {
        &self.0
    }
}

/// Calls `update(k, element)` for the k-th of `slots` with that slot's
/// element of `column`, spread over the threads.
pub fn for_each_active<T: Send>(
    column: &mut [T],
    slots: &ActiveSlots,
    update: impl Fn(usize, &mut T) + Sync,
) {
    // A column of units as long as `column` (a Vec of zero-sized values allocates nothing).
    let mut nothing = vec![(); column.len()];
    for_each_active2(column, &mut nothing, slots, |k, element, _| update(k, element));
}

/// `for_each_active` over two columns at once.
pub fn for_each_active2<T: Send, U: Send>(
    first: &mut [T],
    second: &mut [U],
    slots: &ActiveSlots,
    update: impl Fn(usize, &mut T, &mut U) + Sync,
) {
    let (first, second) = (DistinctSlots::new(first), DistinctSlots::new(second));
    slots.par_iter().enumerate().with_min_len(MIN_PARALLEL_SLOTS).for_each(|(k, &slot)| {
        let slot = slot as usize;
        // SAFETY: the slots are distinct (checked when `slots` was made), so
        // this call is the only one to reach these elements.
        unsafe { update(k, first.element(slot), second.element(slot)) }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_active_slot_is_updated_once_and_the_others_not_at_all() {
        let slots: Vec<u32> = (0..10_000).filter(|s| s % 3 != 1).collect();
        let mut column = vec![0u32; 10_000];
        let mut second = vec![0.0f64; 10_000];
        let slots = ActiveSlots::new(slots);
        for_each_active2(&mut column, &mut second, &slots, |k, a, b| {
            *a += 1 + k as u32;
            *b = 0.5;
        });
        for (s, (&a, &b)) in column.iter().zip(&second).enumerate() {
            let k = slots.iter().position(|&slot| slot as usize == s);
            assert_eq!(a, k.map_or(0, |k| 1 + k as u32), "slot {s}");
            assert_eq!(b, if k.is_some() { 0.5 } else { 0.0 }, "slot {s}");
        }
        for_each_active(&mut column, &slots, |_, a| *a *= 2);
        assert!(slots.iter().enumerate().all(|(k, &s)| column[s as usize] == 2 + 2 * k as u32));
    }

    #[test]
    #[should_panic(expected = "rise strictly")]
    fn a_repeated_slot_is_refused() {
        ActiveSlots::new(vec![1, 2, 2]);
    }
}
