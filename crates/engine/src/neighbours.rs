//! Neighbour searches on the shared tree: k nearest neighbours and balls.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::tree::{box_box_distance2, point_box_distance2, Bounds, Frame, Node, Tree};

#[inline]
pub(crate) fn distance2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Where run `i` lies among members stored one after another, given where
/// each run ends.
fn run_range(ends: &[usize], i: usize) -> std::ops::Range<usize> {
    (if i == 0 { 0 } else { ends[i - 1] })..ends[i]
}

/// The neighbour lists of a sequence of particles (of a search group),
/// stored one after another: no allocation per list.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NeighbourLists {
    ends: Vec<usize>,
    members: Vec<u32>,
}

impl NeighbourLists {
    /// No list yet, with room for `lists` lists of `members` members in all.
    pub fn with_capacity(lists: usize, members: usize) -> Self {
        NeighbourLists { ends: Vec::with_capacity(lists), members: Vec::with_capacity(members) }
    }

    /// Number of lists.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// True when there is no list.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// List `i`.
    pub fn get(&self, i: usize) -> &[u32] {
        &self.members[run_range(&self.ends, i)]
    }

    /// Every member of every list, in order.
    pub fn members(&self) -> &[u32] {
        &self.members
    }

    /// Appends a list: those of `candidates` that `keep` accepts. Branch-free
    /// (a neighbour is kept or not about as often as not).
    pub fn push_kept<C: Copy>(
        &mut self,
        candidates: impl ExactSizeIterator<Item = C>,
        member: impl Fn(C) -> u32,
        keep: impl Fn(C) -> bool,
    ) {
        let start = self.members.len();
        self.members.resize(start + candidates.len(), 0);
        let room = &mut self.members[start..];
        let mut kept = 0;
        for c in candidates {
            room[kept] = member(c);
            kept += keep(c) as usize;
        }
        self.members.truncate(start + kept);
        self.ends.push(self.members.len());
    }
}

/// The neighbour lists of a sequence of particles as its parts (the search
/// groups) wrote them, each part's lists one after another, without copying
/// them into one buffer: list i is list `local` of part `part` in `index`.
#[derive(Default)]
pub struct PartedLists {
    parts: Vec<NeighbourLists>,
    index: Vec<(u32, u32)>,
}

impl PartedLists {
    /// The lists of `parts`, in order.
    pub fn new(parts: Vec<NeighbourLists>) -> Self {
        let index = parts
            .iter()
            .enumerate()
            .flat_map(|(p, part)| (0..part.len() as u32).map(move |j| (p as u32, j)))
            .collect();
        PartedLists { parts, index }
    }

    /// Number of lists.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// True when there is no list.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// List `i`.
    pub fn get(&self, i: usize) -> &[u32] {
        let (part, local) = self.index[i];
        self.parts[part as usize].get(local as usize)
    }

    /// The parts, in order.
    pub fn parts(&self) -> &[NeighbourLists] {
        &self.parts
    }
}

/// Candidates for the neighbour lists of a sequence of particles, one run
/// per particle of slots and their squared distances (side by side, for the
/// vector scan that writes them); the run after the last closed one is open
/// for appending.
#[derive(Default)]
pub struct Candidates {
    ends: Vec<usize>,
    slots: Vec<u32>,
    distance2: Vec<f64>,
}

impl Candidates {
    /// No run yet, with room for `runs` runs of `members` members in all.
    pub fn with_capacity(runs: usize, members: usize) -> Self {
        Candidates {
            ends: Vec::with_capacity(runs),
            slots: Vec::with_capacity(members),
            distance2: Vec::with_capacity(members),
        }
    }

    /// Members in all, the open run's included.
    pub fn members_len(&self) -> usize {
        self.slots.len()
    }

    fn run(&self, range: std::ops::Range<usize>) -> (&[u32], &[f64]) {
        (&self.slots[range.clone()], &self.distance2[range])
    }

    /// Closed run `i`: slots and squared distances.
    pub fn get(&self, i: usize) -> (&[u32], &[f64]) {
        self.run(run_range(&self.ends, i))
    }

    fn open_start(&self) -> usize {
        self.ends.last().copied().unwrap_or(0)
    }

