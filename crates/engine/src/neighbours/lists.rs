//! Storage of neighbour lists: `NeighbourLists`, the one container the
//! searches write and the SPH sums read.

/// Where one list lies: its part and its members' range there.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Place {
    start: usize,
    len: u32,
    part: u32,
}

/// The neighbour lists of a sequence of particles, list `i` that of the
/// `i`-th, stored in parts: each list's members lie one after another in
/// its part, so that a search group writes its lists into a part of its own
/// (on one thread, with no allocation per list), and the groups' lists
/// become one sequence by moving their parts (`concat`), no member copied.
/// The list after the last one closed, in the last part, is open for
/// appending (`close` ends it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NeighbourLists {
    parts: Vec<Vec<u32>>,
    places: Vec<Place>,
}

impl NeighbourLists {
    /// No list yet, with room for `lists` lists of `members` members in all
    /// (in one part).
    pub fn with_capacity(lists: usize, members: usize) -> Self {
        NeighbourLists {
            parts: vec![Vec::with_capacity(members)],
            places: Vec::with_capacity(lists),
        }
    }

    /// The lists of `sequences`, one after another, their parts moved.
    pub fn concat(sequences: Vec<NeighbourLists>) -> Self {
        let mut all = NeighbourLists {
            parts: Vec::with_capacity(sequences.iter().map(|lists| lists.parts.len()).sum()),
            places: Vec::with_capacity(sequences.iter().map(NeighbourLists::len).sum()),
        };
        for lists in sequences {
            let first = all.parts.len() as u32;
            all.places.extend(lists.places.iter().map(|p| Place { part: first + p.part, ..*p }));
            all.parts.extend(lists.parts);
        }
        all
    }

    /// The same lists in one part that holds no more room than their members take.
    pub fn compact_copy(&self) -> Self {
        let mut copy =
            NeighbourLists::with_capacity(self.len(), self.parts.iter().map(Vec::len).sum());
        for i in 0..self.len() {
            copy.push(self.get(i).iter().copied());
        }
        copy
    }

    /// No list, the room of the last part kept (for lists built again and again).
    pub fn clear(&mut self) {
        let last = self.parts.pop();
        self.parts.clear();
        self.parts.extend(last.map(|mut part| {
            part.clear();
            part
        }));
        self.places.clear();
    }

    /// Number of lists.
    pub fn len(&self) -> usize {
        self.places.len()
    }

    /// True when there is no list.
    pub fn is_empty(&self) -> bool {
        self.places.is_empty()
    }

    /// List `i`.
    #[inline]
    pub fn get(&self, i: usize) -> &[u32] {
        let Place { start, len, part } = self.places[i];
        &self.parts[part as usize][start..start + len as usize]
    }

    /// Every member of every list, part by part.
    pub fn parts(&self) -> &[Vec<u32>] {
        &self.parts
    }

    /// Appends a list of `members` (no list being open).
    pub fn push(&mut self, members: impl IntoIterator<Item = u32>) {
        self.open_part().extend(members);
        self.close();
    }

    /// Where the open list starts in the last part.
    pub(super) fn open_start(&self) -> usize {
        match self.places.last() {
            Some(p) if p.part as usize + 1 == self.parts.len() => p.start + p.len as usize,
            _ => 0,
        }
    }

    /// The members of the last part, the open list's last among them.
    pub(super) fn last_part(&self) -> &[u32] {
        self.parts.last().map_or(&[], Vec::as_slice)
    }

    /// The last part, where the open list grows (made if there is none).
    pub(super) fn open_part(&mut self) -> &mut Vec<u32> {
        if self.parts.is_empty() {
            self.parts.push(Vec::new());
        }
        let last = self.parts.len() - 1;
        &mut self.parts[last]
    }

    /// Closes the open list as it is.
    pub(super) fn close(&mut self) {
        let start = self.open_start();
        let end = self.open_part().len();
        // A list holds distinct slots, which are u32.
        let len = (end - start) as u32;
        self.places.push(Place { start, len, part: (self.parts.len() - 1) as u32 });
    }

    /// Appends a list (no list being open): those of `candidates` that
    /// `keep` accepts. Branch-free (a neighbour is kept or not about as
    /// often as not).
    pub(super) fn push_kept<C: Copy>(
        &mut self,
        candidates: impl ExactSizeIterator<Item = C>,
        member: impl Fn(C) -> u32,
        keep: impl Fn(C) -> bool,
    ) {
        let members = self.open_part();
        let start = members.len();
        members.resize(start + candidates.len(), 0);
        let room = &mut members[start..];
        let mut kept = 0;
        for c in candidates {
            room[kept] = member(c);
            kept += keep(c) as usize;
        }
        members.truncate(start + kept);
        self.close();
    }

    /// The range of list `i` in its part.
    pub(super) fn range(&self, i: usize) -> std::ops::Range<usize> {
        let Place { start, len, .. } = self.places[i];
        start..start + len as usize
    }
}

#[cfg(test)]
mod tests {
    use super::NeighbourLists;

    #[test]
    fn lists_read_back_as_pushed_and_joined() {
        // Three lists, one left empty by `keep`; the first in one sequence,
        // the others in a second, then joined.
        let pushed: [&[u32]; 3] = [&[3, 4, 9], &[1], &[2, 5, 6, 8]];
        let keep = |b: u32| b.is_multiple_of(2) || b == 9;
        let expected: Vec<Vec<u32>> =
            pushed.iter().map(|list| list.iter().copied().filter(|&b| keep(b)).collect()).collect();
        let (mut first, mut second) = (NeighbourLists::default(), NeighbourLists::default());
        first.push_kept(pushed[0].iter().copied(), |b| b, keep);
        second.push(expected[1].iter().copied());
        second.push_kept(pushed[2].iter().copied(), |b| b, keep);
        assert_eq!(second.len(), 2);
        assert_eq!(second.parts(), &[expected[1..].concat()]);
        let all = NeighbourLists::concat(vec![first, second]);
        assert_eq!(all.len(), 3);
        assert_eq!((0..3).map(|i| all.get(i).to_vec()).collect::<Vec<_>>(), expected);
        let compact = all.compact_copy();
        assert_eq!(compact.parts().len(), 1);
        assert_eq!(compact.parts()[0].capacity(), compact.parts()[0].len());
        assert_eq!((0..3).map(|i| compact.get(i).to_vec()).collect::<Vec<_>>(), expected);
    }

    #[test]
    fn cleared_lists_are_empty_and_fill_again() {
        let mut lists = NeighbourLists::concat(vec![
            NeighbourLists::with_capacity(1, 4),
            NeighbourLists::with_capacity(1, 4),
        ]);
        lists.push([7, 8]);
        lists.clear();
        assert!(lists.is_empty());
        lists.push([1, 2, 3]);
        lists.push([]);
        assert_eq!(lists.len(), 2);
        assert_eq!((lists.get(0), lists.get(1)), (&[1, 2, 3][..], &[][..]));
    }
}