    /// The open run.
    pub fn open(&self) -> (&[u32], &[f64]) {
        self.run(self.open_start()..self.slots.len())
    }

    /// Appends a member to the open run.
    pub fn push(&mut self, slot: u32, distance2: f64) {
        self.slots.push(slot);
        self.distance2.push(distance2);
    }

    /// Closes the open run as it is.
    pub fn close(&mut self) {
        self.ends.push(self.slots.len());
    }

    /// Closes the open run emptied.
    pub fn close_empty(&mut self) {
        let start = self.open_start();
        self.slots.truncate(start);
        self.distance2.truncate(start);
        self.close();
    }
}

/// Most values `kth_smallest_near` takes, and most values it moves past on
/// either side of its guess, before it selects instead.
const NEAR_VALUES_MAX: usize = 64;
const NEAR_STEPS_MAX: usize = 8;

/// The `k`-th smallest (from 1) of `values` (not negative, such as squared
/// distances), the value `select_nth_unstable_by(k - 1, f64::total_cmp)`
/// puts in place, found faster when `guess` lies within a few values of it
/// (the previous 2h beside the new one): only the side of the guess that
/// holds it is searched, by taking its largest (or smallest) value out
/// until the count is reached, without a branch per value.
pub(crate) fn kth_smallest_near(values: &mut [f64], k: usize, guess: f64) -> f64 {
    assert!(k >= 1 && k <= values.len(), "k = {k} of {} values", values.len());
    debug_assert!(values.iter().all(|&v| v.is_nan() || v >= 0.0));
    if values.len() <= NEAR_VALUES_MAX {
        if let Some(kth) = kth_by_extraction(values, k, guess) {
            return kth;
        }
    }
    *values.select_nth_unstable_by(k - 1, f64::total_cmp).1
}

/// `kth_smallest_near` when the k-th value lies fewer than `NEAR_STEPS_MAX`
/// values from the guess and no value is NaN; None otherwise.
fn kth_by_extraction(values: &[f64], k: usize, guess: f64) -> Option<f64> {
    let mut below = 0;
    let mut ordered = 0;
    for &v in values {
        below += (v < guess) as usize;
        ordered += (v >= guess) as usize;
    }
    if ordered + below != values.len() {
        return None;
    }
    if below >= k {
        (below - k < NEAR_STEPS_MAX).then(|| taken_last::<true>(values, guess, below - k + 1))
    } else {
        (k - below <= NEAR_STEPS_MAX).then(|| taken_last::<false>(values, guess, k - below))
    }
}

/// The `steps`-th largest of the values below `guess` (`FROM_TOP`), or the
/// `steps`-th smallest of those at or above it.
fn taken_last<const FROM_TOP: bool>(values: &[f64], guess: f64, steps: usize) -> f64 {
    // The answer's side, the rest and the padding to whole lanes never taken.
    let padding = if FROM_TOP { f64::NEG_INFINITY } else { f64::INFINITY };
    let mut side = [padding; NEAR_VALUES_MAX];
    for (kept, &v) in side.iter_mut().zip(values) {
        let on_side = if FROM_TOP { v < guess } else { v >= guess };
        *kept = if on_side { v } else { padding };
    }
    let side = &mut side[..values.len().div_ceil(4) * 4];
    let pick = |a: f64, b: f64| {
        if FROM_TOP {
            if a > b {
                a
            } else {
                b
            }
        } else if a < b {
            a
        } else {
            b
        }
    };
    let mut taken = padding;
    for _ in 0..steps {
        let mut best = [side[0], side[1], side[2], side[3]];
        for lane in side[4..].chunks_exact(4) {
            best = std::array::from_fn(|i| pick(best[i], lane[i]));
        }
        taken = pick(pick(best[0], best[1]), pick(best[2], best[3]));
        let at = side.iter().position(|&v| v == taken).unwrap_or(0);
        side[at] = padding;
    }
    taken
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

/// Distance from the particle in `slot` to its `k`-th nearest other particle,
/// with particles where `frame` places them.
///
/// The particle itself is not counted; `k` must be below the particle count.
pub fn kth_neighbour_distance<F: Frame>(frame: &F, slot: usize, k: usize) -> f64 {
    let tree = frame.tree();
    let x = frame.position(slot);
    let mut nearest: BinaryHeap<Candidate> = BinaryHeap::with_capacity(k + 1);
    let mut stack = vec![0u32];
    while let Some(id) = stack.pop() {
        let node = &tree.nodes[id as usize];
        if nearest.len() == k
            && frame.box_distance2(x, id as usize) >= nearest.peek().map_or(f64::INFINITY, |c| c.0)
        {
            continue;
        }
        if node.is_leaf() {
            for j in node.start as usize..node.end as usize {
                if j == slot {
                    continue;
                }
                let d2 = distance2(x, frame.position(j));
                if nearest.len() < k {
                    nearest.push(Candidate(d2));
                } else if d2 < nearest.peek().map_or(f64::INFINITY, |c| c.0) {
                    nearest.pop();
                    nearest.push(Candidate(d2));
                }
            }
        } else {
            // Nearer child last, so that it is searched first.
            let (l, r) = (node.left as usize, node.right as usize);
            if frame.box_distance2(x, l) <= frame.box_distance2(x, r) {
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

/// As `kth_neighbour_distance`, starting from a guess of the distance (e.g.
/// twice the previous smoothing length): all particles within a search
/// radius are gathered and the k-th nearest selected, the radius growing
/// until it holds k. The result is the same exact distance, found without a
/// heap, in one pass when the guess is good.
pub fn kth_neighbour_distance_near<F: Frame>(
    frame: &F,
    slot: usize,
    k: usize,
    guess: f64,
    scratch: &mut Vec<f64>,
) -> f64 {
    if !(guess > 0.0 && guess.is_finite()) || k == 0 {
        return kth_neighbour_distance(frame, slot, k);
    }
    let tree = frame.tree();
    let x = frame.position(slot);
    let mut radius = guess;
    let mut stack = Vec::with_capacity(64);
    loop {
        scratch.clear();
        let r2 = radius * radius;
        stack.push(0u32);
        while let Some(id) = stack.pop() {
            if frame.box_distance2(x, id as usize) >= r2 {
                continue;
            }
            let node = &tree.nodes[id as usize];
            if node.is_leaf() {
                for j in node.start as usize..node.end as usize {
                    let d2 = distance2(x, frame.position(j));
                    if d2 < r2 && j != slot {
                        scratch.push(d2);
                    }
                }
            } else {
                stack.push(node.right);
                stack.push(node.left);
            }
        }
        if scratch.len() >= k {
            return kth_smallest_near(scratch, k, radius * radius).sqrt();
        }
        if scratch.len() + 1 >= tree.len() || !radius.is_finite() {
            // Everything gathered, or positions gone non-finite: the heap search decides.
            return kth_neighbour_distance(frame, slot, k);
        }
        // Grow by the cube root of the missing fraction, with a margin.
        let fill = (k as f64 / scratch.len().max(1) as f64).cbrt();
        radius *= 1.1 * fill.max(1.1);
    }
}

/// Every particle b with |x_a − x_b| < 2 max(h_a, h_b) and its squared
/// distance, in slot order (see `within_either_reach`).
///
/// `smoothing` gives each slot's h, `reach_max` an upper bound on 2h within
/// each node (see `Tree::max_per_node`); the relation is symmetric, so the
/// pair lists of a and b agree.
pub fn mutual_ball<F: Frame>(
    frame: &F,
    slot: usize,
    smoothing: &[f64],
    reach_max: &[f64],
    out: &mut Vec<(u32, f64)>,
) {
    within_either_reach(frame, slot, 2.0 * smoothing[slot], 1.0, smoothing, reach_max, out);
}

/// Every particle b (the particle itself included) closer to the one in
/// `slot` than `own_reach` or `scale` × 2 h_b, with its squared distance, in
/// slot order. `reach_max` bounds 2h within each node.
pub fn within_either_reach<F: Frame>(
    frame: &F,
    slot: usize,
    own_reach: f64,
    scale: f64,
    smoothing: &[f64],
    reach_max: &[f64],
    out: &mut Vec<(u32, f64)>,
) {
    out.clear();
    let x = frame.position(slot);
    let distance2_to = |id: usize| frame.box_distance2(x, id);
    for_leaves_within_reach(frame.tree(), distance2_to, own_reach, scale, reach_max, |node| {
        for j in node.start as usize..node.end as usize {
            let r = own_reach.max(scale * 2.0 * smoothing[j]);
            let d2 = distance2(x, frame.position(j));
            if d2 < r * r {
                out.push((j as u32, d2));
            }
        }
    });
    debug_assert!(out.windows(2).all(|pair| pair[0].0 < pair[1].0));
}

/// Calls `visit` on every leaf, in slot order, that the pruning of the
/// walk keeps: a node is skipped when its squared distance (as
/// `distance2_to` gives it) is at least the square of `own_reach` and of
/// `scale` × its bound on 2h.
fn for_leaves_within_reach(
    tree: &Tree,
    distance2_to: impl Fn(usize) -> f64,
    own_reach: f64,
    scale: f64,
    reach_max: &[f64],
    mut visit: impl FnMut(&Node),
) {
    let mut stack = Vec::with_capacity(64);
    stack.push(0u32);
    while let Some(id) = stack.pop() {
        let node = &tree.nodes[id as usize];
        let reach = own_reach.max(scale * reach_max[id as usize]);
        if distance2_to(id as usize) >= reach * reach {
            continue;
        }
        if node.is_leaf() {
            visit(node);
        } else {
            // Left first: a left child owns the lower slots, so leaves come in slot order.
            stack.push(node.right);
            stack.push(node.left);
        }
    }
}

/// The shell of the vector scans of `Gathered::within_either_reach`, `$lanes`
/// candidates a turn with the intrinsics given (the same operations on
/// each lane as the scalar scan, so the same bits): each turn's squared
/// distances and squared reaches go to `$pack`, which writes the lanes in
/// reach, in order, at the two places given (room for `$lanes` each) and
/// returns how many they are. Returns how many entries the turns covered.
macro_rules! packed_scan {
    ($self:ident, $x:ident, $radius2:ident, $out:ident, $lanes:expr, $set1:ident, $loadu:ident,
     $sub:ident, $mul:ident, $add:ident, $max:ident,
     |$j:ident, $squared:ident, $limit:ident, $slots_at:ident, $distances_at:ident| $pack:block) => {{
        let whole = $self.slots.len() / $lanes * $lanes;
        let start = $out.slots.len();
        $out.slots.reserve(whole);
        $out.distance2.reserve(whole);
        // SAFETY: both columns have room for `start + whole` members.
        let (slot_room, distance2_room) =
            unsafe { ($out.slots.as_mut_ptr().add(start), $out.distance2.as_mut_ptr().add(start)) };
        let (x0, x1, x2) = ($set1($x[0]), $set1($x[1]), $set1($x[2]));
        let radius2 = $set1($radius2);
        let mut kept = 0;
        for $j in (0..whole).step_by($lanes) {
            // SAFETY: j + lanes <= whole <= the length of every column.
            let column = |c: &[f64]| unsafe { $loadu(c.as_ptr().add($j)) };
            let dx = $sub(x0, column(&$self.x));
            let dy = $sub(x1, column(&$self.y));
            let dz = $sub(x2, column(&$self.z));
            let $squared = $add($add($mul(dx, dx), $mul(dy, dy)), $mul(dz, dz));
            let $limit = $max(radius2, column(&$self.reach2));
            // SAFETY: kept <= j, so `lanes` entries from `kept` lie within
            // the room reserved.
            let ($slots_at, $distances_at) =
                unsafe { (slot_room.add(kept), distance2_room.add(kept)) };
            kept += $pack;
        }
        // SAFETY: the first `kept` entries past `start` have just been written.
        unsafe {
            $out.slots.set_len(start + kept);
            $out.distance2.set_len(start + kept);
        }
        whole
    }};
}

/// Relative margin on the squared reach of the test against a group's box.
pub(crate) const BOX_MARGIN: f64 = 1e-12;

/// Particles gathered near a group (`near_box`), side by side for a vector
/// scan: slots, positions (AU) and the square of each one's reach.
#[derive(Default)]
pub struct Gathered {
    slots: Vec<u32>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    reach2: Vec<f64>,
}

impl Gathered {
    /// Gathers what may lie within reach of some particle of `members`
    /// (what `near_box` finds about their box, where `frame` puts them),
    /// each particle b with reach `scale` × 2 `smoothing[b]`.
    pub fn gather<F: Frame>(
        &mut self,
        frame: &F,
        members: &[u32],
        own_reach: f64,
        scale: f64,
        smoothing: &[f64],
        reach_max: &[f64],
    ) {
        let members_box = bounding_box(members.iter().map(|&s| frame.position(s as usize)));
        near_box(frame, members_box, own_reach, scale, reach_max, &mut self.slots);
        let n = self.slots.len();
        for column in [&mut self.x, &mut self.y, &mut self.z, &mut self.reach2] {
            column.resize(n, 0.0);
        }
        // Whole leaves come, many of whose particles lie out of reach of
        // the members' box (their own reach and `own_reach` both): those are
        // dropped here, once, instead of in every member's scan. The margin
        // keeps any whose distance the rounding might put on the wrong side.
        let own_reach2 = own_reach * own_reach;
        let mut kept = 0;
        for k in 0..n {
            let b = self.slots[k];
            // Drifted once, not once per axis.
            let x = frame.position(b as usize);
            let reach2 = (scale * 2.0 * smoothing[b as usize]).powi(2);
            self.slots[kept] = b;
            [self.x[kept], self.y[kept], self.z[kept]] = x;
            self.reach2[kept] = reach2;
            let limit = own_reach2.max(reach2) * (1.0 + BOX_MARGIN);
            kept += (point_box_distance2(x, members_box) < limit) as usize;
        }
        for column in [&mut self.x, &mut self.y, &mut self.z, &mut self.reach2] {
            column.truncate(kept);
        }
        self.slots.truncate(kept);
    }

    /// The slots gathered, in slot order.
    pub fn slots(&self) -> &[u32] {
        &self.slots
    }

    /// Appends to the open run of `out` those closer to `x` than `radius`
    /// or their own reach, with their squared distances, in the gathered
    /// order: the test of `within_either_reach`, the same bits (max(a, b)² =
    /// max(a², b²) for a, b ≥ 0, rounding being monotonic).
    pub fn within_either_reach(&self, x: [f64; 3], radius: f64, out: &mut Candidates) {
        let radius2 = radius * radius;
        #[cfg(target_arch = "x86_64")]
        let scanned = if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the processor has just been found to support AVX-512F.
            unsafe { self.within_either_reach_avx512(x, radius2, out) }
        } else if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has just been found to support AVX2.
            unsafe { self.within_either_reach_avx2(x, radius2, out) }
        } else {
            0
        };
        #[cfg(not(target_arch = "x86_64"))]
        let scanned = 0;
        self.scan_from(scanned, x, radius2, out);
    }

    /// The scan of the entries from `first` on, one at a time.
    fn scan_from(&self, first: usize, x: [f64; 3], radius2: f64, out: &mut Candidates) {
        for j in first..self.slots.len() {
            let d2 = distance2(x, [self.x[j], self.y[j], self.z[j]]);
            if d2 < radius2.max(self.reach2[j]) {
                out.push(self.slots[j], d2);
            }
        }
    }

    /// The scan of `within_either_reach_avx2` eight at a time, the lanes in
    /// reach packed by the processor's compress instruction.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn within_either_reach_avx512(
        &self,
        x: [f64; 3],
        radius2: f64,
        out: &mut Candidates,
    ) -> usize {
        use std::arch::x86_64::*;
        packed_scan! { self, x, radius2, out, 8,
            _mm512_set1_pd, _mm512_loadu_pd, _mm512_sub_pd,
            _mm512_mul_pd, _mm512_add_pd, _mm512_max_pd,
            |j, squared, limit, slots_at, distances_at| {
                let inside = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(squared, limit);
                // SAFETY: j + 8 <= the slots' length; `slots_at` and
                // `distances_at` have room for eight (`packed_scan`).
                unsafe {
                    let slots = _mm512_castsi256_si512(_mm256_loadu_si256(
                        self.slots.as_ptr().add(j).cast(),
                    ));
                    let slots = _mm512_maskz_compress_epi32(inside as __mmask16, slots);
                    _mm512_storeu_pd(distances_at, _mm512_maskz_compress_pd(inside, squared));
                    _mm256_storeu_si256(slots_at.cast(), _mm512_castsi512_si256(slots));
                }
                inside.count_ones() as usize
            }
        }
    }

    /// The scan four at a time, without a branch (whether a candidate is in
    /// reach is a coin toss the predictor loses): the four distances and
    /// slots are written with those in reach moved to the front, and the
    /// count advanced by how many they are. Returns how many entries it
    /// covered.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn within_either_reach_avx2(
        &self,
        x: [f64; 3],
        radius2: f64,
        out: &mut Candidates,
    ) -> usize {
        use std::arch::x86_64::*;
        packed_scan! { self, x, radius2, out, 4,
            _mm256_set1_pd, _mm256_loadu_pd, _mm256_sub_pd,
            _mm256_mul_pd, _mm256_add_pd, _mm256_max_pd,
            |j, squared, limit, slots_at, distances_at| {
                let inside = _mm256_movemask_pd(_mm256_cmp_pd(squared, limit, _CMP_LT_OQ)) as usize;
                let load_order = |table: &[[i32; 8]; 16]| {
                    // SAFETY: the table's rows are 8 i32, one 256-bit load.
                    unsafe { _mm256_loadu_si256(table[inside].as_ptr().cast()) }
                };
                let distances = _mm256_castps_pd(_mm256_permutevar8x32_ps(
                    _mm256_castpd_ps(squared),
                    load_order(&PACK_DOUBLES),
                ));
                // SAFETY: j + 4 <= the slots' length; `slots_at` and
                // `distances_at` have room for four (`packed_scan`).
                unsafe {
                    let slots = _mm_loadu_si128(self.slots.as_ptr().add(j).cast());
                    let slots = _mm256_permutevar8x32_epi32(
                        _mm256_castsi128_si256(slots),
                        load_order(&PACK_WORDS),
                    );
                    _mm256_storeu_pd(distances_at, distances);
                    _mm_storeu_si128(slots_at.cast(), _mm256_castsi256_si128(slots));
                }
                inside.count_ones() as usize
            }
        }
    }
}

/// For each set of four lanes kept (bit i for lane i), the permutation of
/// 32-bit words that moves them, in order, to the front: of four doubles
/// (two words each) or of four 32-bit words.
const PACK_DOUBLES: [[i32; 8]; 16] = pack_order(2);
const PACK_WORDS: [[i32; 8]; 16] = pack_order(1);

const fn pack_order(words_per_lane: usize) -> [[i32; 8]; 16] {
    let mut table = [[0; 8]; 16];
    let mut kept_lanes = 0;
    while kept_lanes < 16 {
        let (mut lane, mut to) = (0, 0);
        while lane < 4 {
            if (kept_lanes >> lane) & 1 == 1 {
                let mut word = 0;
                while word < words_per_lane {
                    table[kept_lanes][to] = (lane * words_per_lane + word) as i32;
                    to += 1;
                    word += 1;
                }
            }
            lane += 1;
        }
        kept_lanes += 1;
    }
    table
}

/// The smallest box holding `points`.
pub(crate) fn bounding_box(points: impl Iterator<Item = [f64; 3]>) -> Bounds {
    points.fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(lo, hi), x| {
        (std::array::from_fn(|a| lo[a].min(x[a])), std::array::from_fn(|a| hi[a].max(x[a])))
    })
}

/// The particles of every leaf that may hold one closer to some point of
/// `members_box` than `own_reach` or than its own `scale` × 2h
/// (`reach_max` bounds 2h within each node), in slot order: a superset,
/// for a group of particles inside the box, of what `within_either_reach`
/// finds for each.
fn near_box<F: Frame>(
    frame: &F,
    members_box: Bounds,
    own_reach: f64,
    scale: f64,
    reach_max: &[f64],
    out: &mut Vec<u32>,
) {
    out.clear();
    let distance2_to = |id: usize| box_box_distance2(members_box, frame.bounds(id));
    for_leaves_within_reach(frame.tree(), distance2_to, own_reach, scale, reach_max, |leaf| {
        out.extend(leaf.start..leaf.end);
    });
}

#[cfg(test)]
mod tests {
    use super::{kth_smallest_near, Candidates, Gathered, NeighbourLists, PartedLists};

    #[test]
    fn kth_smallest_near_is_the_selections_value() {
        // Squared distances with ties (a coarse grid of values), every k
        // from 1 to the length, guesses on both sides, near and far.
        let mut state = 12345u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 40) % 50) as f64 * 0.125
        };
        for n in [1, 2, 5, 37, 64, 100] {
            let values: Vec<f64> = (0..n).map(|_| next()).collect();
            for k in 1..=n {
                let mut selected = values.clone();
                let expected = *selected.select_nth_unstable_by(k - 1, f64::total_cmp).1;
                for guess in [0.0, 0.5, expected, expected + 0.1, 3.0, 10.0] {
                    let found = kth_smallest_near(&mut values.clone(), k, guess);
                    assert_eq!(found.to_bits(), expected.to_bits(), "n {n}, k {k}, guess {guess}");
                }
            }
        }
    }

    #[test]
    fn every_scan_path_gives_the_same_candidates() {
        // 61 gathered particles (not a multiple of any lane count), about
        // half of them within reach of the point scanned for.
        let spread = |i: usize, step: f64| (i as f64 * step).fract() - 0.5;
        let n = 61;
        let gathered = Gathered {
            slots: (0..n as u32).map(|i| 3 * i + 1).collect(),
            x: (0..n).map(|i| spread(i, 0.618_034)).collect(),
            y: (0..n).map(|i| spread(i, 0.754_878)).collect(),
            z: (0..n).map(|i| 0.1 * spread(i, 0.569_840)).collect(),
            reach2: (0..n).map(|i| 0.02 * (1.0 + spread(i, 0.31))).collect(),
        };
        let (x, radius2) = ([0.05, -0.02, 0.01], 0.09);
        let mut scalar = Candidates::default();
        gathered.scan_from(0, x, radius2, &mut scalar);
        let kept = scalar.open().0.len();
        assert!(kept > 10 && kept < n - 10, "{kept} of {n} in reach");
        #[cfg(target_arch = "x86_64")]
        {
            type Path = unsafe fn(&Gathered, [f64; 3], f64, &mut Candidates) -> usize;
            let paths: [(&str, bool, Path); 2] = [
                (
                    "avx2",
                    std::arch::is_x86_feature_detected!("avx2"),
                    Gathered::within_either_reach_avx2,
                ),
                (
                    "avx512f",
                    std::arch::is_x86_feature_detected!("avx512f"),
                    Gathered::within_either_reach_avx512,
                ),
            ];
            for (name, _, path) in paths.into_iter().filter(|p| p.1) {
                let mut vector = Candidates::default();
                // SAFETY: the processor has just been found to support the path.
                let scanned = unsafe { path(&gathered, x, radius2, &mut vector) };
                gathered.scan_from(scanned, x, radius2, &mut vector);
                assert_eq!(vector.open(), scalar.open(), "{name}");
            }
        }
    }

    #[test]
    fn lists_stored_one_after_another_read_back_as_pushed() {
        // Candidates (slot, squared distance), kept below 1.0; one list
        // empty; the first list in one part, the others in a second.
        let candidates: [&[(u32, f64)]; 3] =
            [&[(3, 0.5), (4, 1.5), (9, 0.25)], &[(1, 2.0)], &[(2, 0.0), (5, 0.999), (6, 1.0)]];
        let expected: Vec<Vec<u32>> = candidates
            .iter()
            .map(|list| list.iter().filter(|c| c.1 < 1.0).map(|c| c.0).collect())
            .collect();
        let (mut first, mut second) = (NeighbourLists::default(), NeighbourLists::default());
        first.push_kept(candidates[0].iter().copied(), |c| c.0, |c| c.1 < 1.0);
        for list in &candidates[1..] {
            second.push_kept(list.iter().copied(), |c| c.0, |c| c.1 < 1.0);
        }
        assert_eq!(second.len(), 2);
        assert_eq!(second.members(), expected[1..].concat().as_slice());
        let all = PartedLists::new(vec![first, second]);
        assert_eq!(all.len(), 3);
        assert_eq!((0..3).map(|i| all.get(i).to_vec()).collect::<Vec<_>>(), expected);
    }
}
